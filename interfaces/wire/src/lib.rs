#![deny(missing_docs)]
//! # balbot-wire: the contract between a balbot controller and its plant
//!
//! Everything a plant — balbot's simulator or your hardware adapter — needs
//! to talk to `balbot-controller`, and nothing else: the two samples and
//! their flags ([`StateSample`], [`TorqueCommand`]), the iceoryx2 service
//! names and quality of service ([`services`]), the ports of each role
//! ([`ports`]), CLOCK_MONOTONIC time stamps ([`clock`]), a wait for the
//! peer that ends at its deadline and that a flood of notifications cannot
//! spin ([`wait`]), and the iceoryx2 configuration every peer must share,
//! with the check of its root directory ([`iceoryx`]), and the one event
//! that never changes with the wire version, by which a refused peer says
//! so ([`refusal`]). It depends on
//! iceoryx2 0.10, on bytemuck for the samples' plain-byte views, and on
//! toml (iceoryx2's own) to name a bad line of the configuration.
//!
//! The byte layout, per-tick protocol and behaviour rules are in
//! `docs/wire.md` and `docs/adapters.md`; `docs/balbot_wire.h` is the C view.
//!
//! One tick of a plant, in full (a stand-in controller answers here, so the
//! example runs by itself):
//!
//! ```
//! use balbot_wire::clock::monotonic_ns;
//! use balbot_wire::ports::{ControllerPorts, PlantPorts};
//! use balbot_wire::services::ServiceNames;
//! use balbot_wire::wait::{EventWait, Wake};
//! use balbot_wire::{state_flags, StateSample, TorqueCommand, NO_COMMAND};
//!
//! let names = ServiceNames::new(&format!("doc-{}", std::process::id()))?;
//! let controller = ControllerPorts::open("doc-controller", &names)?;
//! let plant = PlantPorts::open("doc-plant", &names)?;
//! assert!(plant.services.controller_connected());
//!
//! // The plant publishes state 0 (loaned in shared memory, written in place)
//! // and wakes the controller.
//! let period_ns = 1_000_000;
//! let sample = plant.state.loan_uninit()?.write_payload(StateSample {
//!     seq: 0,
//!     publish_time_ns: monotonic_ns(),
//!     period_ns,
//!     applied_seq: NO_COMMAND,
//!     ..Default::default()
//! });
//! sample.send()?;
//! plant.state_ready.notify()?;
//!
//! // The controller answers with the same seq.
//! let state = *controller.state.receive()?.expect("state 0 is there");
//! controller.torque.send_copy(TorqueCommand {
//!     seq: state.seq,
//!     tau_nm: [0.01, 0.01],
//!     publish_time_ns: monotonic_ns(),
//!     ..Default::default()
//! })?;
//! controller.torque_ready.notify()?;
//!
//! // The plant waits for the answer until its deadline, not a jiffy longer.
//! let deadline = state.publish_time_ns + period_ns / 2;
//! let answer = loop {
//!     if let Some(t) = plant.torque.receive()? {
//!         break Some(*t);
//!     }
//!     if EventWait::PRECISE.until(&plant.torque_ready, deadline) == Wake::Deadline {
//!         break None;
//!     }
//! };
//! assert_eq!(answer.map(|t| t.seq), Some(0));
//! assert!(!state.has(state_flags::SAFE_MODE));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#[cfg(feature = "ipc")]
pub mod clock;
mod command;
pub mod exit;
#[cfg(feature = "ipc")]
pub mod iceoryx;
#[cfg(feature = "ipc")]
pub mod ports;
mod publisher;
pub mod refusal;
mod samples;
#[cfg(feature = "ipc")]
pub mod services;
mod stats;
#[cfg(feature = "ipc")]
pub mod wait;

pub use command::{command_flags, motion_mode, MotionCommand, COMMAND_BUFFER, COMMAND_TYPE_NAME};
pub use publisher::PublisherInfo;
pub use samples::{
    drive_status, ns_to_s, plant_time_ns, state_flags, torque_flags, StateSample, TorqueCommand, FUTURE_TOLERANCE_NS,
    NO_COMMAND, STATE_TYPE_NAME, TORQUE_TYPE_NAME, WIRE_VERSION,
};
pub use stats::{stats_role, LatencyStats, StatsSample, STATS_TYPE_NAME};
