//! With the drive and sensor models on (torque and speed limits, torque lag,
//! delay, encoder quantisation, IMU noise and bias), the law still tracks
//! paper-fig3's body-form twin on both published robots — as far as the
//! drive limits make the motion possible.

use balbot_model::Scenario;
use balbot_offline::offline::simulate;
use balbot_simulator::Summary;

fn run(name: &str) -> Summary {
    let s = Scenario::builtin(name).unwrap().unwrap();
    assert!(s.spec.plant.realistic, "{name} runs the realistic models");
    Summary::of(&s, &simulate(&s).unwrap())
}

#[test]
fn nxtway_tracks_fig3_within_its_drive_limits() {
    let s = run("paper-fig3-body-real");
    println!("{s}");
    assert!(s.max_abs_e_alpha_rad.unwrap() < 0.02, "max |e_alpha| {:?}", s.max_abs_e_alpha_rad);
    assert!(s.feasible(), "within torque, speed and friction limits");
}

#[test]
fn cyberpod_tracks_fig3_for_the_full_minute() {
    let s = run("cyberpod-fig3-body-real");
    println!("{s}");
    assert!(s.max_abs_e_alpha_rad.unwrap() < 0.01, "max |e_alpha| {:?}", s.max_abs_e_alpha_rad);
    assert!(s.feasible());
}

/// The full minute of Fig. 3 needs more wheel speed than the NXT motors have.
#[test]
fn nxtway_cannot_follow_fig3_for_a_minute() {
    let s = run("paper-fig3-body-real-60s");
    println!("{s}");
    assert_eq!(s.within_speed_limit, Some(false));
    assert!(s.max_abs_e_alpha_rad.unwrap() > 1.0, "the balance is lost");
}

/// Noise is seeded: the same scenario gives the same run.
#[test]
fn realistic_runs_reproduce() {
    let s = Scenario::builtin("paper-fig3-body-real").unwrap().unwrap();
    assert_eq!(simulate(&s).unwrap(), simulate(&s).unwrap());
}

/// The two processes run the same drive and sensor models: in lockstep they
/// reproduce `balbot sim` bit for bit, noise included.
#[test]
fn processes_reproduce_the_realistic_offline_run() {
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_balbot"))
        .args(["run", "paper-fig3-body-real", "--lockstep", "--duration", "2"])
        .args(["--instance", &format!("real-{}", std::process::id())])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = balbot_files::trajectory::read_csv(&dir.path().join("trajectory.csv")).unwrap();
    let s = Scenario::builtin("paper-fig3-body-real").unwrap().unwrap().with_duration(2.0).unwrap();
    let want = simulate(&s).unwrap();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        assert_eq!(g, w, "row at t = {}", w.t);
    }
}
