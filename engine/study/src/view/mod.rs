//! What outsiders read of one case or of the file formats: a case's figures
//! as JSON and its time series (the CLI's `simulate`, the GUI's API), and
//! the JSON Schema of study files with the results columns. The top layer.

pub(crate) mod case_json;
pub mod motors;
pub mod schema;
pub(crate) mod trace;
