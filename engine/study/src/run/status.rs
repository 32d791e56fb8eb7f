//! `armsweep status`: how far a results folder is, checked part by part.
//!
//! Reads and checks the folder's manifests (a whole run's or every
//! shard's), then every name in the folder: each part must prove it is its
//! chunk of this study (identity in its metadata, row count fitting its
//! chunk, equal to the chunk's length when the study has no `where`
//! filter), match its checksum and decode page by page (`quick` skips the
//! last two); a chunk present twice, or a file readers would take for
//! data, makes the folder incomplete.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::results::part::{check_identity, read_footer, verify_data};
use crate::results::scan::{decode, PartFile, ScanError};
use crate::results::{Manifest, Shard, SCHEMA_VERSION, STUDY_COPY_FILE};
use crate::run::folder::{self, read_checked_manifests, Entry};

/// One shard's progress (the whole study for a single-machine run).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ShardStatus {
    pub shard: Option<Shard>,
    pub chunks: u64,
    pub chunks_done: u64,
    pub cases_done: u64,
    pub ok: u64,
    pub diverged: u64,
    pub error: u64,
    /// Missing chunk ids, as inclusive ranges.
    pub missing: Vec<(u64, u64)>,
    /// The shard's manifest says its run finished.
    pub finished: bool,
    /// The shard has a manifest: its run started at some point.
    pub started: bool,
}

/// A results folder's state.
#[derive(Clone, Debug, PartialEq)]
pub struct FolderStatus {
    pub study_name: String,
    /// The study's hash, as its manifests record it.
    pub study_hash: String,
    pub total_cases: u64,
    pub chunk_size: u64,
    pub chunks: u64,
    /// Per shard, in shard order (one entry for a single-machine run).
    pub shards: Vec<ShardStatus>,
    /// Parts that fail validation, with the reason.
    pub invalid: Vec<(String, String)>,
    /// Newest modification time of a part or manifest [Unix s].
    pub newest_activity: u64,
    /// Input files the run read (URDF arms, catalogues) whose bytes on
    /// disk are no longer those it read, with what changed: `--resume`
    /// refuses to continue the folder with them. The rows are one version's.
    pub changed_inputs: Vec<(String, String)>,
}

impl FolderStatus {
    /// Every chunk present and valid.
    pub fn complete(&self) -> bool {
        self.invalid.is_empty() && self.shards.iter().all(|s| s.chunks_done == s.chunks)
    }

    /// Every shard's missing chunks, merged into inclusive ranges.
    pub fn missing_chunks(&self) -> Vec<(u64, u64)> {
        let mut all: Vec<u64> = self
            .shards
            .iter()
            .flat_map(|s| s.missing.iter().flat_map(|(a, b)| *a..=*b))
            .collect();
        all.sort_unstable();
        ranges(&all)
    }
}

/// Why a folder has no status.
#[derive(Debug, thiserror::Error)]
pub enum StatusError {
    #[error("{} is not a study's results folder: it holds no _manifest*.json", dir.display())]
    NotResults { dir: PathBuf },
    #[error("these folders hold results of different studies (or versions of one): `{first}` and `{other}`")]
    Mixed { first: String, other: String },
    #[error("{}: {why}", path.display())]
    BadManifest { path: PathBuf, why: String },
    #[error("{}: its results are in column layout {theirs}; this armsweep reads and resumes layout {ours} only (`run --resume` refuses it too): rerun the study into a new folder, or read the folder with the armsweep that wrote it", path.display())]
    OtherSchema {
        path: PathBuf,
        theirs: u32,
        ours: u32,
    },
    #[error("{}: it counts {theirs} cases, but the study copy beside it ({STUDY_COPY_FILE}) has {ours}: the manifest or the copy was edited (`run --resume` refuses a manifest that does not count the study's cases)", path.display())]
    OtherTotal {
        path: PathBuf,
        theirs: u64,
        ours: u64,
    },
    #[error("these folders were run with different shard counts ({first} and {other}): they are not one study's shards")]
    MixedLayouts { first: u64, other: u64 },
    #[error("{}: {source}", dir.display())]
    Io {
        dir: PathBuf,
        source: std::io::Error,
    },
}

fn ranges(ids: &[u64]) -> Vec<(u64, u64)> {
    let mut out: Vec<(u64, u64)> = Vec::new();
    for &k in ids {
        match out.last_mut() {
            Some((_, b)) if *b + 1 == k => *b = k,
            _ => out.push((k, k)),
        }
    }
    out
}

/// Counts of `ok`, `diverged`, `error` from part `part`'s `status` column
/// alone, read as every reader reads a part ([`crate::results::scan`]).
fn status_counts(part: &PartFile) -> Result<[u64; 3], String> {
    let mut counts = [0u64; 3];
    for rows in decode(part, &["status".to_string()]).map_err(|e| match e {
        ScanError::Io { source, .. } => source.to_string(),
        ScanError::BadPart { why, .. } => why,
    })? {
        for i in 0..rows.len() {
            match rows.text(0, i) {
                Some("ok") => counts[0] += 1,
                Some("diverged") => counts[1] += 1,
                // A null status is no success.
                _ => counts[2] += 1,
            }
        }
    }
    Ok(counts)
}

/// Checks part `path` as chunk `k`: its identity against the study, then
/// (unless `quick`) its checksum and every page; its rows and status counts.
fn check_part(
    path: &Path,
    k: u64,
    manifest: &Manifest,
    filtered: bool,
    quick: bool,
) -> Result<(u64, [u64; 3]), String> {
    let footer = read_footer(path).map_err(|p| p.to_string())?;
    check_identity(
        &footer,
        &manifest.study_hash,
        k,
        manifest.chunk_size,
        manifest.total_cases,
        filtered,
    )
    .map_err(|p| p.to_string())?;
    let counts = if quick {
        status_counts(&PartFile::new(path.to_path_buf(), k, manifest, filtered))?
    } else {
        verify_data(path, &footer).map_err(|p| p.to_string())?
    };
    Ok((footer.rows, counts))
}

/// The manifests of every folder in `dirs`, each checked (layout, shard)
/// and of the results layout this armsweep resumes: a folder without one
/// is no results folder.
fn every_manifest(dirs: &[PathBuf]) -> Result<Vec<Manifest>, StatusError> {
    let mut manifests: Vec<Manifest> = Vec::new();
    for d in dirs {
        let found = read_checked_manifests(d)
            .map_err(|(path, why)| StatusError::BadManifest { path, why })?;
        if found.is_empty() {
            return Err(StatusError::NotResults { dir: d.clone() });
        }
        // What `run --resume` refuses, status does not call complete.
        if let Some(m) = found.iter().find(|m| m.schema_version != SCHEMA_VERSION) {
            return Err(StatusError::OtherSchema {
                path: d.join(m.shard.manifest_file()),
                theirs: m.schema_version,
                ours: SCHEMA_VERSION,
            });
        }
        manifests.extend(found);
    }
    Ok(manifests)
}

/// The state of the results folder `dir`, every part read in full.
pub fn folder_status(dir: &Path) -> Result<FolderStatus, StatusError> {
    folders_status(&[dir.to_path_buf()], false)
}

/// The state of one study's results spread over several folders (shards run
/// without a shared filesystem, each with its own `--out`), taken together.
/// Every name in the folders is checked: a part must prove it is its chunk
/// of this study (identity, row count) and, unless `quick`, match its
/// checksum and decode page by page; a chunk found twice, or a file readers
/// would take for data that is not a part, makes the folder incomplete.
pub fn folders_status(dirs: &[PathBuf], quick: bool) -> Result<FolderStatus, StatusError> {
    let manifests = every_manifest(dirs)?;
    let dir = &dirs[0];
    let first = manifests.first().ok_or_else(|| StatusError::NotResults {
        dir: dir.to_path_buf(),
    })?;
    if let Some(other) = manifests.iter().find(|m| m.study_hash != first.study_hash) {
        return Err(StatusError::Mixed {
            first: first.study_name.clone(),
            other: other.study_name.clone(),
        });
    }
    let (total, chunk) = (first.total_cases, first.chunk_size.max(1));
    let chunks = total.div_ceil(chunk);
    let copy = crate::input::read_text(&dir.join(STUDY_COPY_FILE), crate::input::MAX_STUDY_BYTES)
        .ok()
        .and_then(|t| crate::file::parse_copy(&dir.join(STUDY_COPY_FILE), &t).ok());
    // (A search round's folder holds a list of the study's cases, not all.)
    if let Some(ours) = copy
        .as_ref()
        .filter(|s| s.search.is_none())
        .and_then(|s| s.total())
    {
        if let Some(m) = manifests.iter().find(|m| m.total_cases != ours) {
            return Err(StatusError::OtherTotal {
                path: dir.join(m.shard.manifest_file()),
                theirs: m.total_cases,
                ours,
            });
        }
    }
    let filtered = copy.is_none_or(|s| !s.filters.is_empty());
    let count = first.shard.count;
    if let Some(m) = manifests.iter().find(|m| m.shard.count != count) {
        return Err(StatusError::MixedLayouts {
            first: count,
            other: m.shard.count,
        });
    }
    let mut newest = 0u64;
    let mut parts: BTreeMap<u64, (u64, [u64; 3])> = BTreeMap::new();
    // Where each chunk was found, to catch a chunk present twice.
    let mut seen: BTreeMap<u64, PathBuf> = BTreeMap::new();
    let mut invalid = Vec::new();
    for d in dirs {
        let io = |source| StatusError::Io {
            dir: d.clone(),
            source,
        };
        for (name, kind) in folder::list(d).map_err(io)? {
            let path = d.join(&name);
            let shown = if dirs.len() > 1 {
                path.display().to_string()
            } else {
                name.clone()
            };
            let modified = std::fs::metadata(&path)
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
                .map_or(0, |d| d.as_secs());
            match kind {
                Entry::Part(k) => {
                    newest = newest.max(modified);
                    if k >= chunks {
                        invalid.push((shown, format!("chunk {k} is beyond the study's {chunks} chunks")));
                        continue;
                    }
                    if let Some(other) = seen.get(&k) {
                        invalid.push((
                            shown,
                            format!("chunk {k} is also in {}: readers would see its cases twice", other.display()),
                        ));
                        parts.remove(&k);
                        continue;
                    }
                    seen.insert(k, path.clone());
                    match check_part(&path, k, first, filtered, quick) {
                        Ok(v) => {
                            parts.insert(k, v);
                        }
                        Err(why) => invalid.push((shown, why)),
                    }
                }
                Entry::PartLike | Entry::Foreign => invalid.push((
                    shown,
                    "is not a part armsweep wrote, and dataset readers would take it for data: delete it or move it aside".into(),
                )),
                Entry::Manifest | Entry::Temporary(_) => newest = newest.max(modified),
                Entry::StudyCopy | Entry::Lock | Entry::Hidden => {}
            }
        }
    }
    invalid.sort();
    let shards = (0..count)
        .map(|i| {
            let shard = Shard { index: i, count };
            let owned: Vec<u64> = (0..chunks).filter(|k| shard.owns(*k)).collect();
            let mut st = ShardStatus {
                shard: (count > 1).then_some(shard),
                chunks: owned.len() as u64,
                finished: manifests
                    .iter()
                    .any(|m| m.shard == shard && m.finished.is_some()),
                started: manifests.iter().any(|m| m.shard == shard),
                ..Default::default()
            };
            let mut missing = Vec::new();
            for k in owned {
                match parts.get(&k) {
                    Some((rows, [ok, dv, er])) => {
                        st.chunks_done += 1;
                        st.cases_done += rows;
                        st.ok += ok;
                        st.diverged += dv;
                        st.error += er;
                    }
                    None => missing.push(k),
                }
            }
            st.missing = ranges(&missing);
            st
        })
        .collect();
    Ok(FolderStatus {
        changed_inputs: changed_inputs(first),
        study_name: first.study_name.clone(),
        study_hash: first.study_hash.clone(),
        total_cases: total,
        chunk_size: chunk,
        chunks,
        shards,
        invalid,
        newest_activity: newest,
    })
}

/// The input files `manifest`'s run read whose bytes on disk differ from
/// those it read (or that can no longer be read), with what is wrong.
fn changed_inputs(manifest: &Manifest) -> Vec<(String, String)> {
    use crate::input::{read_bounded, MAX_CATALOG_BYTES, MAX_URDF_BYTES};
    manifest
        .input_hashes
        .iter()
        .filter_map(|(path, theirs)| {
            match read_bounded(Path::new(path), MAX_URDF_BYTES.max(MAX_CATALOG_BYTES)) {
                Ok(bytes) => {
                    let now = crate::input::fnv1a_hex(&bytes);
                    (now != *theirs).then(|| {
                        (
                            path.clone(),
                            format!("changed since the run read it (hash {theirs}, now {now})"),
                        )
                    })
                }
                Err(e) => Some((path.clone(), format!("can no longer be read: {e}"))),
            }
        })
        .collect()
}
