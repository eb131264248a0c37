//! A classic CAN frame (11-bit identifier, up to 8 data bytes), the unit
//! every transport carries. Plain data: no allocation, `Copy`.

/// The largest identifier of a standard (11-bit) frame.
pub const MAX_STANDARD_ID: u16 = 0x7ff;

/// One classic CAN data (or remote) frame with a standard identifier.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CanFrame {
    /// The 11-bit identifier.
    pub id: u16,
    /// Data length code, 0..=8 (a remote frame's asks for that many bytes).
    pub len: u8,
    /// The data; bytes past `len` are zero.
    pub data: [u8; 8],
    /// A remote transmission request (no data on the wire).
    pub rtr: bool,
}

/// Why bytes are no CAN frame.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum FrameError {
    #[error("CAN identifier {0:#x} does not fit 11 bits")]
    Id(u32),
    #[error("CAN data length {0} is more than 8 bytes")]
    Len(usize),
}

impl CanFrame {
    /// A data frame; `data` at most 8 bytes.
    pub fn new(id: u16, data: &[u8]) -> Result<Self, FrameError> {
        if id > MAX_STANDARD_ID {
            return Err(FrameError::Id(id.into()));
        }
        if data.len() > 8 {
            return Err(FrameError::Len(data.len()));
        }
        let mut frame = Self { id, len: data.len() as u8, ..Self::default() };
        frame.data[..data.len()].copy_from_slice(data);
        Ok(frame)
    }

    /// A remote frame asking for `len` bytes.
    pub fn remote(id: u16, len: u8) -> Result<Self, FrameError> {
        if id > MAX_STANDARD_ID {
            return Err(FrameError::Id(id.into()));
        }
        if len > 8 {
            return Err(FrameError::Len(len.into()));
        }
        Ok(Self { id, len, rtr: true, ..Self::default() })
    }

    /// The data bytes (none for a remote frame).
    pub fn payload(&self) -> &[u8] {
        if self.rtr {
            &[]
        } else {
            &self.data[..usize::from(self.len.min(8))]
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_refuse_what_classic_can_cannot_carry() {
        let f = CanFrame::new(0x2c, &[1, 2, 3]).unwrap();
        assert_eq!((f.len, f.payload()), (3, &[1u8, 2, 3][..]));
        assert_eq!(CanFrame::new(0x800, &[]), Err(FrameError::Id(0x800)));
        assert_eq!(CanFrame::new(1, &[0; 9]), Err(FrameError::Len(9)));
        let r = CanFrame::remote(0x29, 8).unwrap();
        assert!(r.rtr && r.payload().is_empty());
    }
}
