//! Writing files. Every output of armsweep goes through [`write_atomically`]
//! (a temporary sibling, fsync, rename; the temporary is removed on failure),
//! so a reader never sees half a file; every table goes through
//! [`write_table`], one CSV and Parquet writer for the whole project.

use std::fs::File;
use std::path::{Path, PathBuf};

use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties};

/// A file that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum WriteError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {source}", path.display())]
    Arrow {
        path: PathBuf,
        source: arrow::error::ArrowError,
    },
    #[error("{}: {source}", path.display())]
    Parquet {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("{}: the file name must end in .csv or .parquet", path.display())]
    UnknownFormat { path: PathBuf },
}

impl WriteError {
    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        WriteError::Io {
            path: path.to_path_buf(),
            source,
        }
    }
}

/// The table formats, chosen by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TableFormat {
    Csv,
    Parquet,
}

impl TableFormat {
    /// The format named by `path`'s extension (`.csv` or `.parquet`, any case).
    pub fn from_path(path: &Path) -> Option<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("csv") => Some(TableFormat::Csv),
            Some("parquet") => Some(TableFormat::Parquet),
            _ => None,
        }
    }
}

/// The file name of a temporary sibling, `.NAME.tmp-PID-UNIQUE`: the one
/// place it is spelled ([`file_name`](Self::file_name)) and read back
/// ([`parse`](Self::parse)).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TemporaryName {
    /// The file name it will be renamed to.
    pub target: String,
    /// The process writing it.
    pub pid: u32,
    /// Distinguishes temporaries of one target (and of processes with one
    /// id on different hosts); `None` in the names of versions before it
    /// (`.NAME.tmp-PID`).
    pub unique: Option<u64>,
}

impl TemporaryName {
    const MARK: &'static str = ".tmp-";

    /// A fresh temporary name for `target`, of this process.
    pub fn new(target: &str) -> Self {
        TemporaryName {
            target: target.into(),
            pid: std::process::id(),
            unique: Some(unique()),
        }
    }

    pub fn file_name(&self) -> String {
        let (target, mark, pid) = (&self.target, Self::MARK, self.pid);
        match self.unique {
            Some(u) => format!(".{target}{mark}{pid}-{u}"),
            None => format!(".{target}{mark}{pid}"),
        }
    }

    /// The temporary `name` spells, if it spells one.
    pub fn parse(name: &str) -> Option<Self> {
        let (target, ids) = name.strip_prefix('.')?.rsplit_once(Self::MARK)?;
        let (pid, unique) = match ids.split_once('-') {
            Some((pid, u)) => (pid, Some(u.parse().ok()?)),
            None => (ids, None),
        };
        Some(TemporaryName {
            target: target.into(),
            pid: pid.parse().ok()?,
            unique,
        })
    }
}

/// `dir/.name.tmp-PID-UNIQUE` ([`TemporaryName`]): a temporary name in the
/// same directory (so the final rename is atomic).
pub fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(TemporaryName::new(&name).file_name())
}

/// A number that differs between calls and between processes started at the
/// same moment on different hosts (temporary names of concurrent shards on a
/// shared filesystem must not collide).
fn unique() -> u64 {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos() as u64)
        .unwrap_or(0);
    (nanos << 16) ^ COUNTER.fetch_add(1, Ordering::Relaxed)
}

/// A temporary sibling of `path` that keeps its extension
/// (`dir/.tmp-PID-name.ext`), for writers that choose the format by extension.
pub fn temporary_sibling_keeping_extension(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".tmp-{}-{}-{name}", std::process::id(), unique()))
}

/// Finishes a file written at `tmp` by someone else: syncs it to disk and
/// renames it over `path`. On failure `tmp` is removed.
pub fn persist(tmp: &Path, path: &Path) -> Result<(), WriteError> {
    let result = File::open(tmp)
        .and_then(|f| f.sync_all())
        .and_then(|()| std::fs::rename(tmp, path))
        .map_err(|e| WriteError::io(path, e));
    if result.is_err() {
        let _ = std::fs::remove_file(tmp);
    }
    result
}

/// Writes `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), WriteError> {
    write_atomically(path, |f| {
        std::io::Write::write_all(f, text.as_bytes()).map_err(|e| WriteError::io(path, e))
    })
}

/// Creates `path` atomically: `fill` writes a temporary sibling, which is
/// synced to disk and renamed over `path`; on any failure the temporary is
/// removed and `path` is left as it was.
pub fn write_atomically(
    path: &Path,
    fill: impl FnOnce(&mut File) -> Result<(), WriteError>,
) -> Result<(), WriteError> {
    let tmp = temporary_sibling(path);
    let result = (|| {
        let mut file = File::create(&tmp).map_err(|e| WriteError::io(path, e))?;
        fill(&mut file)?;
        file.sync_all().map_err(|e| WriteError::io(path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| WriteError::io(path, e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `batch` to `path` as CSV (a header line, then one line per row) or
/// as zstd Parquet with page statistics, keeping the schema's metadata
/// (units travel in it), atomically.
pub fn write_table(
    path: &Path,
    batch: &RecordBatch,
    format: TableFormat,
) -> Result<(), WriteError> {
    write_atomically(path, |file| match format {
        TableFormat::Csv => {
            let mut w = arrow::csv::WriterBuilder::new()
                .with_header(true)
                .build(&mut *file);
            w.write(&plain_decimals(batch))
                .map_err(|source| WriteError::Arrow {
                    path: path.to_path_buf(),
                    source,
                })
        }
        TableFormat::Parquet => {
            let parquet_err = |source| WriteError::Parquet {
                path: path.to_path_buf(),
                source,
            };
            let props = WriterProperties::builder()
                .set_compression(Compression::ZSTD(ZstdLevel::default()))
                .set_statistics_enabled(EnabledStatistics::Page)
                .build();
            let mut w = ArrowWriter::try_new(&mut *file, batch.schema(), Some(props))
                .map_err(parquet_err)?;
            w.write(batch).map_err(parquet_err)?;
            w.close().map_err(parquet_err)?;
            Ok(())
        }
    })
}

/// `batch` with every Float64 column as text in plain decimal notation
/// (`0.001`, `0`, shortest round-trip digits), which every CSV reader and
/// spreadsheet parses alike; arrow's own writer prints `1e-3` and `0e0`.
pub(crate) fn plain_decimals(batch: &RecordBatch) -> RecordBatch {
    use arrow::array::{Array, ArrayRef, Float64Array, StringArray};
    use arrow::datatypes::{DataType, Field, Schema};
    use std::sync::Arc;
    let schema = batch.schema();
    let mut fields = Vec::with_capacity(schema.fields().len());
    let mut columns: Vec<ArrayRef> = Vec::with_capacity(batch.num_columns());
    for (f, c) in schema.fields().iter().zip(batch.columns()) {
        match c.as_any().downcast_ref::<Float64Array>() {
            Some(a) => {
                let text: StringArray = (0..a.len())
                    .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                    .collect();
                fields.push(Field::new(f.name(), DataType::Utf8, f.is_nullable()));
                columns.push(Arc::new(text));
            }
            None => {
                fields.push(f.as_ref().clone());
                columns.push(c.clone());
            }
        }
    }
    RecordBatch::try_new(Arc::new(Schema::new(fields)), columns).expect("same rows, same names")
}
