//! `balbot scenarios --show NAME`: a scenario's robot — parameters, drive
//! and sensor limits — and plant settings, as TOML a robot file can reuse.

use balbot_model::Scenario;

/// The scenario's robot and plant settings as TOML, with a header line.
pub fn describe_scenario(s: &Scenario) -> anyhow::Result<String> {
    #[derive(serde::Serialize)]
    struct Shown<'a> {
        period_s: f64,
        duration_s: f64,
        command_limit_nm: Option<f64>,
        plant: &'a balbot_model::scenario::PlantSpec,
        robot: &'a balbot_model::RobotParams,
    }
    let shown = Shown {
        period_s: s.spec.control_period_s,
        duration_s: s.spec.duration_s,
        command_limit_nm: s.command_limit_nm(),
        plant: &s.spec.plant,
        robot: &s.robot,
    };
    let body = toml::to_string(&shown)?;
    Ok(format!("# {} ({}): {}\n{body}", s.spec.name, s.origin, s.spec.description))
}
