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

use super::table::{Column, ResultsTable};

impl ResultsTable {
    /// Relabels `robot` where one name stands for several files (or a
    /// URDF file and a built-in robot of that name), as the module says.
    pub(crate) fn tell_robot_files_apart(&mut self) {
        let (Some(Column::Text(files)), Some(Column::Text(robots))) = (
            self.columns.get(armsweep_study::ROBOT_FILE),
            self.columns.get("robot"),
        ) else {
            return;
        };
        // Per robot name, its files ("" for a built-in robot).
        let mut by_name: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
        for (robot, file) in robots.iter().zip(files) {
            by_name.entry(robot).or_default().insert(file);
        }
        let mut labels: HashMap<(&str, &str), String> = HashMap::new();
        for (name, files) in by_name.iter().filter(|(_, f)| f.len() > 1) {
            let named: Vec<&str> = files.iter().copied().filter(|f| !f.is_empty()).collect();
            for (file, tail) in named.iter().zip(distinct_tails(&named)) {
                labels.insert((name, file), format!("{name} ({tail})"));
            }
        }
        if labels.is_empty() {
            return;
        }
        let relabelled: Vec<String> = robots
            .iter()
            .zip(files)
            .map(|(r, f)| labels.get(&(r.as_str(), f.as_str())).unwrap_or(r).clone())
            .collect();
        self.columns
            .insert("robot".to_string(), Column::Text(relabelled));
    }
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

    fn table(rows: &[(&str, &str)]) -> ResultsTable {
        let mut t = ResultsTable {
            rows: rows.len(),
            ..Default::default()
        };
        let col = |k: usize| Column::Text(rows.iter().map(|r| [r.0, r.1][k].into()).collect());
        t.columns.insert("robot".into(), col(0));
        t.columns.insert(armsweep_study::ROBOT_FILE.into(), col(1));
        t
    }

    fn robots(t: &ResultsTable) -> Vec<String> {
        (0..t.rows).map(|i| t.column("robot").label(i)).collect()
    }

    #[test]
    fn files_that_share_a_name_are_told_apart_by_the_least_of_their_paths() {
        let mut t = table(&[
            ("ur5", "/w/arms/a/ur5.urdf"),
            ("ur5", "/w/arms/b/ur5.urdf"),
            ("ur5", "/w/arms/a/ur5.urdf"),
            ("panda", "/w/panda.urdf"),
            ("puma560", ""),
            ("kuka", "/w/k/kuka.urdf"),
            ("kuka", "/w/k/kuka_heavy.urdf"),
        ]);
        t.tell_robot_files_apart();
        assert_eq!(
            robots(&t),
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
        let mut t = table(&[("puma560", ""), ("puma560", "/w/puma560.urdf")]);
        t.tell_robot_files_apart();
        assert_eq!(robots(&t), ["puma560", "puma560 (puma560.urdf)"]);
        // A table without the column (an older layout) is left as it is.
        let mut t = table(&[("ur5", "/a/ur5.urdf"), ("ur5", "/b/ur5.urdf")]);
        t.columns.remove(armsweep_study::ROBOT_FILE);
        t.tell_robot_files_apart();
        assert_eq!(robots(&t), ["ur5", "ur5"]);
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
