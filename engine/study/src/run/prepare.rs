//! The results folder before any work: locked, every name and manifest
//! checked, this shard's temporaries cleaned, the chunks already done.

use super::{chunk_size, RunError, RunOptions};
use std::collections::BTreeSet;
use std::io::Write;
use std::path::Path;

use crate::file::Study;
use crate::results::output::{write_atomically, TemporaryName, WriteError};
use crate::results::part::{check_identity, read_footer, verify_data, PartProblem};
use crate::results::{is_manifest_file, Manifest, SCHEMA_VERSION};
use crate::run::folder::{self, classify, Entry, FolderLock, LockError};

/// The manifests in `dir` (a whole run's and every shard's).
pub fn read_manifests(dir: &Path) -> Vec<Manifest> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        let mut names: Vec<String> = entries
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| is_manifest_file(n))
            .collect();
        names.sort();
        for n in names {
            if let Some(m) =
                crate::input::read_text(&dir.join(&n), crate::input::MAX_MANIFEST_BYTES)
                    .ok()
                    .and_then(|t| serde_json::from_str::<Manifest>(&t).ok())
            {
                out.push(m);
            }
        }
    }
    out
}

/// Prepares the output folder, before any work: locks it for this shard,
/// checks every manifest and every name in it, refuses another study's
/// results, another layout and anything that is not a valid part of this
/// study (naming it), cleans this shard's temporaries, and returns the chunk
/// size, this shard's chunks already done and the lock.
pub(super) fn prepare(
    study: &Study,
    opts: &RunOptions,
    total: u64,
) -> Result<(u64, BTreeSet<u64>, FolderLock), RunError> {
    let dir = &opts.out_dir;
    let io = |e: std::io::Error| RunError::Io {
        path: dir.clone(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(io)?;
    let lock = folder::lock(dir, opts.shard).map_err(|e| match e {
        LockError::Held { holder, what } => RunError::Locked {
            dir: dir.clone(),
            what,
            holder,
        },
        LockError::Refused(why) => RunError::BadLock { why },
        LockError::Io(e) => io(e),
    })?;
    let chunk = chunk_size(total);
    let total_chunks = total.div_ceil(chunk);
    let entries = folder::list(dir).map_err(io)?;
    let manifests = folder::read_checked_manifests(dir)
        .map_err(|(path, why)| RunError::BadManifest { path, why })?;
    let foreign: Vec<String> = entries
        .iter()
        .filter(|(_, e)| matches!(e, Entry::Foreign | Entry::PartLike))
        .map(|(n, _)| n.clone())
        .collect();
    if opts.force {
        if opts.shard.count > 1 {
            return Err(RunError::ForceWithShard { dir: dir.clone() });
        }
        // Only what armsweep wrote is removed, and only once all of it is known to be.
        if !foreign.is_empty() {
            return Err(RunError::ForeignFiles {
                dir: dir.clone(),
                names: foreign,
            });
        }
        for (name, kind) in &entries {
            if let Entry::Part(_) = kind {
                let theirs = matches!(read_footer(&dir.join(name)), Err(PartProblem::NoIdentity));
                if theirs && manifests.is_empty() {
                    return Err(RunError::ForeignFiles {
                        dir: dir.clone(),
                        names: vec![name.clone()],
                    });
                }
            }
        }
        for (name, kind) in &entries {
            if matches!(
                kind,
                Entry::Part(_) | Entry::Temporary(_) | Entry::Manifest | Entry::StudyCopy
            ) {
                std::fs::remove_file(dir.join(name)).map_err(io)?;
            }
        }
        return Ok((chunk, BTreeSet::new(), lock));
    }
    check_earlier_runs(study, opts, total, &entries, &manifests, foreign)?;
    let mut owned_parts = Vec::new();
    for (name, kind) in &entries {
        let path = dir.join(name);
        match *kind {
            // Only this shard's temporaries: another shard may be writing its own.
            // (This shard's lock is held: a temporary of its own is a dead run's.)
            Entry::Temporary(Some(k)) if opts.shard.owns(k) => {
                std::fs::remove_file(&path).map_err(io)?
            }
            Entry::Part(k) if k >= total_chunks => {
                return Err(RunError::BadPart {
                    path,
                    why: format!("is chunk {k}, beyond this study's {total_chunks} chunks"),
                })
            }
            Entry::Part(k) if opts.shard.owns(k) => owned_parts.push((k, path)),
            _ => {}
        }
    }
    let done = check_parts(study, &owned_parts, chunk, total)?;
    Ok((chunk, done, lock))
}

/// Checks what earlier runs left in `dir` (its `entries`, `manifests`
/// and the names readers would take for data, `foreign`) before a run of
/// `study` without `--force`: a folder without manifests holds no data; one
/// with manifests holds this very study, in this layout and split, and
/// is resumed only with `--resume`.
fn check_earlier_runs(
    study: &Study,
    opts: &RunOptions,
    total: u64,
    entries: &[(String, Entry)],
    manifests: &[Manifest],
    foreign: Vec<String>,
) -> Result<(), RunError> {
    let dir = &opts.out_dir;
    if manifests.is_empty() {
        // A folder armsweep has not written results into: it may hold side
        // files only (`_slurm/` from `armsweep slurm`, locks), whatever `--resume` says.
        let data: Vec<String> = entries
            .iter()
            .filter(|(_, e)| {
                matches!(
                    e,
                    Entry::Foreign | Entry::PartLike | Entry::Part(_) | Entry::StudyCopy
                )
            })
            .map(|(n, _)| n.clone())
            .collect();
        if !data.is_empty() {
            return Err(RunError::NotEmpty {
                dir: dir.clone(),
                names: data,
            });
        }
    } else {
        if let Some(m) = manifests.iter().find(|m| m.study_hash != study.hash) {
            if let Some((file, theirs, ours)) = changed_input(m, study) {
                return Err(RunError::InputChanged {
                    dir: dir.clone(),
                    name: study.name.clone(),
                    file,
                    theirs,
                    ours,
                });
            }
            return Err(RunError::ForeignResults {
                dir: dir.clone(),
                same_name: m.study_name == study.name,
                their_name: m.study_name.clone(),
                their_hash: m.study_hash.clone(),
                our_hash: study.hash.clone(),
                resume: opts.resume,
            });
        }
        if let Some(m) = manifests
            .iter()
            .find(|m| m.schema_version != SCHEMA_VERSION)
        {
            return Err(RunError::OtherSchema {
                dir: dir.clone(),
                theirs: m.schema_version,
                ours: SCHEMA_VERSION,
            });
        }
        if let Some(m) = manifests.iter().find(|m| m.shard.count != opts.shard.count) {
            return Err(RunError::OtherShardCount {
                dir: dir.clone(),
                theirs: m.shard.count,
                ours: opts.shard.count,
            });
        }
        if let Some(m) = manifests.iter().find(|m| m.total_cases != total) {
            return Err(RunError::BadManifest {
                path: dir.join(m.shard.manifest_file()),
                why: format!(
                    "it counts {} cases, but this study has {total}: the manifest was edited",
                    m.total_cases
                ),
            });
        }
        // This shard's own earlier run (or, for a whole run, any run).
        let ours = manifests.iter().any(|e| e.shard == opts.shard);
        if !opts.resume && (ours || opts.shard.count == 1) {
            return Err(RunError::AlreadyThere { dir: dir.clone() });
        }
        if !foreign.is_empty() {
            return Err(RunError::ForeignFiles {
                dir: dir.clone(),
                names: foreign,
            });
        }
    }
    Ok(())
}

/// The first input file that `manifest`'s run read with other bytes than
/// `study` was: (path, the run's hash, this study's).
pub(crate) fn changed_input(
    manifest: &Manifest,
    study: &Study,
) -> Option<(String, String, String)> {
    manifest.input_hashes.iter().find_map(|(path, theirs)| {
        let (_, ours) = study.inputs.iter().find(|(p, _)| p == path)?;
        (ours != theirs).then(|| (path.clone(), theirs.clone(), ours.clone()))
    })
}

/// Checks every part this run would keep as `status` checks it (identity,
/// row count, checksum, every page decoded), in parallel, and returns their
/// chunks; the first bad part (by name) is the error.
fn check_parts(
    study: &Study,
    parts: &[(u64, std::path::PathBuf)],
    chunk: u64,
    total: u64,
) -> Result<BTreeSet<u64>, RunError> {
    use rayon::prelude::*;
    let filtered = !study.filters.is_empty();
    let checked: Vec<Result<u64, RunError>> = parts
        .par_iter()
        .map(|(k, path)| {
            let bad = |p: PartProblem| RunError::BadPart {
                path: path.clone(),
                why: p.to_string(),
            };
            let footer = read_footer(path).map_err(bad)?;
            check_identity(&footer, &study.hash, *k, chunk, total, filtered).map_err(bad)?;
            verify_data(path, &footer).map_err(bad)?;
            Ok(*k)
        })
        .collect();
    checked.into_iter().collect()
}

/// Removes this process's temporary part files from `dir` (chunks abandoned
/// when a grace period ran out): parts are written under a [`TemporaryName`]
/// carrying this process's id, then renamed.
pub fn remove_own_temporaries(dir: &Path) {
    let me = std::process::id();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let own = TemporaryName::parse(&name).is_some_and(|t| t.pid == me);
            if own && matches!(classify(&name), Entry::Temporary(_)) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

pub(super) fn write_manifest(dir: &Path, m: &Manifest) -> Result<(), WriteError> {
    let path = dir.join(m.shard.manifest_file());
    let text = serde_json::to_string_pretty(m).expect("a manifest is plain data");
    write_atomically(&path, |f| {
        f.write_all(text.as_bytes())
            .map_err(|e| WriteError::io(&path, e))
    })
}
