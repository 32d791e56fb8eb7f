//! armsweep-report: reading a results folder back and answering questions
//! with it.
//!
//! - [`ResultsTable`]: a results folder opened for questions (its columns,
//!   units and study); each question streams the columns it needs, so
//!   memory follows the answer, not the rows.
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
mod format;
pub mod frontier;
pub mod plot;
pub mod report;
mod robot_files;
mod table;

pub use error::ReportError;
pub use format::{format_column, format_number, format_scientific};
pub use table::{label, same_label, Distinct, Projection, ResultsTable, Variation};
