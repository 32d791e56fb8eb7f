//! `armsweep expand`: a study's cases as a table (case_id and every varying
//! parameter), without running them.

use std::path::Path;
use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;

use super::{CaseError, Study};
use crate::params::Value;
use crate::results::output::{write_table, TableFormat, WriteError};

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
    /// number of cases listed.
    pub fn write_listing(&self, path: &Path, format: TableFormat) -> Result<u64, ListingError> {
        let header = self.listing_header();
        let mut ids = Vec::new();
        let mut cols: Vec<Vec<String>> = vec![Vec::new(); header.len() - 1];
        self.for_each_listed::<ListingError>(|id, cells| {
            ids.push(id);
            for (c, v) in cols.iter_mut().zip(cells) {
                c.push(v);
            }
            Ok(())
        })?;
        let mut fields = vec![Field::new("case_id", DataType::UInt64, false)];
        fields.extend(
            header[1..]
                .iter()
                .map(|h| Field::new(h, DataType::Utf8, false)),
        );
        let n = ids.len() as u64;
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from(ids))];
        arrays.extend(
            cols.into_iter()
                .map(|c| Arc::new(StringArray::from(c)) as ArrayRef),
        );
        let batch = RecordBatch::try_new(Arc::new(Schema::new(fields)), arrays)
            .expect("one column per field");
        write_table(path, &batch, format)?;
        Ok(n)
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
