//! The compute floor: one controller step and one plant step, alone.
//!
//! `cargo bench -p balbot-bench --bench step`

use balbot_core::control::Controller;
use balbot_model::Scenario;
use balbot_simulator::Simulator;
use criterion::{black_box, criterion_group, criterion_main, Criterion};
use nalgebra::Vector2;

fn scenario() -> Scenario {
    Scenario::builtin("balance-body").expect("built-in").expect("valid")
}

fn controller_step(c: &mut Criterion) {
    let scenario = scenario();
    let mut controller = Controller::for_scenario(&scenario).expect("a design").expect("closed loop");
    let mut state = scenario.initial_state();
    state.q[5] = 0.02;
    state.alpha_dot = -0.1;
    state.eta = Vector2::new(3.0, 2.9);
    let mut t = 0.0;
    c.bench_function("controller step (law, body form)", |b| {
        b.iter(|| {
            t += 1e-3;
            black_box(controller.step(black_box(&state), black_box(t)))
        })
    });
}

fn plant_step(c: &mut Criterion) {
    let scenario = scenario();
    let mut group = c.benchmark_group("plant step (1 ms, RK4)");
    for substeps in [1u32, 4, 16] {
        let mut spec = scenario.spec.clone();
        spec.substeps = substeps;
        let s = Scenario::from_spec(spec, "bench", None).expect("valid");
        let mut sim = Simulator::for_scenario(&s);
        let tau = Vector2::new(0.001, 0.0012);
        group.bench_function(format!("{substeps} sub-steps"), |b| b.iter(|| black_box(sim.step(black_box(&tau)))));
    }
    group.finish();
}

/// The clock every latency figure is read from.
fn clock(c: &mut Criterion) {
    c.bench_function("clock_gettime(CLOCK_MONOTONIC)", |b| b.iter(balbot_wire::clock::monotonic_ns));
}

criterion_group!(benches, controller_step, plant_step, clock);
criterion_main!(benches);
