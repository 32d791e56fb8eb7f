//! What can go wrong while reading results back and drawing from them.

use std::path::PathBuf;

use armsweep_study::WriteError;

/// A report or match that could not be made.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("{}: the results hold no rows", dir.display())]
    Empty { dir: PathBuf },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("no column `{key}` in the results{hint}")]
    NoColumn { key: String, hint: String },
    #[error("`{column}` is not numeric{role}")]
    NotNumeric { column: String, role: &'static str },
    #[error("no case with status ok and a finite `{column}` to plot")]
    NothingToPlot { column: String },
    #[error("`{name}` cannot name a file of the report (letters, digits, - and _ only): give the figure a `name`")]
    FileStem { name: String },
    #[error("{}: drawing failed: {message}", path.display())]
    Draw { path: PathBuf, message: String },
    #[error("the study copy beside the results cannot be read: {0}")]
    StudyCopy(#[from] armsweep_study::StudyError),
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error(transparent)]
    Read(#[from] armsweep_study::read::ReadError),
    #[error(transparent)]
    Requirement(#[from] armsweep_study::RequirementError),
}

impl ReportError {
    /// Whether the user's input (folder or keys) is to blame rather than a
    /// failure while working.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            ReportError::Empty { .. }
                | ReportError::NoColumn { .. }
                | ReportError::NotNumeric { .. }
                | ReportError::NothingToPlot { .. }
                | ReportError::FileStem { .. }
                | ReportError::StudyCopy(_)
                | ReportError::Requirement(_)
        ) || matches!(self, ReportError::Read(e) if e.is_input())
    }

    pub(crate) fn not_numeric(column: &str, role: &'static str) -> Self {
        ReportError::NotNumeric {
            column: column.to_string(),
            role,
        }
    }
}
