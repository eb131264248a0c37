//! balbot's benchmark harness. The compute floor (controller step, plant step)
//! is measured by the criterion benchmarks in `benches/step.rs`.
