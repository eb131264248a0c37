/*
 * balbot wire contract, version 2 — C view of wire/src/samples.rs.
 *
 * Two fixed-size samples exchanged through iceoryx2 publish-subscribe
 * services (see docs/wire.md for service names, QoS and the per-tick
 * protocol, docs/adapters.md for the behaviour a plant owes). Every field's
 * offset and size and every constant below are checked against the Rust
 * definitions by tests/c_header.rs. iceoryx2 type names must be exactly
 * BALBOT_STATE_TYPE_NAME and BALBOT_TORQUE_TYPE_NAME.
 *
 * This header is the byte layout only: talk to the services with iceoryx2's
 * own C or C++ bindings for version 0.10 (docs/adapters.md says how to get them).
 */
#ifndef BALBOT_WIRE_H
#define BALBOT_WIRE_H

#include <stdint.h>

#define BALBOT_WIRE_VERSION 2
#define BALBOT_STATE_TYPE_NAME "balbot::StateSample::v2"
#define BALBOT_TORQUE_TYPE_NAME "balbot::TorqueCommand::v2"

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
/* The torque is zero whenever one of these is set. */
#define BALBOT_TORQUE_ZERO_TORQUE (BALBOT_TORQUE_SINGULAR | BALBOT_TORQUE_INPUT_REJECTED | \
                                   BALBOT_TORQUE_OUTPUT_INVALID | BALBOT_TORQUE_STOOD_DOWN)
#define BALBOT_TORQUE_DEFINED 0x1fu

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

/* Controller -> plant, once per state. 80 bytes, alignment 8. */
typedef struct balbot_torque_command {
    uint64_t seq;             /* seq of the state answered */
    double tau_nm[2];         /* wheel torques (right, left) [N m], finite */
    uint64_t receive_time_ns; /* CLOCK_MONOTONIC when the state was taken */
    uint64_t publish_time_ns; /* CLOCK_MONOTONIC at publish */
    double alpha_d_rad;       /* diagnostics: reference */
    double e_alpha_rad;       /* diagnostics: alpha - alpha_d */
    double e_eta_rad_s[2];    /* diagnostics: eta - eta_r */
    uint32_t flags;           /* BALBOT_TORQUE_* */
    uint32_t reserved;        /* 0 */
} balbot_torque_command;

#ifdef __cplusplus
static_assert(sizeof(balbot_state_sample) == 136, "balbot_state_sample layout");
static_assert(sizeof(balbot_torque_command) == 80, "balbot_torque_command layout");
#else
_Static_assert(sizeof(balbot_state_sample) == 136, "balbot_state_sample layout");
_Static_assert(sizeof(balbot_torque_command) == 80, "balbot_torque_command layout");
#endif

#endif /* BALBOT_WIRE_H */
