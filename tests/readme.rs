//! The README's commands, run as documented: every `$ armsweep ...` line of a
//! ```text block must print exactly the lines under it (stdout, then
//! stderr), and an `armsweep ...` line of a ```sh block followed by
//! `# label: values` comments must print those values to their shown
//! precision.

mod common;

use common::armsweep;

const README: &str = include_str!("../README.md");

/// The fenced blocks of `kind` (`text`, `sh`), as lists of lines.
fn blocks(kind: &str) -> Vec<Vec<&'static str>> {
    let open = format!("```{kind}");
    let mut out = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in README.lines() {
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
