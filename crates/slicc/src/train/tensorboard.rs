//! TensorBoard event files, written directly: TFRecord framing (length, masked CRC-32C of the
//! length, the record, masked CRC-32C of the record) around `tensorflow.Event` protobufs with
//! scalar summaries. No maintained Rust crate writes these; the format is small:
//!
//! ```text
//! Event   { double wall_time = 1; int64 step = 2; string file_version = 3; Summary summary = 5; }
//! Summary { repeated Value value = 1; }
//! Value   { string tag = 1; float simple_value = 2; }
//! ```

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// TFRecord's CRC mask.
fn masked_crc(data: &[u8]) -> u32 {
    let crc = crc32c::crc32c(data);
    crc.rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(mut v: u64, out: &mut Vec<u8>) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn length_delimited(field: u32, bytes: &[u8], out: &mut Vec<u8>) {
    varint(((field << 3) | 2) as u64, out);
    varint(bytes.len() as u64, out);
    out.extend_from_slice(bytes);
}

fn event(wall_time: f64, step: i64, body: impl FnOnce(&mut Vec<u8>)) -> Vec<u8> {
    let mut e = Vec::with_capacity(64);
    e.push((1 << 3) | 1); // wall_time, fixed64
    e.extend_from_slice(&wall_time.to_le_bytes());
    e.push(2 << 3); // step, varint
    varint(step as u64, &mut e);
    body(&mut e);
    e
}

fn now() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Appends scalar summaries to one event file.
pub struct EventWriter {
    out: BufWriter<File>,
    path: PathBuf,
}

impl EventWriter {
    /// Creates `dir/events.out.tfevents.<unix time>.slicc` and writes the version record.
    pub fn create(dir: &Path) -> io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        let secs = now() as u64;
        let mut n = 0;
        let path = loop {
            let name = if n == 0 {
                format!("events.out.tfevents.{secs}.slicc")
            } else {
                format!("events.out.tfevents.{secs}.slicc.{n}")
            };
            let p = dir.join(name);
            if !p.exists() {
                break p;
            }
            n += 1;
        };
        let mut w = Self {
            out: BufWriter::new(File::create(&path)?),
            path,
        };
        let e = event(now(), 0, |e| length_delimited(3, b"brain.Event:2", e));
        w.record(&e)?;
        Ok(w)
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn record(&mut self, data: &[u8]) -> io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(data)?;
        self.out.write_all(&masked_crc(data).to_le_bytes())
    }

    /// Writes scalars `(tag, value)` at `step`.
    pub fn scalars(&mut self, step: i64, values: &[(&str, f64)]) -> io::Result<()> {
        let mut summary = Vec::new();
        for (tag, v) in values {
            if !v.is_finite() {
                continue;
            }
            let mut value = Vec::new();
            length_delimited(1, tag.as_bytes(), &mut value);
            value.push((2 << 3) | 5); // simple_value, fixed32
            value.extend_from_slice(&(*v as f32).to_le_bytes());
            length_delimited(1, &value, &mut summary);
        }
        let e = event(now(), step, |e| length_delimited(5, &summary, e));
        self.record(&e)
    }

    /// Flushes buffered records to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.out.flush()
    }
}

/// One scalar read back from an event file.
#[derive(Debug, Clone, PartialEq)]
pub struct Scalar {
    /// The summary tag.
    pub tag: String,
    /// The step.
    pub step: i64,
    /// The value.
    pub value: f32,
}

/// Reads every scalar of an event file, checking both CRCs of every record.
pub fn read_scalars(path: &Path) -> Result<Vec<Scalar>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut out = Vec::new();
    let mut at = 0;
    let mut version_seen = false;
    while at < bytes.len() {
        let fail = |what: &str| format!("{}: record at byte {at}: {what}", path.display());
        if at + 12 > bytes.len() {
            return Err(fail("truncated header"));
        }
        let len_bytes = &bytes[at..at + 8];
        let len = u64::from_le_bytes(len_bytes.try_into().unwrap()) as usize;
        let len_crc = u32::from_le_bytes(bytes[at + 8..at + 12].try_into().unwrap());
        if masked_crc(len_bytes) != len_crc {
            return Err(fail("length CRC mismatch"));
        }
        let start = at + 12;
        if start + len + 4 > bytes.len() {
            return Err(fail("truncated record"));
        }
        let data = &bytes[start..start + len];
        let data_crc = u32::from_le_bytes(bytes[start + len..start + len + 4].try_into().unwrap());
        if masked_crc(data) != data_crc {
            return Err(fail("data CRC mismatch"));
        }
        let (step, version, values) = parse_event(data).ok_or_else(|| fail("bad protobuf"))?;
        version_seen |= version.as_deref() == Some("brain.Event:2");
        for (tag, value) in values {
            out.push(Scalar { tag, step, value });
        }
        at = start + len + 4;
    }
    if !version_seen {
        return Err(format!("{}: no file_version record", path.display()));
    }
    Ok(out)
}

type ParsedEvent = (i64, Option<String>, Vec<(String, f32)>);

fn read_varint(data: &[u8], at: &mut usize) -> Option<u64> {
    let mut v = 0u64;
    for shift in (0..64).step_by(7) {
        let b = *data.get(*at)?;
        *at += 1;
        v |= ((b & 0x7f) as u64) << shift;
        if b < 0x80 {
            return Some(v);
        }
    }
    None
}

/// Iterates `(field, wire type, payload)` of a protobuf message.
fn fields(data: &[u8]) -> Option<Vec<(u32, u8, &[u8])>> {
    let mut at = 0;
    let mut out = Vec::new();
    while at < data.len() {
        let key = read_varint(data, &mut at)?;
        let (field, wire) = ((key >> 3) as u32, (key & 7) as u8);
        let payload = match wire {
            0 => {
                let s = at;
                read_varint(data, &mut at)?;
                &data[s..at]
            }
            1 => {
                at += 8;
                data.get(at - 8..at)?
            }
            2 => {
                let n = read_varint(data, &mut at)? as usize;
                at += n;
                data.get(at - n..at)?
            }
            5 => {
                at += 4;
                data.get(at - 4..at)?
            }
            _ => return None,
        };
        out.push((field, wire, payload));
    }
    Some(out)
}

fn parse_event(data: &[u8]) -> Option<ParsedEvent> {
    let mut step = 0;
    let mut version = None;
    let mut values = Vec::new();
    for (field, _, payload) in fields(data)? {
        match field {
            2 => step = read_varint(payload, &mut 0)? as i64,
            3 => version = Some(String::from_utf8(payload.to_vec()).ok()?),
            5 => {
                for (f, _, v) in fields(payload)? {
                    if f != 1 {
                        continue;
                    }
                    let mut tag = String::new();
                    let mut value = f32::NAN;
                    for (vf, _, vp) in fields(v)? {
                        match vf {
                            1 => tag = String::from_utf8(vp.to_vec()).ok()?,
                            2 => value = f32::from_le_bytes(vp.try_into().ok()?),
                            _ => {}
                        }
                    }
                    values.push((tag, value));
                }
            }
            _ => {}
        }
    }
    Some((step, version, values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masked_crc_matches_tensorflow() {
        // The framing of an empty record as TensorFlow writes it: len = 0 (8 zero bytes).
        // crc32c of 8 zero bytes is 0x8c28b28a; masked: rotr15 + 0xa282ead8.
        assert_eq!(crc32c::crc32c(&[0u8; 8]), 0x8c28_b28a);
        assert_eq!(
            masked_crc(&[0u8; 8]),
            0x8c28_b28au32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }

    #[test]
    fn writes_and_reads_back_with_crcs() {
        let dir = std::env::temp_dir().join(format!("slicc-tb-{}", std::process::id()));
        let mut w = EventWriter::create(&dir).unwrap();
        w.scalars(
            1,
            &[
                ("charts/episodic_return", -12.5),
                ("losses/td_loss_p", 0.25),
            ],
        )
        .unwrap();
        w.scalars(2, &[("charts/episodic_return", -3.0), ("skip", f64::NAN)])
            .unwrap();
        w.flush().unwrap();
        let path = w.path().to_path_buf();
        let s = read_scalars(&path).unwrap();
        assert_eq!(s.len(), 3);
        assert_eq!(
            s[0],
            Scalar {
                tag: "charts/episodic_return".into(),
                step: 1,
                value: -12.5
            }
        );
        assert_eq!(s[1].tag, "losses/td_loss_p");
        assert_eq!((s[2].step, s[2].value), (2, -3.0));
        // A flipped byte is detected.
        let mut bytes = std::fs::read(&path).unwrap();
        let n = bytes.len();
        bytes[n - 6] ^= 0x10;
        std::fs::write(&path, &bytes).unwrap();
        assert!(read_scalars(&path).unwrap_err().contains("CRC"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
