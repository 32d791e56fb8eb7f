//! `_manifest.json`: what a results folder holds and where it came from.
//!
//! The side files of a results folder start with `_` (`_manifest.json`,
//! `_study.toml`) so that pyarrow, pandas and other dataset readers skip them
//! and read the folder itself as one table.

/// The manifest's file name inside a results folder.
pub const MANIFEST_FILE: &str = "_manifest.json";
/// The copy of the study file inside a results folder.
pub const STUDY_COPY_FILE: &str = "_study.toml";

use serde::{Deserialize, Serialize};

/// Which share of a study's chunks a run takes: chunk k belongs to shard
/// `k mod count`. A single-machine run is shard 0 of 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl Shard {
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Whether chunk `k` is this shard's.
    pub fn owns(&self, k: u64) -> bool {
        k % self.count == self.index
    }

    /// The manifest's file name: `_manifest.json` for a whole run,
    /// `_manifest.shard-IIII-of-NNNN.json` for a shard (so that concurrent
    /// shards never write the same file).
    pub fn manifest_file(&self) -> String {
        if self.count == 1 {
            MANIFEST_FILE.to_string()
        } else {
            format!(
                "_manifest.shard-{:04}-of-{:04}.json",
                self.index, self.count
            )
        }
    }
}

fn whole() -> Shard {
    Shard::WHOLE
}

/// Whether `name` is a manifest file (a whole run's or a shard's).
pub fn is_manifest_file(name: &str) -> bool {
    name == MANIFEST_FILE || (name.starts_with("_manifest.shard-") && name.ends_with(".json"))
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Manifest {
    pub armsweep_version: String,
    pub study_name: String,
    /// FNV-1a 64 of the study's parsed content (comments and spacing do not count).
    pub study_hash: String,
    /// Cases in the full expansion (before `where`).
    pub total_cases: u64,
    /// Cases per part (part k holds case ids [k·chunk, (k+1)·chunk) that pass `where`).
    pub chunk_size: u64,
    pub schema_version: u32,
    pub parts: Vec<String>,
    /// Rows written (cases that pass `where`), when complete.
    pub rows: Option<u64>,
    /// Unix time [s].
    pub started: u64,
    pub finished: Option<u64>,
    /// The share of the chunks this manifest's run takes.
    #[serde(default = "whole")]
    pub shard: Shard,
    /// The URDF files the study's `robot` values name, as the run read them
    /// (absent when it names none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub robot_files: Vec<String>,
    /// The motor catalogues the study's `motor.catalog` values name, as the
    /// run read them (absent when it names none).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub motor_catalogs: Vec<String>,
    /// Every input file the run read (URDF arms, motor catalogues): absolute
    /// path → FNV-1a 64 of its bytes, part of the study's hash (absent when
    /// it read none). `--resume` names the file that changed; `status` says
    /// when one has.
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub input_hashes: std::collections::BTreeMap<String, String>,
    /// What armsweep assumed for each URDF arm of `robot_files`, in
    /// sentences: per joint where its default motor came from (and what it
    /// was sized from), and the tool point (absent when the study names no
    /// URDF file). Each case's own notes add its catalogue and `motor.*`
    /// settings (`armsweep simulate`).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub robot_assumptions: std::collections::BTreeMap<String, Vec<String>>,
}

pub fn now() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs())
        .unwrap_or(0)
}
