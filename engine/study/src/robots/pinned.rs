//! Input files pinned for the process (URDF arms, motor catalogues): the
//! first successful read of a file is the version every later use in this
//! process sees, and the hash of those bytes is part of the study's
//! identity (docs/studies.md, "Crash safety"), so a results folder never
//! holds rows of two versions of one file.
//!
//! A failed read is not kept: a file fixed after a refusal is read again.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, OnceLock};

use crate::input::{read_bounded, InputError};

/// One input file's bytes as this process first read them.
#[derive(Clone, Debug)]
pub struct Pinned {
    pub bytes: Arc<[u8]>,
    /// FNV-1a 64 of `bytes`, 16 hex digits ([`crate::fnv1a_hex`]).
    pub hash: String,
}

static PINNED: OnceLock<Mutex<HashMap<PathBuf, Pinned>>> = OnceLock::new();

fn pinned() -> std::sync::MutexGuard<'static, HashMap<PathBuf, Pinned>> {
    PINNED
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|p| p.into_inner())
}

/// The bytes of the file at `path` (at most `limit`, a regular file: see
/// [`read_bounded`]), as this process first read them. Two threads that
/// read a file for the first time at once both read it, and both get the
/// version stored first.
pub fn read(path: &Path, limit: u64) -> Result<Pinned, InputError> {
    let key = super::canonical(path);
    if let Some(p) = pinned().get(&key) {
        return Ok(p.clone());
    }
    let bytes = read_bounded(path, limit)?;
    let fresh = Pinned {
        hash: crate::input::fnv1a_hex(&bytes),
        bytes: bytes.into(),
    };
    Ok(pinned().entry(key).or_insert(fresh).clone())
}

/// Forgets every file read ([`super::forget_input_files`]).
pub(super) fn forget() {
    pinned().clear();
}

/// The hash of the version of `path` this process read, if it read one.
pub fn hash_of(path: &Path) -> Option<String> {
    pinned()
        .get(&super::canonical(path))
        .map(|p| p.hash.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_version_read_is_kept_and_a_failure_is_not() {
        let d = std::env::temp_dir().join(format!("armsweep-pinned-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let f = d.join("arm.urdf");
        assert!(read(&f, 100).is_err(), "no file yet");
        assert_eq!(hash_of(&f), None, "a failure is not pinned");
        std::fs::write(&f, b"first").unwrap();
        let first = read(&f, 100).unwrap();
        assert_eq!(&*first.bytes, b"first");
        assert_eq!(first.hash, crate::input::fnv1a_hex(b"first"));
        std::fs::write(&f, b"second").unwrap();
        let again = read(&f, 100).unwrap();
        assert_eq!(&*again.bytes, b"first", "the process keeps its version");
        // Named another way, the same file.
        let other = d.join(".").join("arm.urdf");
        assert_eq!(hash_of(&other), Some(first.hash));
    }
}
