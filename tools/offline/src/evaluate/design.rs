//! The LQR designs the evaluation runs, per robot: the linearisation
//! (A, B) about upright, the weights, the gain K and the closed loop's
//! eigenvalues — what the report lists so a reader can check the baseline.

use super::matrix::Robot;
use anyhow::{Context, Result};
use balbot_core::control::lqr::{design, LqrDesign};
use balbot_model::{Actuation, LqrWeights, Model, RobotParams};
use nalgebra::{Complex, DMatrix};

/// The control period every cell runs at [s].
pub const PERIOD_S: f64 = 1e-3;

/// One robot's design, as an exact-model cell builds it.
#[derive(Debug, Clone)]
pub struct RobotDesign {
    pub robot: Robot,
    pub weights: LqrWeights,
    pub design: LqrDesign,
    /// Eigenvalues of A − B K (continuous time, the discrete K) per channel [1/s].
    pub forward_eig: Vec<Complex<f64>>,
    pub yaw_eig: Vec<Complex<f64>>,
}

fn eig<const N: usize>(c: &balbot_core::control::lqr::Channel<N>) -> Vec<Complex<f64>> {
    let closed = c.a - c.b * c.k.transpose();
    DMatrix::from_column_slice(N, N, closed.as_slice()).complex_eigenvalues().iter().copied().collect()
}

/// The robot's parameters as a cell's plant has them.
pub fn params(robot: Robot) -> RobotParams {
    match robot {
        Robot::NxtIdeal => RobotParams::nxtway_gs(),
        Robot::NxtReal => RobotParams::nxtway_gs_imu(),
        Robot::CyberpodIdeal => RobotParams::cyberpod(),
        Robot::CyberpodReal => RobotParams::cyberpod_imu(),
    }
}

/// Every robot's design (body form, the evaluation's period, the default weights).
pub fn designs() -> Result<Vec<RobotDesign>> {
    Robot::ALL
        .iter()
        .map(|&robot| {
            let p = params(robot);
            let weights = LqrWeights::bryson(&p);
            let design = design(&Model::new(p), Actuation::Body, PERIOD_S, &weights)
                .with_context(|| format!("the LQR design for {}", robot.name()))?;
            Ok(RobotDesign { robot, forward_eig: eig(&design.forward), yaw_eig: eig(&design.yaw), weights, design })
        })
        .collect()
}
