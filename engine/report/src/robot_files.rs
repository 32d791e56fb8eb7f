//! Two URDF files that share a `<robot name>` (a design variant beside the
//! arm it came from, two files generated from one xacro) are two arms: the
//! `robot` column holds the name, `robot_file` the file. Every reader of a
//! results table (report, match, best) groups and labels by `robot`, so
//! where a name stands for more than one file, each such row's label
//! becomes `name (file)`: the file as the shortest trailing part of its
//! path that tells it from the others of that name (`ur5 (ur5.urdf)` and
//! `ur5 (ur5_heavy.urdf)`, or `ur5 (a/ur5.urdf)` and `ur5 (b/ur5.urdf)`).
//! A name that stands for one file, or a built-in robot, keeps its label.
//! docs/results.md ("Which file a row came from") describes it.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::{Component, Path};

use super::table::{Projection, ResultsTable};
use crate::ReportError;

impl ResultsTable {
    /// The `robot` labels that name the file too, per (robot, robot_file),
    /// where one name stands for several files (or a URDF file and a
    /// built-in robot of that name), as the module says: read from the two
    /// columns alone.
    pub(crate) fn robot_file_labels(
        &self,
    ) -> Result<HashMap<(String, String), String>, ReportError> {
        if !self.has("robot") || !self.has(armsweep_study::ROBOT_FILE) {
            return Ok(HashMap::new());
        }
        let p = Projection::new(self, ["robot", armsweep_study::ROBOT_FILE]);
        let mut pairs: BTreeSet<(String, String)> = BTreeSet::new();
        let mut last: Option<(String, String)> = None;
        self.scan(&p, |rows| {
            for i in 0..rows.len() {
                let robot = rows.text(0, i).unwrap_or_default();
                let file = rows.text(1, i).unwrap_or_default();
                if last.as_ref().is_some_and(|(r, f)| r == robot && f == file) {
                    continue;
                }
                let pair = (robot.to_string(), file.to_string());
                pairs.insert(pair.clone());
                last = Some(pair);
            }
            Ok(())
        })?;
        Ok(labels_for(&pairs))
    }
}

/// The relabelled (robot, file) pairs of `pairs` ("" file: a built-in robot).
fn labels_for(pairs: &BTreeSet<(String, String)>) -> HashMap<(String, String), String> {
    // Per robot name, its files ("" for a built-in robot).
    let mut by_name: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for (robot, file) in pairs {
        by_name.entry(robot).or_default().insert(file);
    }
    let mut labels = HashMap::new();
    for (name, files) in by_name.iter().filter(|(_, f)| f.len() > 1) {
        let named: Vec<&str> = files.iter().copied().filter(|f| !f.is_empty()).collect();
        for (file, tail) in named.iter().zip(distinct_tails(&named)) {
            labels.insert(
                (name.to_string(), file.to_string()),
                format!("{name} ({tail})"),
            );
        }
    }
    labels
}

/// For distinct `paths`, the shortest trailing parts, the same number of
/// components for each, that are all different: `a/ur5.urdf`, `b/ur5.urdf`
/// for `/x/a/ur5.urdf`, `/x/b/ur5.urdf`; the whole paths if none are.
fn distinct_tails(paths: &[&str]) -> Vec<String> {
    let components: Vec<Vec<String>> = paths
        .iter()
        .map(|p| {
            Path::new(p)
                .components()
                .filter(|c| !matches!(c, Component::RootDir | Component::Prefix(_)))
                .map(|c| c.as_os_str().to_string_lossy().into_owned())
                .collect()
        })
        .collect();
    let longest = components.iter().map(Vec::len).max().unwrap_or(0);
    for k in 1..=longest {
        let tails: Vec<String> = components
            .iter()
            .map(|c| {
                let from = c.len().saturating_sub(k);
                c[from..].join("/")
            })
            .collect();
        if tails.iter().collect::<BTreeSet<_>>().len() == tails.len() {
            return tails;
        }
    }
    paths.iter().map(|p| p.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each row's label: its relabelled pair, or its robot name.
    fn robots(rows: &[(&str, &str)]) -> Vec<String> {
        let pairs: BTreeSet<(String, String)> = rows
            .iter()
            .map(|(r, f)| (r.to_string(), f.to_string()))
            .collect();
        let labels = labels_for(&pairs);
        rows.iter()
            .map(|(r, f)| {
                labels
                    .get(&(r.to_string(), f.to_string()))
                    .cloned()
                    .unwrap_or_else(|| r.to_string())
            })
            .collect()
    }

    #[test]
    fn files_that_share_a_name_are_told_apart_by_the_least_of_their_paths() {
        assert_eq!(
            robots(&[
                ("ur5", "/w/arms/a/ur5.urdf"),
                ("ur5", "/w/arms/b/ur5.urdf"),
                ("ur5", "/w/arms/a/ur5.urdf"),
                ("panda", "/w/panda.urdf"),
                ("puma560", ""),
                ("kuka", "/w/k/kuka.urdf"),
                ("kuka", "/w/k/kuka_heavy.urdf"),
            ]),
            [
                "ur5 (a/ur5.urdf)",
                "ur5 (b/ur5.urdf)",
                "ur5 (a/ur5.urdf)",
                "panda",
                "puma560",
                "kuka (kuka.urdf)",
                "kuka (kuka_heavy.urdf)",
            ]
        );
    }

    #[test]
    fn a_file_named_like_a_built_in_robot_is_labelled_with_its_file() {
        assert_eq!(
            robots(&[("puma560", ""), ("puma560", "/w/puma560.urdf")]),
            ["puma560", "puma560 (puma560.urdf)"]
        );
    }

    #[test]
    fn tails_grow_until_they_differ() {
        assert_eq!(
            distinct_tails(&["/x/a/c/r.urdf", "/x/b/c/r.urdf"]),
            ["a/c/r.urdf", "b/c/r.urdf"]
        );
        assert_eq!(
            distinct_tails(&["/a.urdf", "/b.urdf"]),
            ["a.urdf", "b.urdf"]
        );
        // Relative paths, one a tail of the other: the whole path tells them apart.
        assert_eq!(
            distinct_tails(&["r.urdf", "x/r.urdf"]),
            ["r.urdf", "x/r.urdf"]
        );
    }
}
