//! Where balbot's iceoryx2 files live, as an operator deploys it and as
//! another user might tamper with it: a root another user may write or owns
//! is refused (exit 2, before any service), the working directory's
//! `config/iceoryx2.toml` is never read, and a root of balbot's own
//! (`BALBOT_ICEORYX2_CONFIG`) is created private and used by every process
//! of the run.

mod common;

use balbot_harness::exit;
use balbot_wire::iceoryx::CONFIG_ENV;
use std::os::unix::fs::{DirBuilderExt, MetadataExt, PermissionsExt};
use std::path::Path;
use std::process::{Command, Output};

/// An iceoryx2 configuration file in `dir` whose root is `root`.
fn config_for(dir: &Path, root: &Path) -> std::path::PathBuf {
    let file = dir.join("iceoryx2.toml");
    std::fs::write(&file, format!("[global]\nroot-path = \"{}/\"\n", root.display())).unwrap();
    file
}

fn balbot_run(inst: &str, out: &Path) -> Command {
    let mut cmd = Command::new(common::binary("balbot"));
    cmd.args(["run", "balance-body", "--duration", "0.3", "--instance", inst, "--out", out.to_str().unwrap()]);
    cmd
}

fn private_dir() -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::set_permissions(dir.path(), std::fs::Permissions::from_mode(0o700)).unwrap();
    dir
}

fn refused(o: &Output, what: &str, root: &Path, reason: &str) {
    let said = common::stderr(o);
    assert_eq!(o.status.code(), Some(exit::Exit::BadInput.code()), "{what}: {said}");
    assert!(
        said.contains(&root.display().to_string()) && said.contains(reason),
        "{what} must name the root and why: {said}"
    );
}

#[test]
fn a_root_others_may_write_or_another_user_owns_is_refused() {
    let dir = private_dir();
    let root = dir.path().join("shared");
    std::fs::DirBuilder::new().mode(0o700).create(&root).unwrap();
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o777)).unwrap();
    let config = config_for(dir.path(), &root);
    let inst = common::unique_instance("root-777");

    let plant = Command::new(common::binary("balbot-plant"))
        .args(["balance-body", "--instance", &inst, "--duration", "0.1", "--out"])
        .arg(dir.path().join("p"))
        .env(CONFIG_ENV, &config)
        .output()
        .unwrap();
    refused(&plant, "a plant on a 0777 root", &root, "mode 777");
    let run = balbot_run(&inst, &dir.path().join("r")).env(CONFIG_ENV, &config).output().unwrap();
    refused(&run, "balbot run on a 0777 root", &root, "mode 777");
    assert!(std::fs::read_dir(&root).unwrap().next().is_none(), "nothing was created in the refused root");

    // Another user's root (this test runs as root, so it can hand it over).
    std::fs::set_permissions(&root, std::fs::Permissions::from_mode(0o700)).unwrap();
    let nobody = 65534;
    std::os::unix::fs::chown(&root, Some(nobody), Some(nobody)).unwrap();
    let controller = Command::new(common::binary("balbot-controller"))
        .args(["balance-body", "--instance", &inst])
        .env(CONFIG_ENV, &config)
        .output()
        .unwrap();
    refused(&controller, "a controller on another user's root", &root, &format!("uid {nobody}"));
}

#[test]
fn a_private_root_is_made_and_used_and_the_working_directory_is_not_read() {
    let dir = private_dir();
    // A working directory with an iceoryx2 config that points elsewhere:
    // iceoryx2 alone would read it; balbot must not.
    let cwd = dir.path().join("cwd");
    let decoy = dir.path().join("decoy");
    std::fs::create_dir_all(cwd.join("config")).unwrap();
    std::fs::write(cwd.join("config/iceoryx2.toml"), format!("[global]\nroot-path = \"{}/\"\n", decoy.display()))
        .unwrap();

    let root = dir.path().join("run/iceoryx2");
    let config = config_for(dir.path(), &root);
    let inst = common::unique_instance("root-own");
    let o = balbot_run(&inst, &dir.path().join("out")).current_dir(&cwd).env(CONFIG_ENV, &config).output().unwrap();
    common::assert_success("a run on its own root", &o);
    let meta = std::fs::metadata(&root).unwrap();
    assert_eq!(meta.mode() & 0o777, 0o700, "the root is created private");
    assert!(root.join("services").is_dir() && root.join("nodes").is_dir(), "iceoryx2 kept its files there");
    assert!(!decoy.exists(), "the working directory's config was read");

    // Without the variable, the same working directory still does not count.
    let o = balbot_run(&inst, &dir.path().join("out2")).current_dir(&cwd).env_remove(CONFIG_ENV).output().unwrap();
    common::assert_success("a run beside a decoy config", &o);
    assert!(!decoy.exists(), "the working directory's config was read");
}
