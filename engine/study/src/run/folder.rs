//! A results folder's contents, as `run` and `status` must see them before
//! trusting anything: which names are parts, side files, temporaries,
//! locks, and which are not armsweep's; the manifests, checked against the
//! layout rule; and the per-folder lock that keeps two runs of one shard
//! apart.

use std::fs::File;
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

use crate::results::output::TemporaryName;
use crate::results::{is_manifest_file, Manifest, Shard, STUDY_COPY_FILE};

/// What a name in a results folder is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entry {
    /// `part-NNNNN.parquet`, spelled exactly as armsweep spells chunk `k`.
    Part(u64),
    /// Named like a part but not spelled as armsweep spells one
    /// (`part-0000.parquet`, `part-0001-spark.snappy.parquet`).
    PartLike,
    /// A part being written ([`TemporaryName`] of a part's name), with its
    /// chunk when the part's name is spelled as armsweep spells one.
    Temporary(Option<u64>),
    Manifest,
    StudyCopy,
    /// A lock file ([`FolderLock`]).
    Lock,
    /// Any other name starting with `_` or `.`: dataset readers skip it
    /// (`_slurm/`, `_report/`, `_frontier.svg`).
    Hidden,
    /// Anything else: readers would take it for data.
    Foreign,
}

/// The lock files' prefix.
const LOCK_PREFIX: &str = ".armsweep-lock";

/// Part file name of chunk `k`.
pub fn part_name(k: u64) -> String {
    format!("part-{k:05}.parquet")
}

/// What `name` is.
pub fn classify(name: &str) -> Entry {
    if name.starts_with(LOCK_PREFIX) {
        return Entry::Lock;
    }
    if let Some(tmp) = TemporaryName::parse(name) {
        match classify(&tmp.target) {
            Entry::Part(k) => return Entry::Temporary(Some(k)),
            Entry::PartLike => return Entry::Temporary(None),
            _ => {}
        }
    }
    if is_manifest_file(name) {
        return Entry::Manifest;
    }
    if name == STUDY_COPY_FILE {
        return Entry::StudyCopy;
    }
    if name.starts_with('_') || name.starts_with('.') {
        return Entry::Hidden;
    }
    if let Some(digits) = name
        .strip_prefix("part-")
        .and_then(|s| s.strip_suffix(".parquet"))
    {
        if let Ok(k) = digits.parse::<u64>() {
            if part_name(k) == name {
                return Entry::Part(k);
            }
        }
        return Entry::PartLike;
    }
    if name.starts_with("part-") {
        return Entry::PartLike;
    }
    Entry::Foreign
}

/// Every name in `dir` with what it is, sorted by name.
pub fn list(dir: &Path) -> std::io::Result<Vec<(String, Entry)>> {
    let mut out: Vec<(String, Entry)> = std::fs::read_dir(dir)?
        .flatten()
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let kind = classify(&name);
            (name, kind)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(out)
}

/// The largest number of chunks a manifest may describe (the layout rule
/// gives at most about 16,384 below 10^9 cases; 10^12 cases give 15 million).
pub const MAX_CHUNKS: u64 = 16_000_000;

/// Reads and checks every manifest in `dir`: each must parse, describe a
/// layout armsweep writes (`chunk_size` as [`crate::run::chunk_size`] gives it
/// for `total_cases`, a valid shard), and agree with the others.
pub fn read_checked_manifests(dir: &Path) -> Result<Vec<Manifest>, (PathBuf, String)> {
    let mut out: Vec<Manifest> = Vec::new();
    let names = list(dir).map_err(|e| (dir.to_path_buf(), e.to_string()))?;
    for (name, kind) in names {
        if kind != Entry::Manifest {
            continue;
        }
        let path = dir.join(&name);
        let bad = |why: String| (path.clone(), why);
        let text = crate::input::read_text(&path, crate::input::MAX_MANIFEST_BYTES)
            .map_err(|e| bad(e.to_string()))?;
        let m: Manifest = serde_json::from_str(&text)
            .map_err(|e| bad(format!("not an armsweep manifest ({e})")))?;
        let rule = crate::run::chunk_size(m.total_cases);
        if m.total_cases == 0 || m.chunk_size != rule {
            return Err(bad(format!(
                "chunk_size {} for {} cases is not the layout armsweep writes ({rule}): the manifest was edited",
                m.chunk_size, m.total_cases
            )));
        }
        if m.total_cases.div_ceil(m.chunk_size) > MAX_CHUNKS {
            return Err(bad(format!(
                "{} cases is beyond any study armsweep runs",
                m.total_cases
            )));
        }
        if m.shard.count == 0 || m.shard.index >= m.shard.count {
            return Err(bad(format!(
                "shard {}/{} is not a shard (need 0 <= I < N)",
                m.shard.index, m.shard.count
            )));
        }
        if m.shard.manifest_file() != name {
            return Err(bad(format!(
                "it describes shard {}/{}, whose manifest is {}",
                m.shard.index,
                m.shard.count,
                m.shard.manifest_file()
            )));
        }
        if let Some(first) = out.first() {
            if first.shard.count != m.shard.count {
                return Err(bad(format!(
                    "it describes a run split {} way(s) beside one split {}: the folder mixes two layouts",
                    m.shard.count, first.shard.count
                )));
            }
        }
        out.push(m);
    }
    Ok(out)
}

/// Held for a run's whole life: the folder's lock (shared by a folder's
/// shards, exclusive for a whole run) and, for a shard, its own exclusive
/// lock. The kernel releases both when the process dies; the files stay.
pub struct FolderLock {
    _folder: File,
    _shard: Option<File>,
}

/// Why a folder could not be locked.
#[derive(Debug)]
pub enum LockError {
    /// Another process holds it; its pid when it wrote one.
    Held {
        holder: Option<u32>,
        what: String,
    },
    /// The lock file's name is taken by something armsweep did not make
    /// (a symbolic link, a FIFO, a folder): what and what to do.
    Refused(String),
    Io(std::io::Error),
}

/// Opens (or makes) the lock file at `path`: a regular file, never
/// through a symlink (the pid written into it would overwrite the
/// symlink's target) and without blocking on a FIFO.
fn open_lock(path: &Path) -> Result<File, LockError> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true).write(true).create(true).truncate(false);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW | libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    let refused = |what: &str| {
        LockError::Refused(format!(
            "{} is {what}, not the lock file armsweep makes (a regular file): remove it",
            path.display()
        ))
    };
    let file = options.open(path).map_err(|e| {
        #[cfg(unix)]
        if e.raw_os_error() == Some(libc::ELOOP) {
            return refused("a symbolic link");
        }
        LockError::Io(e)
    })?;
    if !file.metadata().map_err(LockError::Io)?.is_file() {
        return Err(refused("not a regular file"));
    }
    Ok(file)
}

fn holder(f: &mut File) -> Option<u32> {
    let mut text = String::new();
    f.rewind().ok()?;
    f.read_to_string(&mut text).ok()?;
    text.trim().parse().ok()
}

fn write_pid(f: &mut File) -> std::io::Result<()> {
    f.set_len(0)?;
    f.rewind()?;
    write!(f, "{}", std::process::id())?;
    f.flush()
}

/// Locks `dir` (which must exist) for a run of `shard`.
pub fn lock(dir: &Path, shard: Shard) -> Result<FolderLock, LockError> {
    use std::fs::TryLockError;
    let mut folder = open_lock(&dir.join(LOCK_PREFIX))?;
    if shard.count == 1 {
        match folder.try_lock() {
            Ok(()) => write_pid(&mut folder).map_err(LockError::Io)?,
            Err(TryLockError::WouldBlock) => {
                return Err(LockError::Held {
                    holder: holder(&mut folder),
                    what: "another armsweep run (or its shards)".into(),
                })
            }
            Err(TryLockError::Error(e)) => return Err(LockError::Io(e)),
        }
        return Ok(FolderLock {
            _folder: folder,
            _shard: None,
        });
    }
    match folder.try_lock_shared() {
        Ok(()) => {}
        Err(TryLockError::WouldBlock) => {
            return Err(LockError::Held {
                holder: holder(&mut folder),
                what: "a whole (unsplit) armsweep run".into(),
            })
        }
        Err(TryLockError::Error(e)) => return Err(LockError::Io(e)),
    }
    let name = format!(
        "{LOCK_PREFIX}.shard-{:04}-of-{:04}",
        shard.index, shard.count
    );
    let mut own = open_lock(&dir.join(name))?;
    match own.try_lock() {
        Ok(()) => write_pid(&mut own).map_err(LockError::Io)?,
        Err(TryLockError::WouldBlock) => {
            return Err(LockError::Held {
                holder: holder(&mut own),
                what: format!("another run of shard {}/{}", shard.index, shard.count),
            })
        }
        Err(TryLockError::Error(e)) => return Err(LockError::Io(e)),
    }
    Ok(FolderLock {
        _folder: folder,
        _shard: Some(own),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_what_they_say() {
        assert_eq!(classify("part-00003.parquet"), Entry::Part(3));
        assert_eq!(classify("part-123456.parquet"), Entry::Part(123_456));
        for like in [
            "part-0003.parquet",
            "part-0001-spark.snappy.parquet",
            "part-x.parquet",
            "part-00003.parquet.bak",
        ] {
            assert_eq!(classify(like), Entry::PartLike, "{like}");
        }
        let tmp = TemporaryName::new(&part_name(3)).file_name();
        assert_eq!(classify(&tmp), Entry::Temporary(Some(3)), "{tmp}");
        assert_eq!(
            classify(".part-00003.parquet.tmp-1-2"),
            Entry::Temporary(Some(3))
        );
        assert_eq!(
            classify(".part-0003.parquet.tmp-1-2"),
            Entry::Temporary(None)
        );
        assert_eq!(
            classify(".part-00003.parquet.tmp-7"),
            Entry::Temporary(Some(3)),
            "an earlier version's name (no unique number)"
        );
        assert_eq!(classify(".part-00003.parquet.tmp-x"), Entry::Hidden);
        assert_eq!(classify("_manifest.json"), Entry::Manifest);
        assert_eq!(
            classify("_manifest.shard-0001-of-0004.json"),
            Entry::Manifest
        );
        assert_eq!(classify("_study.toml"), Entry::StudyCopy);
        assert_eq!(classify("_slurm"), Entry::Hidden);
        assert_eq!(classify(".armsweep-lock"), Entry::Lock);
        for foreign in ["msqerr1.png", "bands.parquet", "notes.txt", "report.md"] {
            assert_eq!(classify(foreign), Entry::Foreign, "{foreign}");
        }
    }
}
