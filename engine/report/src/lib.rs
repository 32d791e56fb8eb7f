//! armsweep-report: reading a results folder back and answering questions
//! with it.
//!
//! - [`ResultsTable`]: every part of a folder as named numeric or text
//!   columns, with units from the Parquet metadata.
//! - [`report`]: figures (SVG and PNG, via plotters) and markdown tables of a
//!   metric against a parameter, one line per group.
//! - [`best`]: the passing case that minimises a column, per demand value
//!   (`armsweep best`).
//! - [`frontier`]: actuator-bandwidth matching as feasible bands
//!   (`armsweep match`), and [`bandplot`] its feasibility map and band plot.
//!
//! Errors are [`ReportError`]s; nothing here prints.

pub mod bandplot;
pub mod best;
mod error;
pub mod frontier;
pub mod plot;
pub mod report;
mod robot_files;
mod table;

pub use error::ReportError;
pub use table::{format_column, format_number, format_scientific, Column, ResultsTable};
