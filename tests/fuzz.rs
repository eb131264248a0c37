//! Seeded random-input fuzzing of every parser that takes outside input:
//! scenario and robot TOML, drive scripts, MCAP recordings, and the sample
//! screens with the whole controller tick behind them (states and motion
//! commands as a foreign process may publish them) and the plant's torque
//! check. No nightly toolchain is assumed (cargo-fuzz needs one), so each
//! target mutates a corpus of valid inputs — byte flips, deletions,
//! duplications, and tokens a parser finds hard (1e300, nan, huge arrays,
//! special files, record lengths of 2^40) — with a fixed seed, for a time
//! budget (`BALBOT_FUZZ_S` seconds per target, default 3).
//!
//! The verdicts: no panic; no hang (a watchdog fails the test when one
//! input takes more than [`HANG_LIMIT`], and prints it); bounded memory
//! (peak RSS of this process grows less than [`MEMORY_LIMIT_KB`]); torques
//! always finite; and every target ran a minimum of inputs, so a budget
//! eaten by a slow machine cannot pass vacuously. The figures (inputs per
//! target, accepted and refused) are printed.

mod common;

use balbot_core::control::tick::{ControllerRules, ControllerTick};
use balbot_core::control::Controller;
use balbot_model::{RobotParams, Scenario};
use balbot_wire::{MotionCommand, StateSample, TorqueCommand};
use rand::{Rng, RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

const SEED: u64 = 0x00ba_1b07_f00d;
/// One input taking longer than this is a hang (inputs are a few kB).
const HANG_LIMIT: Duration = Duration::from_secs(20);
/// Peak RSS may grow by at most this over the whole run [kB].
const MEMORY_LIMIT_KB: u64 = 512 * 1024;
/// Fewer inputs than this per target would be no test.
const MIN_INPUTS: u64 = 200;

fn budget() -> Duration {
    let s = std::env::var("BALBOT_FUZZ_S").ok().and_then(|v| v.parse::<f64>().ok()).unwrap_or(3.0);
    Duration::from_secs_f64(s.clamp(0.1, 3600.0))
}

/// Tokens a parser finds hard.
const TOKENS: &[&str] = &[
    "1e300",
    "-1e300",
    "nan",
    "inf",
    "-inf",
    "-0.0",
    "0",
    "0.0",
    "1e-320",
    "18446744073709551616",
    "-1",
    "[",
    "]",
    "{",
    "}",
    "=",
    "\"",
    "'",
    "\n",
    ",",
    ".",
    "[[",
    "]]",
    "true",
    "false",
    "[1.0, 2.0, 3.0]",
    "[]",
    "{}",
    "\"/dev/zero\"",
    "\"/proc/self/mem\"",
    "\"../../../../etc/passwd\"",
    "duration_s = 1e300\n",
    "k_m = [1.0]\n",
    "control_period_s = 0\n",
    "at_s = 1e300",
    "\u{0}",
    "\u{feff}",
    "é",
    "1979-05-27T07:32:00Z",
];

/// Apply 1–4 random edits to `input`.
fn mutate(rng: &mut ChaCha8Rng, input: &[u8], keys: &[String]) -> Vec<u8> {
    let mut out = input.to_vec();
    for _ in 0..rng.gen_range(1..=4) {
        let at = if out.is_empty() { 0 } else { rng.gen_range(0..out.len()) };
        match rng.gen_range(0..7) {
            0 if !out.is_empty() => out[at] ^= 1 << rng.gen_range(0..8),
            1 if !out.is_empty() => out[at] = rng.gen(),
            2 if !out.is_empty() => {
                let end = (at + rng.gen_range(1..64)).min(out.len());
                out.drain(at..end);
            }
            3 if !out.is_empty() => {
                let end = (at + rng.gen_range(1..256)).min(out.len());
                let copy = out[at..end].to_vec();
                let to = rng.gen_range(0..=out.len());
                out.splice(to..to, copy);
            }
            4 => {
                let token = TOKENS[rng.gen_range(0..TOKENS.len())];
                out.splice(at..at, token.bytes());
            }
            5 if !keys.is_empty() => {
                let key = &keys[rng.gen_range(0..keys.len())];
                let token = TOKENS[rng.gen_range(0..TOKENS.len())];
                let line = format!("\n{key} = {token}\n");
                out.splice(at..at, line.bytes());
            }
            _ => {
                // A number replaced by a hard one.
                if let Some(start) = out.iter().skip(at).position(|b| b.is_ascii_digit()).map(|p| p + at) {
                    let end = out[start..]
                        .iter()
                        .position(|b| !b.is_ascii_digit() && *b != b'.')
                        .map_or(out.len(), |p| p + start);
                    let token = TOKENS[rng.gen_range(0..12)];
                    out.splice(start..end, token.bytes());
                }
            }
        }
    }
    out
}

/// The `key =` names of a TOML corpus (what a mutation inserts).
fn keys_of(corpus: &[String]) -> Vec<String> {
    let mut keys: Vec<String> = corpus
        .iter()
        .flat_map(|t| t.lines())
        .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim().to_string()))
        .filter(|k| !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.'))
        .collect();
    keys.sort();
    keys.dedup();
    keys
}

/// What one target did.
#[derive(Debug, Default)]
struct Figures {
    inputs: u64,
    accepted: u64,
    refused: u64,
}

/// Run `target` on mutations of `corpus` for the budget, under a hang
/// watchdog; returns its figures.
fn fuzz(name: &str, corpus: &[Vec<u8>], keys: &[String], mut target: impl FnMut(&[u8]) -> bool + Send) -> Figures {
    assert!(!corpus.is_empty(), "{name}: an empty corpus");
    let current: Arc<Mutex<Vec<u8>>> = Arc::default();
    let started_ns = Arc::new(AtomicU64::new(0));
    let done = Arc::new(AtomicBool::new(false));
    let epoch = Instant::now();
    let watchdog = {
        let (current, started_ns, done) = (Arc::clone(&current), Arc::clone(&started_ns), Arc::clone(&done));
        let name = name.to_string();
        std::thread::spawn(move || {
            while !done.load(Ordering::Relaxed) {
                let since = epoch.elapsed().saturating_sub(Duration::from_nanos(started_ns.load(Ordering::Relaxed)));
                if since > HANG_LIMIT {
                    let input = current.lock().map(|c| String::from_utf8_lossy(&c).into_owned()).unwrap_or_default();
                    eprintln!("{name}: one input ran {since:?} (a hang); the input:\n{input}");
                    std::process::exit(101);
                }
                std::thread::sleep(Duration::from_millis(100));
            }
        })
    };
    let mut rng = ChaCha8Rng::seed_from_u64(SEED ^ name.len() as u64);
    let mut figures = Figures::default();
    let end = Instant::now() + budget();
    while Instant::now() < end || figures.inputs < MIN_INPUTS {
        let seed = &corpus[rng.gen_range(0..corpus.len())];
        let input = mutate(&mut rng, seed, keys);
        if let Ok(mut c) = current.lock() {
            c.clone_from(&input);
        }
        started_ns.store(epoch.elapsed().as_nanos() as u64, Ordering::Relaxed);
        if target(&input) {
            figures.accepted += 1;
        } else {
            figures.refused += 1;
        }
        figures.inputs += 1;
    }
    done.store(true, Ordering::Relaxed);
    watchdog.join().unwrap();
    println!(
        "fuzz {name}: {} inputs in {:.1} s ({:.0}/s), {} accepted, {} refused",
        figures.inputs,
        epoch.elapsed().as_secs_f64(),
        figures.inputs as f64 / epoch.elapsed().as_secs_f64(),
        figures.accepted,
        figures.refused
    );
    figures
}

fn peak_rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .unwrap()
}

fn scenario_corpus() -> Vec<String> {
    balbot_model::builtin::names()
        .iter()
        .filter_map(|n| balbot_model::builtin::scenario_text(n))
        .map(String::from)
        .collect()
}

fn robot_corpus() -> Vec<String> {
    balbot_model::params::PRESET_NAMES
        .iter()
        .map(|n| toml::to_string(&RobotParams::preset(n).unwrap()).unwrap())
        .collect()
}

const SCRIPTS: &[&str] = &[
    "commands = [\n  { at_s = 1.0, v_m_s = 0.2, omega_rad_s = 0.3 },\n  { at_s = 3.0, v_m_s = 0.0, omega_rad_s = 0.0 },\n]\n",
    "commands = [\n  { at_s = 0.5, x_m = 1.0, y_m = 0.5, theta_rad = 0.0 },\n  { at_s = 4.0, hold = true },\n]\n",
    "[[commands]]\nat_s = 0.0\nv_m_s = 0.1\nomega_rad_s = 0.0\n[[commands]]\nat_s = 2.0\nhold = true\n",
];

/// A small balbot recording's bytes: metadata, the four channels, states,
/// torques and a command, in several lz4 chunks.
fn recording_bytes() -> Vec<u8> {
    use balbot_observe::record::{recorder, schema, COMMAND_TOPIC, STATE_TOPIC, TORQUE_TOPIC};
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut w = mcap::WriteOptions::new()
            .chunk_size(Some(2048))
            .compression(Some(mcap::Compression::Lz4))
            .create(&mut buf)
            .unwrap();
        w.write_metadata(&recorder::run_metadata(None, Some("paper-fig3"), "fuzz")).unwrap();
        let mut channel = |topic: &str, name: &str, schema: serde_json::Value| {
            let id = w.add_schema(name, "jsonschema", schema.to_string().as_bytes()).unwrap();
            w.add_channel(id, topic, "json", &Default::default()).unwrap()
        };
        let state = channel(STATE_TOPIC, balbot_wire::STATE_TYPE_NAME, schema::state_schema());
        let torque = channel(TORQUE_TOPIC, balbot_wire::TORQUE_TYPE_NAME, schema::torque_schema());
        let command = channel(COMMAND_TOPIC, balbot_wire::COMMAND_TYPE_NAME, schema::command_schema());
        for seq in 0..60u64 {
            let s = StateSample { seq, period_ns: 1_000_000, publish_time_ns: seq * 1_000_000, ..Default::default() };
            let t = TorqueCommand { seq, tau_nm: [0.01, -0.01], ..Default::default() };
            for (channel, json) in [(state, schema::state_json(&s)), (torque, schema::torque_json(&t))] {
                let header = mcap::records::MessageHeader {
                    channel_id: channel,
                    sequence: seq as u32,
                    log_time: seq,
                    publish_time: seq,
                };
                w.write_to_known_channel(&header, &serde_json::to_vec(&json).unwrap()).unwrap();
            }
        }
        let c = MotionCommand { seq: 1, ..Default::default() };
        let header = mcap::records::MessageHeader { channel_id: command, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, &serde_json::to_vec(&schema::command_json(&c)).unwrap()).unwrap();
        w.finish().unwrap();
    }
    buf.into_inner()
}

/// Also overwrite a record length with a hard value (the MCAP mutations
/// a byte flip rarely finds).
fn with_bad_length(rng: &mut ChaCha8Rng, mut bytes: Vec<u8>) -> Vec<u8> {
    if bytes.len() > 32 && rng.gen_bool(0.3) {
        let at = rng.gen_range(8..bytes.len() - 9);
        let len: u64 = [1 << 40, u64::MAX, 0, rng.gen::<u32>() as u64][rng.gen_range(0..4)];
        bytes[at..at + 8].copy_from_slice(&len.to_le_bytes());
    }
    bytes
}

/// A sample with random bytes, or a valid one with some fields made hard.
fn random_pod<T: bytemuck::Pod + Default>(rng: &mut ChaCha8Rng, valid: T) -> T {
    let mut bytes = bytemuck::bytes_of(&valid).to_vec();
    if rng.gen_bool(0.3) {
        rng.fill_bytes(&mut bytes);
    } else {
        for _ in 0..rng.gen_range(1..4) {
            let at = rng.gen_range(0..bytes.len() / 8) * 8;
            let hard =
                [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e300, -1e300, 0.0, -0.0, 1e-320, 3.0][rng.gen_range(0..9)];
            let word = if rng.gen_bool(0.5) { hard.to_bits() } else { rng.gen::<u64>() };
            bytes[at..at + 8].copy_from_slice(&word.to_le_bytes());
        }
    }
    bytemuck::pod_read_unaligned(&bytes)
}

#[test]
fn every_parser_of_outside_input_survives_random_input() {
    let rss_before = peak_rss_kb();

    let scenarios = scenario_corpus();
    let keys = keys_of(&scenarios);
    let bytes: Vec<Vec<u8>> = scenarios.iter().map(|s| s.clone().into_bytes()).collect();
    let f = fuzz("scenario TOML", &bytes, &keys, |input| {
        let text = String::from_utf8_lossy(input);
        Scenario::from_toml_str(&text, "fuzz.toml", None).is_ok()
    });
    assert!(f.refused > 0 && f.inputs >= MIN_INPUTS, "scenario: {f:?}");

    let robots = robot_corpus();
    let keys = keys_of(&robots);
    let bytes: Vec<Vec<u8>> = robots.iter().map(|s| s.clone().into_bytes()).collect();
    let f = fuzz("robot TOML", &bytes, &keys, |input| {
        RobotParams::from_toml_str(&String::from_utf8_lossy(input), "robot.toml").is_ok()
    });
    assert!(f.refused > 0 && f.accepted > 0, "robot: {f:?}");

    let scripts: Vec<String> = SCRIPTS.iter().map(|s| s.to_string()).collect();
    let keys = keys_of(&scripts);
    let bytes: Vec<Vec<u8>> = scripts.iter().map(|s| s.clone().into_bytes()).collect();
    let limits = balbot_observe::drive::script::SANITY_LIMITS;
    let f = fuzz("drive script", &bytes, &keys, |input| {
        balbot_observe::drive::script::parse(&String::from_utf8_lossy(input), "script.toml", &limits).is_ok()
    });
    assert!(f.refused > 0 && f.accepted > 0, "script: {f:?}");

    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fuzz.mcap");
    let good = recording_bytes();
    std::fs::write(&file, &good).unwrap();
    assert_eq!(balbot_observe::record::reader::read(&file, false).unwrap().states.len(), 60, "the seed reads");
    let mut length_rng = ChaCha8Rng::seed_from_u64(SEED);
    let f = fuzz("MCAP recording", &[good], &[], |input| {
        std::fs::write(&file, with_bad_length(&mut length_rng, input.to_vec())).unwrap();
        balbot_observe::record::reader::read(&file, length_rng.gen_bool(0.5)).is_ok()
    });
    assert!(f.refused > 0, "recording: {f:?}");

    // The controller's whole tick behind its screens: random states and
    // motion commands, as a foreign publisher may send them.
    for name in ["paper-fig3", "figure-eight"] {
        let scenario = Scenario::load(name).unwrap();
        let controller = Controller::for_scenario(&scenario).unwrap().unwrap();
        let mut tick = ControllerTick::new(ControllerRules::DEFAULT, controller);
        let mut rng = ChaCha8Rng::seed_from_u64(SEED);
        let mut nonfinite = 0u64;
        // A plausible plant most of the time (states in order, on time, near
        // upright), a hostile one otherwise: the screens must hold either way.
        let (mut seq, mut now_ns) = (0u64, 1_000_000_000u64);
        let f = fuzz(&format!("controller tick ({name})"), &[vec![0u8]], &[], |_| {
            seq += 1;
            now_ns += 1_000_000;
            let mut plausible =
                StateSample { seq, period_ns: 1_000_000, publish_time_ns: now_ns - 20_000, ..Default::default() };
            plausible.plant_time_ns = seq * 1_000_000;
            plausible.q[5] = rng.gen_range(-0.05..0.05);
            let mut state = if rng.gen_bool(0.7) { plausible } else { random_pod(&mut rng, plausible) };
            // Repeats, gaps and reordering, but no wild seq: after one, every
            // later state is stale, which the screen rightly refuses.
            state.seq = (seq + rng.gen_range(0..4)).saturating_sub(rng.gen_range(0..4));
            seq = seq.max(state.seq);
            let goal = MotionCommand {
                seq,
                publish_time_ns: now_ns - 10_000,
                mode: rng.gen_range(0..4),
                v_m_s: rng.gen_range(-1.0..1.0),
                ..Default::default()
            };
            if let Some(command) =
                rng.gen_bool(0.1).then(|| if rng.gen_bool(0.5) { goal } else { random_pod(&mut rng, goal) })
            {
                tick.on_command(1, &command);
            }
            let receive_ns = if rng.gen_bool(0.95) { now_ns } else { rng.gen::<u64>() >> rng.gen_range(0..64) };
            let answer = tick.on_state(receive_ns, 1, &state);
            if let Some(a) = &answer {
                nonfinite += u64::from(!a.command.tau_nm.iter().all(|t| t.is_finite()));
            }
            answer.is_some_and(|a| a.screening.is_trusted())
        });
        assert_eq!(nonfinite, 0, "{name}: every answered torque is finite");
        assert!(f.accepted > 0 && f.refused > 0, "{name}: {f:?}");
    }

    let mut rng = ChaCha8Rng::seed_from_u64(SEED);
    let f = fuzz("plant torque check", &[vec![0u8]], &[], |_| {
        let command = random_pod(&mut rng, TorqueCommand { tau_nm: [0.1, 0.1], ..Default::default() });
        let limit = [None, Some(0.5), Some(f64::NAN), Some(-1.0)][rng.gen_range(0..4)];
        balbot_core::plant::command::judge(&command, rng.gen(), limit).is_valid()
    });
    assert!(f.accepted > 0 && f.refused > 0, "torque check: {f:?}");

    let grew_kb = peak_rss_kb().saturating_sub(rss_before);
    println!("peak RSS grew {grew_kb} kB over all targets");
    assert!(grew_kb < MEMORY_LIMIT_KB, "memory grew {grew_kb} kB");
}
