//! Loading TOML configuration with errors that name the origin and the key.
//!
//! Every config file balbot reads (robots, scenarios) goes through
//! [`parse_toml`], so a user always sees `file: key `a.b`: reason`.

use serde::de::DeserializeOwned;
use std::fmt;
use std::path::Path;

/// A configuration problem, located by origin (a file path or a built-in
/// name) and by the dotted key path inside it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub struct ConfigError {
    /// The file path, or `built-in <name>`.
    pub origin: String,
    /// The dotted key path (`controller.k_p`); empty for whole-file errors.
    pub key: String,
    /// What was wrong.
    pub reason: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.key.is_empty() {
            write!(f, "{}: {}", self.origin, self.reason)
        } else {
            write!(f, "{}: key `{}`: {}", self.origin, self.key, self.reason)
        }
    }
}

impl ConfigError {
    pub fn new(origin: impl Into<String>, key: impl Into<String>, reason: impl Into<String>) -> Self {
        Self { origin: origin.into(), key: key.into(), reason: reason.into() }
    }

    /// Prefix the key with a parent table (`robot` + `m_b_kg`).
    pub fn under(mut self, parent: &str) -> Self {
        self.key = if self.key.is_empty() { parent.to_string() } else { format!("{parent}.{}", self.key) };
        self
    }
}

/// Parse `text` as TOML into `T`, locating any error by key path and line.
pub fn parse_toml<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, ConfigError> {
    let deserializer = match toml::Deserializer::parse(text) {
        Ok(d) => d,
        Err(e) => return Err(located(text, origin, String::new(), e)),
    };
    serde_path_to_error::deserialize(deserializer).map_err(|err| {
        let path = err.path().to_string();
        // serde_path_to_error reports "." for the document root.
        let key = if path == "." { String::new() } else { path };
        located(text, origin, key, err.into_inner())
    })
}

/// A TOML error as a [`ConfigError`] at `key`, with the line it points at.
fn located(text: &str, origin: &str, key: String, e: toml::de::Error) -> ConfigError {
    let mut reason = e.message().trim().replace('\n', "; ");
    if let Some(span) = e.span() {
        let line = text[..span.start.min(text.len())].matches('\n').count() + 1;
        reason = format!("{reason} (line {line})");
    }
    ConfigError::new(origin, key, reason)
}

/// The largest configuration file balbot reads [bytes]: a scenario with a
/// long command list is a few kB; anything past this is not a config.
pub const MAX_CONFIG_BYTES: u64 = 1 << 20;

/// A config file's text: it must be a regular file (not `/dev/zero`, a
/// FIFO or a directory) of at most [`MAX_CONFIG_BYTES`], read with that
/// bound (a file that grows while read is cut off and refused).
pub fn read_config_text(path: &Path) -> Result<String, ConfigError> {
    use std::io::Read;
    let origin = path.display().to_string();
    let fail = |why: String| ConfigError::new(&origin, "", why);
    let meta = std::fs::metadata(path).map_err(|e| fail(format!("cannot read file: {e}")))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    if meta.len() > MAX_CONFIG_BYTES {
        return Err(fail(format!("{} bytes: larger than a config file may be ({MAX_CONFIG_BYTES})", meta.len())));
    }
    let file = std::fs::File::open(path).map_err(|e| fail(format!("cannot read file: {e}")))?;
    let mut text = String::new();
    file.take(MAX_CONFIG_BYTES + 1).read_to_string(&mut text).map_err(|e| fail(format!("cannot read file: {e}")))?;
    if text.len() as u64 > MAX_CONFIG_BYTES {
        return Err(fail(format!("grew past {MAX_CONFIG_BYTES} bytes while read")));
    }
    Ok(text)
}

/// Read and parse a TOML file.
pub fn read_toml<T: DeserializeOwned>(path: &Path) -> Result<T, ConfigError> {
    let text = read_config_text(path)?;
    parse_toml(&text, &path.display().to_string())
}

/// A fixed-length array that refuses any other length (serde's own takes
/// the first N and drops the rest): `#[serde(deserialize_with = "exactly")]`.
pub fn exactly<'de, D: serde::Deserializer<'de>, const N: usize>(d: D) -> Result<[f64; N], D::Error> {
    let v: Vec<f64> = serde::Deserialize::deserialize(d)?;
    let n = v.len();
    v.try_into().map_err(|_| serde::de::Error::custom(format!("expected {N} numbers, found {n}")))
}

/// Check a value is finite and strictly positive.
pub fn positive(origin: &str, key: &str, value: f64) -> Result<(), ConfigError> {
    if !value.is_finite() {
        return Err(ConfigError::new(origin, key, format!("must be finite, got {value}")));
    }
    if value <= 0.0 {
        return Err(ConfigError::new(origin, key, format!("must be > 0, got {value}")));
    }
    Ok(())
}

/// Check a value is finite.
pub fn finite(origin: &str, key: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::new(origin, key, format!("must be finite, got {value}")))
    }
}
