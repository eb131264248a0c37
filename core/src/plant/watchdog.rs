//! The plant's watchdog, as real drives have (ODrive `watchdog_timeout`,
//! moteus `servo.default_timeout_s`, VESC's app timeout): no valid torque for
//! N consecutive periods puts the drives in safe mode until valid commands
//! return (automatically after M good ones, or only after an explicit
//! re-arm). It arms on the first valid command: before that the drives are
//! not yet active and no torque flows, which is no fault.

use balbot_model::RobotState;
use nalgebra::Vector2;
use serde::{Deserialize, Serialize};

/// What the drives do in safe mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SafeAction {
    /// No torque: the wheels roll freely.
    Zero,
    /// τ_i = −c (η_i − α̇): brake the motors' speed relative to the body [N·m·s/rad].
    Damping { gain_nm_s: f64 },
}

/// How safe mode ends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Resume {
    /// After this many consecutive valid commands.
    Auto { good_commands: u32 },
    /// Only after [`Watchdog::request_rearm`] (SIGUSR1 to the plant), then one valid command.
    Latched,
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WatchdogConfig {
    /// Consecutive periods without a valid command before safe mode.
    pub timeout_periods: u32,
    pub action: SafeAction,
    pub resume: Resume,
}

impl WatchdogConfig {
    /// Three periods, zero torque, resume after three good commands.
    pub const DEFAULT: Self =
        Self { timeout_periods: 3, action: SafeAction::Zero, resume: Resume::Auto { good_commands: 3 } };
}

impl Default for WatchdogConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Watchdog {
    cfg: WatchdogConfig,
    bad_streak: u32,
    good_streak: u32,
    safe: bool,
    rearm_requested: bool,
    armed: bool,
}

/// What a tick's verdict changed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transition {
    None,
    EnteredSafeMode,
    /// Safe mode ended after `good_streak` consecutive valid commands.
    Resumed {
        good_streak: u32,
    },
}

impl Watchdog {
    pub fn new(cfg: WatchdogConfig) -> Self {
        Self { cfg, bad_streak: 0, good_streak: 0, safe: false, rearm_requested: false, armed: false }
    }

    pub fn is_safe(&self) -> bool {
        self.safe
    }

    /// Ask a latched watchdog to resume on the next valid command.
    pub fn request_rearm(&mut self) {
        self.rearm_requested = true;
    }

    /// One tick's verdict: did a valid command arrive in time?
    pub fn tick(&mut self, valid: bool) -> Transition {
        self.armed |= valid;
        if !self.armed {
            return Transition::None;
        }
        if valid {
            self.bad_streak = 0;
            self.good_streak = self.good_streak.saturating_add(1);
        } else {
            self.good_streak = 0;
            self.bad_streak = self.bad_streak.saturating_add(1);
        }
        if !self.safe {
            if self.bad_streak >= self.cfg.timeout_periods {
                self.safe = true;
                self.rearm_requested = false;
                return Transition::EnteredSafeMode;
            }
            return Transition::None;
        }
        let resume = match self.cfg.resume {
            Resume::Auto { good_commands } => self.good_streak >= good_commands,
            Resume::Latched => valid && self.rearm_requested,
        };
        if resume {
            self.safe = false;
            self.rearm_requested = false;
            return Transition::Resumed { good_streak: self.good_streak };
        }
        Transition::None
    }

    /// The torque the drives apply in safe mode.
    pub fn safe_torque(&self, state: &RobotState) -> Vector2<f64> {
        match self.cfg.action {
            SafeAction::Zero => Vector2::zeros(),
            SafeAction::Damping { gain_nm_s } => {
                let relative = state.eta - Vector2::repeat(state.alpha_dot);
                -relative * gain_nm_s
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn enters_after_n_bad_and_resumes_after_m_good() {
        let mut w = Watchdog::new(WatchdogConfig::default());
        for _ in 0..10 {
            assert_eq!(w.tick(false), Transition::None, "not armed before the first valid command");
        }
        assert_eq!(w.tick(true), Transition::None);
        assert_eq!(w.tick(false), Transition::None);
        assert_eq!(w.tick(false), Transition::None);
        assert_eq!(w.tick(false), Transition::EnteredSafeMode);
        assert!(w.is_safe());
        assert_eq!(w.tick(true), Transition::None);
        assert_eq!(w.tick(true), Transition::None);
        assert_eq!(w.tick(false), Transition::None, "a bad one restarts the count");
        assert_eq!(w.tick(true), Transition::None);
        assert_eq!(w.tick(true), Transition::None);
        assert_eq!(w.tick(true), Transition::Resumed { good_streak: 3 });
        assert!(!w.is_safe());
    }

    #[test]
    fn latched_needs_a_rearm() {
        let mut w = Watchdog::new(WatchdogConfig { resume: Resume::Latched, ..WatchdogConfig::default() });
        w.tick(true);
        for _ in 0..3 {
            w.tick(false);
        }
        for _ in 0..100 {
            assert_eq!(w.tick(true), Transition::None);
        }
        w.request_rearm();
        assert_eq!(w.tick(false), Transition::None, "re-arm waits for a valid command");
        assert_eq!(w.tick(true), Transition::Resumed { good_streak: 1 });
    }

    #[test]
    fn damping_opposes_relative_wheel_speed() {
        let w = Watchdog::new(WatchdogConfig { action: SafeAction::Damping { gain_nm_s: 0.1 }, ..Default::default() });
        let s = RobotState { eta: Vector2::new(3.0, -1.0), alpha_dot: 1.0, ..Default::default() };
        assert_eq!(w.safe_torque(&s), Vector2::new(-0.2, 0.2));
    }
}
