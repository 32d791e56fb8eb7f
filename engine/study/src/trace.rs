//! The time series of one case (`armsweep simulate --trace FILE`), kept in
//! memory and written as one table (CSV or Parquet) by [`crate::write_table`].

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;

use armsweep_core::TraceSink;

use crate::output::{write_table, TableFormat, WriteError};

/// Columns: `t` [s], then per joint `q_jN`, `qd_jN` (actual), `q_d_jN`,
/// `qd_d_jN` (desired) [rad, rad/s], `u_jN` (applied command, V or N m).
pub struct Trace {
    n: usize,
    names: Vec<String>,
    columns: Vec<Vec<f64>>,
}

impl Trace {
    /// An empty trace for `n` joints.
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

    /// Samples recorded.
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

    /// The trace as one Arrow batch, each field's unit in its metadata.
    /// `control_unit` is `V` or `N m`.
    pub fn batch(&self, control_unit: &str) -> RecordBatch {
        let fields: Vec<Field> = self
            .names
            .iter()
            .map(|n| {
                Field::new(n, DataType::Float64, false).with_metadata(HashMap::from([(
                    "unit".to_string(),
                    Self::unit(n, control_unit),
                )]))
            })
            .collect();
        let arrays: Vec<ArrayRef> = self
            .columns
            .iter()
            .map(|c| Arc::new(Float64Array::from(c.clone())) as ArrayRef)
            .collect();
        RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
            .expect("one Float64 column per field")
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
    fn record(&mut self, t: f64, q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], u: &[f64]) {
        let n = self.n;
        self.columns[0].push(t);
        for (block, values) in [q, qd, q_d, qd_d, u].into_iter().enumerate() {
            for (j, v) in values[..n].iter().enumerate() {
                self.columns[1 + block * n + j].push(*v);
            }
        }
    }
}
