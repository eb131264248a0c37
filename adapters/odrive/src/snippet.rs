//! The start of a text, kept inline: an error found on the real-time path
//! (a file that does not hold a number, a garbled slcan line) quotes what
//! it saw without allocating.

/// Up to 32 bytes of a text (cut at a character boundary).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Snippet {
    bytes: [u8; 32],
    len: u8,
}

impl Snippet {
    pub fn of(text: &str) -> Self {
        let mut end = text.len().min(32);
        while !text.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; 32];
        bytes[..end].copy_from_slice(&text.as_bytes()[..end]);
        Self { bytes, len: end as u8 }
    }

    /// Of raw bytes: their valid UTF-8 start.
    pub fn of_bytes(raw: &[u8]) -> Self {
        let raw = &raw[..raw.len().min(32)];
        let valid = match std::str::from_utf8(raw) {
            Ok(text) => text,
            // The first `valid_up_to` bytes are valid UTF-8 by definition.
            Err(e) => std::str::from_utf8(&raw[..e.valid_up_to()]).unwrap_or(""),
        };
        Self::of(valid)
    }

    pub fn as_str(&self) -> &str {
        std::str::from_utf8(&self.bytes[..usize::from(self.len)]).unwrap_or("")
    }
}

impl std::fmt::Display for Snippet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::fmt::Debug for Snippet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn it_keeps_the_start_at_a_character_boundary() {
        assert_eq!(Snippet::of("garbage").to_string(), "garbage");
        let long = "é".repeat(20); // 40 bytes
        assert_eq!(Snippet::of(&long).as_str(), "é".repeat(16));
        assert_eq!(Snippet::of_bytes(b"t02\xff1").as_str(), "t02");
    }
}
