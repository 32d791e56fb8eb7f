//! A results folder loaded into memory as named numeric or text columns.

use std::collections::HashMap;
use std::path::Path;

use arrow::array::{Array, AsArray};
use arrow::datatypes::{DataType, Float64Type};
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;

use armsweep_study::{Manifest, MANIFEST_FILE};

use crate::ReportError;

/// One column: numbers (nulls as NaN) or text (nulls as "").
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    Num(Vec<f64>),
    Text(Vec<String>),
}

impl Column {
    /// The value of row `i` as a label.
    pub fn label(&self, i: usize) -> String {
        match self {
            Column::Num(v) => format_number(v[i]),
            Column::Text(v) => v[i].clone(),
        }
    }
}

/// Compact, readable number formatting for labels and tables.
pub fn format_number(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    if x == 0.0 || (1e-3..1e5).contains(&x.abs()) {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format_scientific(x)
    }
}

/// 3 significant digits in scientific notation, trailing zeros dropped:
/// `1e-4`, `3.16e-5`, `2.5e-1`.
pub fn format_scientific(x: f64) -> String {
    if !x.is_finite() {
        return format_number(x);
    }
    let s = format!("{x:.2e}");
    let (m, e) = s.split_once('e').unwrap_or((s.as_str(), "0"));
    let m = if m.contains('.') {
        m.trim_end_matches('0').trim_end_matches('.')
    } else {
        m
    };
    format!("{m}e{e}")
}

/// A column of numbers written one way: every value as [`format_number`]
/// writes it, unless one of them needs scientific notation, then all of
/// them in it (never `0.0013` above `3.5e-5`).
pub fn format_column(values: &[f64]) -> Vec<String> {
    let plain: Vec<String> = values.iter().map(|x| format_number(*x)).collect();
    if plain.iter().any(|s| s.contains('e') && !s.contains("inf")) {
        values.iter().map(|x| format_scientific(*x)).collect()
    } else {
        plain
    }
}

/// The `part-*.parquet` files of one results folder, sorted.
fn parts_of(dir: &Path) -> Result<Vec<std::path::PathBuf>, ReportError> {
    let mut parts: Vec<_> = std::fs::read_dir(dir)
        .map_err(|source| ReportError::Io {
            path: dir.to_path_buf(),
            source,
        })?
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("part-"))
                && p.extension().is_some_and(|e| e == "parquet")
        })
        .collect();
    parts.sort();
    Ok(parts)
}

/// All rows of a results folder.
#[derive(Clone, Debug, Default)]
pub struct ResultsTable {
    pub study_name: String,
    /// The `[report]` the study file declares (read from the study copy
    /// beside the results), if any.
    pub report: Option<armsweep_study::ReportDecl>,
    /// The study that wrote the folder (its copy beside the results), when
    /// it can be read: what it sweeps, and each case's settings.
    pub study: Option<armsweep_study::Study>,
    /// Set when the run that wrote the folder has not finished: what is
    /// missing and how to complete it.
    pub incomplete: Option<String>,
    pub rows: usize,
    /// Column names in file order.
    pub names: Vec<String>,
    pub columns: HashMap<String, Column>,
    pub units: HashMap<String, String>,
    /// The numeric columns the results store as integers (`case_id`,
    /// `saturated_periods`, ...): their values are whole numbers, which
    /// requirements read as integers and `best`'s table writes as integers.
    pub integers: std::collections::HashSet<String>,
}

impl ResultsTable {
    /// Reads every `part-*.parquet` of `dir` (and the manifest's study
    /// name); for a `[search]`'s folder, every round's (all shards').
    pub fn load(dir: &Path) -> Result<Self, ReportError> {
        // A whole run's manifest, or the shards' (any one names the study).
        let manifests = armsweep_study::read_manifests(dir);
        if manifests.is_empty() {
            let rounds = armsweep_study::search_round_folders(dir);
            if !rounds.is_empty() {
                return Self::load_search(dir, &rounds);
            }
        }
        let manifest = dir.join(MANIFEST_FILE);
        let m: Manifest = manifests
            .first()
            .cloned()
            .ok_or_else(|| ReportError::NotResults {
                dir: dir.to_path_buf(),
                manifest: manifest.clone(),
            })?;
        let parts = parts_of(dir)?;
        let parts_expected = m.total_cases.div_ceil(m.chunk_size.max(1));
        let unfinished = manifests.iter().any(|m| m.finished.is_none());
        let incomplete = (unfinished || (parts.len() as u64) < parts_expected).then(|| {
            let missing = parts_expected.saturating_sub(parts.len() as u64);
            format!(
                "incomplete results: {} of {} parts are present (up to {} cases missing)",
                parts.len(),
                parts_expected,
                (missing * m.chunk_size).min(m.total_cases),
            )
        });
        Self::read(dir, &m.study_name, &parts, incomplete)
    }

    /// A search's folder: the parts of every round, the study from the
    /// first round's copy; incomplete while any shard's search has not
    /// finished.
    fn load_search(dir: &Path, rounds: &[std::path::PathBuf]) -> Result<Self, ReportError> {
        let mut parts = Vec::new();
        for r in rounds {
            parts.extend(parts_of(r)?);
        }
        let study_name = armsweep_study::read_manifests(&rounds[0])
            .first()
            .map(|m| m.study_name.clone())
            .unwrap_or_default();
        let roots = armsweep_study::search_roots(dir);
        let shards = roots.first().map_or(1, |(s, _)| s.count);
        let finished = roots
            .iter()
            .filter(|(_, root)| armsweep_study::search_record(root).is_some())
            .count() as u64;
        let incomplete = (finished < shards).then(|| {
            format!(
                "incomplete results: the search has finished in {finished} of {shards} shard{} (resume it with `armsweep run STUDY --out {} --resume`)",
                if shards == 1 { "" } else { "s" },
                armsweep_study::text::shell_word(&dir.display().to_string())
            )
        });
        Self::read(&rounds[0], &study_name, &parts, incomplete)
    }

    /// The table of `parts`, the study from `copy_dir`'s copy.
    fn read(
        copy_dir: &Path,
        study_name: &str,
        parts: &[std::path::PathBuf],
        incomplete: Option<String>,
    ) -> Result<Self, ReportError> {
        let copy = copy_dir.join(armsweep_study::STUDY_COPY_FILE);
        let study =
            match armsweep_study::input::read_text(&copy, armsweep_study::input::MAX_STUDY_BYTES) {
                Ok(text) => Some(armsweep_study::parse_copy(&copy, &text)?),
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
                Err(source) => return Err(ReportError::Io { path: copy, source }),
            };
        let report = study.as_ref().and_then(|s| s.report.clone());
        let study_name = study_name.to_string();
        let mut t = ResultsTable {
            study_name,
            report,
            study,
            incomplete,
            ..Default::default()
        };
        for p in parts {
            let file =
                armsweep_study::input::open_regular(p).map_err(|source| ReportError::Io {
                    path: p.clone(),
                    source,
                })?;
            let parquet_err = |source| ReportError::Parquet {
                path: p.clone(),
                source,
            };
            let reader = ParquetRecordBatchReaderBuilder::try_new(file)
                .map_err(parquet_err)?
                .build()
                .map_err(parquet_err)?;
            for batch in reader {
                let batch = batch.map_err(|source| ReportError::Arrow {
                    path: p.clone(),
                    source,
                })?;
                t.append(&batch)?;
            }
        }
        t.tell_robot_files_apart();
        Ok(t)
    }

    /// Appends a record batch (columns are created on the first batch).
    pub fn append(&mut self, batch: &arrow::record_batch::RecordBatch) -> Result<(), ReportError> {
        let schema = batch.schema();
        for (f, a) in schema.fields().iter().zip(batch.columns()) {
            let name = f.name().clone();
            if !self.columns.contains_key(&name) {
                self.names.push(name.clone());
                if let Some(u) = f.metadata().get("unit") {
                    self.units.insert(name.clone(), u.clone());
                }
                if f.data_type().is_integer() {
                    self.integers.insert(name.clone());
                }
                let empty = match f.data_type() {
                    DataType::Utf8 | DataType::Dictionary(_, _) | DataType::Boolean => {
                        Column::Text(vec![String::new(); self.rows])
                    }
                    _ => Column::Num(vec![f64::NAN; self.rows]),
                };
                self.columns.insert(name.clone(), empty);
            }
            match self.columns.get_mut(&name).unwrap() {
                Column::Num(v) => {
                    let a = arrow::compute::cast(a, &DataType::Float64).map_err(|source| {
                        ReportError::Column {
                            column: name.clone(),
                            source,
                        }
                    })?;
                    let a = a.as_primitive::<Float64Type>();
                    v.extend(
                        (0..a.len()).map(|i| if a.is_null(i) { f64::NAN } else { a.value(i) }),
                    );
                }
                Column::Text(v) => {
                    let a = arrow::compute::cast(a, &DataType::Utf8).map_err(|source| {
                        ReportError::Column {
                            column: name.clone(),
                            source,
                        }
                    })?;
                    let a = a.as_string::<i32>();
                    v.extend((0..a.len()).map(|i| {
                        if a.is_null(i) {
                            String::new()
                        } else {
                            a.value(i).to_string()
                        }
                    }));
                }
            }
        }
        self.rows += batch.num_rows();
        Ok(())
    }

    /// The column a user's key names: a column name, or a parameter's dotted
    /// name (`motor.bandwidth` → `motor_bandwidth`, per-joint → `_j1`).
    pub fn resolve_key(&self, key: &str) -> Result<String, ReportError> {
        if let Some(c) = armsweep_study::resolve_column(key, &self.names) {
            return Ok(c.to_string());
        }
        let snake = key.replace('.', "_");
        let hint =
            armsweep_study::params::hint_among(&snake, self.names.iter().map(String::as_str));
        Err(ReportError::NoColumn {
            key: key.to_string(),
            hint,
        })
    }

    pub fn num(&self, name: &str) -> Option<&[f64]> {
        match self.columns.get(name)? {
            Column::Num(v) => Some(v),
            Column::Text(_) => None,
        }
    }

    pub fn column(&self, name: &str) -> &Column {
        &self.columns[name]
    }

    pub fn unit(&self, name: &str) -> &str {
        self.units
            .get(name)
            .map(String::as_str)
            .filter(|u| *u != "-")
            .unwrap_or("")
    }

    /// Parameter columns (between `case_id` and the figures) with more than
    /// one distinct value, in file order.
    pub fn varying_parameters(&self) -> Vec<String> {
        let end = self
            .names
            .iter()
            .position(|n| n == "msqerr1")
            .unwrap_or(self.names.len());
        self.names[1.min(end)..end]
            .iter()
            .filter(|n| {
                let c = &self.columns[*n];
                (1..self.rows).any(|i| c.label(i) != c.label(0))
            })
            .cloned()
            .collect()
    }

    /// The columns of the parameters the study sweeps (grid, zips,
    /// samples; never `[derive]`d ones), in the study's order, that take more
    /// than one value here: a per-joint parameter gives its `_j1` column, and
    /// its other joints' columns where they differ from joint 1 somewhere.
    /// Without a readable study copy, [`ResultsTable::varying_parameters`].
    pub fn swept_columns(&self) -> Vec<String> {
        let Some(study) = &self.study else {
            return self.varying_parameters();
        };
        let varies = |c: &Column| (1..self.rows).any(|i| c.label(i) != c.label(0));
        let mut out = Vec::new();
        for spec in study.swept_parameters() {
            let stem = spec.column();
            if let Some(c) = self.columns.get(&stem) {
                if varies(c) {
                    out.push(stem);
                }
                continue;
            }
            let first = format!("{stem}_j1");
            let Some(j1) = self.columns.get(&first) else {
                continue;
            };
            let mut joints = vec![first];
            for j in 2.. {
                let name = format!("{stem}_j{j}");
                let Some(c) = self.columns.get(&name) else {
                    break;
                };
                let differs =
                    (0..self.rows).any(|i| c.label(i) != j1.label(i) && c.label(i) != "NaN");
                if differs {
                    joints.push(name);
                }
            }
            if joints.iter().any(|n| varies(&self.columns[n])) {
                out.extend(joints);
            }
        }
        out
    }

    /// Whether row `i` finished ok.
    pub fn ok(&self, i: usize) -> bool {
        matches!(self.columns.get("status"), Some(Column::Text(s)) if s[i] == "ok")
    }
}

#[cfg(test)]
mod tests {
    use super::{format_column, format_number, format_scientific};

    #[test]
    fn a_column_is_written_in_one_notation() {
        assert_eq!(format_column(&[0.0013, 3.5e-5]), ["1.3e-3", "3.5e-5"]);
        assert_eq!(format_column(&[0.0013, 12.5]), ["0.0013", "12.5"]);
        assert_eq!(format_column(&[11.0427, 2.5e-6]), ["1.1e1", "2.5e-6"]);
        assert_eq!(format_scientific(1.17254), "1.17e0");
        assert_eq!(format_column(&[f64::NAN, 2e-9]), ["NaN", "2e-9"]);
    }

    #[test]
    fn every_float_formats_without_panicking() {
        assert_eq!(format_number(f64::INFINITY), "inf");
        assert_eq!(format_number(f64::NEG_INFINITY), "-inf");
        assert_eq!(format_number(f64::NAN), "NaN");
        assert_eq!(format_number(3.5e-5), "3.5e-5");
        assert_eq!(format_number(0.0013), "0.0013");
        for x in [f64::MIN_POSITIVE, f64::MAX, -f64::MAX, 5e-324, -0.0] {
            assert!(!format_number(x).is_empty());
        }
    }
}
