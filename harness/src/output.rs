//! What a tool writes: a recording is a run's only copy, so an existing
//! file is kept unless the user says otherwise.

use std::path::Path;

/// Refuse to overwrite `file` unless `force` (the message names the file).
pub fn refuse_overwrite(file: &Path, force: bool) -> Result<(), String> {
    if file.exists() && !force {
        return Err(format!("{} exists: give --force to overwrite it", file.display()));
    }
    Ok(())
}
