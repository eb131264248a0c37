//! `balbot scenarios --show NAME`: a scenario's robot — parameters, drive
//! and sensor limits — its plant settings and its controller (the law, its
//! gains or the LQR weights in force), as TOML a robot file can reuse.

use balbot_model::{ControllerKind, Scenario};

/// The scenario's robot and plant settings as TOML, with a header line.
pub fn describe_scenario(s: &Scenario) -> anyhow::Result<String> {
    #[derive(serde::Serialize)]
    struct Shown<'a> {
        period_s: f64,
        duration_s: f64,
        command_limit_nm: Option<f64>,
        plant: &'a balbot_model::scenario::PlantSpec,
        #[serde(skip_serializing_if = "Option::is_none")]
        controller: Option<ShownController>,
        robot: &'a balbot_model::RobotParams,
    }
    /// The law and what it runs with: the paper's gains, or the LQR's weights in force.
    #[derive(serde::Serialize)]
    struct ShownController {
        kind: &'static str,
        #[serde(skip_serializing_if = "Option::is_none")]
        gains: Option<balbot_model::Gains>,
        #[serde(skip_serializing_if = "Option::is_none")]
        lqr: Option<balbot_model::LqrWeights>,
    }
    let shown = Shown {
        period_s: s.spec.control_period_s,
        duration_s: s.spec.duration_s,
        command_limit_nm: s.command_limit_nm(),
        plant: &s.spec.plant,
        controller: s.spec.controller.as_ref().map(|c| match c.kind {
            ControllerKind::Paper => ShownController { kind: "paper", gains: Some(c.paper_gains()), lqr: None },
            ControllerKind::Lqr => {
                ShownController { kind: "lqr", gains: None, lqr: Some(c.lqr_weights(&s.controller_robot)) }
            }
        }),
        robot: &s.robot,
    };
    let body = toml::to_string(&shown)?;
    Ok(format!("# {} ({}): {}\n{body}", s.spec.name, s.origin, s.spec.description))
}
