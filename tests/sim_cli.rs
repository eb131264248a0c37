//! `balbot sim` and `balbot scenarios` as a user runs them: the real binary,
//! real files, real bad input.

use std::path::Path;
use std::process::{Command, Output};

fn balbot(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_balbot")).args(args).output().expect("balbot runs")
}

const REQUIRED_COLUMNS: [&str; 21] = [
    "t",
    "x",
    "y",
    "theta",
    "phi1",
    "phi2",
    "alpha",
    "eta1",
    "eta2",
    "alpha_dot",
    "tau1",
    "tau2",
    "alpha_d",
    "e_alpha",
    "e_eta1",
    "e_eta2",
    "traction1",
    "traction2",
    "normal1",
    "normal2",
    "mu_required",
];

#[test]
fn sim_writes_trajectory_plots_and_summary() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("fig3");
    let o = balbot(&["sim", "paper-fig3", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("tracking summary: paper-fig3"), "{stdout}");

    let mut reader = csv::Reader::from_path(out.join("trajectory.csv")).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    for col in REQUIRED_COLUMNS {
        assert!(header.iter().any(|h| h == col), "missing column {col} in {header:?}");
    }
    let rows: Vec<balbot_files::TrajectoryRow> = reader.deserialize().collect::<Result<_, _>>().unwrap();
    assert_eq!(rows.len(), 60_001, "one row per 1 ms period over 60 s, both ends");
    assert!((rows[1].t - 0.001).abs() < 1e-15);
    let last = rows.last().unwrap();
    assert!((last.alpha_d.unwrap() - 0.05 * (6.0f64).sin()).abs() < 1e-12);

    for png in ["e_alpha.png", "e_eta1.png"] {
        let bytes = std::fs::read(out.join(png)).unwrap();
        assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"), "{png}");
    }
    let summary: toml::Value = toml::from_str(&std::fs::read_to_string(out.join("summary.toml")).unwrap()).unwrap();
    for key in
        ["final_abs_e_alpha_rad", "max_abs_e_eta_rad_s", "peak_abs_tau_nm", "peak_mu_required", "min_normal_force_n"]
    {
        assert!(summary.get(key).is_some(), "summary.toml lacks {key}");
    }
}

#[test]
fn scenarios_lists_every_builtin() {
    let o = balbot(&["scenarios"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for name in balbot_model::builtin::names() {
        assert!(text.contains(name), "{name} missing from\n{text}");
    }
}

fn expect_error(file: &Path, must_contain: &[&str]) {
    let o = balbot(&["sim", file.to_str().unwrap(), "--out", file.with_extension("out").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "should fail: {}", String::from_utf8_lossy(&o.stdout));
    let err = String::from_utf8_lossy(&o.stderr);
    for needle in must_contain {
        assert!(err.contains(needle), "stderr lacks {needle:?}:\n{err}");
    }
    assert!(!file.with_extension("out").exists(), "nothing written for a bad scenario");
}

#[test]
fn bad_scenario_and_robot_files_name_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = balbot_model::builtin::scenario_text("balance-body").unwrap();
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };

    let p = write("unknown.toml", &good.replace("k_p = 100.0", "k_p = 100.0, k_q = 1.0"));
    expect_error(&p, &["unknown.toml", "controller.gains", "k_q"]);

    let p = write("missing.toml", &good.replace("duration_s = 10.0\n", ""));
    expect_error(&p, &["missing.toml", "duration_s"]);

    let p = write("malformed.toml", &good.replace("duration_s = 10.0", "duration_s = = 10.0"));
    expect_error(&p, &["malformed.toml", "line"]);

    let p = write("zero-gain.toml", &good.replace("k_d = 50.0", "k_d = 0.0"));
    expect_error(&p, &["zero-gain.toml", "controller.gains.k_d", "> 0"]);

    // A robot file with a negative mass, referenced from a scenario.
    let mut robot = toml::to_string(&balbot_model::RobotParams::nxtway_gs()).unwrap();
    robot = robot.replace("m_b_kg = 0.6", "m_b_kg = -0.6");
    write("robot.toml", &robot);
    let p = write(
        "uses-robot.toml",
        &good.replace("robot = { preset = \"nxtway-gs\" }", "robot = { file = \"robot.toml\" }"),
    );
    expect_error(&p, &["robot.toml", "m_b_kg", "> 0"]);

    expect_error(&dir.path().join("absent.toml"), &["absent.toml", "not a built-in"]);
}

/// Inputs that are not config files, or not of the length a key needs,
/// are refused at once by name: nothing hangs, nothing is truncated.
#[test]
fn unbounded_or_misshapen_inputs_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let start = std::time::Instant::now();
    expect_error(Path::new("/dev/zero"), &["/dev/zero", "not a regular file"]);
    let big = dir.path().join("big.toml");
    std::fs::write(&big, vec![b'#'; 3 << 20]).unwrap();
    expect_error(&big, &["big.toml", "larger than a config file may be"]);
    let good = balbot_model::builtin::scenario_text("balance-body").unwrap();
    for (name, k_m) in [("km3.toml", "[50.0, 50.0, 7.0]"), ("km1.toml", "[50.0]")] {
        let p = dir.path().join(name);
        std::fs::write(&p, good.replace("k_m = [50.0, 50.0]", &format!("k_m = {k_m}"))).unwrap();
        expect_error(&p, &[name, "controller.gains.k_m", "expected 2 numbers"]);
    }
    // A command at 1e300 s would be waited for for ever.
    let p = dir.path().join("late.toml");
    let hold = balbot_model::builtin::scenario_text("velocity-steps").unwrap();
    std::fs::write(&p, hold.replace("at_s = 2.0", "at_s = 1e300")).unwrap();
    expect_error(&p, &["late.toml", "motion.commands[0].at_s", "a year"]);
    // A plot that would draw nothing says so: an open-loop run has no e_alpha.
    let open = dir.path().join("open");
    assert!(balbot(&["sim", "open-loop-yaw", "--out", open.to_str().unwrap()]).status.success());
    let traj = open.join("trajectory.csv");
    let o = balbot(&["plot", traj.to_str().unwrap(), "--out", dir.path().join("plots").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", String::from_utf8_lossy(&o.stdout));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nothing to draw"));
    // A recording is never overwritten unasked.
    let existing = dir.path().join("kept.mcap");
    std::fs::write(&existing, b"precious").unwrap();
    let o = balbot(&["record", existing.to_str().unwrap(), "--instance", "nobody"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--force"));
    assert_eq!(std::fs::read(&existing).unwrap(), b"precious");
    println!("all refused in {:.0} ms", start.elapsed().as_secs_f64() * 1e3);
}

/// The controller's kind, its LQR weights and its model's factors are
/// checked like every other key.
#[test]
fn a_bad_controller_kind_weight_or_model_factor_names_file_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let good = balbot_model::builtin::scenario_text("balance-body").unwrap();
    // The LQR designs its own gains: its cases drop the paper law's.
    let gains = "gains = { k_m = [50.0, 50.0], k_p = 100.0, k_d = 50.0 }\n";
    assert!(good.contains(gains), "balance-body's gains line");
    let write = |name: &str, extra: &str| {
        let p = dir.path().join(name);
        let text = if extra.contains("lqr") { good.replace(gains, "") } else { good.to_string() };
        std::fs::write(&p, text.replace("[controller]\n", &format!("[controller]\n{extra}\n"))).unwrap();
        p
    };
    let p = write("kind.toml", "kind = \"pid\"");
    expect_error(&p, &["kind.toml", "controller.kind", "unknown variant `pid`", "paper", "lqr"]);
    let lqr = "kind = \"lqr\"\nlqr = { q_forward = [1.0, 1.0, 1.0, 1.0], r_forward = 1.0, q_yaw = [[1.0, 2.0], [2.0, 1.0]], r_yaw = 1.0 }";
    let p = write("indefinite.toml", lqr);
    expect_error(&p, &["indefinite.toml", "controller.lqr.q_yaw", "positive semidefinite"]);
    let p = write(
        "negative-r.toml",
        &lqr.replace("[[1.0, 2.0], [2.0, 1.0]]", "[1.0, 1.0]").replace("r_yaw = 1.0", "r_yaw = -1.0"),
    );
    expect_error(&p, &["negative-r.toml", "controller.lqr.r_yaw", "> 0"]);
    let p = write("shape.toml", &lqr.replace("[1.0, 1.0, 1.0, 1.0]", "[1.0, 1.0, 1.0]"));
    expect_error(&p, &["shape.toml", "controller.lqr.q_forward", "4 numbers"]);
    for (file, factor) in [("zero-scale.toml", "0.0"), ("nan-scale.toml", "nan"), ("inf-scale.toml", "inf")] {
        let p = write(file, &format!("model = {{ scale = {{ m_b_kg = {factor} }} }}"));
        expect_error(&p, &[file, "controller.model.scale.m_b_kg"]);
    }
    // The LQR runs sampled only.
    let p = dir.path().join("continuous.toml");
    let fig2 = balbot_model::builtin::scenario_text("paper-fig2").unwrap();
    let fig2_lqr = fig2.lines().filter(|l| !l.starts_with("gains = ")).collect::<Vec<_>>().join("\n");
    std::fs::write(&p, fig2_lqr.replace("[controller]\n", "[controller]\nkind = \"lqr\"\n")).unwrap();
    expect_error(&p, &["continuous.toml", "controller.kind", "sampled"]);
    // Both: the LQR's own gains cannot be given.
    let p = dir.path().join("lqr-gains.toml");
    std::fs::write(&p, good.replace("[controller]\n", "[controller]\nkind = \"lqr\"\n")).unwrap();
    expect_error(&p, &["lqr-gains.toml", "controller.gains", "designs its own gains"]);
}
