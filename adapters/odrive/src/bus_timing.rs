//! How long a classic CAN frame occupies the bus: its bits, stuff bits
//! counted exactly (the CRC computed as a controller does), at a bitrate.
//! A 1 ms tick at 1 Mbit/s holds about eight 8-byte frames; two axes'
//! torque commands and encoder estimates take half of it, so the loop's
//! budget depends on these figures (ISO 11898-1, base frame format).

use crate::frame::CanFrame;

/// CRC-15/CAN generator polynomial (x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1).
const CRC15_POLY: u16 = 0x4599;
/// After this many equal bits a stuff bit of the other value follows.
const STUFF_RUN: u32 = 5;
/// CRC delimiter, ACK slot, ACK delimiter, end of frame (7), intermission (3):
/// never stuffed.
const TRAILER_BITS: u32 = 1 + 1 + 1 + 7 + 3;

/// The bits from start of frame to the end of the CRC, before stuffing, in
/// transmission order: SOF, identifier, RTR, IDE, r0, DLC, data, CRC.
fn stuffable_bits(frame: &CanFrame, out: &mut [bool; 128]) -> usize {
    /// Append the low `width` bits of `value`, most significant first.
    fn push(out: &mut [bool; 128], n: &mut usize, value: u16, width: u32) {
        for i in (0..width).rev() {
            out[*n] = value >> i & 1 == 1;
            *n += 1;
        }
    }
    let mut n = 0;
    push(out, &mut n, 0, 1); // SOF (dominant)
    push(out, &mut n, frame.id, 11);
    push(out, &mut n, u16::from(frame.rtr), 1); // RTR: recessive for a remote frame
    push(out, &mut n, 0, 2); // IDE (standard frame), r0
    push(out, &mut n, u16::from(frame.len), 4);
    for &byte in frame.payload() {
        push(out, &mut n, u16::from(byte), 8);
    }
    let crc = crc15(&out[..n]);
    push(out, &mut n, crc, 15);
    n
}

/// CRC-15/CAN of `bits`.
pub fn crc15(bits: &[bool]) -> u16 {
    let mut crc: u16 = 0;
    for &bit in bits {
        let feedback = bit ^ (crc >> 14 & 1 == 1);
        crc = (crc << 1) & 0x7fff;
        if feedback {
            crc ^= CRC15_POLY;
        }
    }
    crc
}

/// Stuff bits a transmitter inserts into `bits`.
pub fn stuff_bits(bits: &[bool]) -> u32 {
    let (mut stuffed, mut run, mut last) = (0, 0, None);
    for &bit in bits {
        if Some(bit) == last {
            run += 1;
        } else {
            (run, last) = (1, Some(bit));
        }
        if run == STUFF_RUN {
            // The stuff bit is the complement and starts the next run.
            stuffed += 1;
            (run, last) = (1, Some(!bit));
        }
    }
    stuffed
}

/// Bits `frame` occupies on the bus, intermission included.
pub fn frame_bits(frame: &CanFrame) -> u32 {
    let mut bits = [false; 128];
    let n = stuffable_bits(frame, &mut bits);
    n as u32 + stuff_bits(&bits[..n]) + TRAILER_BITS
}

/// Time `frame` occupies a bus at `bitrate_bps` [ns].
pub fn frame_time_ns(frame: &CanFrame, bitrate_bps: u32) -> u64 {
    u64::from(frame_bits(frame)) * 1_000_000_000 / u64::from(bitrate_bps.max(1))
}

/// The fewest and most bits an `n`-byte data frame can take (no stuffing;
/// a stuff bit every four bits after the first five).
pub fn bits_bounds(n: u32) -> (u32, u32) {
    let stuffable = 34 + 8 * n;
    (stuffable + TRAILER_BITS, stuffable + TRAILER_BITS + (stuffable - 1) / 4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_of_five_gets_one_stuff_bit_and_the_stuff_bit_starts_the_next_run() {
        assert_eq!(stuff_bits(&[false; 4]), 0);
        assert_eq!(stuff_bits(&[false; 5]), 1);
        // 00000 [1] 0000: the stuff bit breaks the run; four zeros follow.
        assert_eq!(stuff_bits(&[false; 9]), 1);
        // 00000 [1] 1111 [0]: the stuff bit counts toward a run of ones.
        let mut bits = [false; 9];
        bits[5..].fill(true);
        assert_eq!(stuff_bits(&bits), 2);
        assert_eq!(stuff_bits(&[true, false, true, false, true, false]), 0);
    }

    #[test]
    fn the_crc_of_a_message_and_its_crc_leaves_no_remainder() {
        let frame = CanFrame::new(0x2c, &[0x12, 0x34, 0x56]).unwrap();
        let mut bits = [false; 128];
        let n = stuffable_bits(&frame, &mut bits);
        assert_eq!(crc15(&bits[..n]), 0, "appending the CRC divides out");
    }

    #[test]
    fn eight_byte_frames_take_111_to_135_bits_and_so_111_to_135_us_at_1_mbit() {
        assert_eq!(bits_bounds(8), (111, 135));
        assert_eq!(bits_bounds(4), (79, 95));
        for (id, data) in
            [(0u16, [0u8; 8]), (0x7ff, [0xff; 8]), (0x2e, [0x55; 8]), (0x0e, [0, 0, 0x80, 0x3f, 0, 0, 0, 0])]
        {
            let f = CanFrame::new(id, &data).unwrap();
            let bits = frame_bits(&f);
            assert!((111..=135).contains(&bits), "{id:#x} {data:?}: {bits} bits");
            assert_eq!(frame_time_ns(&f, 1_000_000), u64::from(bits) * 1000);
        }
        // All zeros stuff the most; alternating bits not at all.
        let zeros = frame_bits(&CanFrame::new(0, &[0; 8]).unwrap());
        let alternating = frame_bits(&CanFrame::new(0x555, &[0x55; 8]).unwrap());
        assert!(zeros > alternating + 10, "{zeros} vs {alternating}");
        // A remote frame carries no data bits.
        assert!(frame_bits(&CanFrame::remote(0x29, 8).unwrap()) <= bits_bounds(0).1);
    }
}
