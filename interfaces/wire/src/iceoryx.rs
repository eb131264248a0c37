//! Which iceoryx2 configuration every balbot process uses, and the check of
//! the root directory iceoryx2 keeps its node and service files in.
//!
//! Left to itself, iceoryx2 reads `config/iceoryx2.toml` from the working
//! directory first: whoever can write there chooses a process's root path
//! and shared-memory prefix, and so which services it opens. balbot never
//! looks there. It reads the file named by [`CONFIG_ENV`], else
//! [`SYSTEM_CONFIG_FILE`] if that exists, else uses iceoryx2's built-in
//! defaults (root `/tmp/iceoryx2/`); and it installs that choice as
//! iceoryx2's global configuration before its first node, so no code path
//! of iceoryx2 falls back to the working directory later.
//!
//! Whoever can write the root can plant a service's static configuration
//! (and so the settings balbot's checks read), remove a node's files or
//! replace the directory. The root must therefore be a directory owned by
//! this process's user that neither group nor others may write, and so must
//! every directory above it, unless root owns it or it is sticky (`/tmp`).
//! A missing root is created with mode 0700. Every peer of one robot must
//! use the same configuration: they find each other under the same root.

use crate::services::ServiceError;
use iceoryx2::prelude::*;
use std::os::unix::fs::{DirBuilderExt, MetadataExt};
use std::path::{Path as StdPath, PathBuf};
use std::sync::OnceLock;

/// Names the iceoryx2 configuration file balbot uses (a deployment sets it
/// in its units; a test points it at a root of its own).
pub const CONFIG_ENV: &str = "BALBOT_ICEORYX2_CONFIG";
/// The configuration file balbot reads when [`CONFIG_ENV`] is not set.
pub const SYSTEM_CONFIG_FILE: &str = "/etc/balbot/iceoryx2.toml";
/// The file that stands for "iceoryx2's defaults": empty TOML, every key defaulted.
const DEFAULTS_FILE: &str = "/dev/null";

/// An iceoryx2 configuration is a page of TOML.
const MAX_CONFIG_BYTES: u64 = 1 << 20;
/// Write permission for group and others.
const GROUP_OTHER_WRITE: u32 = 0o022;
/// The sticky bit: in such a directory only an entry's owner may rename or remove it.
const STICKY: u32 = 0o1000;

/// The file balbot's iceoryx2 configuration comes from, by the rule in the
/// module's docs; `None`: iceoryx2's defaults.
pub fn config_file() -> Option<PathBuf> {
    match std::env::var_os(CONFIG_ENV) {
        Some(file) if !file.is_empty() => Some(PathBuf::from(file)),
        _ => StdPath::new(SYSTEM_CONFIG_FILE).exists().then(|| PathBuf::from(SYSTEM_CONFIG_FILE)),
    }
}

/// balbot's iceoryx2 configuration, loaded, installed as iceoryx2's global
/// one and its root checked (once per process; later calls return it).
pub fn config() -> Result<&'static Config, ServiceError> {
    static CHECKED: OnceLock<&'static Config> = OnceLock::new();
    if let Some(config) = CHECKED.get() {
        return Ok(config);
    }
    let file = config_file();
    let config = install(file.as_deref())?;
    secure_root(StdPath::new(&config.global.root_path().to_string()))?;
    Ok(CHECKED.get_or_init(|| config))
}

/// Load `file` (or the defaults) and make it iceoryx2's global configuration.
fn install(file: Option<&StdPath>) -> Result<&'static Config, ServiceError> {
    let shown = file.map_or_else(|| "iceoryx2's defaults".to_string(), |f| f.display().to_string());
    let bad = |reason: String| ServiceError::Config { file: shown.clone(), reason };
    let wanted = match file {
        Some(f) => {
            let text = read_bounded(f).map_err(&bad)?;
            toml::from_str::<Config>(&text).map_err(|e| {
                let line = e.span().map_or(0, |s| text[..s.start.min(text.len())].matches('\n').count() + 1);
                bad(format!("line {line}: not an iceoryx2 configuration: {}", e.message()))
            })?
        }
        None => Config::default(),
    };
    let path = file.map_or_else(|| DEFAULTS_FILE.to_string(), |f| f.display().to_string());
    let file_path = FilePath::new(path.as_bytes()).map_err(|e| bad(format!("not a path iceoryx2 accepts ({e:?})")))?;
    let installed =
        Config::setup_global_config_from_file(&file_path).map_err(|e| bad(format!("iceoryx2 refused it ({e:?})")))?;
    if *installed != wanted {
        return Err(bad("iceoryx2 had loaded another configuration before balbot chose one".to_string()));
    }
    Ok(installed)
}

/// The text of a configuration file: a regular file of at most [`MAX_CONFIG_BYTES`].
fn read_bounded(file: &StdPath) -> Result<String, String> {
    let meta = std::fs::metadata(file).map_err(|e| format!("cannot be read: {e}"))?;
    if !meta.is_file() {
        return Err("is not a regular file".to_string());
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(format!("is {} bytes, more than the {MAX_CONFIG_BYTES} a configuration may have", meta.len()));
    }
    std::fs::read_to_string(file).map_err(|e| format!("cannot be read: {e}"))
}

/// Make sure `root` is a directory only this user can change, creating it
/// (mode 0700) if it is missing.
pub fn secure_root(root: &StdPath) -> Result<(), ServiceError> {
    let refuse = |reason: String| ServiceError::UnsafeRoot { root: root.display().to_string(), reason };
    if let Some(parent) = root.parent() {
        check_ancestors(parent).map_err(&refuse)?;
    }
    match std::fs::symlink_metadata(root) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => std::fs::DirBuilder::new()
            .recursive(true)
            .mode(0o700)
            .create(root)
            .map_err(|e| refuse(format!("cannot be created: {e}")))?,
        Err(e) => return Err(refuse(format!("cannot be read: {e}"))),
        Ok(_) => {}
    }
    let meta = std::fs::symlink_metadata(root).map_err(|e| refuse(format!("cannot be read: {e}")))?;
    judge_root(&Entry::of(&meta), effective_uid()).map_err(refuse)
}

/// What the checks need to know of one directory entry.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// A real directory (not a symbolic link to one).
    pub is_dir: bool,
    /// Its owner.
    pub uid: u32,
    /// Its permission bits (with the sticky bit).
    pub mode: u32,
}

impl Entry {
    fn of(meta: &std::fs::Metadata) -> Self {
        Self { is_dir: meta.file_type().is_dir(), uid: meta.uid(), mode: meta.mode() & 0o7777 }
    }
}

/// The root itself: ours, a directory, written by no one else.
pub fn judge_root(root: &Entry, euid: u32) -> Result<(), String> {
    if !root.is_dir {
        return Err("is not a directory (or is a symbolic link)".to_string());
    }
    if root.uid != euid {
        return Err(format!("is owned by uid {}, not by this process's uid {euid}", root.uid));
    }
    if root.mode & GROUP_OTHER_WRITE != 0 {
        return Err(format!("may be written by group or others (mode {:o}); chmod go-w it", root.mode));
    }
    Ok(())
}

/// A directory above the root: no one but its owner (us or root) may replace
/// what is in it, unless it is sticky.
pub fn judge_ancestor(dir: &Entry, euid: u32) -> Result<(), String> {
    let trusted_owner = dir.uid == euid || dir.uid == 0;
    let others_may_swap = dir.mode & GROUP_OTHER_WRITE != 0 && dir.mode & STICKY == 0;
    if !trusted_owner || others_may_swap {
        return Err(format!("lies in a directory (uid {}, mode {:o}) that others may change", dir.uid, dir.mode));
    }
    Ok(())
}

fn check_ancestors(parent: &StdPath) -> Result<(), String> {
    let euid = effective_uid();
    for dir in parent.ancestors() {
        match std::fs::metadata(dir) {
            Ok(meta) => judge_ancestor(&Entry::of(&meta), euid).map_err(|e| format!("{e}: {}", dir.display()))?,
            // Created below with mode 0700, by us.
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(format!("cannot read {}: {e}", dir.display())),
        }
    }
    Ok(())
}

fn effective_uid() -> u32 {
    // SAFETY: geteuid takes no arguments, touches no memory and cannot fail.
    unsafe { libc::geteuid() }
}

#[cfg(test)]
mod tests {
    use super::*;

    const ME: u32 = 1000;

    fn dir(uid: u32, mode: u32) -> Entry {
        Entry { is_dir: true, uid, mode }
    }

    #[test]
    fn a_root_of_ours_that_only_we_write_is_accepted() {
        assert_eq!(judge_root(&dir(ME, 0o700), ME), Ok(()));
        assert_eq!(judge_root(&dir(ME, 0o750), ME), Ok(()));
    }

    #[test]
    fn a_root_others_own_or_may_write_is_refused() {
        assert!(judge_root(&dir(1001, 0o700), ME).unwrap_err().contains("uid 1001"));
        assert!(judge_root(&dir(0, 0o700), ME).unwrap_err().contains("uid 0"));
        assert!(judge_root(&dir(ME, 0o777), ME).unwrap_err().contains("mode 777"));
        assert!(judge_root(&dir(ME, 0o720), ME).is_err());
        assert!(judge_root(&Entry { is_dir: false, uid: ME, mode: 0o700 }, ME).is_err());
    }

    #[test]
    fn tmp_is_a_safe_parent_and_a_shared_writable_one_is_not() {
        assert_eq!(judge_ancestor(&dir(0, 0o1777), ME), Ok(()));
        assert_eq!(judge_ancestor(&dir(0, 0o755), ME), Ok(()));
        assert_eq!(judge_ancestor(&dir(ME, 0o700), ME), Ok(()));
        assert!(judge_ancestor(&dir(0, 0o777), ME).is_err());
        assert!(judge_ancestor(&dir(1001, 0o755), ME).is_err());
    }

    #[test]
    fn a_missing_root_is_created_private_and_a_shared_one_refused() {
        let base = std::env::temp_dir().join(format!("balbot-root-test-{}", std::process::id()));
        let root = base.join("iceoryx2");
        std::fs::DirBuilder::new().mode(0o700).create(&base).unwrap();
        secure_root(&root).unwrap();
        let mode = std::fs::metadata(&root).unwrap().mode() & 0o777;
        assert_eq!(mode, 0o700);

        std::fs::set_permissions(&root, std::os::unix::fs::PermissionsExt::from_mode(0o777)).unwrap();
        let err = secure_root(&root).unwrap_err().to_string();
        assert!(err.contains(&root.display().to_string()) && err.contains("mode 777"), "{err}");
        std::fs::remove_dir_all(&base).unwrap();
    }
}
