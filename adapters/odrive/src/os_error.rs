//! An OS error kept as its code: `Copy`, so a fault found on the real-time
//! path carries it without allocating (`std::io::Error` is neither `Clone`
//! nor free to build from every error); it is put in words only when
//! displayed, off the loop.

/// What the OS said.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OsError {
    kind: std::io::ErrorKind,
    code: Option<i32>,
}

impl From<std::io::Error> for OsError {
    fn from(e: std::io::Error) -> Self {
        Self { kind: e.kind(), code: e.raw_os_error() }
    }
}

impl From<std::io::ErrorKind> for OsError {
    fn from(kind: std::io::ErrorKind) -> Self {
        Self { kind, code: None }
    }
}

impl OsError {
    /// The errno, when the OS gave one.
    pub fn code(&self) -> Option<i32> {
        self.code
    }
}

impl std::fmt::Display for OsError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.code {
            Some(code) => write!(f, "{}", std::io::Error::from_raw_os_error(code)),
            None => write!(f, "{}", std::io::Error::from(self.kind)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_reads_as_the_os_error_it_came_from() {
        let e = std::io::Error::from_raw_os_error(libc::ENOENT);
        let said = e.to_string();
        let kept = OsError::from(e);
        assert_eq!(kept.to_string(), said);
        assert_eq!(kept.code(), Some(libc::ENOENT));
        assert_eq!(OsError::from(std::io::ErrorKind::TimedOut).to_string(), "timed out");
    }
}
