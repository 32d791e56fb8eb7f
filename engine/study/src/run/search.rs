//! Running a `[search]` round by round (docs/paper.md, "Band search").
//!
//! A search's folder holds one ordinary results folder per round,
//! `DIR/round-RR/` (for a shard, `DIR/shard-IIII-of-NNNN/round-RR/`), each
//! run, locked, resumed and checked exactly as a grid's folder is. Round 0 is
//! the coarse points of every cell; round r + 1 is the midpoint of every
//! bracket whose two ends' outcomes differ in the rounds before it, read back
//! from their Parquet parts. A round is recomputed from complete rounds only,
//! so a search interrupted anywhere resumes without repeating a finished
//! case. A shard owns whole cells (cell `c` is shard `c mod N`'s) and runs
//! their searches to the end alone, so the shards' union is a single run's
//! rows. `_search.json` beside the rounds records a finished search.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::results::rows::{Cell, Rows};
use crate::results::scan::{scan, PartFile, ScanError, ScanOr};

use super::folder::{classify, Entry};
use super::{read_manifests, run_cases, Cases, Progress, RunError, RunOptions, RunSummary};
use crate::file::{CaseValues, CellValue, Criterion, Outcome, Study};
use crate::results::output::{write_atomically, WriteError};
use crate::results::{now, Shard};

/// The record of a finished search, beside its rounds.
pub const SEARCH_FILE: &str = "_search.json";

/// What `_search.json` holds.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct SearchRecord {
    pub study_name: String,
    pub study_hash: String,
    pub shard: Shard,
    /// Rounds run (the coarse one included).
    pub rounds: u32,
    /// Cases evaluated over all rounds.
    pub cases: u64,
    /// When the search finished [s since the Unix epoch].
    pub finished: u64,
}

/// The folder of round `r`: `round-RR`.
pub fn round_name(r: u32) -> String {
    format!("round-{r:02}")
}

/// The round number of a folder name `round-RR`.
fn parse_round(name: &str) -> Option<u32> {
    let digits = name.strip_prefix("round-")?;
    let r: u32 = digits
        .bytes()
        .all(|b| b.is_ascii_digit())
        .then(|| digits.parse().ok())
        .flatten()?;
    // Only the name armsweep writes: `round-003` beside `round-03` is a copy.
    (round_name(r) == name).then_some(r)
}

/// The folder a shard's search lives in: `dir` for a whole run,
/// `dir/shard-IIII-of-NNNN` for a shard.
pub fn search_root(dir: &Path, shard: Shard) -> PathBuf {
    if shard.count == 1 {
        dir.to_path_buf()
    } else {
        dir.join(format!("shard-{:04}-of-{:04}", shard.index, shard.count))
    }
}

/// The shard a folder name `shard-IIII-of-NNNN` names.
fn parse_shard(name: &str) -> Option<Shard> {
    let rest = name.strip_prefix("shard-")?;
    let (i, n) = rest.split_once("-of-")?;
    let (index, count) = (i.parse().ok()?, n.parse().ok()?);
    (index < count).then_some(Shard { index, count })
}

/// Every search root under `dir`: `dir` itself when it holds rounds, and
/// each `shard-*` folder; with the shard each belongs to.
pub fn search_roots(dir: &Path) -> Vec<(Shard, PathBuf)> {
    let mut out = Vec::new();
    if !rounds_in(dir).is_empty() || dir.join(SEARCH_FILE).exists() {
        out.push((Shard::WHOLE, dir.to_path_buf()));
    }
    let mut shards = subfolders(dir, parse_shard);
    shards.sort_by_key(|(s, _)| (s.count, s.index));
    out.extend(shards);
    out
}

/// The round folders of one search root, by round.
pub fn rounds_in(root: &Path) -> Vec<(u32, PathBuf)> {
    let mut out = subfolders(root, parse_round);
    out.sort();
    out
}

/// The folders directly in `dir` whose names `parse` reads, with what it
/// read (unordered; an unreadable `dir` has none).
fn subfolders<K>(dir: &Path, parse: impl Fn(&str) -> Option<K>) -> Vec<(K, PathBuf)> {
    std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        // A symbolic link to a folder is none of armsweep's (the file type
        // of the entry itself, not of what it points to).
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .filter_map(|e| parse(&e.file_name().to_string_lossy()).map(|k| (k, e.path())))
        .collect()
}

/// Every round folder of a search folder (all shards'), in order: the
/// ordinary results folders whose parts are the search's rows. Empty for a
/// folder that is not a search's.
pub fn search_round_folders(dir: &Path) -> Vec<PathBuf> {
    search_roots(dir)
        .into_iter()
        .flat_map(|(_, root)| rounds_in(&root).into_iter().map(|(_, p)| p))
        .collect()
}

/// The finished-search record of a root, if the search there finished.
pub fn search_record(root: &Path) -> Option<SearchRecord> {
    let text =
        crate::input::read_text(&root.join(SEARCH_FILE), crate::input::MAX_RECORD_BYTES).ok()?;
    serde_json::from_str(&text).ok()
}

/// Runs `study`'s search into `opts.out_dir` (this shard's cells).
pub(super) fn run_search(
    study: &Study,
    opts: &RunOptions,
    progress: &dyn Progress,
) -> Result<RunSummary, RunError> {
    let search = study.search.as_ref().expect("a search study");
    let dir = &opts.out_dir;
    let io = |path: &Path, e: std::io::Error| RunError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    // A grid's results in the folder (a search never writes a manifest
    // there), or another split of the search.
    if let Some(m) = read_manifests(dir).into_iter().next() {
        return Err(RunError::ForeignResults {
            dir: dir.clone(),
            same_name: m.study_name == study.name,
            their_name: m.study_name,
            their_hash: m.study_hash,
            our_hash: study.hash.clone(),
            resume: opts.resume,
        });
    }
    if let Some((theirs, _)) = search_roots(dir)
        .into_iter()
        .find(|(s, _)| s.count != opts.shard.count)
    {
        return Err(RunError::OtherShardCount {
            dir: dir.clone(),
            theirs: theirs.count,
            ours: opts.shard.count,
        });
    }
    // Another study's (or version's) rounds are named as such, not as
    // "already there"; `--force` replaces them.
    if !opts.force {
        check_other_rounds(study, dir, opts.resume)?;
    }
    let root = search_root(dir, opts.shard);
    std::fs::create_dir_all(&root).map_err(|e| io(&root, e))?;
    let existing = rounds_in(&root);
    if opts.force {
        if opts.shard.count > 1 {
            return Err(RunError::ForceWithShard { dir: dir.clone() });
        }
        remove_rounds(&root, &existing)?;
    } else if !opts.resume && (!existing.is_empty() || root.join(SEARCH_FILE).exists()) {
        return Err(RunError::AlreadyThere { dir: dir.clone() });
    }

    // (A shard holds the coarse points of its own cells only.)
    let coarse = study
        .cells()
        .div_ceil(opts.shard.count)
        .saturating_mul(search.grid.initial);
    if coarse > MAX_ROUND_CASES {
        return Err(RunError::SearchTooLarge {
            cases: coarse,
            most: MAX_ROUND_CASES,
        });
    }
    let points = search.grid.points().expect("checked when loaded");
    let mut evaluated: BTreeMap<u64, Vec<(u64, Seen)>> = BTreeMap::new();
    let mut ids = study.search_coarse_round(|c| opts.shard.owns(c));
    let mut total = empty_summary();
    let mut round = 0u32;
    let mut cases = 0u64;
    let started = std::time::Instant::now();
    while !ids.is_empty() {
        // The coarse round and one per halving: bisection cannot ask for
        // more, so a round beyond them is a defect, not a longer search.
        if round > search.grid.rounds() {
            return Err(RunError::SearchUnbounded {
                dir: root.clone(),
                rounds: search.grid.rounds() + 1,
                pending: ids.len() as u64,
            });
        }
        let folder = root.join(round_name(round));
        // Every round, finished or not, is opened as a resumed grid folder
        // is: its manifests and every part checked against this study
        // (an edited study is refused at any round), and a chunk whose part
        // was deleted run again, so the round ends with each case once.
        let round_opts = RunOptions {
            out_dir: folder.clone(),
            threads: opts.threads,
            resume: true,
            force: false,
            calibrate: opts.calibrate && round == 0,
            shard: Shard::WHOLE,
            stop: opts.stop.clone(),
        };
        let s = run_cases(study, Cases::List(&ids), Some(round), &round_opts, progress)?;
        add(&mut total, &s);
        if s.interrupted {
            total.interrupted = true;
            total.wall = started.elapsed();
            return Ok(total);
        }
        cases += ids.len() as u64;
        for (id, seen) in round_outcomes(study, &folder, &ids, &search.criterion)? {
            evaluated
                .entry(id / points)
                .or_default()
                .push((id % points, seen));
        }
        ids = evaluated
            .iter()
            .flat_map(|(cell, seen)| {
                search
                    .grid
                    .refine(seen)
                    .into_iter()
                    .map(|j| study.search_case_id(*cell, j))
            })
            .collect();
        round += 1;
    }
    let record = SearchRecord {
        study_name: study.name.clone(),
        study_hash: study.hash.clone(),
        shard: opts.shard,
        rounds: round,
        cases,
        finished: now(),
    };
    let path = root.join(SEARCH_FILE);
    let text = serde_json::to_string_pretty(&record).expect("plain data");
    write_atomically(&path, |f| {
        use std::io::Write;
        f.write_all(text.as_bytes())
            .map_err(|e| WriteError::io(&path, e))
    })?;
    total.owned_chunks = total.owned_chunks.max(1);
    total.wall = started.elapsed();
    Ok(total)
}

/// The most cases one round of a search holds: its case ids and outcomes
/// are held in memory (8 bytes and about 40 bytes a case).
pub const MAX_ROUND_CASES: u64 = 1 << 27;

/// What a search learnt of one fine-grid point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Seen {
    /// It ran: its outcome under the study's criterion.
    Ran(Outcome),
    /// A `where` filter removes it: no row. An outcome of its own, so
    /// bisection brackets where the excluded points begin and end as it
    /// brackets a band's edge, and never asks for such a point again.
    Excluded,
}

/// The outcome of every case of round `ids` from its complete folder: a
/// row's outcome, or [`Seen::Excluded`] for an id the study's `where`
/// filters remove. A row that is not one of `ids`, an id twice, or an id
/// that should have a row and has none is refused.
fn round_outcomes(
    study: &Study,
    folder: &Path,
    ids: &[u64],
    criterion: &Criterion,
) -> Result<Vec<(u64, Seen)>, RunError> {
    let wanted: std::collections::HashSet<u64> = ids.iter().copied().collect();
    let mut seen: BTreeMap<u64, Seen> = BTreeMap::new();
    let mismatch = |why: String| RunError::RoundMismatch {
        dir: folder.to_path_buf(),
        why,
    };
    for (id, outcome) in read_outcomes(folder, criterion)? {
        if !wanted.contains(&id) {
            return Err(mismatch(format!(
                "it holds case {id}, which this round does not evaluate"
            )));
        }
        if seen.insert(id, Seen::Ran(outcome)).is_some() {
            return Err(mismatch(format!("it holds case {id} twice")));
        }
    }
    for &id in ids {
        if seen.contains_key(&id) {
            continue;
        }
        match study.case(id) {
            Ok(None) => {
                seen.insert(id, Seen::Excluded);
            }
            _ => return Err(mismatch(format!("case {id} has no row"))),
        }
    }
    Ok(seen.into_iter().collect())
}

/// Refuses a search folder any of whose shards' rounds or records (this
/// shard's and every other's) belong to another study or another version
/// of this one: a shard of an edited study must not join the others.
fn check_other_rounds(study: &Study, dir: &Path, resume: bool) -> Result<(), RunError> {
    let foreign = |at: &Path, name: String, hash: String| RunError::ForeignResults {
        dir: at.to_path_buf(),
        same_name: name == study.name,
        their_name: name,
        their_hash: hash,
        our_hash: study.hash.clone(),
        resume,
    };
    for (_, root) in search_roots(dir) {
        for (_, folder) in rounds_in(&root) {
            let manifests = read_manifests(&folder);
            if let Some(m) = manifests.into_iter().find(|m| m.study_hash != study.hash) {
                if let Some((file, theirs, ours)) = super::prepare::changed_input(&m, study) {
                    return Err(RunError::InputChanged {
                        dir: folder,
                        name: study.name.clone(),
                        file,
                        theirs,
                        ours,
                    });
                }
                return Err(foreign(&folder, m.study_name, m.study_hash));
            }
        }
        if let Some(r) = search_record(&root).filter(|r| r.study_hash != study.hash) {
            return Err(foreign(&root, r.study_name, r.study_hash));
        }
    }
    Ok(())
}

/// Removes rounds armsweep wrote (for `--force`), refusing a folder that
/// holds anything else.
fn remove_rounds(root: &Path, rounds: &[(u32, PathBuf)]) -> Result<(), RunError> {
    let io = |path: &Path, e: std::io::Error| RunError::Io {
        path: path.to_path_buf(),
        source: e,
    };
    for (_, folder) in rounds {
        let entries = super::folder::list(folder).map_err(|e| io(folder, e))?;
        let foreign: Vec<String> = entries
            .iter()
            .filter(|(_, e)| matches!(e, Entry::Foreign | Entry::PartLike))
            .map(|(n, _)| n.clone())
            .collect();
        if !foreign.is_empty() {
            return Err(RunError::ForeignFiles {
                dir: folder.clone(),
                names: foreign,
            });
        }
    }
    for (_, folder) in rounds {
        for (name, _) in super::folder::list(folder).map_err(|e| io(folder, e))? {
            if !matches!(classify(&name), Entry::Foreign | Entry::PartLike) {
                std::fs::remove_file(folder.join(&name)).map_err(|e| io(folder, e))?;
            }
        }
        std::fs::remove_dir(folder).map_err(|e| io(folder, e))?;
    }
    let record = root.join(SEARCH_FILE);
    if record.exists() {
        std::fs::remove_file(&record).map_err(|e| io(&record, e))?;
    }
    Ok(())
}

fn empty_summary() -> RunSummary {
    RunSummary {
        rows: 0,
        owned_chunks: 0,
        total_chunks: 0,
        ran: 0,
        skipped_done: 0,
        counts: Default::default(),
        amplifying: 0,
        undersampled: 0,
        interrupted: false,
        wall: Default::default(),
    }
}

fn add(total: &mut RunSummary, s: &RunSummary) {
    total.rows += s.rows;
    total.owned_chunks += s.owned_chunks;
    total.total_chunks += s.total_chunks;
    total.ran += s.ran;
    total.skipped_done += s.skipped_done;
    total.counts.ok += s.counts.ok;
    total.counts.diverged += s.counts.diverged;
    total.counts.error += s.counts.error;
    total.amplifying += s.amplifying;
    total.undersampled += s.undersampled;
}

/// Every case of a complete round folder with its outcome under
/// `criterion`, read back from the parts (the rule `match` applies), each
/// part checked against the round's manifest as it is read
/// ([`crate::results::scan`]: only the columns the rule reads).
pub fn read_outcomes(
    folder: &Path,
    criterion: &Criterion,
) -> Result<Vec<(u64, Outcome)>, RunError> {
    let manifest = read_manifests(folder)
        .into_iter()
        .next()
        .ok_or_else(|| RunError::BadPart {
            path: folder.to_path_buf(),
            why: "the round has no readable manifest".into(),
        })?;
    let mut parts: Vec<PartFile> = super::folder::list(folder)
        .map_err(|source| RunError::Io {
            path: folder.to_path_buf(),
            source,
        })?
        .into_iter()
        .filter_map(|(n, e)| match e {
            // Rows may be fewer than the chunk's cases where `where` drops some.
            Entry::Part(k) => Some(PartFile::new(folder.join(n), k, &manifest, true)),
            _ => None,
        })
        .collect();
    let unreadable = |e: ScanError| match e {
        ScanError::Io { path, source } => RunError::Io { path, source },
        ScanError::BadPart { path, why } => RunError::BadPart {
            path,
            why: format!("cannot be read back for the search's next round: {why}"),
        },
    };
    for p in &mut parts {
        p.read_footer().map_err(unreadable)?;
    }
    let mut names: Vec<String> = ["case_id", "status", "saturated_periods"]
        .map(String::from)
        .to_vec();
    for c in criterion.columns() {
        if !names.contains(&c) {
            names.push(c);
        }
    }
    let metric = names
        .iter()
        .position(|n| *n == criterion.metric)
        .expect("the metric is one of the names");
    let mut out = Vec::new();
    scan(&parts, &names, |rows: &Rows| -> Result<(), RunError> {
        for i in 0..rows.len() {
            let value = |c: &str| -> CellValue<'_> {
                names
                    .iter()
                    .position(|n| n == c)
                    .map_or(CellValue::Null, |k| CellValue::from(rows.get(k, i)))
            };
            let outcome = criterion
                .classify(&CaseValues {
                    status: rows.text(1, i),
                    metric: rows.num(metric, i),
                    saturated: rows.num(2, i),
                    value: &value,
                })
                .map_err(|e| RunError::BadPart {
                    path: folder.to_path_buf(),
                    why: format!("cannot be read back for the search's next round: {e}"),
                })?;
            let Cell::Int(id) = rows.get(0, i) else {
                return Err(RunError::BadPart {
                    path: folder.to_path_buf(),
                    why: "cannot be read back for the search's next round: a row without a case_id"
                        .into(),
                });
            };
            out.push((id as u64, outcome));
        }
        Ok(())
    })
    .map_err(|e| match e {
        ScanOr::Scan(e) => unreadable(e),
        ScanOr::Other(e) => e,
    })?;
    Ok(out)
}

/// One round of a search root in `armsweep status`.
#[derive(Clone, Debug, PartialEq)]
pub struct RoundStatus {
    pub round: u32,
    /// The round's folder, checked as any results folder is.
    pub status: crate::run::status::FolderStatus,
}

/// One shard's search (the whole run's for a single machine).
#[derive(Clone, Debug, PartialEq)]
pub struct SearchRootStatus {
    pub shard: Shard,
    pub rounds: Vec<RoundStatus>,
    /// `_search.json` is there: every edge of the shard's cells is bracketed.
    pub finished: bool,
}

/// A search folder's state: every shard root found and each of its rounds.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchStatus {
    pub study_name: String,
    /// The shards the search was split into (1 for a whole run).
    pub shards: u64,
    pub roots: Vec<SearchRootStatus>,
    /// Files that the documented reader glob `DIR/**/part-*.parquet` would
    /// read but that are no checked part of a round (a copy of a round, a
    /// part under `_old/` or at the top), with why: each makes the folder
    /// incomplete, since readers would see its rows beside the search's.
    pub strays: Vec<(String, String)>,
}

impl SearchStatus {
    /// Every shard's search finished, every round folder complete, and no
    /// stray part anywhere a reader's glob would find it.
    pub fn complete(&self) -> bool {
        self.strays.is_empty()
            && self.roots.len() as u64 == self.shards
            && self
                .roots
                .iter()
                .all(|r| r.finished && r.rounds.iter().all(|x| x.status.complete()))
    }
}

/// The state of a search folder (`None` when `dir` is not one); each round
/// folder is checked part by part as [`crate::folders_status`] checks one.
pub fn search_status(
    dir: &Path,
    quick: bool,
) -> Option<Result<SearchStatus, crate::run::status::StatusError>> {
    let roots = search_roots(dir);
    if roots.is_empty() || !read_manifests(dir).is_empty() {
        return None;
    }
    let shards = roots[0].0.count;
    let mut out = SearchStatus {
        study_name: String::new(),
        shards,
        roots: Vec::new(),
        strays: Vec::new(),
    };
    let mut checked: std::collections::HashSet<PathBuf> = Default::default();
    let mut hash: Option<(String, String)> = None;
    for (shard, root) in roots {
        let mut rounds = Vec::new();
        let record = search_record(&root);
        for (round, folder) in rounds_in(&root) {
            // Rounds run 0, 1, 2, … up to the record's count: a round after a
            // gap, or beyond a finished search's last, is no round of it
            // (its parts are stray).
            let expected = rounds.len() as u32;
            if round != expected || record.as_ref().is_some_and(|r| round >= r.rounds) {
                continue;
            }
            for (name, kind) in super::folder::list(&folder).unwrap_or_default() {
                if matches!(kind, Entry::Part(_)) {
                    checked.insert(folder.join(name));
                }
            }
            match crate::run::status::folders_status(&[folder], quick) {
                Ok(status) => {
                    out.study_name.clone_from(&status.study_name);
                    // Every round of every shard is one version of one study.
                    match &hash {
                        Some((h, name)) if *h != status.study_hash => {
                            return Some(Err(crate::run::status::StatusError::Mixed {
                                first: name.clone(),
                                other: format!("{} in {}", status.study_name, round_name(round)),
                            }))
                        }
                        Some(_) => {}
                        None => hash = Some((status.study_hash.clone(), status.study_name.clone())),
                    }
                    rounds.push(RoundStatus { round, status });
                }
                // A round folder made but not yet started holds no manifest.
                Err(crate::run::status::StatusError::NotResults { .. }) => {}
                Err(e) => return Some(Err(e)),
            }
        }
        // Finished: the record is this study's, and the rounds and cases it
        // counts are all there.
        let cases: u64 = rounds.iter().map(|r| r.status.total_cases).sum();
        let finished = record.is_some_and(|r| {
            hash.as_ref().is_none_or(|(h, _)| *h == r.study_hash)
                && r.rounds as usize == rounds.len()
                && r.cases == cases
        });
        out.roots.push(SearchRootStatus {
            shard,
            rounds,
            finished,
        });
    }
    out.strays = stray_parts(dir, &checked);
    Some(Ok(out))
}

/// Deepest folder level [`stray_parts`] descends to; deeper folders are
/// reported rather than read.
const MAX_WALK_DEPTH: usize = 16;

/// Every file under `dir` (at any depth, hidden and `_` folders included,
/// symbolic links reported and not followed) that the glob
/// `DIR/**/part-*.parquet` would read and that is not in `checked`, with why.
fn stray_parts(dir: &Path, checked: &std::collections::HashSet<PathBuf>) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), 0usize)];
    while let Some((folder, depth)) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&folder) else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            let shown = path
                .strip_prefix(dir)
                .unwrap_or(&path)
                .display()
                .to_string();
            let Ok(meta) = std::fs::symlink_metadata(&path) else {
                continue;
            };
            let name = e.file_name().to_string_lossy().into_owned();
            let globbed = name.starts_with("part-") && name.ends_with(".parquet");
            if meta.file_type().is_symlink() && path.is_dir() {
                out.push((shown, "is a symbolic link, which a reader's glob follows: its rows would be read beside the search's; remove the link".into()));
            } else if meta.is_dir() {
                if depth + 1 >= MAX_WALK_DEPTH {
                    out.push((shown, format!("is a folder {MAX_WALK_DEPTH} levels deep, below which status does not look: move it out of the results folder")));
                } else {
                    stack.push((path, depth + 1));
                }
            } else if globbed && !checked.contains(&path) {
                out.push((shown, "is read by the glob `DIR/**/part-*.parquet` but is no part of a round of this search (a copy, or a file put there): readers would see its rows twice or another study's; delete it or move it out of the results folder".into()));
            }
        }
    }
    out.sort();
    out
}
