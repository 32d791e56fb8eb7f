//! armsweep-study: from parameters and study files to a folder of Parquet
//! results.
//!
//! The folders are the layers, bottom to top (docs/architecture.md); each
//! imports only those before it:
//!
//! - [`input`]: reading an input file (study, URDF, catalogue): regular
//!   files only, bounded in size, never blocking.
//! - [`robots`]: the built-in benchmark arms as data.
//! - [`params`]: the one table of case parameters, their values, and
//!   resolution of settings into an [`armsweep_core::CaseModel`].
//! - `results`: the results table layout ([`Results`], [`ResultRow`]), parts,
//!   manifests, and the one CSV/Parquet table writer and atomic-write helper
//!   every output goes through ([`write_table`], [`write_atomically`]).
//! - `file`: study files (TOML) with `file:line:column` errors ([`load`],
//!   [`Study`]), declared robots, and their streaming expansion into cases.
//! - `exec`: cases designed and simulated, alone or in batches
//!   ([`execute`], [`run_block`]).
//! - `run`: the parallel runner ([`run`]: rayon, Parquet parts, manifests,
//!   resume, shards, locks) and [`folder_status`]. It reports progress
//!   through the [`Progress`] trait and returns typed errors; it never prints
//!   and never exits.
//! - [`read`]: a results folder read back ([`read::ResultsFolder`]): its
//!   parts listed and checked once, then streamed column by column in
//!   bounded memory, typed (integers, text and nulls as they were written).
//! - `view`: one case's figures and time series ([`case_json`], [`Trace`]),
//!   as the CLI's `simulate` and the GUI's API give them, and [`schema`].

mod exec;
mod file;
pub mod input;
mod names;
pub mod params;
pub mod read;
mod results;
pub mod robots;
mod run;
mod view;

pub use names::text;
pub use run::folder;
pub use view::schema;

pub use exec::{batch_isa, execute, execute_many, run_block, run_one, Workspaces, BLOCK_CASES};
pub use file::{
    fnv1a_hex, judge, listing_cell, load, parse, parse_copy, resolve_column, Axis, CaseError,
    CaseValues, CellValue, ComparisonDecl, ComparisonRow, Criterion, Derived, FigureDecl, Filter,
    ListingError, Outcome, PlotSpec, ReportDecl, Requirement, RequirementError, Sample,
    SampleMethod, SampledParam, Search, Study, StudyError, SupplyGrid, DEFAULT_MAX_CASES,
};
pub use results::output::{
    persist, temporary_sibling, temporary_sibling_keeping_extension, write_atomically, write_table,
    write_text, TableFormat, WriteError,
};
pub use results::part::PartIdentity;
pub use results::{
    is_manifest_file, now, CatalogColumn, Manifest, ResultRow, Results, Shard, MANIFEST_FILE,
    ROBOT_FILE, SCHEMA_VERSION, STUDY_COPY_FILE,
};
pub use run::search::{
    read_outcomes, round_name, rounds_in, search_record, search_root, search_roots,
    search_round_folders, search_status, RoundStatus, SearchRecord, SearchRootStatus, SearchStatus,
    SEARCH_FILE,
};
pub use run::status::{folder_status, folders_status, FolderStatus, ShardStatus, StatusError};
pub use run::{
    case_time, chunk_size, estimate_time, read_manifests, remove_own_temporaries, run, Estimate,
    Progress, RunError, RunOptions, RunPlan, RunSummary, Silent, StatusCounts,
};
pub use view::case_json::{case_json, case_warnings, trace_json};
pub use view::motors::motor_lines;
pub use view::trace::{Trace, TraceFile, TRACE_CHUNK_ROWS};
