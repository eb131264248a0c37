/*
 * balbot wire contract, version 1 — C view of interfaces/src/wire.rs.
 *
 * Two fixed-size samples exchanged through iceoryx2 publish-subscribe
 * services (see docs/wire.md for service names, QoS and the per-tick
 * protocol). The layouts below are checked against the Rust definitions by
 * tests/c_header.rs; iceoryx2 type names must be exactly
 * BALBOT_STATE_TYPE_NAME and BALBOT_TORQUE_TYPE_NAME.
 */
#ifndef BALBOT_WIRE_H
#define BALBOT_WIRE_H

#include <stdint.h>

#define BALBOT_WIRE_VERSION 1
#define BALBOT_STATE_TYPE_NAME "balbot::StateSample::v1"
#define BALBOT_TORQUE_TYPE_NAME "balbot::TorqueCommand::v1"

/* StateSample.flags */
#define BALBOT_STATE_SAFE_MODE (1u << 0)
#define BALBOT_STATE_SATURATED (1u << 1)
#define BALBOT_STATE_FALLEN (1u << 2)
#define BALBOT_STATE_DEADLINE_MISSED (1u << 3)
#define BALBOT_STATE_LOCKSTEP (1u << 4)
#define BALBOT_STATE_FINAL (1u << 5)
#define BALBOT_STATE_SKIPPED (1u << 6) /* ticks before this one were skipped (overrun) */

/* TorqueCommand.flags */
#define BALBOT_TORQUE_SINGULAR (1u << 0)
#define BALBOT_TORQUE_INPUT_REJECTED (1u << 1)
#define BALBOT_TORQUE_OUTPUT_INVALID (1u << 2)
#define BALBOT_TORQUE_REINITIALISED (1u << 3)
#define BALBOT_TORQUE_STOOD_DOWN (1u << 4)

/* Plant -> controller, once per tick. 112 bytes, alignment 8. */
typedef struct balbot_state_sample {
    uint64_t seq;             /* tick number from 0; skips only where SKIPPED */
    uint64_t plant_time_ns;   /* seq x period */
    uint64_t publish_time_ns; /* CLOCK_MONOTONIC at publish */
    double q[6];              /* x [m], y [m], theta, phi1, phi2, alpha [rad] */
    double eta[2];            /* phi1', phi2' [rad/s] */
    double alpha_dot;         /* [rad/s] */
    uint64_t period_ns;       /* control period */
    uint32_t flags;           /* BALBOT_STATE_* */
    uint32_t reserved;        /* 0 */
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
static_assert(sizeof(balbot_state_sample) == 112, "balbot_state_sample layout");
static_assert(sizeof(balbot_torque_command) == 80, "balbot_torque_command layout");
#else
_Static_assert(sizeof(balbot_state_sample) == 112, "balbot_state_sample layout");
_Static_assert(sizeof(balbot_torque_command) == 80, "balbot_torque_command layout");
#endif

#endif /* BALBOT_WIRE_H */
