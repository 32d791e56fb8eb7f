//! `armsweep expand`: a study's cases as a table (case_id and every varying
//! parameter), without running them.

use std::fs::File;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::properties::{EnabledStatistics, WriterProperties};

use super::{CaseError, Study};
use crate::params::Value;
use crate::results::output::{persist, temporary_sibling, CsvWriter, TableFormat, WriteError};

/// Why a listing could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ListingError {
    #[error(transparent)]
    Case(#[from] CaseError),
    #[error(transparent)]
    Write(#[from] WriteError),
}

impl Study {
    /// The names of the parameters that vary, in expansion order (grid, zips,
    /// samples, then derived).
    pub fn varying(&self) -> Vec<&'static str> {
        let mut v: Vec<&'static str> = self
            .grid
            .iter()
            .chain(self.zips.iter().flatten())
            .map(|a| a.spec.name)
            .collect();
        if let Some(sm) = &self.sample {
            v.extend(sm.params.iter().map(|p| p.spec.name));
        }
        if let Some(s) = &self.search {
            v.push(s.supply.name);
        }
        v.extend(self.derive.iter().map(|d| d.spec.name));
        v
    }

    /// The listing's header: `case_id`, then the varying parameters as
    /// snake_case column names.
    pub fn listing_header(&self) -> Vec<String> {
        std::iter::once("case_id".to_string())
            .chain(self.varying().iter().map(|n| n.replace('.', "_")))
            .collect()
    }

    /// Calls `row(case_id, cells)` for every case that passes the filters, in
    /// case_id order; cells follow [`Study::varying`]. A search lists its
    /// coarse round (the later rounds depend on its outcomes).
    pub fn for_each_listed<E: From<CaseError>>(
        &self,
        mut row: impl FnMut(u64, Vec<String>) -> Result<(), E>,
    ) -> Result<(), E> {
        let names = self.varying();
        let ids: Box<dyn Iterator<Item = u64>> = match self.search {
            Some(_) => Box::new(self.search_coarse_cases(|_| true)),
            None => Box::new(0..self.total().expect("a loaded study has a size")),
        };
        for id in ids {
            let Some(settings) = self.case(id)? else {
                continue;
            };
            let cells = names
                .iter()
                .map(|n| settings.get(n).map(listing_cell).unwrap_or_default())
                .collect();
            row(id, cells)?;
        }
        Ok(())
    }

    /// Writes the listing to `path` (CSV or Parquet) atomically; returns the
    /// number of cases listed. The rows are written [`LISTING_BATCH_ROWS`]
    /// at a time, so memory does not grow with the study (a raised
    /// `max_cases` lets it hold billions of cases).
    pub fn write_listing(&self, path: &Path, format: TableFormat) -> Result<u64, ListingError> {
        let header = self.listing_header();
        let mut fields = vec![Field::new("case_id", DataType::UInt64, false)];
        fields.extend(
            header[1..]
                .iter()
                .map(|h| Field::new(h, DataType::Utf8, false)),
        );
        let schema = Arc::new(Schema::new(fields));
        let tmp = temporary_sibling(path);
        let written = (|| {
            let file = File::create(&tmp).map_err(|e| WriteError::io(path, e))?;
            let mut out = ListingOut::new(file, &schema, format, path)?;
            let mut ids: Vec<u64> = Vec::new();
            let mut cols: Vec<Vec<String>> = vec![Vec::new(); header.len() - 1];
            let batch = |ids: &mut Vec<u64>, cols: &mut Vec<Vec<String>>| {
                let mut arrays: Vec<ArrayRef> =
                    vec![Arc::new(UInt64Array::from(std::mem::take(ids)))];
                arrays.extend(
                    cols.iter_mut()
                        .map(|c| Arc::new(StringArray::from(std::mem::take(c))) as ArrayRef),
                );
                RecordBatch::try_new(schema.clone(), arrays).expect("one column per field")
            };
            let mut n = 0u64;
            self.for_each_listed::<ListingError>(|id, cells| {
                ids.push(id);
                for (c, v) in cols.iter_mut().zip(cells) {
                    c.push(v);
                }
                n += 1;
                if ids.len() >= LISTING_BATCH_ROWS {
                    out.write(&batch(&mut ids, &mut cols), path)?;
                }
                Ok(())
            })?;
            // The last rows (for CSV, at least the header).
            out.write(&batch(&mut ids, &mut cols), path)?;
            out.finish(path)?;
            Ok::<u64, ListingError>(n)
        })();
        match written {
            Ok(n) => {
                persist(&tmp, path)?;
                Ok(n)
            }
            Err(e) => {
                let _ = std::fs::remove_file(&tmp);
                Err(e)
            }
        }
    }
}

/// Rows a listing holds before it writes them.
pub const LISTING_BATCH_ROWS: usize = 65_536;

/// A listing's file as it is written: zstd Parquet with page statistics, or
/// CSV as every armsweep table ([`CsvWriter`]).
enum ListingOut {
    Parquet(Box<ArrowWriter<File>>),
    Csv(CsvWriter<File>),
}

impl ListingOut {
    fn new(
        file: File,
        schema: &Arc<Schema>,
        format: TableFormat,
        path: &Path,
    ) -> Result<Self, WriteError> {
        Ok(match format {
            TableFormat::Csv => ListingOut::Csv(CsvWriter::new(file)),
            TableFormat::Parquet => {
                let props = WriterProperties::builder()
                    .set_compression(Compression::ZSTD(ZstdLevel::default()))
                    .set_statistics_enabled(EnabledStatistics::Page)
                    .build();
                ListingOut::Parquet(Box::new(
                    ArrowWriter::try_new(file, schema.clone(), Some(props))
                        .map_err(|source| parquet_error(path, source))?,
                ))
            }
        })
    }

    fn write(&mut self, batch: &RecordBatch, path: &Path) -> Result<(), WriteError> {
        match self {
            ListingOut::Parquet(w) => w.write(batch).map_err(|e| parquet_error(path, e)),
            ListingOut::Csv(w) => w.write(batch).map_err(|e| WriteError::io(path, e)),
        }
    }

    fn finish(self, path: &Path) -> Result<(), WriteError> {
        match self {
            ListingOut::Parquet(w) => w.close().map(|_| ()).map_err(|e| parquet_error(path, e)),
            ListingOut::Csv(w) => w.finish().map_err(|e| WriteError::io(path, e)),
        }
    }
}

fn parquet_error(path: &Path, source: parquet::errors::ParquetError) -> WriteError {
    WriteError::Parquet {
        path: path.to_path_buf(),
        source,
    }
}

/// A value as a listing cell: numbers in plain decimal notation (shortest
/// round-trip digits, as every armsweep CSV writes them, not as messages
/// show them), per-joint lists as `a;b` (the CSV writer quotes a cell
/// where it needs quotes).
pub fn listing_cell(v: &Value) -> String {
    match v {
        Value::Float(x) => x.to_string(),
        Value::List(l) => l
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(";"),
        other => other.to_string(),
    }
}
