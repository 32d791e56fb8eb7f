//! One part file's identity and integrity. Every part proves what it is:
//! its Parquet key-value metadata names the study (hash), the chunk, the
//! chunk size, the case-id range and the row count, and carries a checksum
//! (FNV-1a 64) of every byte before the footer, so `--resume` and `status`
//! check a part against the study rather than trusting its file name, and
//! `status` finds flipped bytes inside data pages. (The `parquet` crate
//! verifies page CRCs but does not write them, hence the file checksum.)

use std::fs::File;
use std::io::{Read, Write};
use std::path::Path;

use arrow::record_batch::RecordBatch;
use parquet::arrow::ArrowWriter;
use parquet::basic::{Compression, ZstdLevel};
use parquet::file::metadata::KeyValue;
use parquet::file::properties::{EnabledStatistics, WriterProperties};
use parquet::file::reader::FileReader;
use parquet::file::serialized_reader::SerializedFileReader;

use crate::results::output::{write_atomically, WriteError};

/// What a part says it is.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PartIdentity {
    /// The study's hash ([`crate::Study::hash`]).
    pub study_hash: String,
    /// Chunk k: case ids `[first_case, end_case)` = `[k·C, min((k+1)·C, total))`;
    /// in a `[search]`'s round, positions in the round's list of cases
    /// (the rows' `case_id`s are the study's).
    pub chunk: u64,
    pub chunk_size: u64,
    pub first_case: u64,
    pub end_case: u64,
    /// Rows written (cases of the chunk that pass `where`).
    pub rows: u64,
}

/// The key-value metadata names (prefixed `armsweep.`).
const KEYS: [&str; 6] = [
    "armsweep.study_hash",
    "armsweep.chunk",
    "armsweep.chunk_size",
    "armsweep.first_case",
    "armsweep.end_case",
    "armsweep.rows",
];
const DATA_BYTES: &str = "armsweep.data_bytes";
const DATA_FNV: &str = "armsweep.data_fnv";

/// FNV-1a 64, fed incrementally.
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn feed(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= *b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

/// A writer that hashes what passes through it.
struct Hashing<'a> {
    inner: &'a mut File,
    hash: Fnv,
    bytes: u64,
}

impl Write for Hashing<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.feed(&buf[..n]);
        self.bytes += n as u64;
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Writes `batch` to `path` as a zstd Parquet part with page statistics,
/// its identity and its checksum, atomically.
pub fn write_part(
    path: &Path,
    batch: &RecordBatch,
    identity: &PartIdentity,
) -> Result<(), WriteError> {
    let parquet_err = |source| WriteError::Parquet {
        path: path.to_path_buf(),
        source,
    };
    write_atomically(path, |file| {
        let values = [
            identity.study_hash.clone(),
            identity.chunk.to_string(),
            identity.chunk_size.to_string(),
            identity.first_case.to_string(),
            identity.end_case.to_string(),
            identity.rows.to_string(),
        ];
        let props = WriterProperties::builder()
            .set_compression(Compression::ZSTD(ZstdLevel::default()))
            .set_statistics_enabled(EnabledStatistics::Page)
            .set_key_value_metadata(Some(
                KEYS.iter()
                    .zip(values)
                    .map(|(k, v)| KeyValue::new(k.to_string(), v))
                    .collect(),
            ))
            .build();
        let sink = Hashing {
            inner: file,
            hash: Fnv::new(),
            bytes: 0,
        };
        let mut w = ArrowWriter::try_new(sink, batch.schema(), Some(props)).map_err(parquet_err)?;
        w.write(batch).map_err(parquet_err)?;
        w.flush().map_err(parquet_err)?;
        // Everything before the footer has passed through the hasher now.
        w.sync().map_err(|e| WriteError::io(path, e))?;
        let (bytes, hash) = (w.inner().bytes, w.inner().hash.0);
        w.append_key_value_metadata(KeyValue::new(DATA_BYTES.to_string(), bytes.to_string()));
        w.append_key_value_metadata(KeyValue::new(DATA_FNV.to_string(), format!("{hash:016x}")));
        w.close().map_err(parquet_err)?;
        Ok(())
    })
}

/// Why a file is not a trustworthy part.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PartProblem {
    /// The file is empty, truncated or not Parquet (its footer does not read).
    Unreadable(String),
    /// A Parquet file without armsweep's identity (another tool's, or an
    /// armsweep older than results layout 5).
    NoIdentity,
    /// Its identity or row count disagrees with what it should be.
    Mismatch(String),
    /// Its bytes differ from those it was written with, or a page does not decode.
    Corrupt(String),
}

impl std::fmt::Display for PartProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            PartProblem::Unreadable(e) => write!(f, "cannot be read (empty, truncated or not Parquet: {e})"),
            PartProblem::NoIdentity => write!(f, "is a Parquet file that armsweep did not write (no armsweep identity in its metadata)"),
            PartProblem::Mismatch(why) => write!(f, "is not the part it is named for: {why}"),
            PartProblem::Corrupt(why) => write!(f, "is corrupted: {why}"),
        }
    }
}

/// A part's identity and row count, from its footer alone.
pub struct PartFooter {
    pub identity: PartIdentity,
    /// Rows the footer counts.
    pub rows: u64,
    data_bytes: u64,
    data_fnv: String,
}

/// Reads `path`'s footer: its identity and row count.
pub fn read_footer(path: &Path) -> Result<PartFooter, PartProblem> {
    let f = crate::input::open_regular(path).map_err(|e| PartProblem::Unreadable(e.to_string()))?;
    let reader =
        SerializedFileReader::new(f).map_err(|e| PartProblem::Unreadable(e.to_string()))?;
    footer_of(reader.metadata())
}

/// A part's identity and row count from its parsed footer (the metadata a
/// Parquet reader has already read).
pub fn footer_of(
    metadata: &parquet::file::metadata::ParquetMetaData,
) -> Result<PartFooter, PartProblem> {
    let meta = metadata.file_metadata();
    let kv = meta.key_value_metadata();
    let get = |key: &str| -> Option<String> {
        kv.and_then(|kv| kv.iter().find(|e| e.key == key))
            .and_then(|e| e.value.clone())
    };
    let Some(study_hash) = get(KEYS[0]) else {
        return Err(PartProblem::NoIdentity);
    };
    let num = |key: &str| -> Result<u64, PartProblem> {
        get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| PartProblem::Mismatch(format!("its `{key}` is missing or not a number")))
    };
    Ok(PartFooter {
        identity: PartIdentity {
            study_hash,
            chunk: num(KEYS[1])?,
            chunk_size: num(KEYS[2])?,
            first_case: num(KEYS[3])?,
            end_case: num(KEYS[4])?,
            rows: num(KEYS[5])?,
        },
        rows: u64::try_from(meta.num_rows()).unwrap_or(u64::MAX),
        data_bytes: num(DATA_BYTES)?,
        data_fnv: get(DATA_FNV).unwrap_or_default(),
    })
}

/// Checks `footer` against the part chunk `chunk` of the study with hash
/// `study_hash`, `total` cases and chunks of `chunk_size` should be.
/// `filtered`: the study has `where` filters (a chunk may hold fewer rows).
pub fn check_identity(
    footer: &PartFooter,
    study_hash: &str,
    chunk: u64,
    chunk_size: u64,
    total: u64,
    filtered: bool,
) -> Result<(), PartProblem> {
    let id = &footer.identity;
    let first = chunk.saturating_mul(chunk_size);
    let end = first.saturating_add(chunk_size).min(total);
    let mismatch = |why: String| Err(PartProblem::Mismatch(why));
    if id.study_hash != study_hash {
        return mismatch(format!(
            "it belongs to another study (hash {}, this one {study_hash})",
            id.study_hash
        ));
    }
    if id.chunk != chunk || id.chunk_size != chunk_size {
        return mismatch(format!(
            "it holds chunk {} of {}-case chunks, not chunk {chunk} of {chunk_size}",
            id.chunk, id.chunk_size
        ));
    }
    if (id.first_case, id.end_case) != (first, end) {
        return mismatch(format!(
            "it holds case ids {}..{}, not {first}..{end}",
            id.first_case, id.end_case
        ));
    }
    let expected = end - first;
    if footer.rows != id.rows || id.rows > expected || (!filtered && id.rows != expected) {
        return mismatch(format!(
            "it has {} rows (its metadata says {}), but chunk {chunk} has {expected} cases",
            footer.rows, id.rows
        ));
    }
    Ok(())
}

/// Reads every byte before the footer against the checksum, then decodes
/// every page: counts of `ok`, `diverged` and `error` rows.
pub fn verify_data(path: &Path, footer: &PartFooter) -> Result<[u64; 3], PartProblem> {
    let mut f =
        crate::input::open_regular(path).map_err(|e| PartProblem::Unreadable(e.to_string()))?;
    let mut hash = Fnv::new();
    let mut left = footer.data_bytes;
    let mut buf = vec![0u8; 1 << 16];
    while left > 0 {
        let want = left.min(buf.len() as u64) as usize;
        let n = f
            .read(&mut buf[..want])
            .map_err(|e| PartProblem::Unreadable(e.to_string()))?;
        if n == 0 {
            return Err(PartProblem::Corrupt(
                "shorter than its checksummed data".into(),
            ));
        }
        hash.feed(&buf[..n]);
        left -= n as u64;
    }
    if format!("{:016x}", hash.0) != footer.data_fnv {
        return Err(PartProblem::Corrupt(format!(
            "the checksum of its {} data bytes does not match (bytes changed after it was written)",
            footer.data_bytes
        )));
    }
    decode_all(path)
}

/// Decodes every column of every page: the status counts.
fn decode_all(path: &Path) -> Result<[u64; 3], PartProblem> {
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let f = crate::input::open_regular(path).map_err(|e| PartProblem::Unreadable(e.to_string()))?;
    let reader = ParquetRecordBatchReaderBuilder::try_new(f)
        .and_then(|b| b.build())
        .map_err(|e| PartProblem::Corrupt(e.to_string()))?;
    let mut counts = [0u64; 3];
    for batch in reader {
        let batch =
            batch.map_err(|e| PartProblem::Corrupt(format!("a page does not decode: {e}")))?;
        let col = batch
            .column_by_name("status")
            .ok_or_else(|| PartProblem::Corrupt("no status column".into()))?;
        add_status_counts(col, &mut counts).map_err(PartProblem::Corrupt)?;
    }
    Ok(counts)
}

/// Adds the `ok`, `diverged` and other (`error`) rows of a `status` column
/// to `counts`.
pub(crate) fn add_status_counts(
    col: &arrow::array::ArrayRef,
    counts: &mut [u64; 3],
) -> Result<(), String> {
    use arrow::array::{Array, AsArray};
    let col =
        arrow::compute::cast(col, &arrow::datatypes::DataType::Utf8).map_err(|e| e.to_string())?;
    let col = col.as_string::<i32>();
    for i in 0..col.len() {
        match col.value(i) {
            "ok" => counts[0] += 1,
            "diverged" => counts[1] += 1,
            _ => counts[2] += 1,
        }
    }
    Ok(())
}
