//! Case parameters: the table, values and resolution into a [`crate::case::CaseModel`].

pub mod resolve;
pub mod table;
pub mod value;

pub use resolve::{resolve, resolve_with, Resolved, Settings};
pub use table::{ParamSpec, PARAMS};
pub use value::{ParamError, Value};
