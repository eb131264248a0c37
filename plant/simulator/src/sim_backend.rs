//! The simulator as a plant backend: `write` holds the torque over one period
//! and integrates the model, so simulated time advances one tick per write.

use crate::simulator::Simulator;
use balbot_hardware::{Applied, Backend, BackendError};
use balbot_model::RobotState;
use nalgebra::Vector2;

pub struct SimBackend {
    sim: Simulator,
    active: bool,
    truth: RobotState,
    /// The command the drives hold between writes [N·m].
    held: Vector2<f64>,
}

impl SimBackend {
    pub fn new(sim: Simulator) -> Self {
        let truth = *sim.state();
        Self { sim, active: false, truth, held: Vector2::zeros() }
    }

    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }
}

impl Backend for SimBackend {
    fn name(&self) -> &'static str {
        "simulator"
    }

    fn configure(&mut self, period_ns: u64) -> Result<(), BackendError> {
        if period_ns != self.sim.period_ns() {
            return Err(BackendError::failed(
                "simulator",
                format!("loop period {period_ns} ns differs from the simulator's {} ns", self.sim.period_ns()),
            ));
        }
        Ok(())
    }

    fn activate(&mut self) -> Result<(), BackendError> {
        self.active = true;
        Ok(())
    }

    fn read(&mut self, tick: u64) -> Result<RobotState, BackendError> {
        // Skipped ticks (the plant woke late): the robot did not pause; the
        // drives held the last command over them, and the sensors (their
        // speed windows, the raw IMU's estimator) sampled at every tick as
        // a real IMU and encoder run at their own rate.
        while self.sim.tick() < tick {
            let _ = self.sim.measure();
            self.sim.step(&self.held);
        }
        self.truth = *self.sim.state();
        Ok(self.sim.measure())
    }

    fn ground_truth(&self) -> Option<RobotState> {
        Some(self.truth)
    }

    fn write(&mut self, tau_nm: &Vector2<f64>) -> Result<Applied, BackendError> {
        // Inactive drives deliver nothing, but the robot still moves (falls).
        self.held = if self.active { *tau_nm } else { Vector2::zeros() };
        Ok(self.sim.step(&self.held))
    }

    fn deactivate(&mut self) {
        self.active = false;
    }
}
