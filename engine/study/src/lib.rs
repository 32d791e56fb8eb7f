//! armsweep-study: from parameters and study files to a folder of Parquet
//! results.
//!
//! - [`params`]: the one table of case parameters, their values, and
//!   resolution of settings into an [`armsweep_core::CaseModel`].
//! - [`robots`]: the built-in benchmark arms and user-defined ones as data.
//! - [`load`] / [`Study`]: study files (TOML) with `file:line:column` errors,
//!   and their streaming expansion into cases.
//! - [`run`]: the parallel runner (rayon), Parquet parts, manifest, resume.
//!   It reports progress through the [`Progress`] trait and returns typed
//!   errors; it never prints and never exits.
//! - [`Results`], [`Manifest`]: the results table layout and side files.
//! - [`write_table`], [`write_atomically`]: the one CSV/Parquet table writer
//!   and the one atomic-write helper every output goes through.
//! - [`schema`]: the JSON Schema of study files and the results columns.
//! - [`case_json`], [`Trace`]: one case's figures and time series, as the
//!   CLI's `simulate` and the GUI's API give them.

mod case_json;
mod file;
pub mod folder;
mod output;
pub mod params;
mod results;
pub mod robots;
mod runner;
pub mod schema;
mod status;
mod trace;

pub use case_json::{case_json, trace_json};
pub use file::{
    fnv1a_hex, listing_cell, load, parse, resolve_column, Axis, CaseError, ComparisonDecl,
    ComparisonRow, Derived, FigureDecl, Filter, ListingError, ReportDecl, Sample, SampleMethod,
    SampledParam, Study, StudyError, DEFAULT_MAX_CASES,
};
pub use output::{
    persist, temporary_sibling, temporary_sibling_keeping_extension, write_atomically, write_table,
    write_text, TableFormat, WriteError,
};
pub use results::part::PartIdentity;
pub use results::{
    is_manifest_file, now, Manifest, ResultRow, Results, Shard, MANIFEST_FILE, SCHEMA_VERSION,
    STUDY_COPY_FILE,
};
pub use runner::{
    batch_isa, chunk_size, execute, execute_many, read_manifests, remove_own_temporaries, run,
    run_block, run_one, Progress, RunError, RunOptions, RunPlan, RunSummary, Silent, StatusCounts,
    Workspaces, BLOCK_CASES,
};
pub use status::{folder_status, folders_status, FolderStatus, ShardStatus, StatusError};
pub use trace::{Trace, TraceFile, TRACE_CHUNK_ROWS};
