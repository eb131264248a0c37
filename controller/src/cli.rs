//! Command-line options of the controller binary (also what `balbot run` passes).

use balbot_core::control::tick::ControllerRules;
use balbot_runtime::arg;
use balbot_runtime::realtime::RtArgs;
use balbot_runtime::WaitMode;
use balbot_wire::services::DEFAULT_INSTANCE;
use clap::Parser;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "balbot-controller", version, about = "balbot's controller: the Mazur-Kędzierski law as a process")]
pub struct ControllerArgs {
    /// Built-in scenario name or TOML file (robot, gains, reference, row).
    pub scenario: String,
    /// Robot instance: services live under balbot/<instance>/.
    #[arg(long, default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// How to wait for the state: event (block) or spin (busy-poll).
    #[arg(long, default_value = "event")]
    pub wait: WaitMode,
    /// Spin mode: after taking a state, sleep through this share of its
    /// period before spinning for the next [0, 1). Default: 0 (spin
    /// throughout), or 0.5 under SCHED_FIFO with the kernel's RT throttling on.
    #[arg(long, value_parser = arg::share_below_one)]
    pub spin_guard: Option<f64>,
    /// Keep serving after the plant's final state (default: exit with it).
    #[arg(long)]
    pub keep_running: bool,
    /// No state for this many periods counts as an outage (plant gone):
    /// reported, and η_r re-initialised from the next state. Longer than the
    /// plant's watchdog, so a stall that the drives ride out is no outage.
    #[arg(long, default_value_t = ControllerRules::DEFAULT.state_timeout_periods, value_parser = arg::at_least_one)]
    pub state_timeout_periods: u32,
    /// ... and for at least this long [ms]: a host stall of a few
    /// milliseconds is no outage.
    #[arg(long, default_value_t = ControllerRules::DEFAULT.min_outage_ns as f64 / 1e6, value_parser = arg::non_negative)]
    pub state_timeout_min_ms: f64,
    /// |α| beyond which the robot is down and gets zero torque [rad].
    #[arg(long, default_value_t = ControllerRules::DEFAULT.fall_limit_rad, value_parser = arg::angle)]
    pub fall_limit: f64,
    /// Deadman: no motion command for this long [s of plant time] while
    /// a commander drives → stop (shaped) and hold where the robot stops.
    #[arg(long, default_value_t = ControllerRules::DEFAULT.command_timeout_s, value_parser = arg::seconds)]
    pub command_timeout: f64,
    /// Where to write controller-*.hgrm and controller-stats.toml.
    #[arg(long, default_value = "out/controller")]
    pub out: PathBuf,
    /// Which plant this controller serves: `operator` (the first one; after
    /// it is gone, the next only on SIGUSR1) or `siblings` (only processes
    /// with this controller's parent: its launcher's; what `balbot run`
    /// passes). States from any other publisher are never answered.
    #[arg(long, value_enum, default_value_t = balbot_runtime::arg::PairArg::Operator)]
    pub pair: balbot_runtime::arg::PairArg,
    #[command(flatten)]
    pub rt: RtArgs,
}

impl ControllerArgs {
    /// Every option at its default, for `scenario`.
    pub fn defaults(scenario: &str) -> Self {
        ControllerArgs::parse_from(["balbot-controller", scenario])
    }

    /// These options as the controller's arguments: the one place a field
    /// becomes a flag (the destructuring names every field;
    /// `the_arguments_parse_back_to_the_same_options` checks the spelling).
    pub fn to_argv(&self) -> Vec<String> {
        let ControllerArgs {
            scenario,
            instance,
            wait,
            spin_guard,
            keep_running,
            state_timeout_periods,
            state_timeout_min_ms,
            fall_limit,
            command_timeout,
            out,
            pair,
            rt,
        } = self;
        let mut v = vec![scenario.clone()];
        let mut opt = |flag: &str, value: String| v.extend([flag.to_string(), value]);
        opt("--instance", instance.clone());
        opt("--wait", wait.name().to_string());
        if let Some(g) = spin_guard {
            opt("--spin-guard", g.to_string());
        }
        opt("--state-timeout-periods", state_timeout_periods.to_string());
        opt("--state-timeout-min-ms", state_timeout_min_ms.to_string());
        opt("--fall-limit", fall_limit.to_string());
        opt("--command-timeout", command_timeout.to_string());
        opt("--out", out.display().to_string());
        opt("--pair", arg::value_name(*pair));
        if *keep_running {
            v.push("--keep-running".to_string());
        }
        v.extend(rt.to_argv());
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_arguments_parse_back_to_the_same_options() {
        let mut a = ControllerArgs::defaults("balance-body");
        a.instance = "robot-7".into();
        a.wait = WaitMode::Spin;
        a.spin_guard = Some(0.5);
        a.keep_running = true;
        a.state_timeout_periods = 11;
        a.state_timeout_min_ms = 0.1 + 0.2;
        a.fall_limit = 1.0;
        a.command_timeout = 0.75;
        a.out = "out/x y".into();
        a.pair = balbot_runtime::arg::PairArg::Siblings;
        a.rt = RtArgs { priority: Some(80), cpu: Some(1), no_mlock: true };
        let argv = a.to_argv();
        let back = ControllerArgs::parse_from(std::iter::once("balbot-controller".to_string()).chain(argv.clone()));
        assert_eq!(back, a, "{argv:?}");
    }
}
