//! Hardening, round 3 (issue 33): the files a study reads (URDF arms, motor
//! catalogues, the study file itself, and what a results folder holds) are
//! untrusted input. A FIFO, a device, a folder, a file above its size limit,
//! XML nested without end or a catalogue of a million rows is refused with
//! exit code 2 and a located message, quickly: never a hang, an abort or a
//! panic. Every run here is killed after a deadline, so that a hang fails
//! its test instead of stalling the suite.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{fresh_dir, stderr};

/// Longer than any of these runs takes (they take milliseconds): reaching
/// it means a hang.
const DEADLINE: Duration = Duration::from_secs(60);

/// Runs `armsweep ARGS` (stdout and stderr to files, so that no pipe fills),
/// killed and failed if it outlives [`DEADLINE`].
fn armsweep_within(args: &[&str]) -> Output {
    let dir = fresh_dir("hardening-inputs-out", &format!("{:x}", fnv(args)));
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    let mut child = Command::new(env!("CARGO_BIN_EXE_armsweep"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).unwrap())
        .stderr(std::fs::File::create(&err).unwrap())
        .spawn()
        .expect("binary runs");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > DEADLINE {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{args:?} still ran after {DEADLINE:?}: killed");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let output = Output {
        status,
        stdout: std::fs::read(&out).unwrap(),
        stderr: std::fs::read(&err).unwrap(),
    };
    let _ = std::fs::remove_dir_all(&dir);
    output
}

fn fnv(args: &[&str]) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    for b in args.join("\0").bytes() {
        h = (h ^ b as u64).wrapping_mul(0x100000001b3);
    }
    h
}

/// Runs `args`, expects exit code 2, every `needle` in the error, and no panic.
fn refused(args: &[&str], needles: &[&str]) -> String {
    let o = armsweep_within(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for needle in needles {
        assert!(e.contains(needle), "{args:?}: wanted `{needle}` in\n{e}");
    }
    assert!(!e.contains("panicked"), "{e}");
    e
}

/// Makes a FIFO at `path`.
#[cfg(unix)]
fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: a valid NUL-terminated path.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0, "{path:?}");
}

/// A file of `len` bytes that takes no disk (a sparse file of zeros).
fn sparse(path: &Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

/// The special files each loader must refuse, as (file name, what the
/// message says): a FIFO that no process writes, /dev/zero and a symlink to
/// it, a folder, and a sparse file above every limit.
#[cfg(unix)]
fn special_files(dir: &Path, ext: &str) -> Vec<(PathBuf, &'static str)> {
    let fifo = dir.join(format!("fifo.{ext}"));
    mkfifo(&fifo);
    let zero = dir.join(format!("zero.{ext}"));
    std::os::unix::fs::symlink("/dev/zero", &zero).unwrap();
    let folder = dir.join(format!("folder.{ext}"));
    std::fs::create_dir(&folder).unwrap();
    let big = dir.join(format!("big.{ext}"));
    sparse(&big, 200 << 20);
    let mut out = vec![
        (fifo, "it is a FIFO (named pipe), not a regular file"),
        (zero, "it is a character device, not a regular file"),
        (folder, "it is a folder, not a regular file"),
        (big, "it is 200 MiB, more than the 16 MiB armsweep takes"),
    ];
    // (A robot or a catalogue is a file by its name's ending.)
    if ext == "toml" {
        out.push((PathBuf::from("/dev/zero"), "it is a character device"));
    }
    out
}

#[cfg(unix)]
#[test]
fn a_study_naming_a_special_file_as_its_robot_or_catalogue_is_refused_at_once() {
    let d = fresh_dir("hardening-inputs", "special-study");
    let study = d.join("study.toml");
    let out = d.join("out");
    for (ext, key, extra) in [
        ("urdf", "robot", ""),
        ("csv", "motor.catalog", "motor.model = \"A\"\n"),
    ] {
        for (file, why) in special_files(&d, ext) {
            let text = format!(
                "[study]\nname = \"s\"\n[base]\n{key} = \"{}\"\n{extra}duration = 0.2\n",
                file.display()
            );
            std::fs::write(&study, text).unwrap();
            let e = refused(
                &[
                    "run",
                    study.to_str().unwrap(),
                    "--out",
                    out.to_str().unwrap(),
                ],
                &[why],
            );
            assert!(e.contains("study.toml:4:"), "{file:?}: {e}");
            assert!(!out.exists(), "nothing written for {file:?}");
            // `--set` names the file the same way.
            let set = format!("{key}={}", file.display());
            let mut args = vec!["simulate", "--set", &set];
            if ext == "csv" {
                args.extend(["--set", "motor.model=A"]);
            }
            refused(&args, &[why]);
        }
    }
}

#[cfg(unix)]
#[test]
fn a_study_file_that_is_a_special_file_is_refused_at_once() {
    let d = fresh_dir("hardening-inputs", "special-self");
    for (file, why) in special_files(&d, "toml") {
        let f = file.to_str().unwrap();
        let out = d.join("out");
        refused(
            &["run", f, "--out", out.to_str().unwrap()],
            &["cannot read the study file", why],
        );
        refused(&["expand", f], &["cannot read the study file", why]);
        assert!(!out.exists());
    }
}

#[cfg(unix)]
#[test]
fn the_library_loaders_refuse_special_files() {
    use armsweep_study::robots::{catalog, urdf};
    let d = fresh_dir("hardening-inputs", "special-lib");
    for (file, why) in special_files(&d, "urdf") {
        let e = urdf::load(&file, None).unwrap_err();
        assert_eq!(e.file, file.display().to_string());
        assert!(e.message.contains(why), "{file:?}: {e}");
    }
    for (file, why) in special_files(&d, "csv") {
        let e = catalog::load(&file).unwrap_err();
        assert!(e.message.contains(why), "{file:?}: {e}");
    }
    for (file, why) in special_files(&d, "toml") {
        let e = armsweep_study::load(&file).unwrap_err();
        assert!(e.message.contains(why), "{file:?}: {e}");
    }
    // At the limit a file is read (and refused for what it holds), one byte
    // beyond it is refused unread.
    let at = d.join("at.urdf");
    sparse(&at, armsweep_study::input::MAX_URDF_BYTES);
    let e = urdf::load(&at, None).unwrap_err();
    assert!(!e.message.contains("armsweep takes"), "{e}");
    // (A new name: a process keeps the first version of a file it read.)
    let beyond = d.join("beyond.urdf");
    sparse(&beyond, armsweep_study::input::MAX_URDF_BYTES + 1);
    let e = urdf::load(&beyond, None).unwrap_err();
    assert!(e.message.contains("more than the 16 MiB"), "{e}");
}

/// A URDF nested 20,000 deep aborted on a stack overflow (exit 134); one
/// of 500,000 unclosed `<joint ` openings ran for minutes.
#[test]
fn hostile_xml_is_refused_at_its_line() {
    let d = fresh_dir("hardening-inputs", "xml");
    let deep = d.join("deep.urdf");
    std::fs::write(
        &deep,
        format!(
            "<robot name=\"r\">\n{}{}</robot>\n",
            "<a>".repeat(20_000),
            "</a>".repeat(20_000)
        ),
    )
    .unwrap();
    let set = format!("robot={}", deep.display());
    refused(
        &["simulate", "--set", &set],
        &["deep.urdf:2: elements nest more than 100 deep"],
    );
    let unclosed = d.join("unclosed.urdf");
    std::fs::write(
        &unclosed,
        format!("<robot name=\"r\">\n{}", "<joint \n".repeat(500_000)),
    )
    .unwrap();
    let set = format!("robot={}", unclosed.display());
    refused(
        &["simulate", "--set", &set],
        &["unclosed.urdf:2: not well-formed XML"],
    );
    // In a study, the same refusal at the robot's line.
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"x\"\n[base]\nrobot = \"deep.urdf\"\n",
    )
    .unwrap();
    refused(
        &["expand", study.to_str().unwrap()],
        &["study.toml:4:", "nest more than 100 deep"],
    );
}

const HEADER: &str = "name,ra,la,ki,kb,jm,bm,i_cont,i_peak,price\n";

fn motor_row(i: usize) -> String {
    format!("M-{i:07},1.0,1e-3,0.1,0.1,1e-5,1e-6,2.0,20.0,100.5\n")
}

/// A catalogue of 10^6 rows (52 MB) did not load within a minute; one at
/// the row limit loads (the names are checked with a map), one beyond is
/// refused at its line; a spreadsheet's byte-order mark is accepted.
#[test]
fn large_catalogues_load_or_are_refused_with_their_limits() {
    let d = fresh_dir("hardening-inputs", "catalogue");
    let mut text = String::from(HEADER);
    for i in 0..armsweep_study::robots::catalog::MAX_MOTORS {
        text.push_str(&motor_row(i));
    }
    let full = d.join("full.csv");
    std::fs::write(&full, &text).unwrap();
    let catalog = format!("motor.catalog={}", full.display());
    let o = armsweep_within(&[
        "simulate",
        "--set",
        &catalog,
        "--set",
        "motor.model=M-0099999",
        "--set",
        "duration=0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    text.push_str(&motor_row(100_000));
    std::fs::write(&full, &text).unwrap();
    refused(
        &[
            "simulate",
            "--set",
            &catalog,
            "--set",
            "motor.model=M-0000001",
        ],
        &["full.csv:100002: more than 100000 motors"],
    );
    // A million rows is above the size limit: refused before it is read.
    let million = d.join("million.csv");
    let mut f = std::io::BufWriter::new(std::fs::File::create(&million).unwrap());
    use std::io::Write;
    f.write_all(HEADER.as_bytes()).unwrap();
    for i in 0..1_000_000 {
        f.write_all(motor_row(i).as_bytes()).unwrap();
    }
    drop(f);
    let catalog = format!("motor.catalog={}", million.display());
    refused(
        &[
            "simulate",
            "--set",
            &catalog,
            "--set",
            "motor.model=M-0000001",
        ],
        &["million.csv: cannot read the motor catalogue: it is 49.6 MiB (52000043 bytes), more than the 16 MiB"],
    );
    // A byte-order mark, as spreadsheet programs write one.
    let bom = d.join("bom.csv");
    std::fs::write(&bom, format!("\u{feff}{HEADER}{}", motor_row(1))).unwrap();
    let catalog = format!("motor.catalog={}", bom.display());
    let o = armsweep_within(&[
        "simulate",
        "--set",
        &catalog,
        "--set",
        "motor.model=M-0000001",
        "--set",
        "duration=0.2",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // (57 MB of catalogues: not left behind.)
    let _ = std::fs::remove_dir_all(&d);
}

/// Two extra columns whose names normalise alike wrote two Parquet fields
/// named `motor_a_b_j1`: refused at the header, naming both.
#[test]
fn catalogue_columns_that_would_share_a_results_column_are_refused() {
    let d = fresh_dir("hardening-inputs", "collide");
    std::fs::write(
        d.join("m.csv"),
        "name,ra,la,ki,kb,jm,a b,a-b\nA,1.0,1e-3,0.1,0.1,1e-5,1,2\n",
    )
    .unwrap();
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"c\"\n[base]\nmotor.catalog = \"m.csv\"\nmotor.model = \"A\"\nduration = 0.2\n",
    )
    .unwrap();
    let out = d.join("out");
    refused(
        &[
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        &[
            "study.toml:4:",
            "m.csv:1: columns 7 `a b` and 8 `a-b` would both be the results column `motor_a_b_jN`",
        ],
    );
    assert!(!out.exists());
}

/// What a results folder holds is read by `status`, `report`, `best` and
/// `run --resume`: a FIFO or a device in place of the study's copy, a
/// manifest or a part hung each of them.
#[cfg(unix)]
#[test]
fn special_files_in_a_results_folder_are_refused_without_a_hang() {
    let d = fresh_dir("hardening-inputs", "folder");
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"f\"\n[base]\nduration = 0.2\n[grid]\npayload_error = [0.0, 0.1]\n",
    )
    .unwrap();
    let good = d.join("good");
    let o = armsweep_within(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        good.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = d.join("report");
    for name in [
        armsweep_study::STUDY_COPY_FILE,
        armsweep_study::MANIFEST_FILE,
        "part-00000.parquet",
    ] {
        for fifo in [true, false] {
            let bad = d.join("bad");
            let _ = std::fs::remove_dir_all(&bad);
            std::fs::create_dir(&bad).unwrap();
            for e in std::fs::read_dir(&good).unwrap().flatten() {
                std::fs::copy(e.path(), bad.join(e.file_name())).unwrap();
            }
            std::fs::remove_file(bad.join(name)).unwrap();
            if fifo {
                mkfifo(&bad.join(name));
            } else {
                std::os::unix::fs::symlink("/dev/zero", bad.join(name)).unwrap();
            }
            let what = if fifo { "a FIFO" } else { "a character device" };
            let b = bad.to_str().unwrap();
            for args in [
                vec!["status", b],
                vec!["report", b, "--out", report.to_str().unwrap()],
                vec![
                    "run",
                    study.to_str().unwrap(),
                    "--out",
                    b,
                    "--resume",
                    "--quiet",
                ],
            ] {
                let o = armsweep_within(&args);
                let e = stderr(&o);
                assert!(!e.contains("panicked"), "{args:?}: {e}");
                // The study's copy only adds to what a folder says: without
                // it `status` and `--resume` go on; everything else fails.
                if name == armsweep_study::STUDY_COPY_FILE && args[0] != "report" {
                    continue;
                }
                assert!(!o.status.success(), "{name} as {what}, {args:?}: {e}");
                // (`report` reads whichever manifests it can, and says none is.)
                let said = if name == armsweep_study::MANIFEST_FILE && args[0] == "report" {
                    "no readable"
                } else {
                    what
                };
                let all = format!("{e}{}", common::stdout(&o));
                assert!(all.contains(said), "{name} as {what}, {args:?}: {all}");
            }
        }
    }
}

/// The lock file is the one file armsweep writes in place: a results folder
/// whose `.armsweep-lock` was a symlink had its target overwritten with the
/// run's pid. It is opened without following a symlink and must be a
/// regular file.
#[cfg(unix)]
#[test]
fn a_lock_file_that_is_a_symlink_or_a_fifo_is_refused_and_its_target_kept() {
    let d = fresh_dir("hardening-inputs", "lock");
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"l\"\n[base]\nduration = 0.2\n[grid]\npayload_error = [0.0, 0.1]\n",
    )
    .unwrap();
    let out = d.join("out");
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            study.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--quiet",
        ];
        args.extend(extra);
        armsweep_within(&args)
    };
    assert!(run(&[]).status.success());
    let lock = out.join(".armsweep-lock");
    let victim = d.join("victim.txt");
    std::fs::write(&victim, "precious").unwrap();
    std::fs::remove_file(&lock).unwrap();
    std::os::unix::fs::symlink(&victim, &lock).unwrap();
    let o = run(&["--resume"]);
    assert_eq!(o.status.code(), Some(2), "an input to fix: {}", stderr(&o));
    assert!(
        stderr(&o).contains("is a symbolic link, not the lock file armsweep makes"),
        "{}",
        stderr(&o)
    );
    assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
    std::fs::remove_file(&lock).unwrap();
    mkfifo(&lock);
    let o = run(&["--resume"]);
    assert_eq!(o.status.code(), Some(2), "an input to fix: {}", stderr(&o));
    assert!(
        stderr(&o).contains("is not a regular file"),
        "{}",
        stderr(&o)
    );
    // The lock armsweep makes itself still works.
    std::fs::remove_file(&lock).unwrap();
    assert!(run(&["--resume"]).status.success());
}

/// Two catalogues of one study whose headers make one results column
/// (`Part Number`, `part-number`) write it once, each row its motor's value.
#[test]
fn headers_of_two_catalogues_that_make_one_column_write_it_once() {
    use arrow::array::{Array, StringArray, UInt64Array};
    use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
    let d = fresh_dir("hardening-inputs", "two-catalogues");
    std::fs::write(
        d.join("one.csv"),
        "name,ra,ki,kb,jm,Part Number\nA,1.0,0.1,0.1,1e-5,P-1\n",
    )
    .unwrap();
    std::fs::write(
        d.join("two.csv"),
        "name,ra,ki,kb,jm,part-number\nA,1.0,0.1,0.1,1e-5,Q-2\n",
    )
    .unwrap();
    let study = d.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nname = \"two\"\n[base]\nmotor.model = \"A\"\nduration = 0.2\n[grid]\nmotor.catalog = [\"one.csv\", \"two.csv\"]\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = armsweep_within(&[
        "run",
        study.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let part = std::fs::File::open(out.join("part-00000.parquet")).unwrap();
    let batch = ParquetRecordBatchReaderBuilder::try_new(part)
        .unwrap()
        .build()
        .unwrap()
        .next()
        .unwrap()
        .unwrap();
    let schema = batch.schema();
    let named: Vec<&str> = schema
        .fields()
        .iter()
        .map(|f| f.name().as_str())
        .filter(|n| n.starts_with("motor_part_number"))
        .collect();
    assert_eq!(named, ["motor_part_number_j1", "motor_part_number_j2"]);
    let ids = batch.column_by_name("case_id").unwrap();
    let ids = ids.as_any().downcast_ref::<UInt64Array>().unwrap();
    let parts = batch.column_by_name("motor_part_number_j1").unwrap();
    let parts = parts.as_any().downcast_ref::<StringArray>().unwrap();
    let mut got: Vec<(u64, &str)> = (0..batch.num_rows())
        .map(|i| (ids.value(i), parts.value(i)))
        .collect();
    got.sort_unstable();
    assert_eq!(got, [(0, "P-1"), (1, "Q-2")]);
}
