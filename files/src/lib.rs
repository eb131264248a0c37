//! The CSV files a plant leaves: `trajectory.csv` (one row per tick, with
//! the contact forces), `plant-events.csv` and `plant-timeline.csv`, written
//! off the tick by [`files::CsvRecorder`], and read back by the tools that
//! report, merge and replay them. The simulator plant records with it; an
//! adapter may (it adds csv, nothing of the simulator).

pub mod files;
pub mod timeline;
pub mod trajectory;

pub use files::CsvRecorder;
pub use trajectory::TrajectoryRow;
