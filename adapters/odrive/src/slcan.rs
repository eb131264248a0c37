//! The Lawicel (slcan) ASCII protocol that USB–CAN dongles (CANable,
//! USBtin, CANUSB) speak over a serial line: `Sn\r` sets the bitrate,
//! `O\r` opens the channel, `C\r` closes it, `tIIILDD…\r` is a standard
//! data frame (identifier and data in hex), `rIIIL\r` a remote one; the
//! dongle answers `\r` (or `z\r` after a frame) for done and BEL (0x07)
//! for an error. Both sides here: the adapter's and the simulated bus's.
//! No allocation: a frame encodes into a fixed buffer, lines decode from a
//! fixed one.

use crate::frame::CanFrame;

/// The longest line: `t` + 3 + 1 + 16 hex digits + `\r` (22); room for
/// a timestamp and for what other dongles add.
pub const MAX_LINE: usize = 32;
/// Line end and error answer.
const CR: u8 = b'\r';
const BEL: u8 = 0x07;

/// The bitrates a Lawicel `Sn` command can set, by code.
pub const BITRATES_BPS: [u32; 9] = [10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000];

/// The `Sn` code of `bitrate_bps`; None for a rate slcan cannot set.
pub fn bitrate_code(bitrate_bps: u32) -> Option<u8> {
    BITRATES_BPS.iter().position(|&b| b == bitrate_bps).map(|i| i as u8)
}

const HEX: &[u8; 16] = b"0123456789ABCDEF";

/// `frame` as a Lawicel line into `out`; returns its length.
pub fn encode_frame(frame: &CanFrame, out: &mut [u8; MAX_LINE]) -> usize {
    out[0] = if frame.rtr { b'r' } else { b't' };
    out[1] = HEX[usize::from(frame.id >> 8 & 0x7)];
    out[2] = HEX[usize::from(frame.id >> 4 & 0xf)];
    out[3] = HEX[usize::from(frame.id & 0xf)];
    out[4] = b'0' + frame.len.min(8);
    let mut n = 5;
    for &byte in frame.payload() {
        out[n] = HEX[usize::from(byte >> 4)];
        out[n + 1] = HEX[usize::from(byte & 0xf)];
        n += 2;
    }
    out[n] = CR;
    n + 1
}

/// The line that sets `code` (`Sn\r`).
pub fn bitrate_line(code: u8) -> [u8; 3] {
    [b'S', b'0' + code.min(8), CR]
}

/// Open and close the channel.
pub const OPEN: &[u8] = b"O\r";
pub const CLOSE: &[u8] = b"C\r";

/// One line or answer from the other side.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Line {
    /// A CAN frame (data or remote).
    Frame(CanFrame),
    /// `\r`, `z\r`, `Z\r`: the last command was done.
    Ok,
    /// BEL: the last command failed.
    Error,
    /// `O`: open the channel (a host's command).
    Open,
    /// `C`: close it.
    Close,
    /// `Sn`: the bitrate of code n.
    Bitrate(u8),
    /// Anything else a dongle may say (version, serial number, status).
    Other,
}

/// Why a line is not slcan.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SlcanError {
    #[error("slcan: a line longer than {MAX_LINE} bytes (not an slcan device?)")]
    TooLong,
    #[error("slcan: `{0}` is not a valid frame")]
    BadFrame(crate::snippet::Snippet),
    #[error("slcan: extended (29-bit) frames are not used by CANSimple")]
    Extended,
}

fn hex(b: u8) -> Option<u8> {
    match b {
        b'0'..=b'9' => Some(b - b'0'),
        b'a'..=b'f' => Some(b - b'a' + 10),
        b'A'..=b'F' => Some(b - b'A' + 10),
        _ => None,
    }
}

/// Parse one line without its `\r`.
pub fn parse_line(line: &[u8]) -> Result<Line, SlcanError> {
    let bad = || SlcanError::BadFrame(crate::snippet::Snippet::of_bytes(line));
    match line.first() {
        None | Some(b'z' | b'Z') => Ok(Line::Ok),
        Some(b't' | b'r') => {
            if line.len() < 5 {
                return Err(bad());
            }
            let digit = |i: usize| line.get(i).copied().and_then(hex).ok_or_else(bad);
            let id = u16::from(digit(1)?) << 8 | u16::from(digit(2)?) << 4 | u16::from(digit(3)?);
            let len = digit(4)?;
            if id > crate::frame::MAX_STANDARD_ID || len > 8 {
                return Err(bad());
            }
            if line[0] == b'r' {
                return Ok(Line::Frame(CanFrame { id, len, rtr: true, ..CanFrame::default() }));
            }
            // A timestamp (4 hex digits) may follow the data.
            let data_end = 5 + 2 * usize::from(len);
            if line.len() != data_end && line.len() != data_end + 4 {
                return Err(bad());
            }
            let mut frame = CanFrame { id, len, ..CanFrame::default() };
            for i in 0..usize::from(len) {
                frame.data[i] = digit(5 + 2 * i)? << 4 | digit(6 + 2 * i)?;
            }
            Ok(Line::Frame(frame))
        }
        Some(b'T' | b'R') => Err(SlcanError::Extended),
        Some(b'O') if line.len() == 1 => Ok(Line::Open),
        Some(b'C') if line.len() == 1 => Ok(Line::Close),
        Some(b'S') if line.len() == 2 && (b'0'..=b'8').contains(&line[1]) => Ok(Line::Bitrate(line[1] - b'0')),
        Some(_) => Ok(Line::Other),
    }
}

/// Lines out of a byte stream, one byte at a time (a serial read delivers
/// any number of bytes, split anywhere).
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_LINE],
    len: usize,
    /// Dropping bytes until the end of an overlong line.
    overflowed: bool,
}

impl Default for Decoder {
    fn default() -> Self {
        Self { buf: [0; MAX_LINE], len: 0, overflowed: false }
    }
}

impl Decoder {
    /// Take `byte`; a complete line (or an error) when it ends one.
    pub fn push(&mut self, byte: u8) -> Option<Result<Line, SlcanError>> {
        match byte {
            BEL => {
                self.len = 0;
                Some(Ok(Line::Error))
            }
            CR => {
                let line = &self.buf[..self.len];
                let out =
                    if std::mem::take(&mut self.overflowed) { Err(SlcanError::TooLong) } else { parse_line(line) };
                self.len = 0;
                Some(out)
            }
            // A dongle may end lines with \r\n.
            b'\n' if self.len == 0 => None,
            _ if self.len == MAX_LINE => {
                self.overflowed = true;
                None
            }
            _ => {
                self.buf[self.len] = byte;
                self.len += 1;
                None
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lines(bytes: &[u8]) -> Vec<Result<Line, SlcanError>> {
        let mut d = Decoder::default();
        bytes.iter().filter_map(|&b| d.push(b)).collect()
    }

    #[test]
    fn frames_are_written_as_lawicel_lines() {
        let mut out = [0u8; MAX_LINE];
        let f = CanFrame::new(0x2e, &[0x00, 0x00, 0x80, 0x3f]).unwrap();
        let n = encode_frame(&f, &mut out);
        assert_eq!(&out[..n], b"t02E40000803F\r");
        let n = encode_frame(&CanFrame::remote(0x7ff, 8).unwrap(), &mut out);
        assert_eq!(&out[..n], b"r7FF8\r");
        assert_eq!(bitrate_line(bitrate_code(1_000_000).unwrap()), *b"S8\r");
        assert_eq!(bitrate_code(250_000), Some(5));
        assert_eq!(bitrate_code(1_234), None);
    }

    #[test]
    fn a_stream_split_anywhere_decodes_to_its_lines() {
        let f = CanFrame::new(0x021, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
        let mut out = [0u8; MAX_LINE];
        let n = encode_frame(&f, &mut out);
        let mut stream = b"\r\x07S8\rO\r".to_vec();
        stream.extend_from_slice(&out[..n]);
        stream.extend_from_slice(b"z\rt0211AB1234\r");
        let got = lines(&stream);
        assert_eq!(
            got,
            vec![
                Ok(Line::Ok),
                Ok(Line::Error),
                Ok(Line::Bitrate(8)),
                Ok(Line::Open),
                Ok(Line::Frame(f)),
                Ok(Line::Ok),
                Ok(Line::Frame(CanFrame::new(0x021, &[0xab]).unwrap())),
            ],
            "timestamped frames decode too"
        );
    }

    #[test]
    fn garbage_is_an_error_that_names_it_and_the_stream_goes_on() {
        let got = lines(b"t02G1AA\rt0219\rT123456781AA\rt021\r");
        assert!(matches!(&got[0], Err(SlcanError::BadFrame(s)) if s.as_str() == "t02G1AA"));
        assert!(matches!(&got[1], Err(SlcanError::BadFrame(_))), "length 9");
        assert_eq!(got[2], Err(SlcanError::Extended));
        assert!(got[3].is_err(), "a frame too short");
        let mut long = vec![b't'; 100];
        long.extend_from_slice(b"\rO\r");
        assert_eq!(lines(&long), vec![Err(SlcanError::TooLong), Ok(Line::Open)]);
    }
}
