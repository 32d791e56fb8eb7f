//! Hardening, round 3 (issue 33): text from an input lands escaped where it
//! is written (Markdown, SVG, CSV, shell commands, terminals), and what
//! cannot land safely (control and invisible formatting characters,
//! chained expressions) is refused with exit code 2 where it is given.

mod common;

use std::path::{Path, PathBuf};

use common::{armsweep, fresh_dir, stderr, stdout};

/// A motor name that is a table cell's end and an HTML tag.
const HOSTILE_MOTOR: &str = "M|<img src=x onerror=alert(1)>";
/// Catalogue text that a spreadsheet would run.
const FORMULA: &str = "=cmd|' /C calc'!A0";

/// Two motors: the hostile one, whose `part` is a formula, and a plain one
/// whose `part` is a negative number.
fn catalogue() -> String {
    format!(
        "name,ra [ohm],la [H],ki [N m/A],kb [V s/rad],jm [kg m^2],bm [N m s/rad],i_cont [A],i_peak [A],part\n\
         {HOSTILE_MOTOR},1.6,2e-3,0.18,0.18,8e-5,4e-5,4.0,35,{FORMULA}\n\
         M-120,1.6,2e-3,0.18,0.18,8e-5,4e-5,4.0,35,-0.5\n"
    )
}

/// 4 short cases on planar2r: both motors at two gear ratios.
fn study() -> String {
    format!(
        "[study]\nname = \"hostile-text\"\n[base]\nrobot = \"planar2r\"\nmotor.catalog = \"motors.csv\"\ntrajectory.kind = \"joint\"\ntrajectory.move_time = 0.3\n[grid]\nmotor.model = [\"{}\", \"M-120\"]\nmotor.gear_ratio = [10, 20]\n",
        HOSTILE_MOTOR
    )
}

/// Runs the hostile study in `d`; its results folder.
fn hostile_results(d: &Path) -> PathBuf {
    std::fs::write(d.join("motors.csv"), catalogue()).unwrap();
    let res = d.join("res");
    let o = common::run_study(&d.join("study.toml"), &study(), &res);
    assert!(o.status.success(), "{}", stderr(&o));
    res
}

fn ok(args: &[&str]) -> String {
    let o = armsweep(args);
    assert!(o.status.success(), "{args:?}: {}", stderr(&o));
    stdout(&o)
}

/// Runs `args`, expects exit code 2 and `needle` in the error.
fn refused(args: &[&str], needle: &str) -> String {
    let o = armsweep(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(e.contains(needle), "{args:?}: wanted `{needle}` in\n{e}");
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// The `|` of a Markdown line that end cells (not backslash-escaped).
fn cell_bars(line: &str) -> usize {
    let b = line.as_bytes();
    (0..b.len())
        .filter(|&i| b[i] == b'|' && (i == 0 || b[i - 1] != b'\\'))
        .count()
}

#[test]
fn names_from_the_inputs_land_escaped_in_markdown_and_figures() {
    let d = fresh_dir("hardening-text", "report");
    let res = hostile_results(&d);
    let rep = d.join("rep");
    ok(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
    ]);
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(!md.contains("<img"), "raw HTML in the report:\n{md}");
    assert!(
        md.contains("M\\|&lt;img src=x onerror=alert(1)&gt;"),
        "the motor's name, escaped:\n{md}"
    );
    // Every row of a table has as many cells as its header.
    let mut tables = 0;
    let mut header = None;
    for line in md.lines() {
        if !line.starts_with('|') {
            header = None;
            continue;
        }
        match header {
            None => {
                header = Some(cell_bars(line));
                tables += 1;
            }
            Some(n) => assert_eq!(cell_bars(line), n, "a broken table row: {line}\n{md}"),
        }
    }
    assert!(tables >= 1, "{md}");
    // The figures: plotters writes the label as XML text.
    for f in ["msqerr1.svg", "msqerr2.svg"] {
        let svg = std::fs::read_to_string(rep.join(f)).unwrap();
        assert!(!svg.contains("<img"), "{f}");
        assert!(svg.contains("M|&lt;img src=x onerror=alert(1)&gt;"), "{f}");
    }
}

/// A small arm in URDF text, named `name` (XML-escaped as written).
fn arm(name: &str) -> String {
    format!(
        r#"<?xml version="1.0"?>
<robot name="{name}">
  <link name="base"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <link name="l1"><inertial><origin xyz="0 0 0.1"/><mass value="1"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/></joint>
  <link name="l2"><inertial><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.001"/></inertial></link>
</robot>
"#
    )
}

#[test]
fn a_robot_name_lands_escaped_in_the_report() {
    let d = fresh_dir("hardening-text", "robot");
    // The results name a URDF arm by its <robot name>; the hostile one is
    // also in a file whose name is hostile (a file name holds no `/`).
    let hostile = "a|b<script>x.urdf";
    std::fs::write(d.join("plain.urdf"), arm("plain")).unwrap();
    std::fs::write(
        d.join(hostile),
        arm("a|b&lt;img src=x onerror=alert(1)&gt;"),
    )
    .unwrap();
    let text = format!(
        "[study]\nname = \"hostile-robot\"\n[base]\nduration = 0.2\n[grid]\nrobot = [\"plain.urdf\", \"{hostile}\"]\nmotor.gear_ratio = [20, 40]\n"
    );
    let res = d.join("res");
    let o = common::run_study(&d.join("study.toml"), &text, &res);
    assert!(o.status.success(), "{}", stderr(&o));
    let rep = d.join("rep");
    ok(&[
        "report",
        res.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
        "--x",
        "motor.gear_ratio",
        "--by",
        "robot",
    ]);
    let md = std::fs::read_to_string(rep.join("report.md")).unwrap();
    assert!(!md.contains("<img"), "{md}");
    assert!(
        md.contains("a\\|b&lt;img src=x onerror=alert(1)&gt;"),
        "{md}"
    );
    let rows: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(rows.len(), 4, "{md}");
    for line in rows {
        assert_eq!(cell_bars(line), 4, "{line}");
    }
    let svg = std::fs::read_to_string(rep.join("msqerr1.svg")).unwrap();
    assert!(!svg.contains("<img"), "{svg}");
    assert!(
        svg.contains("a|b&lt;img src=x onerror=alert(1)&gt;"),
        "{svg}"
    );
    // A name with a bidirectional override is refused at its line.
    std::fs::write(d.join("rlo.urdf"), arm("arm\u{202e}x")).unwrap();
    let f = d.join("rlo.toml");
    std::fs::write(&f, "[study]\nname = \"r\"\n[base]\nrobot = \"rlo.urdf\"\n").unwrap();
    let e = refused(
        &["expand", f.to_str().unwrap(), "--count"],
        "bidirectional formatting character U+202E",
    );
    assert!(e.contains("rlo.urdf:2"), "{e}");
}

/// The rows of a CSV file's lines as fields (RFC 4180 quoting).
fn csv_rows(text: &str) -> Vec<Vec<String>> {
    let mut rows = Vec::new();
    for line in text.lines() {
        let mut fields = Vec::new();
        let (mut field, mut quoted, mut chars) = (String::new(), false, line.chars().peekable());
        while let Some(c) = chars.next() {
            match (c, quoted) {
                ('"', true) if chars.peek() == Some(&'"') => {
                    chars.next();
                    field.push('"');
                }
                ('"', _) => quoted = !quoted,
                (',', false) => fields.push(std::mem::take(&mut field)),
                (c, _) => field.push(c),
            }
        }
        fields.push(field);
        rows.push(fields);
    }
    rows
}

#[test]
fn csv_outputs_neutralise_formulas_and_keep_numbers() {
    let d = fresh_dir("hardening-text", "csv");
    let res = hostile_results(&d);
    let r = res.to_str().unwrap();
    let best = d.join("best.csv");
    ok(&[
        "best",
        r,
        "--demand",
        "motor.gear_ratio",
        "--minimise",
        "msqerr1",
        "--allow-saturation",
        "--by",
        "motor_part_j1",
        "--out",
        best.to_str().unwrap(),
    ]);
    let bands = d.join("bands.csv");
    ok(&[
        "match",
        r,
        "--demand",
        "trajectory.move_time",
        "--supply",
        "motor.gear_ratio",
        "--metric",
        "msqerr1",
        "--threshold",
        "1e9",
        "--allow-saturation",
        "--by",
        "motor_part_j1",
        "--out",
        bands.to_str().unwrap(),
        "--figure",
        d.join("fig").to_str().unwrap(),
    ]);
    let listing = d.join("cases.csv");
    ok(&[
        "expand",
        d.join("study.toml").to_str().unwrap(),
        "--out",
        listing.to_str().unwrap(),
    ]);
    for (file, column) in [
        (&best, "motor_part_j1"),
        (&bands, "motor_part_j1"),
        (&listing, ""),
    ] {
        let text = std::fs::read_to_string(file).unwrap();
        let rows = csv_rows(&text);
        // No cell a spreadsheet would run.
        for row in &rows {
            for cell in row {
                assert!(
                    !cell.starts_with(['=', '+', '@', '\t', '\r'])
                        && (!cell.starts_with('-') || cell.parse::<f64>().is_ok()),
                    "{}: a formula cell {cell:?}\n{text}",
                    file.display()
                );
            }
        }
        if column.is_empty() {
            continue;
        }
        // The formula is kept, behind a quote and in quotes; the negative
        // number and every number column are as they were.
        assert!(
            text.contains(&format!("\"'{FORMULA}\"")),
            "{}:\n{text}",
            file.display()
        );
        let k = rows[0].iter().position(|h| h == column).unwrap();
        let parts: Vec<&str> = rows[1..].iter().map(|r| r[k].as_str()).collect();
        assert!(parts.contains(&"-0.5"), "{parts:?}");
    }
    // A motor name a spreadsheet would run, listed by `expand` on stdout
    // and in `--out`.
    let named = d.join("named");
    std::fs::create_dir_all(&named).unwrap();
    std::fs::write(
        named.join("motors.csv"),
        catalogue().replace(HOSTILE_MOTOR, "@SUM(1+1)*cmd"),
    )
    .unwrap();
    let f = named.join("study.toml");
    std::fs::write(&f, study().replace(HOSTILE_MOTOR, "@SUM(1+1)*cmd")).unwrap();
    let listed = named.join("cases.csv");
    let printed = ok(&["expand", f.to_str().unwrap()]);
    ok(&[
        "expand",
        f.to_str().unwrap(),
        "--out",
        listed.to_str().unwrap(),
    ]);
    for text in [printed, std::fs::read_to_string(&listed).unwrap()] {
        assert!(text.contains("\"'@SUM(1+1)*cmd\""), "{text}");
        assert!(!text.lines().any(|l| l.contains(",@")), "{text}");
    }
    // A per-joint list is one field, written once (not quoted twice).
    let f = d.join("lists.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"l\"\n[grid]\nmotor.gear_ratio = [10, [20, 30]]\n",
    )
    .unwrap();
    let printed = ok(&["expand", f.to_str().unwrap()]);
    assert!(printed.lines().any(|l| l == "1,20;30"), "{printed}");
    // Numbers in number columns stay plain.
    let rows = csv_rows(&std::fs::read_to_string(&best).unwrap());
    let k = rows[0].iter().position(|h| h == "msqerr1").unwrap();
    for r in &rows[1..] {
        assert!(r[k].parse::<f64>().is_ok(), "{:?}", r[k]);
    }
}

#[test]
fn a_path_run_takes_is_a_path_simulate_takes() {
    let d = fresh_dir("hardening-text", "paths");
    let odd = d.join("a\nb");
    std::fs::create_dir_all(&odd).unwrap();
    std::fs::write(odd.join("motors.csv"), catalogue()).unwrap();
    let f = odd.join("study.toml");
    std::fs::write(&f, study()).unwrap();
    let e = refused(
        &["expand", f.to_str().unwrap(), "--count"],
        "which holds a newline",
    );
    assert!(e.contains("study.toml:5:"), "at the catalogue's line: {e}");
    // Refused alike at `simulate`, which the `rerun:` commands would call.
    let path = odd.join("motors.csv");
    refused(
        &[
            "simulate",
            "--set",
            &format!("motor.catalog={}", path.display()),
        ],
        "control characters",
    );
    // A plain folder with spaces and quotes runs, and `best`'s rerun
    // command reruns its case.
    let plain = d.join("o d'd");
    std::fs::create_dir_all(&plain).unwrap();
    let res = hostile_results(&plain);
    let out = ok(&[
        "best",
        res.to_str().unwrap(),
        "--demand",
        "motor.gear_ratio",
        "--minimise",
        "msqerr1",
        "--allow-saturation",
    ]);
    let rerun = out
        .lines()
        .find_map(|l| l.trim().strip_prefix("rerun: "))
        .expect("a rerun command");
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(rerun.replacen("armsweep", env!("CARGO_BIN_EXE_armsweep"), 1))
        .output()
        .unwrap();
    assert!(o.status.success(), "{rerun}: {}", stderr(&o));
}

#[test]
fn invisible_formatting_characters_are_refused_where_control_characters_are() {
    let d = fresh_dir("hardening-text", "bidi");
    let rlo = '\u{202e}';
    for set in [
        format!("motor.model=M-60{rlo}"),
        format!("robot=arm{rlo}.urdf"),
        format!("motor.catalog=m{rlo}.csv"),
        format!("robot.tip_link=l2{rlo}"),
        "motor.model=M\u{200b}60".to_string(),
    ] {
        refused(
            &["simulate", "--set", &set],
            "invisible formatting characters",
        );
    }
    // A catalogue's motor name or any of its fields.
    for (name, part) in [(format!("M-60{rlo}"), "1"), ("M-60".into(), "x\u{2066}y")] {
        let text = format!("name,ra,ki,kb,jm,part\n{name},1,1,1,1,{part}\n");
        std::fs::write(d.join("m.csv"), text).unwrap();
        let study = "[study]\nname = \"b\"\n[base]\nrobot = \"planar2r\"\nmotor.catalog = \"m.csv\"\nmotor.model = \"M-60\"\n";
        let f = d.join("study.toml");
        std::fs::write(&f, study).unwrap();
        let e = refused(
            &["expand", f.to_str().unwrap(), "--count"],
            "bidirectional formatting character",
        );
        assert!(e.contains("m.csv:2:"), "{e}");
        // The message shows the character as an escape, never the character.
        assert!(!e.contains(rlo) && !e.contains('\u{2066}'), "{e}");
    }
    // A study's expression.
    let f = d.join("where.toml");
    std::fs::write(
        &f,
        format!("[study]\nname = \"w\"\nwhere = [\"payload_error >= 0 {rlo}\"]\n[grid]\npayload_error = [0, 0.1]\n"),
    )
    .unwrap();
    let e = refused(
        &["expand", f.to_str().unwrap(), "--count"],
        "bidirectional formatting character U+202E",
    );
    assert!(e.contains("where.toml:3:"), "{e}");
    // A Slurm script's values and paths.
    let s = d.join("s.toml");
    std::fs::write(
        &s,
        "[study]\nname = \"s\"\n[grid]\npayload_error = [0, 0.1]\n",
    )
    .unwrap();
    let out = d.join("out");
    refused(
        &[
            "slurm",
            s.to_str().unwrap(),
            "--tasks",
            "1",
            "--out",
            out.to_str().unwrap(),
            "--partition",
            &format!("gpu{rlo}"),
        ],
        "bidirectional formatting character",
    );
    refused(
        &[
            "slurm",
            s.to_str().unwrap(),
            "--tasks",
            "1",
            "--out",
            &format!("{}{rlo}", out.display()),
        ],
        "bidirectional formatting character",
    );
}

#[test]
fn an_escape_sequence_in_an_input_reaches_the_terminal_as_text() {
    let d = fresh_dir("hardening-text", "ansi");
    std::fs::write(
        d.join("m.csv"),
        "name,ra,ki,kb,jm\nA\u{1b}[2J\u{1b}[31m,1,1,1,1\n",
    )
    .unwrap();
    let o = armsweep(&[
        "simulate",
        "--set",
        &format!("motor.catalog={}", d.join("m.csv").display()),
        "--set",
        "motor.model=A",
    ]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(!e.contains('\u{1b}'), "a raw escape on the terminal: {e:?}");
    assert!(e.contains("the control character U+001B"), "{e}");
}

#[test]
fn an_expression_is_one_expression() {
    let d = fresh_dir("hardening-text", "chain");
    let res = hostile_results(&d);
    let r = res.to_str().unwrap();
    let chained = "msqerr1 > 1e9; msqerr1 >= 0";
    refused(
        &[
            "best",
            r,
            "--demand",
            "motor.gear_ratio",
            "--minimise",
            "msqerr1",
            "--require",
            chained,
        ],
        "`;` chains expressions",
    );
    refused(
        &[
            "match",
            r,
            "--demand",
            "trajectory.move_time",
            "--supply",
            "motor.gear_ratio",
            "--metric",
            "msqerr1",
            "--threshold",
            "1",
            "--require",
            chained,
        ],
        "`;` chains expressions",
    );
    refused(
        &[
            "best",
            r,
            "--demand",
            "motor.gear_ratio",
            "--minimise",
            "msqerr1",
            "--require",
            "msqerr1 = 1",
        ],
        "a comparison is `==`",
    );
    // In a study: `where` and `[derive]`, at their line.
    let cases = [
        (
            "where = [\"payload_error > 1; payload_error >= 0\"]",
            "`;` chains expressions",
        ),
        ("where = [\"payload_error = 0.1\"]", "a comparison is `==`"),
        (
            "where = [\"payload_error >= 0, payload_error < 1\"]",
            "`,` outside a function",
        ),
    ];
    for (line, needle) in cases {
        let f = d.join("w.toml");
        std::fs::write(
            &f,
            format!("[study]\nname = \"w\"\n{line}\n[grid]\npayload_error = [0, 0.1]\n"),
        )
        .unwrap();
        let e = refused(&["expand", f.to_str().unwrap(), "--count"], needle);
        assert!(e.contains("w.toml:3:"), "{e}");
    }
    let f = d.join("derive.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"d\"\n[grid]\npayload_error = [0, 0.1]\n[derive]\ntrajectory.omega = \"payload_error; 2\"\n",
    )
    .unwrap();
    let e = refused(
        &["expand", f.to_str().unwrap(), "--count"],
        "`;` chains expressions",
    );
    assert!(e.contains("derive.toml:6:"), "{e}");
}

#[test]
fn a_report_writes_its_files_only_under_plain_names() {
    let d = fresh_dir("hardening-text", "stems");
    for (name, needle) in [("", "is empty"), ("../up", "is a file stem")] {
        let decl = format!(
            "[[report.figure]]\nname = \"{name}\"\nx = \"payload_error\"\ny = \"msqerr1\"\n"
        );
        let f = d.join("study.toml");
        std::fs::write(
            &f,
            format!("[study]\nname = \"s\"\n[grid]\npayload_error = [0, 0.1]\n{decl}"),
        )
        .unwrap();
        let e = refused(&["expand", f.to_str().unwrap(), "--count"], needle);
        assert!(e.contains("study.toml:6:"), "{e}");
    }
}

#[test]
fn printed_commands_name_odd_folders_as_one_shell_word() {
    let d = fresh_dir("hardening-text", "hints");
    let f = d.join("study.toml");
    std::fs::write(
        &f,
        "[study]\nname = \"h\"\n[base]\nduration = 0.1\n[grid]\npayload_error = [0, 0.1]\n",
    )
    .unwrap();
    let canary = d.join("pwned");
    let out = d.join(format!("o d'd $(touch {})", canary.display()));
    let o = armsweep(&["run", f.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let hint = e
        .lines()
        .find_map(|l| l.strip_prefix("read them: "))
        .unwrap_or_else(|| panic!("no hint in {e}"));
    // Run the hint's folder change, not the reader: it must land in `out`
    // and run nothing else.
    let cd = hint.split(" && ").next().unwrap();
    assert!(cd.starts_with("cd "), "{hint}");
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg(format!("{cd} && pwd"))
        .output()
        .unwrap();
    assert_eq!(
        stdout(&o).trim_end(),
        std::fs::canonicalize(&out).unwrap().display().to_string(),
        "{hint}"
    );
    assert!(!canary.exists(), "the hint ran a command substitution");
}

#[test]
fn status_shows_a_hostile_file_name_as_text() {
    let d = fresh_dir("hardening-text", "status");
    let f = d.join("study.toml");
    let res = d.join("res");
    let o = common::run_study(
        &f,
        "[study]\nname = \"st\"\n[base]\nduration = 0.1\n[grid]\npayload_error = [0, 0.1]\n",
        &res,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::write(res.join("part-00000\u{1b}[2J\u{1b}[31m.parquet"), "x").unwrap();
    let o = armsweep(&["status", res.to_str().unwrap()]);
    let out = stdout(&o);
    assert!(
        !out.contains('\u{1b}'),
        "a raw escape on the terminal: {out:?}"
    );
    assert!(
        out.contains("part-00000\\u{1b}[2J\\u{1b}[31m.parquet"),
        "{out}"
    );
}
