//! balbot without a clock: drivers of both tick cores that need no other
//! process — lockstep with the simulator (`offline`), a recorded run's
//! timeline re-run (`replay_timeline`) — and what is built on them: the
//! control-quality matrix (`evaluate`) and the PNG panels (`plot`).

pub mod evaluate;
pub mod offline;
pub mod plot;
pub mod replay_timeline;
