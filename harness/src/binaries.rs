//! Where balbot's binaries are: side by side (as cargo and an install put
//! them), so a launcher finds the plant, the controller and the bench peers
//! next to itself.

use std::path::PathBuf;

/// The binary `name` next to the running executable (or one level up, where
/// cargo puts test executables in `deps/`).
pub fn sibling(name: &str) -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| format!("locating the running binary: {e}"))?;
    let dir = exe.parent().ok_or_else(|| "the running binary has no directory".to_string())?;
    [dir.join(name), dir.join("..").join(name)].into_iter().find(|c| c.is_file()).ok_or_else(|| {
        format!("{name} not found next to {}: build it with `cargo build --release --workspace`", exe.display())
    })
}
