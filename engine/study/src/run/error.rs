//! Why a run could not start, or stopped: what is wrong, never which flag helps.

use std::path::PathBuf;

use crate::results::output::WriteError;

/// Why a run could not start (the input is to blame) or failed while working.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{} holds results of {} study `{their_name}` (hash {their_hash}, this file {our_hash}){}",
        dir.display(),
        if *same_name { "a different version of" } else { "another" },
        if *resume { "; they cannot be continued with a changed study file" } else { "" })]
    ForeignResults {
        dir: PathBuf,
        their_name: String,
        their_hash: String,
        our_hash: String,
        same_name: bool,
        resume: bool,
    },
    #[error("{} holds results of study `{name}` read with another version of {file} (hash {theirs}, now {ours}); they cannot be continued with a changed input file: restore the file, or run into a new folder", dir.display())]
    InputChanged {
        dir: PathBuf,
        name: String,
        file: String,
        theirs: String,
        ours: String,
    },
    #[error("{} already holds results of this study", dir.display())]
    AlreadyThere { dir: PathBuf },
    #[error("{} holds shards of a run split {theirs} ways; this run is {}, and chunks would be owned twice", dir.display(), if *ours == 1 { "not split".to_string() } else { format!("split {ours} ways") })]
    OtherShardCount {
        dir: PathBuf,
        theirs: u64,
        ours: u64,
    },
    #[error("starting {} afresh from one shard would delete the other shards' parts", dir.display())]
    ForceWithShard { dir: PathBuf },
    #[error("{} holds results in column layout {theirs}; this armsweep writes layout {ours}, and one folder cannot mix them", dir.display())]
    OtherSchema {
        dir: PathBuf,
        theirs: u32,
        ours: u32,
    },
    #[error("{} holds files armsweep did not write and no armsweep manifest ({}): armsweep writes only into empty folders or its own results; choose another folder", dir.display(), list_names(names))]
    NotEmpty { dir: PathBuf, names: Vec<String> },
    #[error("{} holds {} that {} not part of this study's results: {}; delete {} or move {} aside (nothing was changed)", dir.display(), if names.len() == 1 { "a file" } else { "files" }, if names.len() == 1 { "is" } else { "are" }, list_names(names), if names.len() == 1 { "it" } else { "them" }, if names.len() == 1 { "it" } else { "them" })]
    ForeignFiles { dir: PathBuf, names: Vec<String> },
    #[error("{} {why}; delete it (its cases run again when resumed) or move it aside (nothing was changed)", path.display())]
    BadPart { path: PathBuf, why: String },
    #[error("{}: {why}; restore it, or start the folder afresh", path.display())]
    BadManifest { path: PathBuf, why: String },
    #[error("{} is in use by {what}{}: wait for it to finish, or stop it first", dir.display(), holder.map(|p| format!(" (pid {p})")).unwrap_or_default())]
    Locked {
        dir: PathBuf,
        what: String,
        holder: Option<u32>,
    },
    #[error("{why} (nothing was changed)")]
    BadLock { why: String },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error(transparent)]
    Write(#[from] WriteError),
    #[error("{}: cannot read the part back: {source}; delete it (its cases run again when resumed)", path.display())]
    PartUnreadable {
        path: PathBuf,
        source: parquet::errors::ParquetError,
    },
    #[error("{}: {why}; the round's parts do not match the search: delete the round folder (it runs again when resumed)", dir.display())]
    RoundMismatch { dir: PathBuf, why: String },
    #[error("{}: the search still has {pending} case(s) to evaluate after its {rounds} rounds (the coarse one and one per halving); this is a defect in armsweep, please report it with the study file", dir.display())]
    SearchUnbounded {
        dir: PathBuf,
        rounds: u32,
        pending: u64,
    },
    #[error("the search's coarse round alone has {cases} cases (cells × initial), more than the {most} a round of one shard may hold in memory: use fewer cells or a smaller `initial`, or shard the search (`--shard I/N`)")]
    SearchTooLarge { cases: u64, most: u64 },
    #[error("cannot start {threads} worker threads: {source}")]
    Threads {
        threads: usize,
        source: rayon::ThreadPoolBuildError,
    },
}

impl RunError {
    /// Whether the user's input is to blame (a folder that cannot be used as
    /// asked), rather than a failure while working.
    pub fn is_input(&self) -> bool {
        matches!(
            self,
            RunError::ForeignResults { .. }
                | RunError::InputChanged { .. }
                | RunError::AlreadyThere { .. }
                | RunError::NotEmpty { .. }
                | RunError::OtherSchema { .. }
                | RunError::OtherShardCount { .. }
                | RunError::ForceWithShard { .. }
                | RunError::ForeignFiles { .. }
                | RunError::BadPart { .. }
                | RunError::BadManifest { .. }
                | RunError::Locked { .. }
                | RunError::BadLock { .. }
                | RunError::RoundMismatch { .. }
                | RunError::SearchTooLarge { .. }
        )
    }
}

/// Up to 8 names, then how many more.
fn list_names(names: &[String]) -> String {
    let shown: Vec<&str> = names.iter().take(8).map(|s| s.as_str()).collect();
    if names.len() > 8 {
        format!("{} and {} more", shown.join(", "), names.len() - 8)
    } else {
        shown.join(", ")
    }
}
