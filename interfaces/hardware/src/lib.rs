//! The hardware interface: what an adapter implements to take the
//! simulator's place. A [`Backend`] (ros2_control's hardware interface:
//! configure → activate → read/write per tick → deactivate) is all an
//! adapter writes; the plant runtime (balbot-plant) runs the rest — the
//! tick core, the clock, the IPC, what the run leaves behind.
//!
//! The contract alone: no IO, no IPC, no simulator. An adapter in another
//! language implements the wire instead (docs/wire.md).

mod backend;

pub use backend::{Applied, Backend, BackendError};

// What an adapter implementing `Backend` names, from the versions this
// crate was built with.
pub use balbot_model::{nalgebra, RobotState, Scenario};
