//! Reading a results folder back: the one reader every consumer uses
//! (`report`, `match`, `best`, a search's next round, `status`).
//!
//! [`ResultsFolder::open`] lists the folder's parts once (a whole run's, its
//! shards', or every round of a `[search]`) and checks each footer's
//! identity against its manifest, as `armsweep status --quick` does;
//! [`ResultsFolder::scan`] then streams the columns asked for (Parquet
//! projection), parts decoded in parallel, folded in part order, so memory is
//! one window of batches, not the rows, and a fold that depends on order
//! (a sum) gives the same bits whatever the thread count.

use std::path::{Path, PathBuf};

use rayon::prelude::*;

use crate::file::{parse_copy, Study};
use crate::results::scan::{scan, PartFile, ScanError, ScanOr};
use crate::results::{Manifest, MANIFEST_FILE, STUDY_COPY_FILE};
use crate::run::folder::{list, Entry};
use crate::run::read_manifests;
use crate::run::search::{search_record, search_roots, search_round_folders};

pub use crate::results::rows::{Cell, ColumnKind, OwnedCell, Rows};

/// Why a results folder could not be read.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    #[error("{} is not a results folder: no readable {}", dir.display(), manifest.display())]
    NotResults { dir: PathBuf, manifest: PathBuf },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{}: {why} (`armsweep status {}` checks every part)", path.display(), crate::names::text::shell_word(&dir.display().to_string()))]
    BadPart {
        path: PathBuf,
        dir: PathBuf,
        why: String,
    },
    #[error("{}: column `{column}` is {found} here and {first} in the parts before it", path.display())]
    MixedTypes {
        path: PathBuf,
        column: String,
        first: String,
        found: String,
    },
    #[error("the study copy beside the results cannot be read: {0}")]
    StudyCopy(#[from] crate::file::StudyError),
}

impl ReadError {
    fn scan(e: ScanError, dir: &Path) -> Self {
        match e {
            ScanError::Io { path, source } => ReadError::Io { path, source },
            ScanError::BadPart { path, why } => ReadError::BadPart {
                path,
                dir: dir.to_path_buf(),
                why,
            },
        }
    }

    /// Whether the folder is to blame (not a failure of this machine).
    pub fn is_input(&self) -> bool {
        !matches!(self, ReadError::Io { .. })
    }
}

/// One column of a results folder.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnInfo {
    pub name: String,
    /// Its unit from the Parquet field metadata (`-` when it has none).
    pub unit: String,
    pub kind: ColumnKind,
}

/// A results folder, listed and checked, ready to stream.
#[derive(Clone, Debug)]
pub struct ResultsFolder {
    pub dir: PathBuf,
    pub study_name: String,
    /// The study that wrote the folder (its copy beside the results), when
    /// it can be read: what it sweeps, and each case's settings.
    pub study: Option<Study>,
    /// Set when the run that wrote the folder has not finished: what is
    /// missing and how to complete it.
    pub incomplete: Option<String>,
    /// Every column of the parts, in file order.
    pub columns: Vec<ColumnInfo>,
    parts: Vec<PartFile>,
}

impl ResultsFolder {
    /// Lists and checks `dir`'s parts (every round's, all shards', for a
    /// `[search]`'s folder); reads no row.
    pub fn open(dir: &Path) -> Result<Self, ReadError> {
        let manifests = read_manifests(dir);
        if manifests.is_empty() {
            let rounds = search_round_folders(dir);
            if !rounds.is_empty() {
                return Self::open_search(dir, &rounds);
            }
        }
        let m = manifests.first().ok_or_else(|| ReadError::NotResults {
            dir: dir.to_path_buf(),
            manifest: dir.join(MANIFEST_FILE),
        })?;
        let study = read_copy(dir)?;
        let parts = parts_of(dir, m, study.as_ref())?;
        let expected = m.total_cases.div_ceil(m.chunk_size.max(1));
        let unfinished = manifests.iter().any(|m| m.finished.is_none());
        let incomplete = (unfinished || (parts.len() as u64) < expected).then(|| {
            let missing = expected.saturating_sub(parts.len() as u64);
            format!(
                "incomplete results: {} of {} parts are present (up to {} cases missing)",
                parts.len(),
                expected,
                (missing * m.chunk_size).min(m.total_cases),
            )
        });
        Self::checked(dir, m.study_name.clone(), study, parts, incomplete)
    }

    /// A search's folder: the parts of every round, the study from the
    /// first round's copy; incomplete while any shard's search has not
    /// finished.
    fn open_search(dir: &Path, rounds: &[PathBuf]) -> Result<Self, ReadError> {
        let study = read_copy(&rounds[0])?;
        let mut parts = Vec::new();
        let mut study_name = String::new();
        for r in rounds {
            let manifests = read_manifests(r);
            let Some(m) = manifests.first() else {
                continue;
            };
            if study_name.is_empty() {
                study_name = m.study_name.clone();
            }
            parts.extend(parts_of(r, m, study.as_ref())?);
        }
        // A round missing parts of its own (deleted after it finished) is
        // incomplete whatever the search's record says.
        let mut short: Vec<String> = Vec::new();
        for r in rounds {
            let Some(m) = read_manifests(r).into_iter().next() else {
                continue;
            };
            let expected = m.total_cases.div_ceil(m.chunk_size.max(1));
            let present = parts
                .iter()
                .filter(|p| p.path.parent() == Some(r.as_path()))
                .count() as u64;
            if present < expected {
                short.push(format!(
                    "{} has {present} of its {expected} parts",
                    r.strip_prefix(dir).unwrap_or(r).display()
                ));
            }
        }
        let roots = search_roots(dir);
        let shards = roots.first().map_or(1, |(s, _)| s.count);
        let finished = roots
            .iter()
            .filter(|(_, root)| search_record(root).is_some())
            .count() as u64;
        let incomplete = if finished < shards {
            Some(format!(
                "incomplete results: the search has finished in {finished} of {shards} shard{} (resume it with `armsweep run STUDY --out {} --resume`)",
                if shards == 1 { "" } else { "s" },
                crate::names::text::shell_word(&dir.display().to_string())
            ))
        } else if !short.is_empty() {
            Some(format!("incomplete results: {}", short.join(", ")))
        } else {
            None
        };
        Self::checked(dir, study_name, study, parts, incomplete)
    }

    /// Reads every part's footer (in parallel): its identity must be the
    /// part it is named for; the columns are the union of the parts'.
    fn checked(
        dir: &Path,
        study_name: String,
        study: Option<Study>,
        mut parts: Vec<PartFile>,
        incomplete: Option<String>,
    ) -> Result<Self, ReadError> {
        let names: Vec<Result<Vec<String>, ScanError>> =
            parts.par_iter_mut().map(PartFile::read_footer).collect();
        let mut columns: Vec<ColumnInfo> = Vec::new();
        let mut first_type: Vec<arrow::datatypes::DataType> = Vec::new();
        let mut known: std::collections::HashSet<String> = Default::default();
        for (p, names) in parts.iter().zip(names) {
            let names = names.map_err(|e| ReadError::scan(e, dir))?;
            if names.iter().all(|n| known.contains(n)) {
                continue;
            }
            // Types and units from the Arrow schema in the footer, read
            // once for the first part and again only for a part that
            // brings new columns.
            let schema = p.arrow_schema().map_err(|e| ReadError::scan(e, dir))?;
            known.extend(names);
            for f in schema.fields() {
                let kind = ColumnKind::of(f.data_type());
                match columns.iter().position(|c| c.name == *f.name()) {
                    Some(k) if columns[k].kind != kind => {
                        return Err(ReadError::MixedTypes {
                            path: p.path.clone(),
                            column: f.name().clone(),
                            first: first_type[k].to_string(),
                            found: f.data_type().to_string(),
                        })
                    }
                    Some(_) => {}
                    None => {
                        columns.push(ColumnInfo {
                            name: f.name().clone(),
                            unit: f
                                .metadata()
                                .get("unit")
                                .cloned()
                                .unwrap_or_else(|| "-".into()),
                            kind,
                        });
                        first_type.push(f.data_type().clone());
                    }
                }
            }
        }
        Ok(ResultsFolder {
            dir: dir.to_path_buf(),
            study_name,
            study,
            incomplete,
            columns,
            parts,
        })
    }

    /// Rows in the folder (from the footers).
    pub fn rows(&self) -> u64 {
        self.parts.iter().map(|p| p.rows).sum()
    }

    /// Column names in file order.
    pub fn names(&self) -> Vec<String> {
        self.columns.iter().map(|c| c.name.clone()).collect()
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&ColumnInfo> {
        self.columns.iter().find(|c| c.name == name)
    }

    /// Streams the columns `names` of every row, part by part in order
    /// ([`crate::results::scan::scan`]): `fold` sees each batch, its
    /// columns in the order of `names` (a name no part has reads as nulls).
    pub fn scan<E: From<ReadError>>(
        &self,
        names: &[String],
        mut fold: impl FnMut(&Rows) -> Result<(), E>,
    ) -> Result<(), E> {
        scan(&self.parts, names, |rows| fold(rows)).map_err(|e| match e {
            ScanOr::Scan(e) => E::from(ReadError::scan(e, &self.dir)),
            ScanOr::Other(e) => e,
        })
    }

    /// `name`'s unit, "" when it has none (or no such column).
    pub fn unit(&self, name: &str) -> &str {
        self.column(name)
            .map(|c| c.unit.as_str())
            .filter(|u| *u != "-")
            .unwrap_or("")
    }
}

/// The study copy beside the results in `dir`, if there is one.
fn read_copy(dir: &Path) -> Result<Option<Study>, ReadError> {
    let copy = dir.join(STUDY_COPY_FILE);
    match crate::input::read_text(&copy, crate::input::MAX_STUDY_BYTES) {
        Ok(text) => Ok(Some(parse_copy(&copy, &text)?)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(ReadError::Io { path: copy, source }),
    }
}

/// The parts of `dir` (named as armsweep names them), in chunk order, each
/// to be checked against manifest `m`.
fn parts_of(dir: &Path, m: &Manifest, study: Option<&Study>) -> Result<Vec<PartFile>, ReadError> {
    let entries = list(dir).map_err(|source| ReadError::Io {
        path: dir.to_path_buf(),
        source,
    })?;
    let filtered = study.is_none_or(|s| !s.filters.is_empty());
    Ok(entries
        .into_iter()
        .filter_map(|(name, e)| match e {
            Entry::Part(k) => Some(PartFile::new(dir.join(name), k, m, filtered)),
            _ => None,
        })
        .collect())
}
