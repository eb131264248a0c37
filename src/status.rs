//! The one refreshed line `balbot run` shows on a terminal while a long run
//! goes on; nothing at all when stdout is not a terminal (logs, CI).

use crate::observer::Snapshot;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::time::{Duration, Instant};

/// Refresh at most this often.
const REFRESH: Duration = Duration::from_millis(250);

pub struct StatusLine {
    bar: ProgressBar,
    started: Instant,
    last: Option<Instant>,
}

impl StatusLine {
    pub fn new() -> Self {
        let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stdout());
        bar.set_style(ProgressStyle::with_template("{msg}").unwrap_or_else(|_| ProgressStyle::default_spinner()));
        Self { bar, started: Instant::now(), last: None }
    }

    pub fn update(&mut self, snap: &Snapshot, restarts: u32) {
        if self.bar.is_hidden() || self.last.is_some_and(|t| t.elapsed() < REFRESH) {
            return;
        }
        self.last = Some(Instant::now());
        self.bar.set_message(line(self.started.elapsed(), snap, restarts));
    }

    /// A message that stays (on stderr), above the refreshed line.
    pub fn println(&self, text: &str) {
        self.bar.suspend(|| balbot_runtime::tell!("{text}"));
    }

    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Default for StatusLine {
    fn default() -> Self {
        Self::new()
    }
}

/// `elapsed 12.3 s | tick 12300 | misses 3 | skipped 0 | running | restarts 0`
pub fn line(elapsed: Duration, snap: &Snapshot, restarts: u32) -> String {
    format!(
        "elapsed {:.1} s | tick {} | misses {} | skipped {} | {} | restarts {restarts}",
        elapsed.as_secs_f64(),
        snap.last_seq.map_or("-".to_string(), |s| s.to_string()),
        snap.misses,
        snap.skipped,
        if snap.safe_mode { "SAFE MODE" } else { "running" },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_line_says_tick_misses_skips_mode_and_restarts() {
        let snap = Snapshot { last_seq: Some(42), misses: 3, skipped: 7, safe_mode: true, ..Default::default() };
        let l = line(Duration::from_millis(1500), &snap, 2);
        assert_eq!(l, "elapsed 1.5 s | tick 42 | misses 3 | skipped 7 | SAFE MODE | restarts 2");
    }
}
