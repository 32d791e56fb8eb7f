//! `_manifest.json`: what a results folder holds and where it came from.
//!
//! The side files of a results folder start with `_` (`_manifest.json`,
//! `_study.toml`) so that pyarrow, pandas and other dataset readers skip them
//! and read the folder itself as one table.

/// The manifest's file name inside a results folder.
pub const MANIFEST_FILE: &str = "_manifest.json";
/// The copy of the study file inside a results folder.
pub const STUDY_COPY_FILE: &str = "_study.toml";

use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub armsweep_version: String,
    pub study_name: String,
    /// FNV-1a 64 of the study's parsed content (comments and spacing do not count).
    pub study_hash: String,
    /// Cases in the full expansion (before `where`).
    pub total_cases: u64,
    /// Cases per part (part k holds case ids [k·chunk, (k+1)·chunk) that pass `where`).
    pub chunk_size: u64,
    pub schema_version: u32,
    pub parts: Vec<String>,
    /// Rows written (cases that pass `where`), when complete.
    pub rows: Option<u64>,
    /// Unix time [s].
    pub started: u64,
    pub finished: Option<u64>,
}

pub fn now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}
