//! The expression language (issue 35, docs/expressions.md): every example
//! of the doc evaluated as it says; on a real study's results, the one
//! clause `max(current_ratio_rms_j*) <= 1` equal to its long form row by
//! row, and `saturated_periods == 0` comparing an integer column as a
//! number, in `best` and `match`; `NAME_j*` in a study's `where`.

mod common;
use common::{armsweep, fresh_dir, stderr};

use armsweep_study::{CellValue, Requirement};
use std::path::Path;

/// The fenced block of `doc` whose info string is `tag`, line by line.
fn block<'d>(doc: &'d str, tag: &str) -> Vec<&'d str> {
    let start = doc
        .find(&format!("```{tag}\n"))
        .unwrap_or_else(|| panic!("docs/expressions.md has a ```{tag} block"));
    let body = &doc[start + tag.len() + 4..];
    let end = body.find("```").expect("the block is closed");
    body[..end]
        .lines()
        .filter(|l| !l.trim().is_empty())
        .collect()
}

#[test]
fn every_example_of_the_doc_evaluates_as_it_says() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/expressions.md"))
        .unwrap();
    let mut row: Vec<(String, CellValue<'static>)> = Vec::new();
    for line in block(&doc, "row") {
        let (name, value) = line.split_once(" = ").expect("NAME = VALUE");
        let value = value.trim();
        let v = if value == "null" {
            CellValue::Num(f64::NAN)
        } else if let Some(i) = value.strip_suffix(" (integer)") {
            CellValue::Int(i.parse().unwrap())
        } else if let Some(t) = value.strip_prefix('"') {
            CellValue::Text(Some(Box::leak(
                t.trim_end_matches('"').to_string().into_boxed_str(),
            )))
        } else {
            CellValue::Num(value.parse().unwrap())
        };
        row.push((name.trim().to_string(), v));
    }
    let columns: Vec<String> = row.iter().map(|(n, _)| n.clone()).collect();
    let value = |c: &str| {
        row.iter()
            .find(|(n, _)| n == c)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("the row has {c}"))
    };
    let examples = block(&doc, "examples");
    assert!(examples.len() >= 20, "{examples:?}");
    for line in examples {
        let (text, expected) = line.rsplit_once("=>").expect("EXPR => RESULT");
        let (text, expected) = (text.trim(), expected.trim());
        let got = match Requirement::parse(text, &columns) {
            Err(_) => "refused".to_string(),
            Ok(r) => r.holds(&value).unwrap().to_string(),
        };
        assert_eq!(got, expected, "docs/expressions.md: `{text}`");
    }
}

/// A study of 3 catalogue motors × 3 gear ratios × 2 speeds on planar2r,
/// run into `dir/res`: some cases saturate, some overheat a joint.
fn run_study(dir: &Path) -> std::path::PathBuf {
    let catalog = Path::new(env!("CARGO_MANIFEST_DIR")).join("motors/illustrative.csv");
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        format!(
            r#"[study]
name = "expressions"
[base]
robot = "planar2r"
motor.catalog = "{}"
control.prediction_step = 0.0025
[grid]
trajectory.omega = [0.5, 1.0]
motor.model = ["M-120", "M-250", "M-750"]
motor.gear_ratio = [10, 30, 80]
"#,
            catalog.display()
        ),
    )
    .unwrap();
    let out = dir.join("res");
    let o = armsweep(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    out
}

/// `best` with every case its own demand: the `passing` column says, row
/// by row, whether the case passes.
fn per_case(res: &Path, out: &Path, require: &str) -> String {
    let o = armsweep(&[
        "best",
        res.to_str().unwrap(),
        "--demand",
        "case_id",
        "--minimise",
        "case_id",
        "--allow-saturation",
        "--require",
        require,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{require}: {}", stderr(&o));
    std::fs::read_to_string(out).unwrap()
}

fn passing(csv: &str) -> Vec<u32> {
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header.iter().position(|h| *h == "passing").unwrap();
    lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect()
}

fn match_csv(res: &Path, out: &Path, require: &str) -> String {
    let o = armsweep(&[
        "match",
        res.to_str().unwrap(),
        "--demand",
        "trajectory.omega",
        "--supply",
        "motor.gear_ratio",
        "--by",
        "motor.model",
        "--metric",
        "msqerr1",
        "--threshold",
        "1",
        "--allow-saturation",
        "--require",
        require,
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{require}: {}", stderr(&o));
    std::fs::read_to_string(out).unwrap()
}

#[test]
fn one_clause_for_every_joint_and_integers_as_numbers_on_real_results() {
    let d = fresh_dir("expressions", "real");
    let res = run_study(&d);
    let csv = |name: &str| d.join(name);

    // max(NAME_j*) and all(...) equal the long form, case by case.
    let long = per_case(
        &res,
        &csv("long.csv"),
        "current_ratio_rms_j1 <= 1 && current_ratio_rms_j2 <= 1",
    );
    let pass = passing(&long);
    assert_eq!(pass.len(), 18);
    assert!(
        pass.contains(&0) && pass.contains(&1),
        "both outcomes: {pass:?}"
    );
    for short in [
        "max(current_ratio_rms_j*) <= 1",
        "all(current_ratio_rms_j* <= 1)",
    ] {
        let one = per_case(&res, &csv("short.csv"), short);
        assert_eq!(passing(&one), pass, "{short}");
        // The same table, the same columns shown.
        assert_eq!(one, long, "{short}");
    }

    // saturated_periods is an integer column: == 0 is < 1.
    let eq = per_case(&res, &csv("eq.csv"), "saturated_periods == 0");
    let lt = per_case(&res, &csv("lt.csv"), "saturated_periods < 1");
    let sat = passing(&lt);
    assert!(sat.contains(&0) && sat.contains(&1), "both: {sat:?}");
    assert_eq!(eq, lt);
    // Integers stay integers in best's table.
    let header: Vec<&str> = eq.lines().next().unwrap().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == "saturated_periods")
        .unwrap();
    for l in eq.lines().skip(1) {
        let v = l.split(',').nth(k).unwrap();
        assert!(v.is_empty() || v.parse::<u64>().is_ok(), "{v}");
    }

    // match: the same bands either way.
    let m_eq = match_csv(&res, &csv("m_eq.csv"), "saturated_periods == 0");
    let m_lt = match_csv(&res, &csv("m_lt.csv"), "saturated_periods < 1");
    assert_eq!(m_eq.replace("== 0", "< 1"), m_lt);
    let m_long = match_csv(
        &res,
        &csv("m_long.csv"),
        "current_ratio_rms_j1 <= 1 && current_ratio_rms_j2 <= 1",
    );
    let m_star = match_csv(&res, &csv("m_star.csv"), "max(current_ratio_rms_j*) <= 1");
    assert_eq!(
        m_star.replace("max(current_ratio_rms_j*) <= 1", "LONG"),
        m_long.replace(
            "current_ratio_rms_j1 <= 1 && current_ratio_rms_j2 <= 1",
            "LONG"
        )
    );

    // A bare NAME_j* is refused, saying what to write.
    let o = armsweep(&[
        "best",
        res.to_str().unwrap(),
        "--demand",
        "case_id",
        "--minimise",
        "case_id",
        "--require",
        "current_ratio_rms_j* <= 1",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("wrap it in max(…), min(…), sum(…), all(…) or any(…)"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn where_reads_per_joint_parameters_and_compares_numbers_as_numbers() {
    let d = fresh_dir("expressions", "where");
    let study = d.join("study.toml");
    let listing = |where_: &str| {
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"w\"\nwhere = [{where_:?}]\n[base]\nrobot = \"planar2r\"\n[grid]\nmotor.gear_ratio = [[10, 30], [50, 50], [80, 20]]\npayload_error = [0, 0.1]\n"
            ),
        )
        .unwrap();
        armsweep(&["expand", study.to_str().unwrap()])
    };
    let count = |where_: &str| {
        let o = listing(where_);
        assert!(o.status.success(), "{where_}: {}", stderr(&o));
        // The header, then a line per case.
        String::from_utf8_lossy(&o.stdout).lines().count() - 1
    };
    let all = count("payload_error >= 0");
    // A float parameter against an integer literal.
    assert_eq!(count("payload_error == 0") * 2, all);
    // Per joint: max over the list.
    assert_eq!(count("max(motor.gear_ratio_j*) <= 50") * 3, all * 2);
    assert_eq!(count("min(motor.gear_ratio_j*) >= 20") * 3, all * 2);
    let o = listing("motor.gear_ratio_j* <= 50");
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("wrap it in max"), "{}", stderr(&o));
}

/// A `[search]` whose requirements use the one clause and an integer
/// equality bisects to the same bands as with the long forms.
#[test]
fn a_search_with_the_one_clause_finds_the_long_forms_bands() {
    let d = fresh_dir("expressions", "search");
    let bands = |name: &str, require: &str| {
        let study = d.join(format!("{name}.toml"));
        std::fs::write(
            &study,
            format!(
                "[study]\nname = \"{name}\"\n[base]\npayload_error = 0.1\n[grid]\nmotor.gear_ratio = [20]\ntrajectory.omega = [1.0, 4.0]\n[search]\nsupply = \"motor.bandwidth\"\nrange = {{ min = 0.05, max = 10000.0, scale = \"log\" }}\nmetric = \"msqerr1\"\nthreshold = 1e-4\ntolerance = 0.05\ninitial = 8\nallow_saturation = true\nrequire = [{require}]\n"
            ),
        )
        .unwrap();
        let res = d.join(name);
        let o = armsweep(&[
            "run",
            study.to_str().unwrap(),
            "--out",
            res.to_str().unwrap(),
            "--quiet",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = d.join(format!("{name}.csv"));
        let o = armsweep(&[
            "match",
            res.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        std::fs::read_to_string(out).unwrap()
    };
    let star = bands(
        "star",
        r#""max(peak_voltage_j*) <= 40", "saturated_periods == 0""#,
    )
    .replace("max(peak_voltage_j*) <= 40", "R1")
    .replace("saturated_periods == 0", "R2");
    let long = bands(
        "long",
        r#""peak_voltage_j1 <= 40 && peak_voltage_j2 <= 40", "saturated_periods < 1""#,
    )
    .replace("peak_voltage_j1 <= 40 && peak_voltage_j2 <= 40", "R1")
    .replace("saturated_periods < 1", "R2");
    assert_eq!(star, long);
    // The requirement bounds a band: it is what fails below it.
    assert!(star.contains("require R1"), "{star}");
}
