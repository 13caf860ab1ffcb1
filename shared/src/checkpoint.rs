//! Checkpoints: a directory holding a `manifest.toml` and the files it lists, each with its size
//! and CRC-32C. The learner writes a checkpoint; the evaluator (a separate process) reads the
//! policy from one, so the format lives here.
//!
//! Writing is atomic: everything goes into `<dir>.tmp`, is synced, and only then replaces
//! `<dir>` (the previous checkpoint is kept as `<dir>.old` until the new one is in place). A
//! reader that finds no `<dir>` (a crash between the two renames) reads `<dir>.old`. Nothing
//! already stored is lost by a failed write.

use crate::train_config::TrainConfig;
use lnt_controller::Counters;
use serde::{Deserialize, Serialize};
use std::fs::{self, File};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// The format version; a reader refuses any other.
pub const FORMAT: u32 = 1;
/// The file with the parameter snapshot (little-endian `f32`s, laid out as
/// [`lnt_nn::snapshot::SnapshotLayout`]).
pub const SNAPSHOT_FILE: &str = "snapshot.bin";

/// One file of a checkpoint.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    /// Its name inside the checkpoint directory.
    pub name: String,
    /// Its size in bytes.
    pub bytes: u64,
    /// Its CRC-32C.
    pub crc32c: u32,
}

/// What a checkpoint holds and where the run was.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`FORMAT`].
    pub format: u32,
    /// The run's resolved configuration (task, networks, controller).
    pub config: TrainConfig,
    /// Env steps of all actors.
    pub env_steps: u64,
    /// Updates of the forward agent.
    pub forward_updates: u64,
    /// Updates of the reset agent.
    pub reset_updates: u64,
    /// Updates the forward and the reset agent still owed for the env steps taken (a run
    /// stopped before it caught up pays them after `--resume`).
    #[serde(default)]
    pub owed_updates: (f64, f64),
    /// The version of the snapshot in [`SNAPSHOT_FILE`].
    pub snapshot_version: u64,
    /// The snapshot layout's fingerprint.
    pub layout_hash: u64,
    /// The actors' counters, summed.
    pub counters: Counters,
    /// Each actor rank's counters over all its processes.
    #[serde(default)]
    pub actor_counters: Vec<Counters>,
    /// At every evaluation: `(env steps, hard resets, status-quo hard resets, early aborts)`.
    #[serde(default)]
    pub history: Vec<(u64, u64, u64, u64)>,
    /// The evaluations so far: `(env steps, average reward per step)`.
    pub eval_history: Vec<(u64, f64)>,
    /// Seconds since the run started.
    pub wall_s: f64,
    /// Every file, with its size and checksum.
    pub files: Vec<FileEntry>,
}

fn crc_of(path: &Path) -> std::io::Result<(u64, u32)> {
    let mut f = File::open(path)?;
    let mut buf = vec![0u8; 1 << 20];
    let (mut crc, mut n) = (0u32, 0u64);
    loop {
        let k = f.read(&mut buf)?;
        if k == 0 {
            return Ok((n, crc));
        }
        crc = crc32c::crc32c_append(crc, &buf[..k]);
        n += k as u64;
    }
}

fn sibling(dir: &Path, suffix: &str) -> PathBuf {
    let mut s = dir.as_os_str().to_owned();
    s.push(suffix);
    PathBuf::from(s)
}

/// A checkpoint being written into `<dir>.tmp`.
pub struct CheckpointWriter {
    dir: PathBuf,
    tmp: PathBuf,
    files: Vec<FileEntry>,
}

impl CheckpointWriter {
    /// Starts a checkpoint that will replace `dir`.
    pub fn begin(dir: &Path) -> std::io::Result<Self> {
        let tmp = sibling(dir, ".tmp");
        if tmp.exists() {
            fs::remove_dir_all(&tmp)?;
        }
        fs::create_dir_all(&tmp)?;
        Ok(CheckpointWriter {
            dir: dir.to_path_buf(),
            tmp,
            files: Vec::new(),
        })
    }

    /// Where a file named `name` should be written (for writers that write to a path); list it
    /// with [`CheckpointWriter::add_written`] afterwards.
    pub fn path(&self, name: &str) -> PathBuf {
        self.tmp.join(name)
    }

    /// Writes `bytes` as the file `name`; returns its entry.
    pub fn add_bytes(&mut self, name: &str, bytes: &[u8]) -> std::io::Result<FileEntry> {
        let mut f = File::create(self.path(name))?;
        f.write_all(bytes)?;
        f.sync_all()?;
        let entry = FileEntry {
            name: name.into(),
            bytes: bytes.len() as u64,
            crc32c: crc32c::crc32c(bytes),
        };
        self.files.push(entry.clone());
        Ok(entry)
    }

    /// Keeps the file `entry` names from the checkpoint this one replaces, unchanged: a hard
    /// link to it (a copy where the file system has none), so that nothing is written. Files
    /// are never written again once listed, so the link shares no later change. Fails, with
    /// nothing added, if the previous checkpoint has no such file of that size; the caller
    /// then writes it.
    pub fn keep(&mut self, entry: &FileEntry) -> std::io::Result<()> {
        let (from, to) = (self.dir.join(&entry.name), self.path(&entry.name));
        if fs::metadata(&from)?.len() != entry.bytes {
            return Err(std::io::Error::other(format!(
                "{} is not the file the last checkpoint listed",
                from.display()
            )));
        }
        if fs::hard_link(&from, &to).is_err() {
            fs::copy(&from, &to)?;
            File::open(&to)?.sync_all()?;
        }
        self.files.push(entry.clone());
        Ok(())
    }

    /// Lists the file `name` that the caller wrote at [`CheckpointWriter::path`].
    pub fn add_written(&mut self, name: &str) -> std::io::Result<()> {
        let path = self.path(name);
        File::open(&path)?.sync_all()?;
        let (bytes, crc32c) = crc_of(&path)?;
        self.files.push(FileEntry {
            name: name.into(),
            bytes,
            crc32c,
        });
        Ok(())
    }

    /// Writes the manifest (its file list replaced by what was added) and puts the checkpoint in
    /// place of the old one.
    pub fn commit(self, mut manifest: Manifest) -> std::io::Result<()> {
        manifest.files = self.files;
        manifest.format = FORMAT;
        let text = toml::to_string(&manifest).map_err(std::io::Error::other)?;
        let mut f = File::create(self.tmp.join("manifest.toml"))?;
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        File::open(&self.tmp)?.sync_all()?;
        let old = sibling(&self.dir, ".old");
        if old.exists() {
            fs::remove_dir_all(&old)?;
        }
        if self.dir.exists() {
            fs::rename(&self.dir, &old)?;
        }
        fs::rename(&self.tmp, &self.dir)?;
        if let Some(parent) = self.dir.parent() {
            File::open(parent)?.sync_all()?;
        }
        if old.exists() {
            fs::remove_dir_all(&old)?;
        }
        Ok(())
    }
}

/// A checkpoint opened for reading: its manifest, checked.
#[derive(Clone, Debug)]
pub struct Checkpoint {
    /// Where it is.
    pub dir: PathBuf,
    /// What it holds.
    pub manifest: Manifest,
}

impl Checkpoint {
    /// Opens the checkpoint at `path`: a checkpoint directory, or a run directory holding one
    /// (`<run>/checkpoint`). Every error names the problem.
    pub fn open(path: &Path) -> Result<Self, CheckpointError> {
        Self::open_text(path).map_err(CheckpointError)
    }

    fn open_text(path: &Path) -> Result<Self, String> {
        let candidates = [
            path.to_path_buf(),
            path.join("checkpoint"),
            sibling(&path.join("checkpoint"), ".old"),
        ];
        let dir = candidates
            .iter()
            .find(|d| d.join("manifest.toml").is_file())
            .cloned()
            .ok_or_else(|| {
                format!(
                    "no checkpoint at '{}' (no manifest.toml there or in its checkpoint/)",
                    path.display()
                )
            })?;
        let manifest_path = dir.join("manifest.toml");
        let text = fs::read_to_string(&manifest_path)
            .map_err(|e| format!("checkpoint '{}': cannot read manifest.toml: {e}", dir.display()))?;
        let manifest: Manifest = toml::from_str(&text).map_err(|e| {
            format!(
                "checkpoint '{}': manifest.toml is not a checkpoint manifest: {e}",
                dir.display()
            )
        })?;
        if manifest.format != FORMAT {
            return Err(format!(
                "checkpoint '{}' has format {}, this program reads format {FORMAT}",
                dir.display(),
                manifest.format
            ));
        }
        manifest
            .config
            .validate()
            .map_err(|e| format!("checkpoint '{}': {e}", dir.display()))?;
        Ok(Checkpoint { dir, manifest })
    }

    /// The path of a listed file, after checking its size and checksum.
    pub fn verified_path(&self, name: &str) -> Result<PathBuf, CheckpointError> {
        self.verified_path_text(name).map_err(CheckpointError)
    }

    fn verified_path_text(&self, name: &str) -> Result<PathBuf, String> {
        let entry = self.entry(name)?;
        let path = self.dir.join(name);
        let (bytes, crc) =
            crc_of(&path).map_err(|e| format!("checkpoint '{}': {name}: {e}", self.dir.display()))?;
        self.check(entry, bytes, crc)?;
        Ok(path)
    }

    /// The manifest's entry of `name`.
    fn entry(&self, name: &str) -> Result<&FileEntry, String> {
        self.manifest
            .files
            .iter()
            .find(|f| f.name == name)
            .ok_or_else(|| format!("checkpoint '{}' has no {name}", self.dir.display()))
    }

    /// Whether a file of `bytes` bytes with CRC `crc` is the one `entry` lists.
    fn check(&self, entry: &FileEntry, bytes: u64, crc: u32) -> Result<(), String> {
        if bytes != entry.bytes || crc != entry.crc32c {
            return Err(format!(
                "checkpoint '{}': {} is corrupt ({bytes} bytes with CRC {crc:08x}, the manifest says {} bytes with {:08x})",
                self.dir.display(),
                entry.name,
                entry.bytes,
                entry.crc32c
            ));
        }
        Ok(())
    }

    /// The bytes of a listed file, checked (read once: the check runs on the bytes read).
    pub fn read(&self, name: &str) -> Result<Vec<u8>, CheckpointError> {
        let entry = self.entry(name).map_err(CheckpointError)?;
        let bytes = fs::read(self.dir.join(name))
            .map_err(|e| CheckpointError(format!("checkpoint '{}': {name}: {e}", self.dir.display())))?;
        self.check(entry, bytes.len() as u64, crc32c::crc32c(&bytes))
            .map_err(CheckpointError)?;
        Ok(bytes)
    }

    /// The parameter snapshot, checked against the layout the manifest's configuration implies.
    pub fn snapshot(&self, expected_hash: u64, floats: usize) -> Result<Vec<f32>, CheckpointError> {
        if self.manifest.layout_hash != expected_hash {
            return Err(CheckpointError(format!(
                "checkpoint '{}' holds networks of layout {:016x}, its configuration implies {expected_hash:016x}",
                self.dir.display(),
                self.manifest.layout_hash
            )));
        }
        let bytes = self.read(SNAPSHOT_FILE)?;
        if bytes.len() != floats * 4 {
            return Err(CheckpointError(format!(
                "checkpoint '{}': {SNAPSHOT_FILE} has {} bytes, {floats} parameters need {}",
                self.dir.display(),
                bytes.len(),
                floats * 4
            )));
        }
        Ok(bytes
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect())
    }
}

/// A checkpoint that cannot be read back: missing, corrupt, truncated, of another format or
/// layout (bad input; the message names the file and the problem).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct CheckpointError(pub String);

/// The little-endian bytes of a parameter vector (the [`SNAPSHOT_FILE`] format).
pub fn f32_bytes(v: &[f32]) -> Vec<u8> {
    v.iter().flat_map(|x| x.to_le_bytes()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::train_config::{Overrides, Preset};

    fn manifest() -> Manifest {
        Manifest {
            format: 0,
            config: TrainConfig::resolve(Preset::Quick, &Overrides::default(), "ck").unwrap(),
            env_steps: 10,
            forward_updates: 2,
            reset_updates: 3,
            owed_updates: (0.5, 1.5),
            snapshot_version: 4,
            layout_hash: 0xAB,
            counters: Counters::default(),
            actor_counters: vec![Counters::default()],
            history: vec![(10, 1, 2, 3)],
            eval_history: vec![(10, 0.5)],
            wall_s: 1.0,
            files: Vec::new(),
        }
    }

    /// A fresh directory, removed when dropped.
    struct Scratch(PathBuf);

    impl std::ops::Deref for Scratch {
        type Target = Path;
        fn deref(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    fn scratch(name: &str) -> Scratch {
        let d = std::env::temp_dir().join(format!("lnt-ck-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        Scratch(d)
    }

    #[test]
    fn a_written_checkpoint_reads_back_and_replaces_the_previous_one() {
        let run = scratch("roundtrip");
        let dir = run.join("checkpoint");
        for version in [1.0f32, 2.0] {
            let mut w = CheckpointWriter::begin(&dir).unwrap();
            w.add_bytes(SNAPSHOT_FILE, &f32_bytes(&[version, -version]))
                .unwrap();
            fs::write(w.path("extra.bin"), b"xyz").unwrap();
            w.add_written("extra.bin").unwrap();
            w.commit(manifest()).unwrap();
        }
        let c = Checkpoint::open(&run).unwrap();
        assert_eq!(c.manifest.format, FORMAT);
        assert_eq!(c.snapshot(0xAB, 2).unwrap(), vec![2.0, -2.0]);
        assert_eq!(c.read("extra.bin").unwrap(), b"xyz");
        assert!(!sibling(&dir, ".tmp").exists() && !sibling(&dir, ".old").exists());
        assert!(c.snapshot(0xCD, 2).unwrap_err().0.contains("layout"));
        assert!(c.snapshot(0xAB, 3).unwrap_err().0.contains("parameters"));
    }

    #[test]
    fn corrupt_missing_and_foreign_checkpoints_are_named() {
        let run = scratch("bad");
        let dir = run.join("checkpoint");
        assert!(Checkpoint::open(&run).unwrap_err().0.contains("no checkpoint"));
        let mut w = CheckpointWriter::begin(&dir).unwrap();
        w.add_bytes(SNAPSHOT_FILE, &f32_bytes(&[1.0, 2.0])).unwrap();
        w.commit(manifest()).unwrap();
        let mut bytes = fs::read(dir.join(SNAPSHOT_FILE)).unwrap();
        bytes[3] ^= 0x40;
        fs::write(dir.join(SNAPSHOT_FILE), &bytes).unwrap();
        let e = Checkpoint::open(&dir).unwrap().snapshot(0xAB, 2).unwrap_err();
        assert!(e.0.contains("corrupt") && e.0.contains(SNAPSHOT_FILE), "{e}");
        fs::write(dir.join("manifest.toml"), "format = 1\nnonsense = true\n").unwrap();
        assert!(
            Checkpoint::open(&dir)
                .unwrap_err()
                .0
                .contains("not a checkpoint manifest")
        );
        let text = toml::to_string(&Manifest {
            format: 99,
            ..manifest()
        })
        .unwrap();
        fs::write(dir.join("manifest.toml"), text).unwrap();
        assert!(Checkpoint::open(&dir).unwrap_err().0.contains("format 99"));
    }

    #[test]
    fn a_crash_between_the_renames_leaves_the_old_checkpoint_readable() {
        let run = scratch("crash");
        let dir = run.join("checkpoint");
        let mut w = CheckpointWriter::begin(&dir).unwrap();
        w.add_bytes(SNAPSHOT_FILE, &f32_bytes(&[7.0])).unwrap();
        w.commit(manifest()).unwrap();
        fs::rename(&dir, sibling(&dir, ".old")).unwrap();
        assert_eq!(
            Checkpoint::open(&run).unwrap().snapshot(0xAB, 1).unwrap(),
            vec![7.0]
        );
    }
}
