//! The README's and the reference pages' commands, run as documented: every `$ armsweep ...` line of a
//! ```text block must print exactly the lines under it (stdout, then
//! stderr), and an `armsweep ...` line of a ```sh block followed by
//! `# label: values` comments must print those values to their shown
//! precision.

mod common;

use common::armsweep;

/// The README and the reference pages it links to, whose examples are
/// checked alike.
const DOCS: &[(&str, &str)] = &[
    ("README.md", include_str!("../README.md")),
    ("docs/studies.md", include_str!("../docs/studies.md")),
    ("docs/results.md", include_str!("../docs/results.md")),
    ("docs/cluster.md", include_str!("../docs/cluster.md")),
    ("docs/cli.md", include_str!("../docs/cli.md")),
];

/// The fenced blocks of `kind` (`text`, `sh`) of every page, as lists of lines.
fn blocks(kind: &str) -> Vec<Vec<&'static str>> {
    let open = format!("```{kind}");
    let mut out = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in DOCS.iter().flat_map(|(_, text)| text.lines()) {
        if current.is_none() {
            if line == open {
                current = Some(Vec::new());
            }
        } else if line == "```" {
            out.extend(current.take());
        } else if let Some(b) = current.as_mut() {
            b.push(line);
        }
    }
    out
}

/// Splits a shell-like command line (no quoting is used in the README's).
fn args(line: &str) -> Vec<&str> {
    line.split_whitespace().skip(1).collect()
}

#[test]
fn text_blocks_print_what_the_readme_shows() {
    let mut checked = 0;
    for block in blocks("text") {
        let mut i = 0;
        while i < block.len() {
            let Some(cmd) = block[i].strip_prefix("$ ") else {
                i += 1;
                continue;
            };
            let mut expected = Vec::new();
            i += 1;
            while i < block.len() && !block[i].starts_with("$ ") {
                expected.push(block[i]);
                i += 1;
            }
            if !cmd.starts_with("armsweep ") {
                continue;
            }
            let o = armsweep(&args(cmd));
            let got = format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
            let got: Vec<&str> = got.lines().collect();
            assert_eq!(got, expected, "README: `{cmd}`");
            checked += 1;
        }
    }
    assert!(checked >= 3, "the README's examples were found ({checked})");
}

#[test]
fn commented_values_in_sh_blocks_are_what_the_command_prints() {
    let mut checked = 0;
    for block in blocks("sh") {
        for (i, line) in block.iter().enumerate() {
            if !line.starts_with("armsweep ") {
                continue;
            }
            let comments: Vec<&str> = block[i + 1..]
                .iter()
                .take_while(|l| l.starts_with("# "))
                .map(|l| &l[2..])
                .collect();
            if comments.is_empty() {
                continue;
            }
            let o = armsweep(&args(line));
            assert!(o.status.success(), "README: `{line}`");
            let out = String::from_utf8_lossy(&o.stdout).into_owned();
            for c in comments {
                let (label, values) = c.split_once(": ").unwrap();
                let printed = out
                    .lines()
                    .find_map(|l| {
                        l.strip_prefix(label)
                            .map(|r| r.trim_start_matches(':').trim())
                    })
                    .unwrap_or_else(|| panic!("README: `{line}` prints no `{label}`"));
                let shown: Vec<&str> = values.split(", ").collect();
                let actual: Vec<f64> = printed
                    .split(", ")
                    .map(|v| v.trim().parse().unwrap())
                    .collect();
                assert_eq!(shown.len(), actual.len(), "README: {label}");
                for (s, a) in shown.iter().zip(&actual) {
                    let decimals = s.split_once('.').map_or(0, |(_, d)| d.len());
                    let v: f64 = s.parse().unwrap();
                    assert!(
                        (v - a).abs() <= 0.5 * 10f64.powi(-(decimals as i32)) + 1e-12,
                        "README: {label} shows {s}, the command prints {a}"
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked >= 1);
}

#[test]
fn the_readme_is_a_front_page_whose_links_all_lead_somewhere() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let (_, readme) = DOCS[0];
    let lines = readme.lines().count();
    assert!(
        lines <= 300,
        "README.md has {lines} lines; the reference belongs in docs/"
    );
    let pages = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "md"))
        .map(|e| (e.path(), std::fs::read_to_string(e.path()).unwrap()));
    let mut checked = 0;
    for (page, text) in pages.chain([(root.join("README.md"), readme.to_string())]) {
        let dir = page.parent().unwrap();
        // Markdown links `](target)`, relative ones only.
        for piece in text.split("](").skip(1) {
            let target = piece.split(')').next().unwrap().split('#').next().unwrap();
            if target.is_empty() || target.contains("://") || target.contains(' ') {
                continue;
            }
            assert!(
                dir.join(target).exists(),
                "{}: link to {target}, which does not exist",
                page.display()
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "links found: {checked}");
    // Every reference page is linked from the README.
    for (name, _) in &DOCS[1..] {
        assert!(
            readme.contains(&format!("]({name})")),
            "README links no {name}"
        );
    }
}
