//! Study results: one row per case in zstd Parquet parts (see
//! `schemas/results.md` for every column), plus `_manifest.json`.

pub mod columns;
pub mod manifest;

pub use columns::{ResultRow, Results};
