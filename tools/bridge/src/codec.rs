//! What goes on Zenoh: each message's own `#[repr(C)]` bytes (the wire's
//! layout, little-endian), tagged `application/octet-stream;<type name>`
//! so any Zenoh client can tell what it got and check the version before
//! it decodes. No self-describing encoding: the layouts are pinned, short
//! and documented, and a reader in any language unpacks them with one
//! format string (`docs/bridge.md`).

use zenoh::bytes::Encoding;

#[cfg(target_endian = "big")]
compile_error!("the bridge puts the wire's little-endian bytes on the network as they are");

/// The encoding of a message of type `schema`.
pub fn encoding(schema: &str) -> Encoding {
    Encoding::APPLICATION_OCTET_STREAM.with_schema(schema.to_string())
}

/// Why bytes are not a message.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// The encoding names another type (or version).
    #[error("encoding `{found}`, expected `{expected}`")]
    Encoding {
        /// The sample's encoding.
        found: String,
        /// This build's.
        expected: String,
    },
    /// The payload is not the type's size.
    #[error("{found} bytes, expected {expected}")]
    Size {
        /// The payload's length.
        found: usize,
        /// The type's size.
        expected: usize,
    },
}

/// Decode `T` from `bytes` with encoding `found` (`schema` is `T`'s name);
/// a copy, so the payload's alignment does not matter.
pub fn decode<T: bytemuck::Pod>(bytes: &[u8], found: &Encoding, schema: &str) -> Result<T, DecodeError> {
    let expected = encoding(schema);
    if *found != expected {
        return Err(DecodeError::Encoding { found: found.to_string(), expected: expected.to_string() });
    }
    if bytes.len() != core::mem::size_of::<T>() {
        return Err(DecodeError::Size { found: bytes.len(), expected: core::mem::size_of::<T>() });
    }
    Ok(bytemuck::pod_read_unaligned(bytes))
}

#[cfg(test)]
mod tests {
    use super::*;
    use balbot_wire::{StateSample, STATE_TYPE_NAME};

    #[test]
    fn a_state_round_trips_and_a_wrong_tag_or_size_is_named() {
        let s = StateSample { seq: 7, q: [1.0, 2.0, 0.5, 0.0, 0.0, -0.02], ..Default::default() };
        let bytes = bytemuck::bytes_of(&s).to_vec();
        let e = encoding(STATE_TYPE_NAME);
        assert_eq!(e.to_string(), "application/octet-stream;balbot::StateSample::v3");
        assert_eq!(decode::<StateSample>(&bytes, &e, STATE_TYPE_NAME), Ok(s));
        let old = encoding("balbot::StateSample::v2");
        assert!(matches!(decode::<StateSample>(&bytes, &old, STATE_TYPE_NAME), Err(DecodeError::Encoding { .. })));
        let err = decode::<StateSample>(&bytes[1..], &e, STATE_TYPE_NAME).unwrap_err();
        assert_eq!(err.to_string(), "135 bytes, expected 136");
    }
}
