//! Recordings as a damaged disk, a foreign tool or an attacker leaves them:
//! a chunk that claims 2^40 bytes (as a record, and uncompressed), a chunk
//! compressed with zstd, a bit flipped inside a chunk. `balbot replay` and
//! `balbot plot` answer each with a clear error (exit 2) that names the
//! file and what is wrong — never a hang, never "truncated", never a plot.
//! Each answer is timed and printed; the verdict is the answer, not the
//! time (the files are a few kB: a reader that trusted the claim would
//! hang or allocate terabytes, not be slow).

use balbot_observe::record::{recorder, schema, STATE_TOPIC};
use balbot_wire::StateSample;
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::Arc;
use std::time::Instant;

const CHUNK_OPCODE: u8 = 0x06;

/// A small balbot recording: metadata, a state channel, `n` states in
/// several lz4 chunks.
fn recording(path: &Path, n: u64) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = mcap::WriteOptions::new()
        .chunk_size(Some(4096))
        .compression(Some(mcap::Compression::Lz4))
        .create(file)
        .unwrap();
    w.write_metadata(&recorder::run_metadata(None, Some("paper-fig3"), "damaged")).unwrap();
    let schema = mcap::Schema {
        id: 1,
        name: balbot_wire::STATE_TYPE_NAME.into(),
        encoding: "jsonschema".into(),
        data: Cow::Owned(serde_json::to_vec(&schema::state_schema()).unwrap()),
    };
    let channel = Arc::new(mcap::Channel {
        id: 1,
        topic: STATE_TOPIC.into(),
        schema: Some(Arc::new(schema)),
        message_encoding: "json".into(),
        metadata: BTreeMap::new(),
    });
    for seq in 0..n {
        let state = StateSample { seq, period_ns: 1_000_000, publish_time_ns: seq * 1_000_000, ..Default::default() };
        let data = serde_json::to_vec(&schema::state_json(&state)).unwrap();
        let message = mcap::Message {
            channel: Arc::clone(&channel),
            sequence: seq as u32,
            log_time: seq,
            publish_time: seq,
            data: Cow::Owned(data),
        };
        w.write(&message).unwrap();
    }
    w.finish().unwrap();
}

/// Each record of the file: (offset of its opcode, opcode, body range).
fn records(bytes: &[u8]) -> Vec<(usize, u8, std::ops::Range<usize>)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() - 8 {
        let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
        out.push((at, bytes[at], at + 9..at + 9 + len));
        at += 9 + len;
    }
    out
}

fn first_chunk(bytes: &[u8]) -> (usize, std::ops::Range<usize>) {
    let (at, _, body) = records(bytes).into_iter().find(|r| r.1 == CHUNK_OPCODE).expect("a chunk");
    (at, body)
}

/// The chunk body's layout: start, end, uncompressed size (u64 each), CRC
/// (u32), compression (u32 length + bytes), compressed size (u64), data.
const UNCOMPRESSED_SIZE_AT: usize = 16;
const COMPRESSION_AT: usize = 28;

fn damaged(dir: &Path, name: &str, edit: impl FnOnce(&mut Vec<u8>)) -> PathBuf {
    let good = dir.join("good.mcap");
    if !good.exists() {
        recording(&good, 400);
    }
    let mut bytes = std::fs::read(&good).unwrap();
    edit(&mut bytes);
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// The first chunk recompressed as "zstd" (its bytes stay lz4's: the name
/// is what a reader must act on).
fn as_zstd(bytes: &mut Vec<u8>) {
    let (at, body) = first_chunk(bytes);
    let old_name_len = u32::from_le_bytes(bytes[body.start + COMPRESSION_AT..][..4].try_into().unwrap()) as usize;
    let mut chunk = bytes[body.start..body.start + COMPRESSION_AT].to_vec();
    chunk.extend_from_slice(&4u32.to_le_bytes());
    chunk.extend_from_slice(b"zstd");
    chunk.extend_from_slice(&bytes[body.start + COMPRESSION_AT + 4 + old_name_len..body.end]);
    let mut out = bytes[..at + 1].to_vec();
    out.extend_from_slice(&(chunk.len() as u64).to_le_bytes());
    out.extend_from_slice(&chunk);
    out.extend_from_slice(&bytes[body.end..]);
    *bytes = out;
}

fn balbot(args: &[&str]) -> (Output, f64) {
    let start = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_balbot")).args(args).output().unwrap();
    (o, start.elapsed().as_secs_f64())
}

#[test]
fn damaged_recordings_are_refused_by_name_and_reason() {
    let dir = tempfile::tempdir().unwrap();
    let good = damaged(dir.path(), "copy.mcap", |_| {});
    let rec = balbot_observe::record::reader::read(&good, false).unwrap();
    assert_eq!((rec.states.len(), rec.truncated), (400, false), "the undamaged copy reads whole");

    let cases: Vec<(PathBuf, &str)> = vec![
        (
            damaged(dir.path(), "huge-record.mcap", |b| {
                let (at, _) = first_chunk(b);
                b[at + 1..at + 9].copy_from_slice(&(1u64 << 40).to_le_bytes());
            }),
            "a record claims 1099511627776 bytes",
        ),
        (
            damaged(dir.path(), "huge-chunk.mcap", |b| {
                let (_, body) = first_chunk(b);
                b[body.start + UNCOMPRESSED_SIZE_AT..][..8].copy_from_slice(&(1u64 << 40).to_le_bytes());
            }),
            "a chunk claims 1099511627776 bytes uncompressed",
        ),
        (damaged(dir.path(), "zstd.mcap", as_zstd), "compressed with `zstd`"),
        (
            damaged(dir.path(), "bit-flip.mcap", |b| {
                let (_, body) = first_chunk(b);
                let middle = (body.start + body.end) / 2;
                b[middle] ^= 0x10;
            }),
            "damaged at byte",
        ),
    ];
    for (file, reason) in &cases {
        let name = file.file_name().unwrap().to_str().unwrap();
        for command in ["replay", "plot"] {
            let out = dir.path().join(format!("plot-{name}"));
            let mut args = vec![command, file.to_str().unwrap()];
            if command == "plot" {
                args.extend(["--out", out.to_str().unwrap()]);
            }
            let (o, took_s) = balbot(&args);
            let said = String::from_utf8_lossy(&o.stderr);
            println!("balbot {command} {name}: exit {:?} in {took_s:.3} s: {}", o.status.code(), said.trim());
            assert_eq!(o.status.code(), Some(2), "{command} {name}: {said}");
            assert!(said.contains(name) && said.contains(reason), "{command} {name} must say `{reason}`: {said}");
            assert!(!said.contains("truncated"), "{command} {name} is damaged, not truncated: {said}");
            if command == "plot" {
                assert!(!out.exists() || std::fs::read_dir(&out).unwrap().next().is_none(), "{name}: nothing plotted");
            }
        }
    }
}
