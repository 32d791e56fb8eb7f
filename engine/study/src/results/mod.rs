//! Study results: one row per case in zstd Parquet parts (see
//! `schemas/results.md` for every column), plus `_manifest.json`.

mod columns;
mod manifest;
pub mod part;

pub use columns::{ResultRow, Results, SCHEMA_VERSION};
pub use manifest::{is_manifest_file, now, Manifest, Shard, MANIFEST_FILE, STUDY_COPY_FILE};
