//! Reading an input file (a study file, a URDF arm, a motor catalogue, and
//! what a results folder holds: the study's copy, manifests, parts) as
//! untrusted input: only a regular file (after symlinks are followed), of at
//! most a stated size, opened so that it never blocks (docs/studies.md,
//! "Input files").
//!
//! A FIFO, a device (`/dev/zero`), a socket or a folder is refused from the
//! opened handle's own metadata, not from a check made before opening (the
//! path could change in between); on Unix the file is opened with
//! `O_NONBLOCK`, so opening a FIFO that no process writes returns at once
//! instead of waiting for a writer. A file above the limit is refused before
//! a byte is read, and at most `limit + 1` bytes are ever read (a file that
//! grows while it is read is refused too).

use std::io::Read;
use std::path::Path;

/// The largest study file read [bytes]: 16 MiB.
pub const MAX_STUDY_BYTES: u64 = 16 << 20;
/// The largest URDF file read [bytes]: 16 MiB (published arms' URDF files
/// are below 100 KiB; meshes live in their own files, which armsweep does
/// not read).
pub const MAX_URDF_BYTES: u64 = 16 << 20;
/// The largest motor catalogue read [bytes]: 16 MiB (about 300,000 rows of
/// ten columns).
pub const MAX_CATALOG_BYTES: u64 = 16 << 20;

/// The largest manifest read [bytes]: 1 GiB (a manifest lists its parts;
/// the most chunks a study has, 16 million, take about 420 MB).
pub const MAX_MANIFEST_BYTES: u64 = 1 << 30;
/// The largest finished-search record read [bytes]: 1 MiB (it holds a
/// handful of numbers and the study's name).
pub const MAX_RECORD_BYTES: u64 = 1 << 20;

/// Why an input file was not read. Its text names no file: the caller's
/// error does.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    #[error("cannot open it: {0}")]
    Open(std::io::Error),
    #[error("cannot read it: {0}")]
    Read(std::io::Error),
    /// Not a regular file; `kind` says what it is ("a FIFO", "a folder").
    #[error("it is {kind}, not a regular file: armsweep reads regular files only")]
    NotAFile { kind: &'static str },
    /// Larger than `limit` bytes before it was read.
    #[error("it is {}, more than the {} armsweep takes (docs/studies.md, \"Input files\")", bytes(*size), bytes(*limit))]
    TooLarge { size: u64, limit: u64 },
    /// Grew past `limit` bytes while it was read.
    #[error("it grew past the {} armsweep takes while it was read", bytes(*limit))]
    Grew { limit: u64 },
}

/// `n` bytes for a message: `16 MiB`, `49.6 MiB (52000043 bytes)`, `512 bytes`.
fn bytes(n: u64) -> String {
    const MIB: u64 = 1 << 20;
    if n >= MIB && n.is_multiple_of(MIB) {
        format!("{} MiB", n / MIB)
    } else if n >= MIB {
        format!("{:.1} MiB ({n} bytes)", n as f64 / MIB as f64)
    } else {
        format!("{n} bytes")
    }
}

/// What a file that is not a regular file is, for a message.
fn kind(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        return "a folder";
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if t.is_char_device() {
            return "a character device";
        }
        if t.is_block_device() {
            return "a block device";
        }
        if t.is_socket() {
            return "a socket";
        }
    }
    "not a file"
}

/// Opens `path` for reading without blocking on a FIFO and without making a
/// terminal the process's controlling terminal.
fn open(path: &Path) -> std::io::Result<std::fs::File> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK | libc::O_NOCTTY);
    }
    options.open(path)
}

/// The regular file at `path` (symlinks followed), opened for reading, and
/// its metadata; anything else refused.
fn open_file(path: &Path) -> Result<(std::fs::File, std::fs::Metadata), InputError> {
    let file = open(path).map_err(InputError::Open)?;
    let meta = file.metadata().map_err(InputError::Read)?;
    if !meta.file_type().is_file() {
        return Err(InputError::NotAFile {
            kind: kind(meta.file_type()),
        });
    }
    Ok((file, meta))
}

/// The regular file at `path` (symlinks followed), opened for reading in
/// place (a Parquet part, read by its footer and pages, not whole); a FIFO,
/// device, socket or folder is refused (`InvalidInput`) without blocking.
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    open_file(path).map(|(f, _)| f).map_err(Into::into)
}

/// [`read_bounded`]'s bytes as UTF-8 text, its refusals as an
/// [`std::io::Error`] (`NotFound` stays `NotFound`): for callers that
/// reported `std::fs::read_to_string`'s.
pub fn read_text(path: &Path, limit: u64) -> std::io::Result<String> {
    String::from_utf8(read_bounded(path, limit)?).map_err(|_| {
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            "not a text file (invalid UTF-8)",
        )
    })
}

impl From<InputError> for std::io::Error {
    fn from(e: InputError) -> Self {
        match e {
            InputError::Open(e) | InputError::Read(e) => e,
            other => std::io::Error::new(std::io::ErrorKind::InvalidInput, other.to_string()),
        }
    }
}

/// The bytes of the regular file at `path` (symlinks followed), refused if
/// it is not a regular file or holds more than `limit` bytes.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, InputError> {
    let (file, meta) = open_file(path)?;
    if meta.len() > limit {
        return Err(InputError::TooLarge {
            size: meta.len(),
            limit,
        });
    }
    let mut out = Vec::with_capacity(meta.len() as usize + 1);
    file.take(limit + 1)
        .read_to_end(&mut out)
        .map_err(InputError::Read)?;
    if out.len() as u64 > limit {
        return Err(InputError::Grew { limit });
    }
    Ok(out)
}

/// FNV-1a 64-bit hash of `bytes`, as 16 hex digits: what names a study
/// and the input files it read.
pub fn fnv1a_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("armsweep-input-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn a_regular_file_within_the_limit_is_read_whole() {
        let d = dir("regular");
        let f = d.join("a.txt");
        std::fs::write(&f, b"0123456789").unwrap();
        assert_eq!(read_bounded(&f, 10).unwrap(), b"0123456789");
        let e = read_bounded(&f, 9).unwrap_err();
        assert!(
            matches!(e, InputError::TooLarge { size: 10, limit: 9 }),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("it is 10 bytes, more than the 9 bytes"),
            "{e}"
        );
        let e = read_bounded(&d.join("missing.txt"), 9).unwrap_err();
        assert!(matches!(e, InputError::Open(_)), "{e}");
    }

    #[test]
    fn a_sparse_file_above_the_limit_is_refused_before_reading() {
        let d = dir("sparse");
        let f = d.join("big.urdf");
        std::fs::File::create(&f)
            .unwrap()
            .set_len(200 << 20)
            .unwrap();
        let e = read_bounded(&f, MAX_URDF_BYTES).unwrap_err();
        assert_eq!(
            e.to_string(),
            "it is 200 MiB, more than the 16 MiB armsweep takes (docs/studies.md, \"Input files\")"
        );
    }

    #[test]
    fn a_folder_is_not_a_file() {
        let d = dir("folder");
        let e = read_bounded(&d, 100).unwrap_err();
        assert!(
            e.to_string()
                .starts_with("it is a folder, not a regular file"),
            "{e}"
        );
    }

    #[cfg(unix)]
    #[test]
    fn devices_fifos_and_symlinks_to_them_are_refused_without_blocking() {
        let d = dir("special");
        let fifo = d.join("fifo.urdf");
        let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
        // SAFETY: a valid NUL-terminated path.
        assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
        let e = read_bounded(&fifo, 100).unwrap_err();
        assert!(e.to_string().starts_with("it is a FIFO"), "{e}");
        let e = read_bounded(Path::new("/dev/zero"), 100).unwrap_err();
        assert!(e.to_string().starts_with("it is a character device"), "{e}");
        let link = d.join("zero.csv");
        std::os::unix::fs::symlink("/dev/zero", &link).unwrap();
        let e = read_bounded(&link, 100).unwrap_err();
        assert!(e.to_string().starts_with("it is a character device"), "{e}");
        let e = open_regular(&fifo).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
        assert!(e.to_string().starts_with("it is a FIFO"), "{e}");
        let e = read_text(&link, 100).unwrap_err();
        assert!(e.to_string().starts_with("it is a character device"), "{e}");
        let e = read_text(&d.join("missing"), 100).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::NotFound);
        // A symlink to a regular file is that file.
        let target = d.join("t.csv");
        std::fs::write(&target, "x").unwrap();
        let link = d.join("t-link.csv");
        std::os::unix::fs::symlink(&target, &link).unwrap();
        assert_eq!(read_bounded(&link, 100).unwrap(), b"x");
    }
}
