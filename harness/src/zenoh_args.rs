//! `--zenoh ENDPOINT [--zenoh-config FILE]`: the options every tool that can
//! reach a robot through its bridge shares. Only the options: the launcher
//! takes them too (and hands them on to a tool) without linking Zenoh.

use clap::Args;
use std::path::PathBuf;

/// Reach the robot through its bridge (`balbot bridge`) instead of on this machine.
#[derive(Debug, Clone, Default, Args)]
pub struct ZenohArgs {
    /// Reach the robot over Zenoh through its bridge (`balbot bridge`) at
    /// ENDPOINT, e.g. tcp/192.168.1.20:7447, instead of on this machine.
    #[arg(long, value_name = "ENDPOINT")]
    pub zenoh: Option<String>,
    /// A Zenoh configuration file for that session (credentials, TLS).
    #[arg(long, value_name = "FILE", requires = "zenoh")]
    pub zenoh_config: Option<PathBuf>,
}

impl ZenohArgs {
    /// The same options as arguments, to hand on to a tool.
    pub fn to_args(&self) -> Vec<std::ffi::OsString> {
        let mut v = Vec::new();
        if let Some(e) = &self.zenoh {
            v.extend(["--zenoh".into(), e.into()]);
        }
        if let Some(f) = &self.zenoh_config {
            v.extend(["--zenoh-config".into(), f.into()]);
        }
        v
    }
}
