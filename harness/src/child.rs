//! Child processes as balbot's launchers and checkers handle them: signal
//! one, and stop one the way a service manager does (SIGTERM, a grace
//! period for it to finish its tick and write its results, then SIGKILL).

use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

/// How often a wait on a child looks at it.
const POLL: Duration = Duration::from_millis(5);

/// Send `sig` to `child` (no effect once it has been reaped).
pub fn signal(child: &Child, sig: libc::c_int) {
    // SAFETY: kill(2) on the pid of our own, not yet reaped, child.
    unsafe { libc::kill(child.id() as libc::pid_t, sig) };
}

/// Wait for `child` to exit for at most `limit`.
pub fn wait_for(child: &mut Child, limit: Duration) -> std::io::Result<Option<ExitStatus>> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(Some(status));
        }
        if start.elapsed() >= limit {
            return Ok(None);
        }
        std::thread::sleep(POLL);
    }
}

/// SIGTERM, then SIGKILL after `grace`; returns the exit status, and whether
/// it had to be killed.
pub fn terminate(child: &mut Child, grace: Duration) -> std::io::Result<(ExitStatus, bool)> {
    if let Some(status) = child.try_wait()? {
        return Ok((status, false));
    }
    signal(child, libc::SIGTERM);
    if let Some(status) = wait_for(child, grace)? {
        return Ok((status, false));
    }
    child.kill()?;
    Ok((child.wait()?, true))
}

/// "exit 0", "signal 9 (SIGKILL)", ...: how a child ended, for messages.
pub fn describe(status: &ExitStatus) -> String {
    use std::os::unix::process::ExitStatusExt;
    match (status.code(), status.signal()) {
        (Some(code), _) => format!("exit {code}"),
        (None, Some(sig)) => format!("signal {sig} ({})", signal_name(sig)),
        _ => status.to_string(),
    }
}

/// The pid of a running `binary` whose command line names robot `instance`
/// (`--instance NAME`): how a harness finds the processes `balbot run`
/// started, to inject faults into them.
pub fn find_process(binary: &str, instance: &str) -> Option<i32> {
    for entry in std::fs::read_dir("/proc").ok()?.flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmdline.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        let is_binary = args.first().is_some_and(|a| a.rsplit('/').next() == Some(binary));
        if is_binary && args.windows(2).any(|w| w[0] == "--instance" && w[1] == instance) {
            return Some(pid);
        }
    }
    None
}

/// Send `sig` to process `pid`.
pub fn signal_pid(pid: i32, sig: libc::c_int) {
    // SAFETY: kill(2) with a pid and a signal number; failure only means it is gone.
    unsafe { libc::kill(pid, sig) };
}

fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGFPE => "SIGFPE",
        libc::SIGILL => "SIGILL",
        libc::SIGHUP => "SIGHUP",
        _ => "signal",
    }
}

/// The child dies with its parent (the launcher): the kernel sends it
/// SIGTERM when the launcher goes (killed with SIGKILL included), so a robot is never left
/// running unsupervised, and its clean stop disables the drives.
pub fn dies_with_parent(cmd: &mut std::process::Command) {
    use std::os::unix::process::CommandExt;
    // SAFETY: getpid cannot fail.
    let launcher = unsafe { libc::getpid() };
    // SAFETY: between fork and exec the closure calls only prctl and
    // getppid, both async-signal-safe, and allocates nothing.
    unsafe {
        cmd.pre_exec(move || {
            if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            // The launcher died before the prctl took effect: do not start.
            if libc::getppid() != launcher {
                return Err(std::io::Error::other("the launcher is gone"));
            }
            Ok(())
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::Command;

    #[test]
    fn terminate_stops_a_child_and_names_how() {
        let mut sleeper = Command::new("sleep").arg("30").spawn().unwrap();
        let (status, killed) = terminate(&mut sleeper, Duration::from_secs(5)).unwrap();
        assert!(!killed);
        assert_eq!(describe(&status), "signal 15 (SIGTERM)");
        let mut stubborn = Command::new("sh").args(["-c", "trap '' TERM; sleep 30"]).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(200));
        let (status, killed) = terminate(&mut stubborn, Duration::from_millis(300)).unwrap();
        assert!(killed);
        assert_eq!(describe(&status), "signal 9 (SIGKILL)");
    }
}
