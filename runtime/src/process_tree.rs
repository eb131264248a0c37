//! Who started a process: its parent's pid, read from `/proc/<pid>/stat`
//! without touching the heap, so a loop may ask on its rare pairing events
//! (a few syscalls, no allocation).

/// The parent of process `pid`, or None when it is gone or unreadable.
pub fn parent_of(pid: i32) -> Option<i32> {
    if pid <= 0 {
        return None;
    }
    // "/proc/<pid>/stat\0" in a stack buffer.
    let mut path = [0u8; 32];
    let mut n = copy(&mut path, 0, b"/proc/");
    n = write_decimal(&mut path, n, pid as u64)?;
    n = copy(&mut path, n, b"/stat");
    *path.get_mut(n)? = 0;
    let mut buf = [0u8; 512];
    // SAFETY: `path` is a NUL-terminated byte string living for the call.
    let fd = unsafe { libc::open(path.as_ptr().cast(), libc::O_RDONLY | libc::O_CLOEXEC) };
    if fd < 0 {
        return None;
    }
    // SAFETY: `buf` is valid for `buf.len()` bytes of writing; `fd` is ours.
    let read = unsafe { libc::read(fd, buf.as_mut_ptr().cast(), buf.len()) };
    // SAFETY: `fd` was opened above and is closed once.
    unsafe { libc::close(fd) };
    let text = buf.get(..usize::try_from(read).ok()?)?;
    parse_ppid(text)
}

/// The fourth field of a stat line, after the command in parentheses
/// (which may itself hold spaces and parentheses: the last `)` ends it).
fn parse_ppid(stat: &[u8]) -> Option<i32> {
    let close = stat.iter().rposition(|&b| b == b')')?;
    let mut fields = stat.get(close + 1..)?.split(|&b| b == b' ').filter(|f| !f.is_empty());
    let _state = fields.next()?;
    let ppid = fields.next()?;
    core::str::from_utf8(ppid).ok()?.parse().ok()
}

fn copy(buf: &mut [u8], at: usize, bytes: &[u8]) -> usize {
    let end = (at + bytes.len()).min(buf.len());
    buf[at..end].copy_from_slice(&bytes[..end - at]);
    end
}

fn write_decimal(buf: &mut [u8], at: usize, mut v: u64) -> Option<usize> {
    let mut digits = [0u8; 20];
    let mut len = 0;
    loop {
        digits[len] = b'0' + (v % 10) as u8;
        len += 1;
        v /= 10;
        if v == 0 {
            break;
        }
    }
    let end = at + len;
    if end > buf.len() {
        return None;
    }
    for i in 0..len {
        buf[at + i] = digits[len - 1 - i];
    }
    Some(end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_parent_of_this_process_is_its_parent() {
        // SAFETY: getpid/getppid cannot fail.
        let (me, parent) = unsafe { (libc::getpid(), libc::getppid()) };
        assert_eq!(parent_of(me), Some(parent));
        assert_eq!(parent_of(-1), None);
        assert_eq!(parent_of(i32::MAX), None, "no such process");
    }

    #[test]
    fn a_command_with_spaces_and_parentheses_does_not_confuse_the_parse() {
        assert_eq!(parse_ppid(b"42 (a (b) c) S 17 42 42 0"), Some(17));
        assert_eq!(parse_ppid(b"garbage"), None);
    }
}
