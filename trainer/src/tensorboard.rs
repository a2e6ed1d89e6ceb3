//! TensorBoard event files next to `metrics.csv`, so `tensorboard --logdir
//! runs/` shows every run and every `compare` folder: a TFRecord file of
//! `Event` protobufs, one per episode, each a summary of scalars at the
//! run's environment step. Written by hand (the format is small and
//! stable) rather than through a protobuf stack.
//!
//! The file follows `metrics.csv`: one event per row, appended as rows are;
//! a resumed run rewrites it from the rows its checkpoint kept.

use std::{
    fs,
    io::Write,
    path::{Path, PathBuf},
    time::{SystemTime, UNIX_EPOCH},
};

use anyhow::{bail, Context, Result};

use crate::metrics::Episode;

/// The file's name (TensorBoard reads files whose name has `tfevents`).
pub const FILE: &str = "events.out.tfevents.trainer";

const CRC32C: crc::Crc<u32> = crc::Crc::<u32>::new(&crc::CRC_32_ISCSI);

/// TFRecord's checksum: CRC-32C, rotated and offset.
fn masked_crc(bytes: &[u8]) -> u32 {
    let crc = CRC32C.checksum(bytes);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push(v as u8 | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

/// A length-delimited protobuf field.
fn bytes_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    varint(out, field << 3 | 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// `Event { wall_time, step, summary { value { tag, simple_value } ... } }`,
/// or the file's first event, `file_version: "brain.Event:2"`.
fn event(wall_time: f64, step: i64, scalars: &[(&str, f32)], file_version: bool) -> Vec<u8> {
    let mut e = Vec::new();
    varint(&mut e, 1 << 3 | 1);
    e.extend_from_slice(&wall_time.to_le_bytes());
    varint(&mut e, 2 << 3);
    varint(&mut e, step as u64);
    if file_version {
        bytes_field(&mut e, 3, b"brain.Event:2");
    }
    let mut summary = Vec::new();
    for (tag, value) in scalars {
        let mut v = Vec::new();
        bytes_field(&mut v, 1, tag.as_bytes());
        varint(&mut v, 2 << 3 | 5);
        v.extend_from_slice(&value.to_le_bytes());
        bytes_field(&mut summary, 1, &v);
    }
    if !scalars.is_empty() {
        bytes_field(&mut e, 5, &summary);
    }
    e
}

/// One TFRecord: length, its checksum, the data, its checksum.
fn record(data: &[u8]) -> Vec<u8> {
    let len = (data.len() as u64).to_le_bytes();
    let mut r = Vec::with_capacity(data.len() + 16);
    r.extend_from_slice(&len);
    r.extend_from_slice(&masked_crc(&len).to_le_bytes());
    r.extend_from_slice(data);
    r.extend_from_slice(&masked_crc(data).to_le_bytes());
    r
}

/// The scalars of one episode, under TensorBoard tags.
fn scalars(e: &Episode) -> Vec<(&'static str, f32)> {
    let mut s = vec![
        ("episode/return", e.ret as f32),
        ("episode/laps", e.laps as f32),
        ("episode/ticks", e.ticks as f32),
        ("loss/critic", e.critic_loss as f32),
        ("loss/actor", e.actor_loss as f32),
        ("opgd/orthogonality_residual", e.orth_residual as f32),
        ("opgd/grad_loss", e.grad_loss as f32),
        ("opgd/grad_rel_error", e.grad_rel_error as f32),
        ("time/wall_s", e.wall_s as f32),
    ];
    if let Some(t) = e.lap_time {
        s.push(("episode/lap_time", t as f32));
    }
    for (tag, v) in [("critic/q_estimate", e.q_estimate), ("critic/mc_return", e.mc_return)] {
        if v.is_finite() {
            s.push((tag, v as f32));
        }
    }
    s
}

fn now() -> f64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0.0, |d| d.as_secs_f64())
}

/// Appends a run's episodes to its event file.
pub struct Events {
    file: fs::File,
    path: PathBuf,
}

impl Events {
    /// Writes `run/FILE` anew with `episodes` (their wall times counted back
    /// from now) and keeps it open for the next ones.
    pub fn rewrite(run: &Path, episodes: &[Episode]) -> Result<Events> {
        let path = run.join(FILE);
        let last = episodes.last().map_or(0.0, |e| e.wall_s);
        let mut bytes = record(&event(now(), 0, &[], true));
        for e in episodes {
            let wall = now() - (last - e.wall_s).max(0.0);
            bytes.extend(record(&event(wall, e.step as i64, &scalars(e), false)));
        }
        crate::train::write_atomic(&path, &bytes)?;
        let file = fs::OpenOptions::new().append(true).open(&path).with_context(|| format!("cannot open {}", path.display()))?;
        Ok(Events { file, path })
    }

    /// One more episode.
    pub fn episode(&mut self, e: &Episode) -> Result<()> {
        self.file
            .write_all(&record(&event(now(), e.step as i64, &scalars(e), false)))
            .with_context(|| format!("cannot write {}", self.path.display()))
    }
}

/// One scalar read back: tag, step, value.
pub type Scalar = (String, i64, f32);

fn read_varint(b: &[u8], at: &mut usize) -> Result<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let Some(&byte) = b.get(*at) else { bail!("truncated varint") };
        *at += 1;
        v |= ((byte & 0x7f) as u64) << shift;
        if byte < 0x80 {
            return Ok(v);
        }
    }
    bail!("varint too long")
}

/// One protobuf field: number, wire type, varint value, bytes (fixed or
/// length-delimited).
type Field<'a> = (u64, u64, u64, &'a [u8]);

/// The fields of a protobuf message.
fn fields(b: &[u8]) -> Result<Vec<Field<'_>>> {
    let mut at = 0;
    let mut out = Vec::new();
    while at < b.len() {
        let key = read_varint(b, &mut at)?;
        let (field, wire) = (key >> 3, key & 7);
        let (value, bytes): (u64, &[u8]) = match wire {
            0 => (read_varint(b, &mut at)?, &[]),
            1 | 5 => {
                let n = if wire == 1 { 8 } else { 4 };
                let s = b.get(at..at + n).context("truncated fixed field")?;
                at += n;
                (0, s)
            }
            2 => {
                let n = read_varint(b, &mut at)? as usize;
                let s = b.get(at..at + n).context("truncated field")?;
                at += n;
                (0, s)
            }
            w => bail!("wire type {w}"),
        };
        out.push((field, wire, value, bytes));
    }
    Ok(out)
}

/// Every scalar of an event file, each record's checksums checked.
pub fn read(path: &Path) -> Result<Vec<Scalar>> {
    let b = fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut at = 0;
    let mut out = Vec::new();
    while at < b.len() {
        let head = b.get(at..at + 12).context("truncated record header")?;
        let len = u64::from_le_bytes(head[..8].try_into()?) as usize;
        if masked_crc(&head[..8]).to_le_bytes() != head[8..12] {
            bail!("{}: bad length checksum at byte {at}", path.display());
        }
        let data = b.get(at + 12..at + 12 + len).context("truncated record")?;
        let crc = b.get(at + 12 + len..at + 16 + len).context("truncated record checksum")?;
        if masked_crc(data).to_le_bytes() != crc {
            bail!("{}: bad data checksum at byte {at}", path.display());
        }
        at += 16 + len;
        let event = fields(data)?;
        let step = event.iter().find(|f| f.0 == 2).map_or(0, |f| f.2 as i64);
        for (_, _, _, summary) in event.iter().filter(|f| f.0 == 5) {
            for (_, _, _, value) in fields(summary)?.iter().filter(|f| f.0 == 1) {
                let v = fields(value)?;
                let tag = v.iter().find(|f| f.0 == 1).context("a value without a tag")?.3;
                let x = v.iter().find(|f| f.0 == 2 && f.1 == 5).context("a value without simple_value")?.3;
                out.push((String::from_utf8_lossy(tag).into_owned(), step, f32::from_le_bytes(x.try_into()?)));
            }
        }
    }
    Ok(out)
}
