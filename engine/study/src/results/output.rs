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

/// Writes `batch` to `path` as CSV ([`CsvWriter`]: a header line, then one
/// line per row) or as zstd Parquet with page statistics, keeping the
/// schema's metadata (units travel in it), atomically.
pub fn write_table(
    path: &Path,
    batch: &RecordBatch,
    format: TableFormat,
) -> Result<(), WriteError> {
    write_atomically(path, |file| match format {
        TableFormat::Csv => {
            let mut w = CsvWriter::new(&mut *file);
            w.write(batch).map_err(|e| WriteError::io(path, e))?;
            w.finish().map_err(|e| WriteError::io(path, e))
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

/// The one CSV writer of armsweep's tables, batch by batch: the header
/// (the first batch's column names) once, then one line per row, every
/// field as [`text::csv_field`](crate::names::text::csv_field) writes it
/// (quoted where needed; a text cell a spreadsheet would run as a formula
/// neutralised). Float64 cells are written in plain decimal notation
/// (`0.001`, `0`, shortest round-trip digits), which every CSV reader and
/// spreadsheet parses alike (arrow's own writer prints `1e-3` and `0e0`);
/// other cells as arrow displays them; nulls as empty fields.
pub(crate) struct CsvWriter<W: std::io::Write> {
    out: std::io::BufWriter<W>,
    header: bool,
}

impl<W: std::io::Write> CsvWriter<W> {
    pub(crate) fn new(out: W) -> Self {
        CsvWriter {
            out: std::io::BufWriter::new(out),
            header: false,
        }
    }

    /// Appends `batch`'s rows (and, on the first call, the header), and
    /// flushes them to the file.
    pub(crate) fn write(&mut self, batch: &RecordBatch) -> std::io::Result<()> {
        use crate::names::text::csv_field;
        use arrow::array::{Array, AsArray};
        use arrow::datatypes::{DataType, Float64Type};
        use arrow::util::display::{ArrayFormatter, FormatOptions};
        use std::io::Write;
        let schema = batch.schema();
        if !self.header {
            let names: Vec<_> = schema
                .fields()
                .iter()
                .map(|f| csv_field(f.name(), true))
                .collect();
            writeln!(self.out, "{}", names.join(","))?;
            self.header = true;
        }
        let invalid = |e: arrow::error::ArrowError| std::io::Error::other(e.to_string());
        let options = FormatOptions::default().with_null("");
        // Each column's cells as text, and whether they are text cells.
        let mut columns: Vec<(Vec<Option<String>>, bool)> = Vec::new();
        for (f, c) in schema.fields().iter().zip(batch.columns()) {
            let cells: Vec<Option<String>> = match f.data_type() {
                DataType::Float64 => {
                    let a = c.as_primitive::<Float64Type>();
                    (0..a.len())
                        .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                        .collect()
                }
                DataType::Utf8 => {
                    let a = c.as_string::<i32>();
                    (0..a.len())
                        .map(|i| (!a.is_null(i)).then(|| a.value(i).to_string()))
                        .collect()
                }
                _ => {
                    let fmt = ArrayFormatter::try_new(c.as_ref(), &options).map_err(invalid)?;
                    (0..c.len())
                        .map(|i| (!c.is_null(i)).then(|| fmt.value(i).to_string()))
                        .collect()
                }
            };
            let text = matches!(
                f.data_type(),
                DataType::Utf8
                    | DataType::LargeUtf8
                    | DataType::Utf8View
                    | DataType::Dictionary(_, _)
            );
            columns.push((cells, text));
        }
        let mut line = String::new();
        for row in 0..batch.num_rows() {
            line.clear();
            for (k, (cells, text)) in columns.iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                if let Some(cell) = &cells[row] {
                    line.push_str(&csv_field(cell, *text));
                }
            }
            line.push('\n');
            self.out.write_all(line.as_bytes())?;
        }
        // A full disk shows at the batch that met it.
        self.out.flush()
    }

    /// Writes out what is buffered; the error, if the file cannot take it.
    pub(crate) fn finish(mut self) -> std::io::Result<()> {
        std::io::Write::flush(&mut self.out)
    }
}

#[cfg(test)]
mod csv_tests {
    use super::CsvWriter;
    use arrow::array::{ArrayRef, BooleanArray, Float64Array, StringArray, UInt64Array};
    use arrow::datatypes::{DataType, Field, Schema};
    use arrow::record_batch::RecordBatch;
    use std::sync::Arc;

    #[test]
    fn text_cells_that_would_run_as_formulas_are_neutralised_and_numbers_are_not() {
        let schema = Schema::new(vec![
            Field::new("motor", DataType::Utf8, true),
            Field::new("x", DataType::Float64, true),
            Field::new("n", DataType::UInt64, false),
            Field::new("ok", DataType::Boolean, false),
        ]);
        let columns: Vec<ArrayRef> = vec![
            Arc::new(StringArray::from(vec![
                Some("=cmd|' /C calc'!A0"),
                Some("-0.5"),
                None,
                Some("a,\"b\""),
            ])),
            Arc::new(Float64Array::from(vec![
                Some(-0.5),
                Some(1e-3),
                None,
                Some(0.0),
            ])),
            Arc::new(UInt64Array::from(vec![1, 2, 3, 4])),
            Arc::new(BooleanArray::from(vec![true, false, true, false])),
        ];
        let batch = RecordBatch::try_new(Arc::new(schema), columns).unwrap();
        let mut out = Vec::new();
        let mut w = CsvWriter::new(&mut out);
        w.write(&batch).unwrap();
        w.write(&batch.slice(0, 1)).unwrap();
        w.finish().unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "motor,x,n,ok\n\"'=cmd|' /C calc'!A0\",-0.5,1,true\n-0.5,0.001,2,false\n,,3,true\n\"a,\"\"b\"\"\",0,4,false\n\"'=cmd|' /C calc'!A0\",-0.5,1,true\n"
        );
    }
}
