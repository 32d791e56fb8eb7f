//! Which files a request may make the server read: only those below its
//! root folder (the folder `armsweep gui` was started in, or `--root DIR`).
//!
//! Two parameters name files, `robot` (a path ending in `.urdf`) and
//! `motor.catalog` (a `.csv`). Their error texts say whether a file exists
//! and quote its content, so a request naming any path could probe the whole
//! machine. Each such path is therefore resolved first (relative to the
//! root; symlinks and `..` followed as the operating system follows them)
//! and answered only when it lands below the root; any other path gets
//! [`outside`], one text that is the same whether or not the file exists.
//! Whoever can write below the root is trusted: a symlink swapped in between
//! the check and the read is not guarded against.

use std::path::{Component, Path, PathBuf};

use axum::http::StatusCode;

use armsweep_study::params::{find, Kind, Settings, Value};

use crate::api::ApiError;

/// The one refusal for a path that is not below the root (or cannot be
/// checked): it names the key and the root, never the path or the file.
pub fn outside(key: &str, root: &Path) -> ApiError {
    ApiError::new(
        StatusCode::FORBIDDEN,
        format!(
            "`{key}`: this server reads only files below {}; put the file there, or start `armsweep gui --root DIR` with DIR holding it (docs/gui.md)",
            root.display()
        ),
    )
}

/// Whether the setting `key = text` names a file: a URDF robot or a catalogue.
fn names_a_file(key: &str, text: &str) -> bool {
    match find(key).map(|s| s.kind) {
        Some(Kind::Robot(_)) => armsweep_study::robots::is_urdf(text),
        Some(Kind::Catalog) => true,
        _ => false,
    }
}

/// Where `given` lands below `root` (canonical): the file's real path, or
/// for a missing file the path it would have. `None` when it lands
/// elsewhere, or cannot be resolved for any reason but missing parts.
///
/// An existing path is canonicalised whole. A missing one is accepted when
/// its deepest existing folder is below the root and what follows it is
/// plain names, the first of them absent (not a dangling symlink, whose
/// error would tell what its target is).
fn locate(root: &Path, given: &Path) -> Option<PathBuf> {
    let path = root.join(given);
    if let Ok(real) = std::fs::canonicalize(&path) {
        return real.starts_with(root).then_some(real);
    }
    let mut missing = Vec::new();
    for ancestor in path.ancestors() {
        if let Ok(real) = std::fs::canonicalize(ancestor) {
            missing.reverse();
            let plain = missing
                .iter()
                .all(|c: &Component| matches!(c, Component::Normal(_)));
            let first_absent = missing.first().is_some_and(|first| {
                matches!(
                    std::fs::symlink_metadata(real.join(first)),
                    Err(e) if e.kind() == std::io::ErrorKind::NotFound
                )
            });
            let below = plain && first_absent && real.starts_with(root);
            return below.then(|| missing.iter().fold(real, |p, c| p.join(c)));
        }
        missing.extend(ancestor.components().next_back());
    }
    None
}

/// A file a request named: its key, the path as given and the path it is
/// read at.
#[derive(Clone, Debug, PartialEq)]
pub struct Named {
    pub key: &'static str,
    pub given: String,
    pub read_at: String,
}

/// Checks every file `settings` name against `root` and rewrites each to
/// the path below the root it is read at (a relative path is relative to
/// the root, whatever the server's working folder). Returns what it
/// rewrote, so that the answer can show the paths as given.
pub fn admit(settings: &mut Settings, root: &Path) -> Result<Vec<Named>, ApiError> {
    let named: Vec<(&'static str, String)> = settings
        .iter()
        .filter_map(|(key, value)| match value {
            Value::Text(t) if names_a_file(key, t) => Some((*key, t.clone())),
            _ => None,
        })
        .collect();
    if named.is_empty() {
        return Ok(Vec::new());
    }
    let Ok(real_root) = std::fs::canonicalize(root) else {
        return Err(outside(named[0].0, root));
    };
    let mut given = Vec::new();
    for (key, text) in named {
        let Some(real) = locate(&real_root, Path::new(&text)) else {
            return Err(outside(key, &real_root));
        };
        // A folder, FIFO or device would be read forever or not at all.
        if real.exists() && !real.is_file() {
            return Err(ApiError::new(
                StatusCode::BAD_REQUEST,
                format!("`{key}`: `{text}` is not a regular file (a folder, FIFO or device); name a .urdf or .csv file"),
            ));
        }
        let read_at = real_root.join(&text);
        let Some(read_at) = read_at.to_str() else {
            return Err(outside(key, &real_root));
        };
        settings.insert(key, Value::Text(read_at.to_string()));
        given.push(Named {
            key,
            given: text,
            read_at: read_at.to_string(),
        });
    }
    Ok(given)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh folder under the system's temporary folder.
    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("armsweep-gui-files-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::canonicalize(dir).unwrap()
    }

    #[test]
    fn paths_land_below_the_root_or_nowhere() {
        let base = scratch("locate");
        let root = base.join("root");
        std::fs::create_dir_all(root.join("sub")).unwrap();
        std::fs::write(root.join("sub/a.csv"), "x").unwrap();
        std::fs::write(base.join("out.csv"), "x").unwrap();
        let at = |p: &str| locate(&root, Path::new(p));
        assert_eq!(at("sub/a.csv"), Some(root.join("sub/a.csv")));
        assert_eq!(at("sub/../sub/a.csv"), Some(root.join("sub/a.csv")));
        assert_eq!(
            at(root.join("sub/a.csv").to_str().unwrap()),
            Some(root.join("sub/a.csv"))
        );
        // Missing below the root: answered (the read says it is missing).
        assert_eq!(at("sub/none.csv"), Some(root.join("sub/none.csv")));
        assert_eq!(at("new/none.csv"), Some(root.join("new/none.csv")));
        // Outside, present or not, and `..` past a missing folder.
        for p in [
            "../out.csv",
            "../none.csv",
            "/etc/none.csv",
            "sub/../../out.csv",
            "new/../../out.csv",
        ] {
            assert_eq!(at(p), None, "{p}");
        }
        assert_eq!(locate(&root, &base.join("out.csv")), None);
        #[cfg(unix)]
        {
            use std::os::unix::fs::symlink;
            symlink(base.join("out.csv"), root.join("link.csv")).unwrap();
            symlink(base.join("gone.csv"), root.join("dangling.csv")).unwrap();
            symlink(&base, root.join("up")).unwrap();
            symlink(root.join("sub/a.csv"), root.join("inside.csv")).unwrap();
            assert_eq!(at("link.csv"), None, "a symlink out of the root");
            assert_eq!(at("dangling.csv"), None, "a dangling symlink out");
            assert_eq!(at("up/out.csv"), None, "a folder symlink out");
            assert_eq!(
                at("up/none.csv"),
                None,
                "a missing file through a folder symlink out"
            );
            assert_eq!(at("inside.csv"), Some(root.join("sub/a.csv")));
        }
        let _ = std::fs::remove_dir_all(base);
    }

    #[test]
    fn admit_rewrites_files_below_the_root_and_leaves_other_values() {
        let root = scratch("admit");
        std::fs::write(root.join("m.csv"), "x").unwrap();
        let mut s = Settings::new();
        s.insert("motor.catalog", Value::Text("m.csv".into()));
        s.insert("robot", Value::Text("planar3r".into()));
        let given = admit(&mut s, &root).unwrap();
        let read_at = root.join("m.csv").to_str().unwrap().to_string();
        assert_eq!(
            given,
            [Named {
                key: "motor.catalog",
                given: "m.csv".into(),
                read_at: read_at.clone()
            }]
        );
        assert_eq!(s["motor.catalog"], Value::Text(read_at));
        assert_eq!(s["robot"], Value::Text("planar3r".into()));
        s.insert("robot", Value::Text("../x.urdf".into()));
        let e = admit(&mut s, &root).unwrap_err();
        assert_eq!(e, outside("robot", &root));
        std::fs::create_dir(root.join("d.csv")).unwrap();
        let mut s = Settings::new();
        s.insert("motor.catalog", Value::Text("d.csv".into()));
        let e = admit(&mut s, &root).unwrap_err();
        assert!(e.message.contains("not a regular file"), "{e:?}");
        let _ = std::fs::remove_dir_all(root);
    }
}
