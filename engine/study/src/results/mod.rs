//! Study results: one row per case in zstd Parquet parts (see
//! `schemas/results.md` for every column), plus `_manifest.json`, and
//! the writers every output goes through (`output`: atomic writes, CSV and
//! Parquet tables). Imports `params`.

mod columns;
mod manifest;
pub(crate) mod output;
pub mod part;
pub mod rows;
pub mod scan;

pub use columns::{CatalogColumn, ResultRow, Results, ROBOT_FILE, SCHEMA_VERSION};
pub use manifest::{is_manifest_file, now, Manifest, Shard, MANIFEST_FILE, STUDY_COPY_FILE};
