//! TensorBoard event files, written by hand: the format is small (length-prefixed records with
//! masked CRC-32C checksums, each an `Event` protobuf) and the Rust crates that write it pull in
//! stale protobuf stacks.
//!
//! Record framing: `len: u64 LE`, `masked_crc(len bytes): u32 LE`, `data`, `masked_crc(data): u32 LE`
//! with `masked_crc(x) = rotate_right(crc32c(x), 15) + 0xa282ead8`. The first event carries
//! `file_version = "brain.Event:2"`; each scalar is `Event { wall_time, step, summary { value {
//! tag, simple_value } } }`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

fn masked_crc(data: &[u8]) -> u32 {
    crc32c::crc32c(data).rotate_right(15).wrapping_add(0xa282_ead8)
}

fn varint(out: &mut Vec<u8>, mut v: u64) {
    while v >= 0x80 {
        out.push((v as u8) | 0x80);
        v >>= 7;
    }
    out.push(v as u8);
}

fn key(out: &mut Vec<u8>, field: u64, wire_type: u64) {
    varint(out, (field << 3) | wire_type);
}

fn bytes_field(out: &mut Vec<u8>, field: u64, bytes: &[u8]) {
    key(out, field, 2);
    varint(out, bytes.len() as u64);
    out.extend_from_slice(bytes);
}

/// An `Event` with wall time, step, and either a file version or one scalar.
fn event(wall_time: f64, step: i64, file_version: Option<&str>, scalar: Option<(&str, f32)>) -> Vec<u8> {
    let mut e = Vec::new();
    key(&mut e, 1, 1);
    e.extend_from_slice(&wall_time.to_le_bytes());
    key(&mut e, 2, 0);
    varint(&mut e, step as u64);
    if let Some(v) = file_version {
        bytes_field(&mut e, 3, v.as_bytes());
    }
    if let Some((tag, value)) = scalar {
        let mut val = Vec::new();
        bytes_field(&mut val, 1, tag.as_bytes());
        key(&mut val, 2, 5);
        val.extend_from_slice(&value.to_le_bytes());
        let mut summary = Vec::new();
        bytes_field(&mut summary, 1, &val);
        bytes_field(&mut e, 5, &summary);
    }
    e
}

fn now() -> f64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// An open event file.
pub struct EventWriter {
    out: BufWriter<File>,
    path: PathBuf,
}

impl EventWriter {
    /// Creates a new `dir/events.out.tfevents.<time>.lnt.<pid>.<n>` (never replacing an older
    /// file, so a resumed run keeps its curves) and writes the file-version event.
    pub fn create(dir: &Path) -> std::io::Result<Self> {
        let t = now();
        let mut n = 0;
        let (file, path) = loop {
            let name = format!("events.out.tfevents.{}.lnt.{}.{n}", t as u64, std::process::id());
            let path = dir.join(name);
            match File::create_new(&path) {
                Ok(f) => break (f, path),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => n += 1,
                Err(e) => return Err(e),
            }
        };
        let mut w = EventWriter {
            out: BufWriter::new(file),
            path,
        };
        w.record(&event(t, 0, Some("brain.Event:2"), None))?;
        Ok(w)
    }

    /// The file written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn record(&mut self, data: &[u8]) -> std::io::Result<()> {
        let len = (data.len() as u64).to_le_bytes();
        self.out.write_all(&len)?;
        self.out.write_all(&masked_crc(&len).to_le_bytes())?;
        self.out.write_all(data)?;
        self.out.write_all(&masked_crc(data).to_le_bytes())
    }

    /// Appends one scalar.
    pub fn scalar(&mut self, tag: &str, step: u64, value: f64) -> std::io::Result<()> {
        self.record(&event(now(), step as i64, None, Some((tag, value as f32))))
    }

    /// Makes everything written so far durable.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.out.flush()
    }
}

/// Reads the records of an event file back, checking both checksums of each (for tests and
/// tools).
pub fn read_records(path: &Path) -> Result<Vec<Vec<u8>>, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut records = Vec::new();
    let mut at = 0;
    while at < bytes.len() {
        let header = bytes.get(at..at + 12).ok_or("truncated record header")?;
        let (len_bytes, crc) = header.split_at(8);
        if masked_crc(len_bytes).to_le_bytes() != crc {
            return Err(format!("bad length checksum at byte {at}"));
        }
        let len = u64::from_le_bytes(len_bytes.try_into().expect("8 bytes")) as usize;
        let data = bytes.get(at + 12..at + 12 + len).ok_or("truncated record")?;
        let crc = bytes
            .get(at + 12 + len..at + 16 + len)
            .ok_or("truncated record checksum")?;
        if masked_crc(data).to_le_bytes() != crc {
            return Err(format!("bad data checksum at byte {at}"));
        }
        records.push(data.to_vec());
        at += 16 + len;
    }
    Ok(records)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32c_matches_the_standard_check_value() {
        // CRC-32C of "123456789" is 0xE3069283 (RFC 3720).
        assert_eq!(crc32c::crc32c(b"123456789"), 0xE306_9283);
        assert_eq!(
            masked_crc(b"123456789"),
            0xE306_9283u32.rotate_right(15).wrapping_add(0xa282_ead8)
        );
    }

    #[test]
    fn varints_and_scalar_events_encode_as_protobuf() {
        let mut v = Vec::new();
        varint(&mut v, 300);
        assert_eq!(v, [0xAC, 0x02]);
        let e = event(1.5, 7, None, Some(("eval/reward", 0.25)));
        assert_eq!(e[0], 0x09, "field 1, fixed64");
        assert_eq!(&e[1..9], &1.5f64.to_le_bytes());
        assert_eq!(&e[9..11], &[0x10, 7], "field 2, varint 7");
        assert_eq!(e[11], 0x2A, "field 5, length-delimited summary");
        let tail = &e[e.len() - 5..];
        assert_eq!(tail[0], 0x15, "simple_value: field 2, fixed32");
        assert_eq!(&tail[1..], &0.25f32.to_le_bytes());
        assert!(e.windows(11).any(|w| w == b"eval/reward"));
    }

    #[test]
    fn written_files_read_back_with_valid_checksums() {
        let dir = std::env::temp_dir().join(format!("lnt-tb-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut w = EventWriter::create(&dir).unwrap();
        w.scalar("lnt/hard_resets", 10, 3.0).unwrap();
        w.scalar("lnt/hard_resets", 20, 4.0).unwrap();
        w.flush().unwrap();
        let records = read_records(w.path()).unwrap();
        assert_eq!(records.len(), 3);
        assert!(records[0].windows(13).any(|x| x == b"brain.Event:2"));
        let mut bytes = std::fs::read(w.path()).unwrap();
        let last = bytes.len() - 6;
        bytes[last] ^= 1;
        std::fs::write(w.path(), &bytes).unwrap();
        assert!(read_records(w.path()).unwrap_err().contains("checksum"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
