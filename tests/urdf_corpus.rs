//! The URDF corpus (docs/model.md, "URDF arms"): every arm of the PyPI
//! package example-robot-data that is a serial chain, or whose chain a tip
//! link picks, as the package ships it (tests/data/urdf_corpus/, with its
//! LICENSE note). Each is loaded as `robot = "FILE.urdf"` (with
//! `robot.tip_link`) loads it, and either matches Pinocchio's M(q),
//! C(q, qd) qd + g(q) and g(q) at three states to 1e-10, or is refused. What
//! happens to each arm is the committed table tests/data/urdf_corpus.md: the
//! test fails when an arm's result differs from its row, so a change in
//! what loads updates the table (`ARMSWEEP_WRITE_CORPUS_TABLE=1` rewrites
//! it from the current results). The Pinocchio values are kept in
//! tests/data/urdf_corpus.json, made by `bash benches/pinocchio/corpus.sh`;
//! CI does not run Pinocchio.

use std::path::{Path, PathBuf};

use armsweep_core::dynamics::Gravity;
use armsweep_study::robots::urdf::{self, UrdfArm};

mod common;
use common::{bias, mass};

/// The largest difference from Pinocchio that still matches, relative to
/// the largest entry of Pinocchio's value (see [`rel_diff`]).
const TOLERANCE: f64 = 1e-10;

const TABLE: &str = "tests/data/urdf_corpus.md";
const WRITE: &str = "ARMSWEEP_WRITE_CORPUS_TABLE";

#[derive(serde::Deserialize)]
struct Reference {
    pinocchio: String,
    #[serde(rename = "example-robot-data")]
    package: String,
    arms: Vec<Arm>,
    excluded: Vec<Excluded>,
}

/// One corpus file: `tests/data/urdf_corpus/{name}.urdf`.
#[derive(serde::Deserialize)]
struct Arm {
    name: String,
    /// Its path in the package's `share/example-robot-data/robots/`.
    source: String,
    /// The `robot.tip_link` given; `None` for a serial chain.
    tip_link: Option<String>,
    /// The link the chain ends at (armsweep's tool point).
    chain_end: String,
    /// Whether the copy left out `<visual>` and `<collision>`.
    visuals_dropped: bool,
    /// Pinocchio's reduced chain, root to tip.
    joints: Vec<String>,
    states: Vec<State>,
}

/// Pinocchio's values at one state: q [rad] (a continuous joint's angle),
/// qd [rad/s]; M row-major [kg m^2], bias `C qd + g` and `g` [N m].
#[derive(serde::Deserialize)]
struct State {
    q: Vec<f64>,
    qd: Vec<f64>,
    mass: Vec<f64>,
    bias: Vec<f64>,
    gravity: Vec<f64>,
}

#[derive(serde::Deserialize)]
struct Excluded {
    source: String,
    reason: String,
}

/// What armsweep makes of one corpus file.
enum Outcome {
    /// Loads the same chain and matches Pinocchio: the largest relative
    /// difference.
    Matches(f64),
    /// Loads the same chain with other dynamics: the largest relative
    /// difference, and where it is.
    Differs(f64, String),
    /// Loads, but not the chain Pinocchio's reduced model has.
    OtherChain(String),
    /// Refused: the first line of the message, the file named by its name.
    Refused(String),
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn corpus_file(name: &str) -> PathBuf {
    root().join(format!("tests/data/urdf_corpus/{name}.urdf"))
}

fn reference() -> Reference {
    let text = std::fs::read_to_string(root().join("tests/data/urdf_corpus.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// `max |a - b| / scale`, infinite where a value is not a number.
fn rel_diff(a: &[f64], b: &[f64], scale: f64) -> f64 {
    assert_eq!(a.len(), b.len());
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(
            0.0,
            |m: f64, d| if d.is_nan() { f64::INFINITY } else { m.max(d) },
        );
    d / scale.max(f64::MIN_POSITIVE)
}

/// The largest difference of armsweep's M, `C qd + g` and g from
/// Pinocchio's over the arm's states: M relative to the largest |entry|
/// of Pinocchio's M, the torques relative to the largest |entry| of
/// Pinocchio's `C qd + g` and g together (g is zero for an arm whose joints
/// all turn about the vertical). With where it is.
fn compare(a: &UrdfArm, arm: &Arm) -> (f64, String) {
    let mut worst = (0.0, String::new());
    for (k, s) in arm.states.iter().enumerate() {
        let n = s.q.len();
        assert!(s.qd.len() == n && s.mass.len() == n * n && s.bias.len() == n);
        let torques = max_abs(&s.bias).max(max_abs(&s.gravity));
        let zero = vec![0.0; n];
        for (what, ours, theirs, scale) in [
            ("M", mass(&a.chain, &s.q), &s.mass, max_abs(&s.mass)),
            (
                "C qd + g",
                bias(&a.chain, &s.q, &s.qd, Gravity::On),
                &s.bias,
                torques,
            ),
            (
                "g",
                bias(&a.chain, &s.q, &zero, Gravity::On),
                &s.gravity,
                torques,
            ),
        ] {
            let r = rel_diff(&ours, theirs, scale);
            if r > worst.0 {
                worst = (r, format!("{what} at state {k}"));
            }
        }
    }
    worst
}

fn outcome(arm: &Arm) -> Outcome {
    let path = corpus_file(&arm.name);
    match urdf::load(&path, arm.tip_link.as_deref()) {
        Err(e) => {
            let text = e
                .to_string()
                .replace(&path.display().to_string(), &format!("{}.urdf", arm.name));
            Outcome::Refused(text.lines().next().unwrap_or("").to_string())
        }
        Ok(a) if a.joint_names != arm.joints => {
            Outcome::OtherChain(format!("armsweep's chain is {}", names(&a.joint_names)))
        }
        Ok(a) if a.tip_link != arm.chain_end => {
            Outcome::OtherChain(format!("armsweep's chain ends at `{}`", a.tip_link))
        }
        Ok(a) => match compare(&a, arm) {
            (r, _) if r <= TOLERANCE => Outcome::Matches(r),
            (r, at) => Outcome::Differs(r, at),
        },
    }
}

fn names(joints: &[String]) -> String {
    joints
        .iter()
        .map(|j| format!("`{j}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Text from a file, safe in a Markdown table cell: no HTML, no cell break.
fn cell(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('|', "\\|")
        .replace(['\n', '\r'], " ")
}

const DIFF: &str = "max rel. diff ";

fn result(o: &Outcome) -> String {
    match o {
        Outcome::Matches(r) => format!("matches Pinocchio ({DIFF}{r:.0e})"),
        Outcome::Differs(r, at) => {
            format!("loads, but differs from Pinocchio ({DIFF}{r:.1e}, {at})")
        }
        Outcome::OtherChain(why) => format!("loads another chain: {}", cell(why)),
        Outcome::Refused(first) => format!("refused: {}", cell(first)),
    }
}

/// The whole table, from the reference and each arm's outcome.
fn table(r: &Reference, outcomes: &[Outcome]) -> String {
    let count = |f: fn(&Outcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let matching = count(|o| matches!(o, Outcome::Matches(_)));
    let refused = count(|o| matches!(o, Outcome::Refused(_)));
    let mut t = format!(
        "# URDF corpus: what armsweep makes of real arms

Written by `tests/urdf_corpus.rs`: do not edit by hand. After a change in
what armsweep loads, rewrite it with

    {WRITE}=1 cargo test --release --test urdf_corpus

and review the diff. Without that variable the test fails when any arm's
result differs from its row (the figure after \"{}\" is the
largest difference found, and only its being at most {TOLERANCE:.0e} is
checked).

Each arm is a URDF file of the PyPI package `example-robot-data` {package}
(`share/example-robot-data/robots/`), copied into `tests/data/urdf_corpus/`
(provenance and licences in its `LICENSE`), loaded with the tip link shown
(`robot.tip_link`; none for a serial chain, where armsweep picks the end).
\"matches Pinocchio\" means armsweep loads the chain Pinocchio {pinocchio}'s
reduced model has (the revolute and continuous joints from the root link
to the tip, every other joint locked at 0 and merged, gravity -9.81 m/s^2
along the root link's z), and its M(q), C(q, qd) qd + g(q) and g(q) at
three states agree to {TOLERANCE:.0e} of the largest entry (of M; of
C qd + g and g together for the torques). \"refused\" gives the first line
of armsweep's message. `benches/pinocchio/corpus.sh` made the copies and
the Pinocchio values (`tests/data/urdf_corpus.json`).

{n} arms: {matching} match Pinocchio, {refused} are refused, {other} other.

| arm | file in the package | joints | tip link | result |
| --- | --- | --- | --- | --- |
",
        DIFF.trim_end(),
        package = r.package,
        pinocchio = r.pinocchio,
        n = outcomes.len(),
        other = outcomes.len() - matching - refused,
    );
    for (arm, o) in r.arms.iter().zip(outcomes) {
        let file = if arm.visuals_dropped {
            format!("`{}` (without its visuals and collisions)", arm.source)
        } else {
            format!("`{}`", arm.source)
        };
        let tip = match &arm.tip_link {
            Some(tip) => format!("`{tip}`"),
            None => format!("none given (the chain ends at `{}`)", arm.chain_end),
        };
        t += &format!(
            "| `{}` | {} | {}: {} | {} | {} |\n",
            arm.name,
            cell(&file),
            arm.joints.len(),
            cell(&names(&arm.joints)),
            cell(&tip),
            result(o)
        );
    }
    t += "\nFiles of the package that are not in the corpus:\n\n| file | why |\n| --- | --- |\n";
    for e in &r.excluded {
        t += &format!("| `{}` | {} |\n", cell(&e.source), cell(&e.reason));
    }
    t
}

/// A line with the figure after "max rel. diff " left out.
fn without_figure(line: &str) -> String {
    match line.find(DIFF) {
        Some(i) => {
            let rest = &line[i + DIFF.len()..];
            let end = rest.find([',', ')']).unwrap_or(rest.len());
            format!("{}…{}", &line[..i + DIFF.len()], &rest[end..])
        }
        None => line.to_string(),
    }
}

#[test]
fn every_corpus_arm_loads_and_matches_pinocchio_or_is_refused_as_its_table_row_says() {
    let r = reference();
    assert_eq!(r.pinocchio, "4.1.0");
    // The folder holds exactly the reference's files.
    let mut files: Vec<String> = std::fs::read_dir(root().join("tests/data/urdf_corpus"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|f| f.ends_with(".urdf"))
        .collect();
    files.sort();
    let mut named: Vec<String> = r.arms.iter().map(|a| format!("{}.urdf", a.name)).collect();
    named.sort();
    assert_eq!(files, named, "tests/data/urdf_corpus/ and urdf_corpus.json");

    let outcomes: Vec<Outcome> = r.arms.iter().map(outcome).collect();
    let want = table(&r, &outcomes);
    let path = root().join(TABLE);
    if std::env::var(WRITE).as_deref() == Ok("1") {
        std::fs::write(&path, &want).unwrap();
        return;
    }
    let have = std::fs::read_to_string(&path)
        .unwrap_or_else(|e| panic!("{TABLE}: {e} (write it with {WRITE}=1)"));
    let (want_lines, have_lines): (Vec<_>, Vec<_>) = (
        want.lines().map(without_figure).collect(),
        have.lines().map(without_figure).collect(),
    );
    let mut differences = Vec::new();
    for i in 0..want_lines.len().max(have_lines.len()) {
        let (w, h) = (want_lines.get(i), have_lines.get(i));
        if w != h {
            differences.push(format!(
                "line {}:\n  table: {}\n  now:   {}",
                i + 1,
                h.map_or("(none)", |s| s.as_str()),
                w.map_or("(none)", |s| s.as_str())
            ));
        }
    }
    assert!(
        differences.is_empty(),
        "{TABLE} does not say what armsweep does now; if the change is meant, \
         rewrite the table with {WRITE}=1 cargo test --release --test urdf_corpus\n{}",
        differences.join("\n")
    );
}

/// The table check can fail: a changed result, a changed refusal text and
/// a missing row are each a difference the comparison sees; the figure of
/// a match is not.
#[test]
fn the_table_check_sees_a_changed_row() {
    let a = "| `x` | f | 1: `j` | t | matches Pinocchio (max rel. diff 2e-16) |";
    let b = "| `x` | f | 1: `j` | t | matches Pinocchio (max rel. diff 5e-15) |";
    assert_eq!(without_figure(a), without_figure(b));
    let refused = "| `x` | f | 1: `j` | t | refused: x.urdf:3: link `l`'s inertia … |";
    assert_ne!(without_figure(a), without_figure(refused));
    let other = refused.replace("inertia", "mass");
    assert_ne!(without_figure(refused), without_figure(&other));
    assert_eq!(
        without_figure("differs (max rel. diff 1.0e-3, M at state 0)"),
        "differs (max rel. diff …, M at state 0)"
    );
    assert_eq!(cell("add <inertial> | x"), "add &lt;inertial&gt; \\| x");
}
