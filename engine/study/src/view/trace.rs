//! The time series of one case (`armsweep simulate --trace FILE`), kept in
//! memory and written as one table (CSV or Parquet) by [`crate::results::output::write_table`].

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;

use armsweep_core::TraceSink;

use crate::results::output::{write_table, TableFormat, WriteError};

/// Columns: `t` [s], then per joint `q_jN`, `qd_jN` (actual), `q_d_jN`,
/// `qd_d_jN` (desired) [rad, rad/s], `u_jN` (applied command, V or N m);
/// for planar arms then the tip's `x_tip`, `y_tip` (actual) and `x_tip_d`,
/// `y_tip_d` (desired) [m], by forward kinematics; with DC motors last the
/// armature currents `current_jN` [A] ([`Trace::with_currents`]).
///
/// Joint `jN` is the chain's N-th joint; its name (a URDF joint's, or `jN`
/// for the built-in arms) is in each per-joint field's metadata (`joint`)
/// and, in order, in the schema's `armsweep.joints` (a JSON list).
pub struct Trace {
    n: usize,
    /// The joints' names, in chain order.
    joints: Vec<String>,
    /// Whether the `current_jN` columns are kept, and the currents of the
    /// sample [`TraceSink::record`] reports next.
    currents: bool,
    current: Vec<f64>,
    /// Link lengths of a planar arm [m].
    planar: Option<Vec<f64>>,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
    /// Every `stride`-th sample is kept (1: all of them).
    stride: usize,
    /// Samples seen.
    seen: usize,
    /// The latest sample, one value per column.
    row: Vec<f64>,
    /// Whether `row` holds a sample the stride skipped (kept by
    /// [`Trace::finish`]).
    pending: bool,
    /// Set from outside to stop the case at its next period
    /// ([`TraceSink::cancelled`]).
    cancel: Option<Arc<std::sync::atomic::AtomicBool>>,
}

impl Trace {
    /// An empty trace for `n` joints; `planar` (link lengths [m]) adds the
    /// tip columns.
    pub fn new(n: usize, planar: Option<Vec<f64>>) -> Self {
        Self::sampled(n, planar, 1)
    }

    /// Like [`Trace::new`], keeping every `stride`-th sample (the first
    /// included) and, after [`Trace::finish`], the last: a plot's worth of
    /// a long case, in bounded memory.
    pub fn sampled(n: usize, planar: Option<Vec<f64>>, stride: usize) -> Self {
        let mut names = vec!["t".to_string()];
        for stem in ["q", "qd", "q_d", "qd_d", "u"] {
            for j in 1..=n {
                names.push(format!("{stem}_j{j}"));
            }
        }
        if planar.is_some() {
            names.extend(["x_tip", "y_tip", "x_tip_d", "y_tip_d"].map(String::from));
        }
        let columns = vec![Vec::new(); names.len()];
        let names_len = names.len();
        Trace {
            n,
            joints: (1..=n).map(|j| format!("j{j}")).collect(),
            currents: false,
            current: vec![0.0; n],
            planar,
            names,
            columns,
            stride: stride.max(1),
            seen: 0,
            row: Vec::with_capacity(names_len),
            pending: false,
            cancel: None,
        }
    }

    /// Adds the armature currents `current_jN` [A] as the last columns (DC
    /// motors; the loop reports them with [`TraceSink::record_current`]).
    pub fn with_currents(mut self, currents: bool) -> Self {
        if currents && !self.currents {
            self.currents = true;
            for j in 1..=self.n {
                self.names.push(format!("current_j{j}"));
                self.columns.push(Vec::new());
            }
        }
        self
    }

    /// Names the joints (one per joint, in chain order) in the schema.
    pub fn with_joint_names(mut self, names: &[String]) -> Self {
        if names.len() == self.n {
            self.joints = names.to_vec();
        }
        self
    }

    /// The case stops at its next control period once `flag` is set.
    pub fn cancelled_by(mut self, flag: Arc<std::sync::atomic::AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// Keeps the last sample seen if the stride skipped it.
    pub fn finish(&mut self) {
        if self.pending {
            for (c, v) in self.columns.iter_mut().zip(&self.row) {
                c.push(*v);
            }
            self.pending = false;
        }
    }

    /// Column names, in order.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The values of column `name`.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.columns[i])
    }

    /// Samples recorded.
    pub fn rows(&self) -> usize {
        self.columns[0].len()
    }

    /// The unit of column `name`.
    fn unit(name: &str, control_unit: &str) -> String {
        match name.split("_j").next().unwrap_or(name) {
            "t" => "s".into(),
            "q" | "q_d" => "rad".into(),
            "x_tip" | "y_tip" | "x_tip_d" | "y_tip_d" => "m".into(),
            "qd" | "qd_d" => "rad/s".into(),
            "current" => "A".into(),
            _ => control_unit.into(),
        }
    }

    /// The trace's schema: each field's unit in its metadata (and a
    /// per-joint field's joint name), the joints' names in the schema's.
    fn schema(&self, control_unit: &str) -> Arc<Schema> {
        let fields: Vec<Field> = self
            .names
            .iter()
            .map(|n| {
                let mut meta = HashMap::from([("unit".to_string(), Self::unit(n, control_unit))]);
                let joint = n
                    .rsplit_once("_j")
                    .and_then(|(_, j)| j.parse::<usize>().ok())
                    .and_then(|j| self.joints.get(j.wrapping_sub(1)));
                if let Some(name) = joint {
                    meta.insert("joint".to_string(), name.clone());
                }
                Field::new(n, DataType::Float64, false).with_metadata(meta)
            })
            .collect();
        let joints = serde_json::to_string(&self.joints).expect("JSON of strings");
        Arc::new(Schema::new_with_metadata(
            fields,
            HashMap::from([("armsweep.joints".to_string(), joints)]),
        ))
    }

    /// The trace as one Arrow batch, each field's unit in its metadata.
    /// `control_unit` is `V` or `N m`.
    pub fn batch(&self, control_unit: &str) -> RecordBatch {
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef)
            .collect();
        RecordBatch::try_new(self.schema(control_unit), arrays)
            .expect("one Float64 column per field")
    }

    /// The samples kept so far as one batch, and the trace emptied of them
    /// (its buffers keep their capacity).
    fn take_batch(&mut self, control_unit: &str) -> RecordBatch {
        let batch = self.batch(control_unit);
        for c in &mut self.columns {
            c.clear();
        }
        batch
    }

    /// Writes the trace to `path` (CSV or Parquet by extension), atomically.
    pub fn write(&self, path: &Path, control_unit: &str) -> Result<(), WriteError> {
        let format = TableFormat::from_path(path).ok_or_else(|| WriteError::UnknownFormat {
            path: path.to_path_buf(),
        })?;
        write_table(path, &self.batch(control_unit), format)
    }
}

impl TraceSink for Trace {
    fn record_current(&mut self, current: &[f64]) {
        let n = self.n;
        self.current[..n].copy_from_slice(&current[..n]);
    }

    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]) {
        let n = self.n;
        let keep = self.seen.is_multiple_of(self.stride);
        self.seen += 1;
        let row = &mut self.row;
        row.clear();
        row.push(t);
        for values in [q, qd, q_d, qd_d, u] {
            row.extend_from_slice(&values[..n]);
        }
        if let Some(l) = &self.planar {
            let (x, y) = armsweep_core::planar_tip(l, q);
            let (xd, yd) = armsweep_core::planar_tip(l, q_d);
            row.extend([x, y, xd, yd]);
        }
        if self.currents {
            row.extend_from_slice(&self.current);
        }
        if keep {
            for (c, v) in self.columns.iter_mut().zip(&self.row) {
                c.push(*v);
            }
        }
        self.pending = !keep;
    }

    fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Rows a [`TraceFile`] holds before writing them out.
pub const TRACE_CHUNK_ROWS: usize = 8_192;

/// Where a [`TraceFile`]'s rows go.
enum TraceOut {
    // (Boxed: a Parquet writer is ten times a CSV writer's size.)
    Parquet(Box<parquet::arrow::ArrowWriter<std::fs::File>>),
    Csv(crate::results::output::CsvWriter<std::fs::File>),
}

/// A trace streamed to a file as it is produced (`simulate --trace`):
/// every [`TRACE_CHUNK_ROWS`] rows are written to a temporary sibling of
/// the file (Parquet row groups of at most 65,536 rows), so memory does not
/// grow with the case's length; [`TraceFile::finish`] renames it into
/// place, and a failed or abandoned trace leaves no file.
pub struct TraceFile {
    trace: Trace,
    control_unit: String,
    path: std::path::PathBuf,
    tmp: std::path::PathBuf,
    out: Option<TraceOut>,
    rows: usize,
    /// The first write error; the case is cancelled when one happens.
    failed: Option<WriteError>,
}

impl TraceFile {
    /// Starts `path` (CSV or Parquet by extension) for the joints named
    /// `joints` (in chain order), with the `current_jN` columns when
    /// `currents` (DC motors).
    pub fn create(
        path: &Path,
        joints: &[String],
        planar: Option<Vec<f64>>,
        currents: bool,
        control_unit: &str,
    ) -> Result<TraceFile, WriteError> {
        let format = TableFormat::from_path(path).ok_or_else(|| WriteError::UnknownFormat {
            path: path.to_path_buf(),
        })?;
        let trace = Trace::new(joints.len(), planar)
            .with_joint_names(joints)
            .with_currents(currents);
        let tmp = crate::results::output::temporary_sibling_keeping_extension(path);
        let file = std::fs::File::create(&tmp).map_err(|e| WriteError::io(path, e))?;
        let out = match format {
            TableFormat::Parquet => {
                let props = parquet::file::properties::WriterProperties::builder()
                    .set_compression(parquet::basic::Compression::ZSTD(Default::default()))
                    .set_max_row_group_row_count(Some(65_536))
                    .build();
                let w = parquet::arrow::ArrowWriter::try_new(
                    file,
                    trace.schema(control_unit),
                    Some(props),
                )
                .map_err(|source| WriteError::Parquet {
                    path: path.to_path_buf(),
                    source,
                });
                match w {
                    Ok(w) => TraceOut::Parquet(Box::new(w)),
                    Err(e) => {
                        let _ = std::fs::remove_file(&tmp);
                        return Err(e);
                    }
                }
            }
            TableFormat::Csv => TraceOut::Csv(crate::results::output::CsvWriter::new(file)),
        };
        Ok(TraceFile {
            trace,
            control_unit: control_unit.to_string(),
            path: path.to_path_buf(),
            tmp,
            out: Some(out),
            rows: 0,
            failed: None,
        })
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows + self.trace.rows()
    }

    fn flush_rows(&mut self) {
        if self.failed.is_some() || self.trace.rows() == 0 {
            return;
        }
        let batch = self.trace.take_batch(&self.control_unit);
        let path = self.path.clone();
        let result = match self.out.as_mut() {
            Some(TraceOut::Parquet(w)) => w
                .write(&batch)
                .map_err(|source| WriteError::Parquet { path, source }),
            Some(TraceOut::Csv(w)) => w.write(&batch).map_err(|e| WriteError::io(&path, e)),
            None => Ok(()),
        };
        match result {
            Ok(()) => self.rows += batch.num_rows(),
            Err(e) => self.failed = Some(e),
        }
    }

    /// Writes the last rows, closes the file and renames it into place.
    pub fn finish(mut self) -> Result<usize, WriteError> {
        self.flush_rows();
        if let Some(e) = self.failed.take() {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(e);
        }
        let closed = match self.out.take() {
            Some(TraceOut::Parquet(w)) => {
                w.close().map(|_| ()).map_err(|source| WriteError::Parquet {
                    path: self.path.clone(),
                    source,
                })
            }
            Some(TraceOut::Csv(w)) => w.finish().map_err(|e| WriteError::io(&self.path, e)),
            None => Ok(()),
        };
        if let Err(e) = closed {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(e);
        }
        crate::results::output::persist(&self.tmp, &self.path)?;
        Ok(self.rows)
    }
}

impl Drop for TraceFile {
    fn drop(&mut self) {
        // Not finished: no half file is left behind.
        if self.out.is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

impl TraceSink for TraceFile {
    fn record_current(&mut self, current: &[f64]) {
        self.trace.record_current(current);
    }

    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]) {
        self.trace.record(t, q, qd, q_d, qd_d, u);
        if self.trace.rows() >= TRACE_CHUNK_ROWS {
            self.flush_rows();
        }
    }

    fn cancelled(&self) -> bool {
        self.failed.is_some()
    }
}
