/*
 * balbot wire contract, version 3 — C view of interfaces/wire/src/samples.rs and
 * interfaces/wire/src/command.rs.
 *
 * Two fixed-size samples exchanged through iceoryx2 publish-subscribe
 * services (see docs/wire.md for service names, QoS and the per-tick
 * protocol, docs/adapters.md for the behaviour a plant owes), and the motion
 * command a commander sends the controller (docs/wire.md, "Motion
 * commands"). Every field's offset and size and every constant below are
 * checked against the Rust definitions by tests/c_header.rs. iceoryx2 type
 * names must be exactly BALBOT_STATE_TYPE_NAME, BALBOT_TORQUE_TYPE_NAME and
 * BALBOT_COMMAND_TYPE_NAME.
 *
 * This header is the byte layout only: talk to the services with iceoryx2's
 * own C or C++ bindings for version 0.10 (docs/adapters.md says how to get them).
 */
#ifndef BALBOT_WIRE_H
#define BALBOT_WIRE_H

#include <stdint.h>

#define BALBOT_WIRE_VERSION 3
#define BALBOT_STATE_TYPE_NAME "balbot::StateSample::v3"
#define BALBOT_TORQUE_TYPE_NAME "balbot::TorqueCommand::v3"
/* Versioned apart from the plant's wire (a commander is not an adapter). */
#define BALBOT_COMMAND_TYPE_NAME "balbot::MotionCommand::v1"

/* The attribute every balbot sample service is created with and required on
 * open (key = value); a service without it, or with more than one publisher
 * slot, is not balbot's and must be refused (docs/wire.md, Services). */
#define BALBOT_WIRE_ATTRIBUTE_KEY "balbot.wire"
#define BALBOT_WIRE_ATTRIBUTE_VALUE "1"

/* A peer a sample service refuses (another payload type or attribute, or
 * another publisher limit) notifies the event "balbot/<instance>/refused"
 * before it exits, with event id
 *   wire_version << 4 | service << 2 | reason
 * (docs/wire.md, Versions). Its settings never change with the version:
 * event_id_max_value, max_notifiers, max_listeners, max_nodes below; the
 * notifier created/dropped/dead events disabled. */
#define BALBOT_REFUSED_EVENT_ID_MAX 0xfffu
#define BALBOT_REFUSED_MAX_NOTIFIERS 16u
#define BALBOT_REFUSED_MAX_LISTENERS 4u
#define BALBOT_REFUSED_MAX_NODES 24u
#define BALBOT_REFUSED_STATE 0u          /* service */
#define BALBOT_REFUSED_TORQUE 1u
#define BALBOT_REFUSED_COMMAND 2u
#define BALBOT_REFUSED_STATS 3u
#define BALBOT_REFUSED_TYPES 0u          /* reason: another payload type */
#define BALBOT_REFUSED_ATTRIBUTES 1u     /* another wire attribute */
#define BALBOT_REFUSED_PUBLISHERS 2u     /* another publisher limit */

/* balbot_state_sample.applied_seq before any command, and in safe mode. */
#define BALBOT_NO_COMMAND UINT64_MAX
/* A time stamp this far past the receiver's clock is from the future [ns]. */
#define BALBOT_FUTURE_TOLERANCE_NS 1000000u

/* balbot_state_sample.flags */
#define BALBOT_STATE_SAFE_MODE (1u << 0)       /* the watchdog holds the drives in safe mode */
#define BALBOT_STATE_SATURATED (1u << 1)       /* a drive limit changed the command applied */
#define BALBOT_STATE_FALLEN (1u << 2)          /* |alpha| beyond the plant's fall limit */
#define BALBOT_STATE_DEADLINE_MISSED (1u << 3) /* the answer to the previous state missed its deadline */
#define BALBOT_STATE_LOCKSTEP (1u << 4)        /* no clock: the plant waits for every answer */
#define BALBOT_STATE_FINAL (1u << 5)           /* the last state of the run */
#define BALBOT_STATE_SKIPPED (1u << 6)         /* ticks before this one were skipped (overrun) */
#define BALBOT_STATE_DEFINED 0x7fu             /* other bits are reserved: zero */

/* balbot_state_sample.drive_status */
#define BALBOT_DRIVE_FAULT (1u << 0)            /* the drives deliver no torque */
#define BALBOT_DRIVE_OVER_CURRENT (1u << 1)
#define BALBOT_DRIVE_ENCODER_ERROR (1u << 2)
#define BALBOT_DRIVE_OVER_TEMPERATURE (1u << 3)
#define BALBOT_DRIVE_UNDER_VOLTAGE (1u << 4)
#define BALBOT_DRIVE_DEFINED 0x1fu             /* other bits are reserved: zero */

/* balbot_torque_command.flags */
#define BALBOT_TORQUE_SINGULAR (1u << 0)
#define BALBOT_TORQUE_INPUT_REJECTED (1u << 1)
#define BALBOT_TORQUE_OUTPUT_INVALID (1u << 2)
#define BALBOT_TORQUE_REINITIALISED (1u << 3)
#define BALBOT_TORQUE_STOOD_DOWN (1u << 4)
#define BALBOT_TORQUE_MOTION (1u << 5)         /* the outer loops ran: the *_ref fields are valid */
/* The torque is zero whenever one of these is set. */
#define BALBOT_TORQUE_ZERO_TORQUE (BALBOT_TORQUE_SINGULAR | BALBOT_TORQUE_INPUT_REJECTED | \
                                   BALBOT_TORQUE_OUTPUT_INVALID | BALBOT_TORQUE_STOOD_DOWN)
#define BALBOT_TORQUE_DEFINED 0x3fu            /* other bits are reserved: zero */

/* balbot_motion_command.mode */
#define BALBOT_MOTION_HOLD 0u     /* stop (shaped) and hold where the robot stops */
#define BALBOT_MOTION_VELOCITY 1u /* drive at v_m_s, turn at omega_rad_s */
#define BALBOT_MOTION_POSE 2u     /* go to (x_m, y_m), face theta_rad: turn, drive, turn */

/* balbot_motion_command.flags: none defined in v1; any bit set is rejected. */
#define BALBOT_COMMAND_DEFINED 0u

/* Plant -> controller, once per tick. 136 bytes, alignment 8. */
typedef struct balbot_state_sample {
    uint64_t seq;                /* tick number from 0; skips only where SKIPPED */
    uint64_t plant_time_ns;      /* seq x period */
    uint64_t publish_time_ns;    /* CLOCK_MONOTONIC at publish */
    double q[6];                 /* x [m], y [m], theta, phi1, phi2, alpha [rad] */
    double eta[2];               /* phi1', phi2' [rad/s] */
    double alpha_dot;            /* [rad/s] */
    uint64_t period_ns;          /* control period */
    uint64_t applied_seq;        /* seq whose answer the drives applied over the last period */
    double delivered_tau_nm[2];  /* torque the drives delivered over it [N m] */
    uint32_t flags;              /* BALBOT_STATE_* */
    uint32_t drive_status;       /* BALBOT_DRIVE_* */
} balbot_state_sample;

/* Controller -> plant, once per state. 128 bytes, alignment 8. */
typedef struct balbot_torque_command {
    uint64_t seq;               /* seq of the state answered */
    double tau_nm[2];           /* wheel torques (right, left) [N m], finite */
    uint64_t receive_time_ns;   /* CLOCK_MONOTONIC when the state was taken */
    uint64_t publish_time_ns;   /* CLOCK_MONOTONIC at publish */
    double alpha_d_rad;         /* diagnostics: reference */
    double e_alpha_rad;         /* diagnostics: alpha - alpha_d */
    double e_eta_rad_s[2];      /* diagnostics: eta - eta_r */
    uint32_t flags;             /* BALBOT_TORQUE_* */
    uint32_t capped_commands;   /* motion goals capped to the robot's envelope so far */
    double x_ref_m;             /* outer loops' reference (with BALBOT_TORQUE_MOTION, else 0) [m] */
    double y_ref_m;             /* [m] */
    double theta_ref_rad;       /* [rad] */
    double v_ref_m_s;           /* [m/s] */
    double omega_ref_rad_s;     /* [rad/s] */
    uint32_t rejected_commands; /* motion commands rejected so far */
    uint32_t reserved;          /* 0 */
} balbot_torque_command;

/* Commander -> controller, on balbot/<instance>/command. 72 bytes, alignment 8. */
typedef struct balbot_motion_command {
    uint64_t seq;                 /* increases with every command (keep-alives too) */
    uint64_t publish_time_ns;     /* CLOCK_MONOTONIC at publish */
    uint64_t start_plant_time_ns; /* plant time the goal holds from; 0: at once */
    uint32_t mode;                /* BALBOT_MOTION_* */
    uint32_t flags;               /* 0 (BALBOT_COMMAND_DEFINED) */
    double v_m_s;                 /* forward speed [m/s] (VELOCITY) */
    double omega_rad_s;           /* yaw rate [rad/s], counter-clockwise positive (VELOCITY) */
    double x_m;                   /* goal position [m] in the plant's frame (POSE) */
    double y_m;                   /* [m] (POSE) */
    double theta_rad;             /* goal heading [rad] (POSE) */
} balbot_motion_command;

#ifdef __cplusplus
static_assert(sizeof(balbot_state_sample) == 136, "balbot_state_sample layout");
static_assert(sizeof(balbot_torque_command) == 128, "balbot_torque_command layout");
static_assert(sizeof(balbot_motion_command) == 72, "balbot_motion_command layout");
#else
_Static_assert(sizeof(balbot_state_sample) == 136, "balbot_state_sample layout");
_Static_assert(sizeof(balbot_torque_command) == 128, "balbot_torque_command layout");
_Static_assert(sizeof(balbot_motion_command) == 72, "balbot_motion_command layout");
#endif

#endif /* BALBOT_WIRE_H */
