//! The time series of one case (`armsweep simulate --trace FILE`), kept in
//! memory and written as CSV or Parquet. Files are written to a temporary
//! name beside the target and renamed when complete.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::WriterProperties;

use crate::simulate::TraceSink;

/// Columns: `t`, then per joint `q_jN`, `qd_jN`, `q_d_jN`, `qd_d_jN`, `u_jN`.
pub struct Trace {
    n: usize,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

/// The output formats `--trace` understands, by file extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TraceFormat {
    Csv,
    Parquet,
}

impl TraceFormat {
    /// The format named by `path`'s extension, if any.
    pub fn from_path(path: &Path) -> Option<Self> {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref()
        {
            Some("csv") => Some(TraceFormat::Csv),
            Some("parquet") => Some(TraceFormat::Parquet),
            _ => None,
        }
    }
}

impl Trace {
    pub fn new(n: usize) -> Self {
        let mut names = vec!["t".to_string()];
        for stem in ["q", "qd", "q_d", "qd_d", "u"] {
            for j in 1..=n {
                names.push(format!("{stem}_j{j}"));
            }
        }
        let columns = vec![Vec::new(); names.len()];
        Trace { n, names, columns }
    }

    pub fn rows(&self) -> usize {
        self.columns[0].len()
    }

    /// The unit of column `name`.
    fn unit(name: &str, control_unit: &str) -> String {
        match name.split("_j").next().unwrap_or(name) {
            "t" => "s".into(),
            "q" | "q_d" => "rad".into(),
            "qd" | "qd_d" => "rad/s".into(),
            _ => control_unit.into(),
        }
    }

    /// Writes the trace to `path` (CSV or Parquet by extension), atomically.
    /// `control_unit` is `V` or `N m`.
    pub fn write(&self, path: &Path, control_unit: &str) -> std::io::Result<()> {
        let format = TraceFormat::from_path(path)
            .ok_or_else(|| std::io::Error::other("trace file must end in .csv or .parquet"))?;
        let tmp = temporary_sibling(path);
        let result = match format {
            TraceFormat::Csv => self.write_csv(&tmp),
            TraceFormat::Parquet => self.write_parquet(&tmp, control_unit),
        };
        match result {
            Ok(()) => std::fs::rename(&tmp, path),
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(e)
            }
        }
    }

    fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut w = BufWriter::new(File::create(path)?);
        writeln!(w, "{}", self.names.join(","))?;
        for r in 0..self.rows() {
            for (c, col) in self.columns.iter().enumerate() {
                if c > 0 {
                    w.write_all(b",")?;
                }
                write!(w, "{:e}", col[r])?;
            }
            w.write_all(b"\n")?;
        }
        w.into_inner().map_err(|e| e.into_error())?.sync_all()
    }

    fn write_parquet(&self, path: &Path, control_unit: &str) -> std::io::Result<()> {
        let fields: Vec<Field> = self
            .names
            .iter()
            .map(|n| {
                Field::new(n, DataType::Float64, false).with_metadata(
                    std::collections::HashMap::from([(
                        "unit".to_string(),
                        Self::unit(n, control_unit),
                    )]),
                )
            })
            .collect();
        let schema = Arc::new(Schema::new(fields));
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef)
            .collect();
        let batch = RecordBatch::try_new(schema.clone(), arrays).map_err(std::io::Error::other)?;
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .build();
        let file = File::create(path)?;
        let mut writer = ArrowWriter::try_new(file.try_clone()?, schema, Some(props))
            .map_err(std::io::Error::other)?;
        writer.write(&batch).map_err(std::io::Error::other)?;
        writer.close().map_err(std::io::Error::other)?;
        file.sync_all()
    }
}

impl TraceSink for Trace {
    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]) {
        let n = self.n;
        self.columns[0].push(t);
        for (block, values) in [q, qd, q_d, qd_d, u].into_iter().enumerate() {
            for j in 0..n {
                self.columns[1 + block * n + j].push(values[j]);
            }
        }
    }
}

/// `dir/.name.tmp-PID`: a temporary name in the same directory (so the
/// final rename is atomic).
pub fn temporary_sibling(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}", std::process::id()))
}
