//! The compute floor: the controller step and the plant step alone, timed
//! one call at a time in this process (hot caches: a lower bound for what
//! the loops see).

use balbot_core::control::Controller;
use balbot_model::Scenario;
use balbot_runtime::latency::Latency;
use balbot_simulator::Simulator;
use balbot_wire::clock::monotonic_ns;

pub struct ComputeFloor {
    pub controller_step: Latency,
    pub plant_step: Latency,
}

/// Time `iterations` controller steps and plant steps of `scenario`.
pub fn measure(scenario: &Scenario, iterations: u64) -> ComputeFloor {
    let mut controller = Controller::for_scenario(scenario).expect("a design").expect("a closed-loop scenario");
    let mut sim = Simulator::for_scenario(scenario);
    let (mut c, mut p) = (Latency::new(), Latency::new());
    let period_s = scenario.spec.control_period_s;
    for k in 0..iterations {
        let state = *sim.state();
        let t0 = monotonic_ns();
        let out = controller.step(&state, k as f64 * period_s);
        let t1 = monotonic_ns();
        sim.step(&std::hint::black_box(out.tau_nm));
        let t2 = monotonic_ns();
        c.record_ns(t1 - t0);
        p.record_ns(t2 - t1);
        if k % 10_000 == 9_999 {
            // Keep the robot in its envelope over long measurements.
            sim = Simulator::for_scenario(scenario);
            controller.reset();
        }
    }
    ComputeFloor { controller_step: c, plant_step: p }
}
