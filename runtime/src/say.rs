//! Output that never panics. `println!` and `eprintln!` panic when their
//! stream is gone (`balbot run | head -1`, a launcher started with its
//! stderr closed): for a process that supervises a robot that is the
//! wrong failure. These write what they can and drop the rest — a broken
//! pipe ends the output, not the process.

/// Give a process started with stdin, stdout or stderr closed /dev/null
/// in their place, before it opens anything: otherwise its first file
/// (a shared-memory segment) takes fd 1 or 2, and a message lands in it.
pub fn guard_std_streams() {
    for fd in 0..3 {
        // SAFETY: F_GETFD only queries the descriptor.
        if unsafe { libc::fcntl(fd, libc::F_GETFD) } == -1 {
            // SAFETY: a NUL-terminated path; the lowest free descriptor is `fd`.
            unsafe { libc::open(c"/dev/null".as_ptr(), libc::O_RDWR) };
        }
    }
}

/// `println!` that drops the line when stdout is gone.
#[macro_export]
macro_rules! say {
    () => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stdout());
    }};
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stdout(), $($arg)*);
    }};
}

/// `print!` that drops the text when stdout is gone.
#[macro_export]
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::write!(::std::io::stdout(), $($arg)*);
    }};
}

/// `eprintln!` that drops the line when stderr is gone.
#[macro_export]
macro_rules! tell {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stderr(), $($arg)*);
    }};
}

/// A tool's `main`: its streams guarded, its work done, and an error told
/// as `TOOL: error: …` (with its causes) and ended with exit status 2 (bad
/// input or set-up). A tool with other statuses exits with them itself.
pub fn tool_main<E: std::fmt::Display>(tool: &str, work: impl FnOnce() -> Result<(), E>) -> std::process::ExitCode {
    guard_std_streams();
    match work() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            crate::tell!("{tool}: error: {e:#}");
            balbot_wire::exit::Exit::BadInput.into()
        }
    }
}

#[cfg(test)]
mod tests {
    /// A closed stdout: the line is dropped, the process goes on.
    #[test]
    fn a_closed_stdout_is_no_panic() {
        // SAFETY: pipe() fills the two descriptors; dup/dup2/close on our own fds.
        unsafe {
            let mut fds = [0i32; 2];
            assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
            libc::close(fds[0]); // no reader: writes get EPIPE (SIGPIPE is ignored by Rust)
            let saved = libc::dup(1);
            libc::dup2(fds[1], 1);
            crate::say!("into a broken pipe");
            crate::say_raw!("{}", 42);
            libc::dup2(saved, 1);
            libc::close(saved);
            libc::close(fds[1]);
        }
    }
}
