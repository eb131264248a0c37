//! The points of the plant contract, as pure functions of what the checker
//! saw: each returns PASS or FAIL with the figure it measured and the
//! threshold it was held to.

use super::peer::Seen;
use balbot_wire::{drive_status, state_flags, StateSample, NO_COMMAND};

/// Tolerance on the publishing rate (median interval vs period).
pub const RATE_TOLERANCE: f64 = 0.05;
/// Share of served ticks whose answer must land in time: a plant that does
/// not wait for its answer (or looks for the wrong seq) misses nearly all,
/// a plant on a loaded host some; the figure says which.
pub const MIN_ANSWERED_SHARE: f64 = 0.5;
/// Share of served ticks whose drive feedback must name the command in force.
pub const MIN_FEEDBACK_SHARE: f64 = 0.95;
/// Periods beyond `resume_after` a plant may take to leave safe mode once
/// answers return: answers that miss their deadline on a loaded host
/// restart its count of good commands.
pub const RESUME_SLACK_PERIODS: u64 = 10;
/// Delivered torque vs the command at the end of a plateau: this share of
/// the command, plus a floor [N·m] for a drive's measurement noise.
pub const TORQUE_RELATIVE_TOLERANCE: f64 = 0.05;
pub const TORQUE_ABSOLUTE_TOLERANCE_NM: f64 = 1e-6;

/// One point of the contract.
#[derive(Debug, Clone)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub figure: String,
}

pub fn check(name: &'static str, passed: bool, figure: String) -> Check {
    Check { name, passed, figure }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The median interval between publishes, against the period the states claim.
pub fn rate(name: &'static str, seen: &[Seen]) -> Check {
    let period = seen.first().map_or(0, |s| s.sample.period_ns);
    let intervals: Vec<f64> = seen
        .windows(2)
        .map(|w| {
            let steps = w[1].sample.seq.saturating_sub(w[0].sample.seq).max(1) as f64;
            (w[1].sample.publish_time_ns as f64 - w[0].sample.publish_time_ns as f64) / steps
        })
        .collect();
    let med = median(intervals);
    let ok = period > 0 && ((med - period as f64) / period as f64).abs() < RATE_TOLERANCE;
    check(
        name,
        ok,
        format!(
            "median interval {:.1} us for a {:.1} us period over {} states (within {:.0} %)",
            med / 1e3,
            period as f64 / 1e3,
            seen.len(),
            RATE_TOLERANCE * 100.0
        ),
    )
}

/// seq increases by one, or by more where the plant says it skipped.
pub fn sequence(seen: &[Seen]) -> Check {
    let (mut back, mut unflagged, mut skips, mut skipped) = (0, 0, 0, 0);
    for w in seen.windows(2) {
        let (a, b) = (&w[0].sample, &w[1].sample);
        if b.seq <= a.seq {
            back += 1;
        } else if b.seq > a.seq + 1 {
            if b.has(state_flags::SKIPPED) {
                skips += 1;
                skipped += b.seq - a.seq - 1;
            } else {
                unflagged += 1;
            }
        }
    }
    check(
        "seq increasing by one, or a flagged skip",
        back == 0 && unflagged == 0,
        format!(
            "{} steps: {back} repeated or backwards, {unflagged} gaps without SKIPPED (0 allowed); \
             {skips} overrun(s) skipped {skipped} tick(s)",
            seen.len().saturating_sub(1)
        ),
    )
}

/// Publish times monotonic, not from the future, plant time = seq × period.
pub fn timestamps(seen: &[Seen]) -> Check {
    let monotonic = seen.windows(2).all(|w| w[1].sample.publish_time_ns >= w[0].sample.publish_time_ns);
    let plausible = seen
        .iter()
        .all(|s| s.receive_ns >= s.sample.publish_time_ns && s.receive_ns - s.sample.publish_time_ns < 1_000_000_000);
    let plant_time = seen.iter().all(|s| s.sample.plant_time_ns == s.sample.seq * s.sample.period_ns);
    let worst_age = seen.iter().map(|s| s.receive_ns.saturating_sub(s.sample.publish_time_ns)).max().unwrap_or(0);
    check(
        "time stamps monotonic and plausible",
        monotonic && plausible && plant_time,
        format!(
            "monotonic {monotonic}, publish <= receive < 1 s {plausible} (oldest {:.1} us), \
             plant time = seq x period {plant_time}",
            worst_age as f64 / 1e3
        ),
    )
}

/// While served at once, answers land in time (no DEADLINE_MISSED).
pub fn answered_in_time(served: &[Seen]) -> Check {
    let judged = &served[served.len().min(10)..];
    let on_time = judged.iter().filter(|s| !s.sample.has(state_flags::DEADLINE_MISSED)).count();
    let share = on_time as f64 / judged.len().max(1) as f64;
    check(
        "answers land in time (no DEADLINE_MISSED)",
        share >= MIN_ANSWERED_SHARE,
        format!(
            "{:.2} % of {} served ticks (at least {:.0} %)",
            share * 100.0,
            judged.len(),
            MIN_ANSWERED_SHARE * 100.0
        ),
    )
}

/// The drive feedback names the command in force: each state's
/// `applied_seq` is the seq of the answer to the previous state (same-tick)
/// or to the one before (next-tick), the same lag throughout. A state
/// after a miss names the held command, after a skip the one before the
/// skip, in safe mode none: those are judged by the flags' checks.
pub fn feedback_follows(served: &[Seen]) -> Check {
    let mut lags = [0usize; 2];
    let mut judged = 0;
    let excused = state_flags::DEADLINE_MISSED | state_flags::SAFE_MODE | state_flags::SKIPPED;
    for s in &served[served.len().min(10)..] {
        let st = &s.sample;
        if st.flags & excused != 0 {
            continue;
        }
        judged += 1;
        match st.seq.checked_sub(st.applied_seq) {
            Some(1) => lags[0] += 1,
            Some(2) => lags[1] += 1,
            _ => {}
        }
    }
    let (best, lag) = if lags[0] >= lags[1] { (lags[0], 1) } else { (lags[1], 2) };
    let share = best as f64 / judged.max(1) as f64;
    check(
        "drive feedback names the command it applied (applied_seq)",
        judged > 0 && share >= MIN_FEEDBACK_SHARE,
        format!(
            "{:.2} % of {judged} served ticks report applied_seq = seq - {lag} ({}; at least {:.0} %)",
            share * 100.0,
            if lag == 1 { "same-tick" } else { "next-tick" },
            MIN_FEEDBACK_SHARE * 100.0
        ),
    )
}

/// The torque the checker chose, by seq, as it sent it.
fn sent_for(seen: &[Seen], seq: u64) -> Option<[f64; 2]> {
    seen.iter().rev().find(|s| s.sample.seq == seq).and_then(|s| s.sent)
}

/// Near the end of each plateau of chosen torques, the delivered torque is
/// the command (within the tolerance a drive's response and measurement
/// leave). The last command of the plateau's second half that a state
/// reports as applied is judged (a missed deadline or a skipped tick on a
/// busy host may take the very last one).
pub fn applies_chosen(phase: &[Seen], plateaus: &[(u64, u64)]) -> Check {
    let mut worst: f64 = 0.0;
    let mut bad = Vec::new();
    for &(start, end) in plateaus {
        let judged = (start + (end - start) / 2..=end)
            .rev()
            .find_map(|seq| phase.iter().find(|s| s.sample.seq > seq && s.sample.applied_seq == seq).map(|s| (seq, s)));
        let Some((end, state)) = judged else {
            bad.push(format!("no state reports applying a command of the plateau of ticks {start}..={end}"));
            continue;
        };
        let Some(sent) = sent_for(phase, end) else { continue };
        // A drive at its limits (the peak torque, the speed limit) delivers
        // less, and says so.
        if state.sample.has(state_flags::SATURATED) {
            continue;
        }
        for (wheel, (delivered, sent)) in state.sample.delivered_tau_nm.iter().zip(sent).enumerate() {
            let err = (delivered - sent).abs();
            let tol = TORQUE_RELATIVE_TOLERANCE * sent.abs() + TORQUE_ABSOLUTE_TOLERANCE_NM;
            worst = worst.max(err);
            if err > tol {
                bad.push(format!("tick {end} wheel {}: delivered {delivered:.6} N m for {sent:.6} sent", wheel + 1));
            }
        }
    }
    check(
        "applies the torques it is sent (delivered_tau_nm)",
        bad.is_empty(),
        if bad.is_empty() {
            format!(
                "{} plateaus delivered within {:.0} % + {:e} N m of the command (worst {:.3e} N m off)",
                plateaus.len(),
                TORQUE_RELATIVE_TOLERANCE * 100.0,
                TORQUE_ABSOLUTE_TOLERANCE_NM,
                worst
            )
        } else {
            bad.join("; ")
        },
    )
}

/// Every command beyond the peak torque comes back clamped and SATURATED:
/// each over-limit command a state reports applying (in time) is judged,
/// and at least `required` of them must be reported.
pub fn saturates(phase: &[Seen], huge_seqs: &[u64], peak_nm: f64, required: usize) -> Check {
    let mut flagged = 0;
    let mut bad = Vec::new();
    for &seq in huge_seqs {
        let Some(s) = phase
            .iter()
            .find(|s| s.sample.seq > seq && s.sample.applied_seq == seq && !s.sample.has(state_flags::DEADLINE_MISSED))
        else {
            continue;
        };
        let over = s.sample.delivered_tau_nm.iter().any(|t| t.abs() > peak_nm * (1.0 + 1e-9) + 1e-12);
        let saturated = s.sample.has(state_flags::SATURATED);
        if saturated && !over {
            flagged += 1;
        } else {
            bad.push(format!("tick {seq}: delivered {:?} N m, SATURATED {saturated}", s.sample.delivered_tau_nm));
        }
    }
    let reports = flagged + bad.len();
    check(
        "clamps every command beyond its peak torque and says SATURATED",
        reports >= required && bad.is_empty(),
        if reports < required {
            format!(
                "only {reports} of {} over-limit commands were reported applied in time (at least {required} needed)",
                huge_seqs.len()
            )
        } else if bad.is_empty() {
            format!("{flagged} of {reports} over-limit commands delivered within ±{peak_nm} N m and flagged SATURATED")
        } else {
            format!("{flagged} of {reports} flagged and clamped; {} (peak {peak_nm} N m)", bad.join("; "))
        },
    )
}

/// Flags as the contract defines them while served: SAFE_MODE only after
/// `watchdog` misses, no LOCKSTEP, FALLEN exactly when |α| > the fall
/// limit, reserved bits zero, and every state finite (a NaN is a failed
/// read the plant must not publish as a state).
pub fn flags(seen: &[Seen], watchdog_periods: u64, fall_limit_rad: f64) -> Check {
    let (mut unjustified, mut misses_in_row, mut was_safe) = (0, 0u64, false);
    for s in seen {
        let safe = s.sample.has(state_flags::SAFE_MODE);
        if safe && !was_safe && misses_in_row < watchdog_periods.saturating_sub(1) {
            unjustified += 1;
        }
        misses_in_row = if s.sample.has(state_flags::DEADLINE_MISSED) { misses_in_row + 1 } else { 0 };
        was_safe = safe;
    }
    let lockstep = seen.iter().any(|s| s.sample.has(state_flags::LOCKSTEP));
    let fallen_wrong: Vec<&StateSample> = seen
        .iter()
        .map(|s| &s.sample)
        .filter(|s| s.has(state_flags::FALLEN) != (s.alpha_rad().abs() > fall_limit_rad))
        .collect();
    let max_alpha = seen.iter().map(|s| s.sample.alpha_rad().abs()).fold(0.0, f64::max);
    let reserved = seen
        .iter()
        .all(|s| s.sample.flags & !state_flags::DEFINED == 0 && s.sample.drive_status & !drive_status::DEFINED == 0);
    let nonfinite = seen.iter().filter(|s| !s.sample.is_finite()).count();
    let fallen_figure = match fallen_wrong.first() {
        None => format!("FALLEN exactly when |alpha| > {fall_limit_rad:.4} rad (max |alpha| {max_alpha:.4} rad)"),
        Some(s) => format!(
            "FALLEN {} at |alpha| {:.4} rad against the fall limit {fall_limit_rad:.4} rad ({} states)",
            if s.has(state_flags::FALLEN) { "set" } else { "not set" },
            s.alpha_rad().abs(),
            fallen_wrong.len()
        ),
    };
    check(
        "flags as specified while served",
        unjustified == 0 && !lockstep && fallen_wrong.is_empty() && reserved && nonfinite == 0,
        format!(
            "SAFE_MODE entries without {watchdog_periods} misses before them: {unjustified} (0 allowed); \
             LOCKSTEP {lockstep}; {fallen_figure}; reserved bits zero {reserved}; non-finite states {nonfinite} (0 allowed)"
        ),
    )
}

/// After the last answer, SAFE_MODE within the watchdog; meanwhile the
/// drives name no command.
pub fn safe_mode_entry(silence: &[Seen], last_answered: u64, entered: bool, watchdog_periods: u64) -> Check {
    let first_safe = silence.iter().find(|s| s.sample.has(state_flags::SAFE_MODE));
    // State k + 1 carries the mode decided at tick k: count the ticks the
    // plant ran without an answer before it (ticks it skipped on a busy
    // host were never judged by its watchdog, and are not counted).
    let periods = first_safe.map_or(0, |f| {
        silence.iter().filter(|s| s.sample.seq > last_answered && s.sample.seq < f.sample.seq).count() as u64
    });
    let no_command =
        silence.iter().filter(|s| s.sample.has(state_flags::SAFE_MODE)).all(|s| s.sample.applied_seq == NO_COMMAND);
    check(
        "enters safe mode when the controller goes away",
        entered && periods <= watchdog_periods + 1 && no_command,
        if entered {
            format!(
                "SAFE_MODE {periods} periods after the last answer (at most {} with a {watchdog_periods}-period \
                 watchdog); applied_seq NO_COMMAND in safe mode {no_command}",
                watchdog_periods + 1
            )
        } else {
            "no SAFE_MODE within 500 ms of silence".to_string()
        },
    )
}

/// Answers are back: SAFE_MODE clears within the resume count and slack.
pub fn recovery(back: &[Seen], recovered: bool, back_from: u64, resumed_at: u64, resume_after: u64) -> Check {
    // The ticks the plant ran (skipped ones are not judged by its watchdog).
    let periods = back.iter().filter(|s| s.sample.seq > back_from && s.sample.seq < resumed_at).count() as u64;
    let limit = resume_after + RESUME_SLACK_PERIODS;
    check(
        "recovers when the controller returns",
        recovered && periods <= limit,
        if recovered {
            format!("SAFE_MODE cleared {periods} periods after answers resumed (at most {limit}: resume after {resume_after} + {RESUME_SLACK_PERIODS})")
        } else {
            "still in SAFE_MODE 1 s after answers resumed".to_string()
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seen(seq: u64, flags: u32, applied: u64) -> Seen {
        Seen {
            sample: StateSample {
                seq,
                period_ns: 1_000_000,
                publish_time_ns: seq * 1_000_000,
                plant_time_ns: seq * 1_000_000,
                applied_seq: applied,
                flags,
                ..Default::default()
            },
            receive_ns: seq * 1_000_000 + 10_000,
            sent: Some([0.01, 0.01]),
        }
    }

    #[test]
    fn a_clean_stream_passes_and_a_gap_without_skipped_fails() {
        let clean: Vec<Seen> = (0..100).map(|k| seen(k, 0, k.wrapping_sub(1))).collect();
        assert!(rate("rate", &clean).passed && sequence(&clean).passed && timestamps(&clean).passed);
        assert!(feedback_follows(&clean).passed);
        let mut gap = clean.clone();
        gap.remove(50);
        assert!(!sequence(&gap).passed);
        gap[50].sample.flags = state_flags::SKIPPED;
        assert!(sequence(&gap).passed, "a flagged skip is allowed");
    }

    #[test]
    fn feedback_after_many_skips_still_follows() {
        // Every fifth tick skips two: the state after it names the command
        // before the skip (seq - 3), as the behaviour table says.
        let mut s = Vec::new();
        let mut k: u64 = 0;
        while s.len() < 100 {
            let skipped = s.len() % 5 == 4;
            let prev = if skipped { k - 1 } else { k.wrapping_sub(1) };
            if skipped {
                k += 2;
            }
            s.push(seen(k, if skipped { state_flags::SKIPPED } else { 0 }, prev));
            k += 1;
        }
        let c = feedback_follows(&s);
        assert!(c.passed, "{}", c.figure);
    }

    #[test]
    fn feedback_that_does_not_follow_fails() {
        let stale: Vec<Seen> = (0..100).map(|k| seen(k, 0, 3)).collect();
        let c = feedback_follows(&stale);
        assert!(!c.passed, "{}", c.figure);
    }

    #[test]
    fn fallen_is_judged_against_the_fall_limit() {
        let mut s: Vec<Seen> = (0..10).map(|k| seen(k, 0, k.wrapping_sub(1))).collect();
        s[3].sample.q[5] = 0.1;
        s[3].sample.flags = state_flags::FALLEN;
        let c = flags(&s, 3, std::f64::consts::FRAC_PI_2);
        assert!(!c.passed && c.figure.contains("FALLEN set at |alpha| 0.1000"), "{}", c.figure);
        assert!(flags(&s, 3, 0.05).passed, "with the plant's own limit it is right");
    }

    #[test]
    fn a_clamped_command_without_saturated_fails() {
        let mut s: Vec<Seen> = (0..5).map(|k| seen(k, 0, k.wrapping_sub(1))).collect();
        s[3].sample.delivered_tau_nm = [0.38, 0.38];
        assert!(!saturates(&s, &[2], 0.38, 1).passed);
        s[3].sample.flags = state_flags::SATURATED;
        assert!(saturates(&s, &[2], 0.38, 1).passed);
        s[3].sample.delivered_tau_nm = [1000.0, 0.38];
        assert!(!saturates(&s, &[2], 0.38, 1).passed, "delivered beyond the peak");
    }

    #[test]
    fn two_of_five_saturated_fails_and_five_of_five_passes() {
        let mut s: Vec<Seen> = (0..12).map(|k| seen(k, 0, k.wrapping_sub(1))).collect();
        for st in &mut s[3..8] {
            st.sample.delivered_tau_nm = [0.38, -0.38];
        }
        s[3].sample.flags = state_flags::SATURATED;
        s[5].sample.flags = state_flags::SATURATED;
        let c = saturates(&s, &[2, 3, 4, 5, 6], 0.38, 5);
        assert!(!c.passed && c.figure.starts_with("2 of 5 flagged"), "{}", c.figure);
        for st in &mut s[3..8] {
            st.sample.flags = state_flags::SATURATED;
        }
        assert!(saturates(&s, &[2, 3, 4, 5, 6], 0.38, 5).passed);
    }

    #[test]
    fn over_limit_commands_never_reported_fail() {
        let mut s: Vec<Seen> = (0..12).map(|k| seen(k, 0, k.wrapping_sub(1))).collect();
        for st in &mut s[3..8] {
            st.sample.delivered_tau_nm = [0.38, -0.38];
            st.sample.flags = state_flags::SATURATED | state_flags::DEADLINE_MISSED;
        }
        s[3].sample.flags = state_flags::SATURATED;
        let c = saturates(&s, &[2, 3, 4, 5, 6], 0.38, 5);
        assert!(!c.passed && c.figure.starts_with("only 1 of 5"), "{}", c.figure);
    }
}
