//! The folders of engine/core and engine/study are layers
//! (docs/architecture.md): a module may import its own layer and the ones
//! below it, never one above, and not through the crate root's re-exports
//! (which would hide where an item lives). Reads the sources.

use std::path::Path;

/// Each crate's layers, bottom to top, and the crate-root items every layer
/// may name.
const CRATES: &[(&str, &[&str], &[&str])] = &[
    (
        "engine/core/src",
        &[
            "num",
            "linalg",
            "dynamics",
            "trajectory",
            "model",
            "design",
            "sim",
        ],
        &["MAX_DOF"],
    ),
    (
        "engine/study/src",
        &[
            "names", "input", "robots", "params", "results", "file", "exec", "run", "read", "view",
        ],
        &[],
    ),
];

/// The `crate::NAME` paths in the code (not the comments) of `text`.
fn crate_paths(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in text.lines() {
        let code = line.split("//").next().unwrap_or("");
        let mut rest = code;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let name: String = after
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            out.push(name);
            rest = after;
        }
    }
    out
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn no_module_imports_a_layer_above_its_own() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut problems = Vec::new();
    for (src, layers, root_items) in CRATES {
        let src = root.join(src);
        // Every folder is a layer, and only lib.rs sits at the root.
        for e in std::fs::read_dir(&src).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if e.path().is_dir() {
                assert!(
                    layers.contains(&name.as_str()),
                    "{}: folder {name} is no layer",
                    src.display()
                );
            } else {
                assert_eq!(
                    name,
                    "lib.rs",
                    "{}: {name} belongs in a layer's folder",
                    src.display()
                );
            }
        }
        for (rank, layer) in layers.iter().enumerate() {
            let mut files = Vec::new();
            rust_files(&src.join(layer), &mut files);
            assert!(!files.is_empty(), "{layer} has no files");
            for f in files {
                let text = std::fs::read_to_string(&f).unwrap();
                for name in crate_paths(&text) {
                    let allowed = match layers.iter().position(|l| *l == name) {
                        Some(r) => r <= rank,
                        None => root_items.contains(&name.as_str()),
                    };
                    if !allowed {
                        problems.push(format!("{}: crate::{name}", f.display()));
                    }
                }
            }
        }
    }
    assert!(
        problems.is_empty(),
        "imports against the layers:\n{}",
        problems.join("\n")
    );
}

#[test]
fn the_checker_sees_an_import_from_above() {
    let paths = crate_paths(
        "use crate::sim::Workspace; // crate::design in a comment\nlet x = crate::MAX_DOF;",
    );
    assert_eq!(paths, ["sim", "MAX_DOF"]);
}
