//! Streaming parts: decoded in parallel a window at a time (only the
//! columns asked for, each footer checked against the identity the part
//! must have), their batches folded in part order. The one way results are
//! read back ([`crate::read`] lists a folder's parts; a search's next round
//! and `status` read a round's or a part's through here).

use std::path::PathBuf;
use std::sync::Arc;

use parquet::arrow::arrow_reader::{
    ArrowReaderMetadata, ArrowReaderOptions, ParquetRecordBatchReader,
};
use parquet::arrow::{parquet_to_arrow_field_levels, ProjectionMask};
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;
use rayon::prelude::*;

use super::part::{check_identity, footer_of, PartProblem};
use super::rows::Rows;
use super::Manifest;

/// Why parts could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ScanError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The part is not what it is named for, or does not decode.
    #[error("{}: {why}", path.display())]
    BadPart { path: PathBuf, why: String },
}

/// A fold's own error, or the scan's.
#[derive(Debug)]
pub enum ScanOr<E> {
    Scan(ScanError),
    Other(E),
}

impl<E> From<ScanError> for ScanOr<E> {
    fn from(e: ScanError) -> Self {
        ScanOr::Scan(e)
    }
}

/// A part to read and what it must prove to be.
#[derive(Clone, Debug)]
pub struct PartFile {
    pub path: PathBuf,
    chunk: u64,
    study_hash: String,
    chunk_size: u64,
    total: u64,
    /// Its study has `where` filters (a chunk may hold fewer rows).
    filtered: bool,
    /// Rows, once its footer has been read ([`PartFile::read_footer`]).
    pub rows: u64,
}

impl PartFile {
    /// Chunk `chunk` of the run `manifest` describes, at `path`; `filtered`:
    /// the study has `where` filters.
    pub fn new(path: PathBuf, chunk: u64, manifest: &Manifest, filtered: bool) -> Self {
        PartFile {
            path,
            chunk,
            study_hash: manifest.study_hash.clone(),
            chunk_size: manifest.chunk_size,
            total: manifest.total_cases,
            filtered,
            rows: 0,
        }
    }

    /// Whether the footer `meta` proves this is the part it is named for.
    fn check(&self, meta: &parquet::file::metadata::ParquetMetaData) -> Result<(), PartProblem> {
        let footer = footer_of(meta)?;
        check_identity(
            &footer,
            &self.study_hash,
            self.chunk,
            self.chunk_size,
            self.total,
            self.filtered,
        )
    }

    /// Reads and checks the footer; records the part's rows; the names of
    /// its columns.
    pub fn read_footer(&mut self) -> Result<Vec<String>, ScanError> {
        let reader = open_part(self)?;
        self.rows = reader.metadata().file_metadata().num_rows().max(0) as u64;
        Ok(root_names(reader.as_ref()))
    }

    /// The part's Arrow schema (its columns' types and units), read from
    /// the schema Arrow writers embed in the footer.
    pub fn arrow_schema(&self) -> Result<arrow::datatypes::SchemaRef, ScanError> {
        let file = crate::input::open_regular(&self.path).map_err(|source| ScanError::Io {
            path: self.path.clone(),
            source,
        })?;
        ArrowReaderMetadata::load(&file, ArrowReaderOptions::default())
            .map(|m| m.schema().clone())
            .map_err(|e| ScanError::BadPart {
                path: self.path.clone(),
                why: PartProblem::Unreadable(e.to_string()).to_string(),
            })
    }
}

/// Rows decoded before they are folded: with a dozen columns asked for,
/// about 25 MB whatever the folder's size.
const WINDOW_ROWS: u64 = 1 << 18;
/// Rows per record batch.
const BATCH_ROWS: usize = 8192;

/// `part` opened and its footer (Parquet's own metadata, no Arrow schema)
/// checked against its identity.
fn open_part(part: &PartFile) -> Result<Arc<dyn FileReader>, ScanError> {
    let file = crate::input::open_regular(&part.path).map_err(|source| ScanError::Io {
        path: part.path.clone(),
        source,
    })?;
    let bad = |why: String| ScanError::BadPart {
        path: part.path.clone(),
        why,
    };
    let reader = SerializedFileReader::new(file)
        .map_err(|e| bad(PartProblem::Unreadable(e.to_string()).to_string()))?;
    part.check(reader.metadata())
        .map_err(|p| bad(p.to_string()))?;
    Ok(Arc::new(reader))
}

/// The names of a part's columns, from its Parquet schema.
fn root_names(reader: &dyn FileReader) -> Vec<String> {
    reader
        .metadata()
        .file_metadata()
        .schema_descr()
        .root_schema()
        .get_fields()
        .iter()
        .map(|f| f.name().to_string())
        .collect()
}

/// Every batch of `part`, its columns `names` (in that order): only those
/// columns are decoded.
pub fn decode(part: &PartFile, names: &[String]) -> Result<Vec<Rows>, ScanError> {
    let reader = open_part(part)?;
    let bad = |why: String| ScanError::BadPart {
        path: part.path.clone(),
        why,
    };
    let columns = root_names(reader.as_ref());
    let roots: Vec<usize> = names
        .iter()
        .filter_map(|n| columns.iter().position(|c| c == n))
        .collect();
    let schema = reader.metadata().file_metadata().schema_descr();
    let levels = parquet_to_arrow_field_levels(schema, ProjectionMask::roots(schema, roots), None)
        .map_err(|e| bad(format!("cannot be read: {e}")))?;
    let batches =
        ParquetRecordBatchReader::try_new_with_row_groups(&levels, &reader, BATCH_ROWS, None)
            .map_err(|e| bad(format!("cannot be read: {e}")))?;
    let mut out = Vec::new();
    for batch in batches {
        let batch = batch.map_err(|e| bad(format!("a page does not decode: {e}")))?;
        let rows = Rows::new(&batch, names)
            .map_err(|(column, e)| bad(format!("column `{column}` cannot be read: {e}")))?;
        out.push(rows);
    }
    Ok(out)
}

/// Streams the columns `names` of every row of `parts`, part by part in
/// order: `fold` sees each batch ([`Rows`], columns in the order of
/// `names`; a name a part lacks reads as nulls). Parts are decoded in
/// parallel a window at a time and folded in order, so the fold sees the
/// rows in the same order whatever the thread count. The parts' rows
/// ([`PartFile::read_footer`]) size the windows.
pub fn scan<E>(
    parts: &[PartFile],
    names: &[String],
    mut fold: impl FnMut(&Rows) -> Result<(), E>,
) -> Result<(), ScanOr<E>> {
    // A window: parts up to WINDOW_ROWS rows (at least one), at most four
    // per thread.
    let most = 4 * rayon::current_num_threads().max(1);
    let window_end = |start: usize| {
        let mut end = start + 1;
        let mut rows = parts[start].rows;
        while end < parts.len() && end - start < most && rows + parts[end].rows <= WINDOW_ROWS {
            rows += parts[end].rows;
            end += 1;
        }
        end
    };
    std::thread::scope(|s| {
        // One thread decodes the windows (on the rayon pool), in order, while
        // this one folds: a window waits in the channel while the next is
        // decoded, so at most two windows are ahead of the fold.
        let (tx, rx) = std::sync::mpsc::sync_channel::<Result<Vec<Rows>, ScanError>>(most);
        s.spawn(move || {
            let mut start = 0;
            while start < parts.len() {
                let end = window_end(start);
                let decoded: Vec<Result<Vec<Rows>, ScanError>> = parts[start..end]
                    .par_iter()
                    .map(|p| decode(p, names))
                    .collect();
                for part in decoded {
                    // The fold stopped (an error): nothing more to decode.
                    if tx.send(part).is_err() {
                        return;
                    }
                }
                start = end;
            }
        });
        for part in rx {
            for batch in part? {
                fold(&batch).map_err(ScanOr::Other)?;
            }
        }
        Ok(())
    })
}
