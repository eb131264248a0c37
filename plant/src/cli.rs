//! Command-line options of the plant binary (also what `balbot run` passes).

use balbot_model::ApplyMode;
use balbot_runtime::arg;
use balbot_runtime::realtime::RtArgs;
use balbot_runtime::WaitMode;
use balbot_wire::services::DEFAULT_INSTANCE;
use clap::Parser;
use std::path::PathBuf;

#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "balbot-plant", version, about = "balbot's plant: the simulated robot on a fixed-rate clock")]
pub struct PlantArgs {
    /// Built-in scenario name or TOML file (robot, initial state, duration, rate).
    pub scenario: String,
    /// Robot instance: services live under balbot/<instance>/.
    #[arg(long, env = "BALBOT_INSTANCE", default_value = DEFAULT_INSTANCE)]
    pub instance: String,
    /// Tick rate [Hz]; overrides the scenario's control period.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Run length [s]; overrides the scenario's duration. 0: until SIGINT/SIGTERM.
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// When the torque answering state k is applied: `same-tick` (within
    /// tick k, by the deadline) or `next-tick` (at tick k + 1, as a fieldbus
    /// drive). Overrides the scenario's `plant.apply`.
    #[arg(long)]
    pub apply: Option<ApplyMode>,
    /// `same-tick`: answer deadline as a share of the period.
    #[arg(long, default_value_t = balbot_core::plant::tick::DEFAULT_DEADLINE_FRAC, value_parser = arg::share)]
    pub deadline_frac: f64,
    /// `next-tick`: the answer is due this long before the next tick [us].
    /// Default: min(20 us, a twentieth of the period).
    #[arg(long, value_parser = arg::non_negative)]
    pub apply_margin_us: Option<f64>,
    /// How to wait for the torque: event (block) or spin (busy-poll).
    #[arg(long, default_value = "event")]
    pub wait: WaitMode,
    /// Spin mode: sleep to this long before each tick, then spin to it [us].
    /// Default: min(200 us, a quarter period).
    #[arg(long, value_parser = arg::non_negative)]
    pub spin_margin_us: Option<f64>,
    /// Wait for every answer, no clock and no deadline.
    #[arg(long)]
    pub lockstep: bool,
    /// Who may pair with this plant as its controller: `operator` (the
    /// first controller; after it is gone, the next only on SIGUSR1) or
    /// `siblings` (only processes with this plant's parent: its launcher's;
    /// what `balbot run` passes). Samples from any other torque publisher
    /// are counted and never applied.
    #[arg(long, value_enum, default_value_t = balbot_runtime::arg::PairArg::Operator)]
    pub pair: balbot_runtime::arg::PairArg,
    /// Where to write trajectory.csv, plant-*.hgrm, plant-stats.toml.
    #[arg(long, default_value = "out/plant")]
    pub out: PathBuf,
    /// Do not write trajectory.csv (a service that runs for days; record
    /// with `balbot record` instead). Events and counters are still written.
    #[arg(long)]
    pub no_trajectory: bool,
    #[command(flatten)]
    pub rt: RtArgs,
    /// Wait this long for a controller before giving up [s].
    #[arg(long, default_value_t = 10.0, value_parser = arg::seconds)]
    pub startup_timeout: f64,
    /// |α| beyond which the robot counts as fallen [rad].
    #[arg(long, default_value_t = balbot_model::DEFAULT_FALL_LIMIT_RAD, value_parser = arg::angle)]
    pub fall_limit: f64,
    /// Watchdog: periods without a valid torque before safe mode.
    #[arg(long, default_value_t = balbot_core::plant::watchdog::WatchdogConfig::DEFAULT.timeout_periods, value_parser = arg::at_least_one)]
    pub watchdog_periods: u32,
    /// Safe mode: `zero` torque, or `damping` (brake relative wheel speed).
    #[arg(long, value_enum, default_value_t = SafeActionArg::Zero)]
    pub safe_action: SafeActionArg,
    /// Damping gain for `--safe-action damping` [N m s/rad].
    #[arg(long, default_value_t = 0.01, value_parser = arg::non_negative)]
    pub damping_gain: f64,
    /// Leave safe mode `auto`matically after --resume-after good commands,
    /// or only when `latched`: re-arm with SIGUSR1 to the plant.
    #[arg(long, value_enum, default_value_t = ResumeArg::Auto)]
    pub resume: ResumeArg,
    /// Good commands that end safe mode with `--resume auto`.
    #[arg(long, default_value_t = 3, value_parser = arg::at_least_one)]
    pub resume_after: u32,
}

/// What the drives do in safe mode (`--safe-action`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SafeActionArg {
    Zero,
    Damping,
}

/// How safe mode ends (`--resume`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ResumeArg {
    Auto,
    Latched,
}

impl PlantArgs {
    /// Every option at its default, for `scenario` (a launcher sets the
    /// fields it wants, typed, then hands [`PlantArgs::to_argv`] on).
    pub fn defaults(scenario: &str) -> Self {
        let mut a = PlantArgs::parse_from(["balbot-plant", scenario]);
        a.instance = DEFAULT_INSTANCE.to_string();
        a
    }

    /// These options as the plant's arguments: the one place a field
    /// becomes a flag (the destructuring names every field, so a new one
    /// cannot be forgotten; `the_arguments_parse_back_to_the_same_options`
    /// checks each flag's spelling).
    pub fn to_argv(&self) -> Vec<String> {
        let PlantArgs {
            scenario,
            instance,
            rate,
            duration,
            apply,
            deadline_frac,
            apply_margin_us,
            wait,
            spin_margin_us,
            lockstep,
            pair,
            out,
            no_trajectory,
            rt,
            startup_timeout,
            fall_limit,
            watchdog_periods,
            safe_action,
            damping_gain,
            resume,
            resume_after,
        } = self;
        let mut v = vec![scenario.clone()];
        let mut opt = |flag: &str, value: String| v.extend([flag.to_string(), value]);
        opt("--instance", instance.clone());
        if let Some(r) = rate {
            opt("--rate", r.to_string());
        }
        if let Some(d) = duration {
            opt("--duration", d.to_string());
        }
        if let Some(a) = apply {
            opt("--apply", a.name().to_string());
        }
        opt("--deadline-frac", deadline_frac.to_string());
        if let Some(m) = apply_margin_us {
            opt("--apply-margin-us", m.to_string());
        }
        opt("--wait", wait.name().to_string());
        if let Some(m) = spin_margin_us {
            opt("--spin-margin-us", m.to_string());
        }
        opt("--pair", arg::value_name(*pair));
        opt("--out", out.display().to_string());
        opt("--startup-timeout", startup_timeout.to_string());
        opt("--fall-limit", fall_limit.to_string());
        opt("--watchdog-periods", watchdog_periods.to_string());
        opt("--safe-action", arg::value_name(*safe_action));
        opt("--damping-gain", damping_gain.to_string());
        opt("--resume", arg::value_name(*resume));
        opt("--resume-after", resume_after.to_string());
        if *lockstep {
            v.push("--lockstep".to_string());
        }
        if *no_trajectory {
            v.push("--no-trajectory".to_string());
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
        let mut a = PlantArgs::defaults("balance-body");
        a.instance = "robot-7".into();
        a.rate = Some(1234.5);
        a.duration = Some(0.1 + 0.2);
        a.apply = Some(ApplyMode::NextTick);
        a.deadline_frac = 0.25;
        a.apply_margin_us = Some(15.0);
        a.wait = WaitMode::Spin;
        a.spin_margin_us = Some(50.0);
        a.lockstep = true;
        a.pair = balbot_runtime::arg::PairArg::Siblings;
        a.out = "out/x y".into();
        a.no_trajectory = true;
        a.rt = RtArgs { priority: Some(80), cpu: Some(1), no_mlock: true };
        a.startup_timeout = 2.5;
        a.fall_limit = 1.0;
        a.watchdog_periods = 7;
        a.safe_action = SafeActionArg::Damping;
        a.damping_gain = 0.02;
        a.resume = ResumeArg::Latched;
        a.resume_after = 9;
        let argv = a.to_argv();
        let back = PlantArgs::parse_from(std::iter::once("balbot-plant".to_string()).chain(argv.clone()));
        assert_eq!(back, a, "{argv:?}");
        let d = PlantArgs::defaults("balance-body");
        assert_eq!(PlantArgs::parse_from(std::iter::once("balbot-plant".to_string()).chain(d.to_argv())), d);
    }
}
