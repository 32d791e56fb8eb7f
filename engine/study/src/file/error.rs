//! A study file that cannot be used: where, what is wrong, what would be right.

use std::path::{Path, PathBuf};

use super::location::Location;

/// `file:line:column: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{}:{}:{}: {message}", file.display(), at.line, at.column)]
pub struct StudyError {
    pub file: PathBuf,
    pub at: Location,
    pub message: String,
}

impl StudyError {
    pub fn new(file: &Path, at: Location, message: impl Into<String>) -> Self {
        StudyError {
            file: file.to_path_buf(),
            at,
            message: message.into(),
        }
    }
}

/// Why one case of a loaded study could not be expanded (its `[derive]`
/// expressions or `where` filters failed on its values). The case becomes an
/// `error` row; the study goes on.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum CaseError {
    #[error("[derive] `{name}` = \"{expression}\": {cause}")]
    DeriveFailed {
        name: &'static str,
        expression: String,
        cause: String,
    },
    #[error("[derive] `{name}` = \"{expression}\" gave {got}, not a value")]
    DeriveNotAValue {
        name: &'static str,
        expression: String,
        got: String,
    },
    #[error("[derive] \"{expression}\" gave a bad value: {source}")]
    DeriveBadValue {
        expression: String,
        source: crate::params::ParamError,
    },
    #[error("where \"{expression}\" gave {got}, not true or false")]
    FilterNotBool { expression: String, got: String },
    #[error("where \"{expression}\": {cause}")]
    FilterFailed { expression: String, cause: String },
}
