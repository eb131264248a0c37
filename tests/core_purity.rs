//! balbot-core is pure: it gets no time from the OS and does no IO, so the
//! same rules run in the real-time processes, in lockstep and in a
//! timeline's replay. Its sources are read here for what would break that.

use std::path::{Path, PathBuf};

fn sources(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// What a rule of the core must never call or name: a clock, a sleep, a
/// file, a socket, a process, the IPC or the OS.
const FORBIDDEN: [&str; 14] = [
    "Instant::now",
    "SystemTime",
    "clock_gettime",
    "std::time::Instant",
    "thread::sleep",
    "std::thread",
    "std::fs",
    "std::net",
    "std::process",
    "std::env",
    "iceoryx2",
    "libc::",
    "anyhow",
    "signal_hook",
];

#[test]
fn the_core_reads_no_clock_and_does_no_io() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("core/src");
    let mut files = Vec::new();
    sources(&root, &mut files);
    assert!(files.len() >= 20, "the core's sources were not found: {files:?}");
    let mut found = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let code = line.split("//").next().unwrap_or("");
            for word in FORBIDDEN {
                if code.contains(word) {
                    found.push(format!("{}:{}: {word}: {}", file.display(), n + 1, line.trim()));
                }
            }
        }
    }
    assert!(found.is_empty(), "balbot-core must not read a clock or do IO:\n{}", found.join("\n"));
    println!("{} source files of balbot-core read; none names a clock, a file, a socket or the IPC", files.len());
}

/// The check above sees what it looks for: a clock read in a sample line is found.
#[test]
fn the_purity_check_finds_a_clock_read() {
    let line = "    let t = std::time::Instant::now();";
    assert!(FORBIDDEN.iter().any(|w| line.split("//").next().unwrap().contains(w)));
    assert!(!FORBIDDEN.iter().any(|w| "// Instant::now is for drivers".split("//").next().unwrap().contains(w)));
}
