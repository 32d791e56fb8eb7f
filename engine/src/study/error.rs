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
