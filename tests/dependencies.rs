//! The contract crate stays lean, and the workspace's pinned versions are
//! the current ones: `cargo tree` on the real lockfile.

use std::process::Command;

fn cargo_tree(package: &str, extra: &[&str]) -> String {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let o = Command::new(cargo)
        .args(["tree", "--offline", "-p", package, "-e", "normal", "--prefix", "none", "--format", "{p}"])
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    assert!(o.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// An adapter that depends on balbot-wire inherits iceoryx2 and what the
/// sample types need, none of balbot's tooling.
#[test]
fn balbot_wire_depends_on_iceoryx2_and_what_the_types_need_only() {
    let direct = cargo_tree("balbot-wire", &["--depth", "1"]);
    let mut names: Vec<&str> = direct.lines().skip(1).filter_map(|l| l.split_whitespace().next()).collect();
    names.sort();
    // toml: iceoryx2 reads its configuration with it already (the same
    // version); balbot-wire parses that file itself to name a bad line.
    assert_eq!(names, ["bytemuck", "iceoryx2", "libc", "thiserror", "toml"], "balbot-wire's own dependencies");
    let tree = cargo_tree("balbot-wire", &[]);
    let crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    for forbidden in ["clap", "hdrhistogram", "thread-priority", "plotters", "csv", "core_affinity", "nalgebra", "rtrb"]
    {
        assert!(!crates.contains(&forbidden), "balbot-wire pulls in {forbidden}:\n{tree}");
    }
    println!("balbot-wire depends on {names:?}; {} crates in its whole normal tree", crates.len());
}

/// An adapter built on the hardware-facing interface links none of the
/// simulator, the CSV records or the random numbers the simulator's sensor
/// noise draws: the loopback adapter is one (on the plant runtime alone).
#[test]
fn an_adapter_on_the_plant_runtime_links_no_simulator_csv_or_rand() {
    let mut sizes = Vec::new();
    for adapter in ["balbot-loopback", "balbot-odrive"] {
        let tree = cargo_tree(adapter, &[]);
        let mut crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
        crates.sort();
        crates.dedup();
        for forbidden in ["balbot-simulator", "balbot-files", "csv", "rand", "rand_chacha", "rand_distr", "plotters"] {
            assert!(!crates.contains(&forbidden), "{adapter} pulls in {forbidden}:\n{tree}");
        }
        for needed in ["balbot-plant", "balbot-hardware", "balbot-wire"] {
            assert!(crates.contains(&needed), "{adapter} lacks {needed}: {crates:?}");
        }
        sizes.push((adapter, crates.len()));
    }
    let plant = cargo_tree("balbot-simulator", &[]);
    let mut with_sim: Vec<&str> = plant.lines().filter_map(|l| l.split_whitespace().next()).collect();
    with_sim.sort();
    with_sim.dedup();
    assert!(with_sim.contains(&"csv") && with_sim.contains(&"rand"), "the check would not see them: {with_sim:?}");
    println!("crates in each normal tree: {sizes:?}; balbot-simulator: {}", with_sim.len());
}

/// The real-time binaries never link the network stack (Zenoh lives in the bridge).
#[test]
fn the_real_time_binaries_do_not_link_zenoh() {
    for package in ["balbot-simulator", "balbot-plant", "balbot-controller", "balbot-loopback", "balbot-odrive"] {
        let tree = cargo_tree(package, &[]);
        assert!(!tree.lines().any(|l| l.starts_with("zenoh")), "{package} links Zenoh");
    }
}

#[test]
fn the_lockfile_has_the_current_nalgebra_and_thread_priority() {
    let lock = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/Cargo.lock")).unwrap();
    let version = |name: &str| -> Vec<String> {
        lock.split("[[package]]")
            .filter(|p| p.contains(&format!("name = \"{name}\"\n")))
            .filter_map(|p| p.lines().find(|l| l.starts_with("version = ")).map(|l| l[11..l.len() - 1].to_string()))
            .collect()
    };
    assert_eq!(version("nalgebra").iter().map(|v| &v[..4]).collect::<Vec<_>>(), ["0.35"], "{:?}", version("nalgebra"));
    assert!(version("thread-priority").iter().all(|v| v.starts_with("3.")), "{:?}", version("thread-priority"));
    assert!(version("toml").iter().all(|v| v.starts_with("0.9")), "one TOML stack: {:?}", version("toml"));
}

/// The launcher that runs on the robot links none of the tools' stacks:
/// each tool is a binary of its own that `balbot` runs.
#[test]
fn the_launcher_links_no_network_plotting_or_ui_stack() {
    let tree = cargo_tree("balbot", &[]);
    let mut crates: Vec<&str> = tree.lines().map(|l| l.trim_end_matches(" (*)")).collect();
    crates.sort();
    crates.dedup();
    for forbidden in
        ["zenoh", "tokio", "foxglove", "plotters", "ratatui", "mcap", "rayon", "balbot-bridge", "balbot-observe"]
    {
        assert!(!crates.iter().any(|c| c.split_whitespace().next() == Some(forbidden)), "balbot links {forbidden}");
    }
    assert!(crates.len() <= 150, "the launcher's normal tree has {} packages (at most 150)", crates.len());
    println!("the launcher's normal tree: {} packages", crates.len());
}

/// balbot-core holds every rule and no IO: neither the IPC, the OS, the
/// command line nor the binaries' error type is in its normal tree (the
/// samples come from balbot-wire without its `ipc` feature).
#[test]
fn the_core_crate_links_no_ipc_os_or_command_line() {
    let tree = cargo_tree("balbot-core", &[]);
    let crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert!(
        crates.contains(&"balbot-wire") && crates.contains(&"nalgebra"),
        "the check would not see the tree: {crates:?}"
    );
    for forbidden in
        ["iceoryx2", "libc", "clap", "anyhow", "signal-hook", "thread-priority", "core_affinity", "hdrhistogram"]
    {
        assert!(!crates.contains(&forbidden), "balbot-core pulls in {forbidden}:\n{tree}");
    }
    let mut unique = crates.clone();
    unique.sort();
    unique.dedup();
    println!("balbot-core's normal tree: {} packages", unique.len());
}

/// The hardware interface is the contract alone: what an adapter
/// implements, with no IPC, no OS and no runtime in its tree.
#[test]
fn the_hardware_interface_links_no_ipc_os_or_runtime() {
    let tree = cargo_tree("balbot-hardware", &[]);
    let crates: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    assert!(crates.contains(&"balbot-model"), "the check would not see the tree: {crates:?}");
    for forbidden in
        ["iceoryx2", "libc", "clap", "anyhow", "balbot-wire", "balbot-plant", "balbot-runtime", "balbot-core"]
    {
        assert!(!crates.contains(&forbidden), "balbot-hardware pulls in {forbidden}:\n{tree}");
    }
}
