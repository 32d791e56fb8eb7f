//! `armsweep expand` and `armsweep run`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::progress::human_duration;
use crate::progress::Shown;
use crate::CliError;
use armsweep_study::text::{csv_field, shell_word, visible};
use armsweep_study::{CaseError, RunError, RunOptions, Shard, Study, TableFormat};

fn load(file: &Path) -> Result<Study, CliError> {
    armsweep_study::load(file).map_err(|e| CliError::Input(e.to_string()))
}

impl From<CaseError> for CliError {
    fn from(e: CaseError) -> Self {
        CliError::Runtime(e.to_string())
    }
}

/// A closed pipe (`| head`) ends the listing quietly.
fn write_err(e: std::io::Error) -> CliError {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        CliError::Quiet
    } else {
        CliError::Runtime(format!("cannot write to standard output: {e}"))
    }
}

pub fn expand(file: &Path, count: bool, out: Option<&Path>) -> Result<(), CliError> {
    if let Some(p) = out {
        crate::app::usable_output_file(p)?;
    }
    let format = match out {
        Some(p) => Some(TableFormat::from_path(p).ok_or_else(|| {
            CliError::Input(format!(
                "--out {}: the file name must end in .csv or .parquet",
                p.display()
            ))
        })?),
        None => None,
    };
    let s = load(file)?;
    if let Some(search) = &s.search {
        // The coarse round is known now; the rounds after it depend on its
        // outcomes, so only their largest size is.
        let coarse = s.cells().saturating_mul(search.grid.initial);
        let most = s.cells() * search.grid.max_cases(2);
        let note = format!(
            "search over {}: {} cells × {} coarse points = {coarse} cases in round 0, then at most {} rounds of bisection; \
             at most {most} cases in all with two edges per cell (cells × (initial + rounds × transitions), more for a cell with more outcome changes)",
            search.supply.name,
            s.cells(),
            search.grid.initial,
            search.grid.rounds(),
        );
        if count {
            println!("{coarse}");
            eprintln!("{note}");
            eprintln!("{}", estimate(&s, most, "at most"));
            return Ok(());
        }
        eprintln!("{note}; listing round 0");
    }
    if count && s.filters.is_empty() {
        // Without `where` filters every case of the product is kept.
        let total = s.total().expect("a loaded study has a size");
        println!("{total}");
        eprintln!("{}", estimate(&s, total, ""));
        return Ok(());
    }
    if count {
        let mut kept = 0u64;
        for id in 0..s.total().expect("a loaded study has a size") {
            if s.case(id)?.is_some() {
                kept += 1;
            }
        }
        println!("{kept}");
        eprintln!("{}", estimate(&s, kept, ""));
        return Ok(());
    }
    if let (Some(p), Some(format)) = (out, format) {
        let n = s
            .write_listing(p, format)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        eprintln!("{n} cases written to {}", p.display());
        return Ok(());
    }
    // The same CSV fields as `--out` writes (quoted where needed, formulas
    // neutralised: docs/results.md).
    let line = |cells: &[String]| -> String {
        cells
            .iter()
            .map(|c| csv_field(c, true))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut w = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(w, "{}", line(&s.listing_header())).map_err(write_err)?;
    s.for_each_listed::<CliError>(|id, cells| {
        writeln!(w, "{id},{}", line(&cells)).map_err(write_err)
    })?;
    w.flush().map_err(write_err)
}

/// The time `cases` of study `s` would take on this machine's cores as it
/// is loaded now, from cases timed across the study on all of them at once
/// (as `run` estimates before it starts), with its uncertainty and what it
/// assumes.
fn estimate(s: &armsweep_study::Study, cases: u64, qualifier: &str) -> String {
    let threads = crate::app::cores();
    let e = match armsweep_study::estimate_time(s, threads) {
        Ok(e) => e,
        Err(e) => return format!("no estimate: {e}"),
    };
    format!(
        "on {threads} thread{}: {}; {:.2e} s per case on each thread, timed on this machine across the study",
        if threads == 1 { "" } else { "s" },
        crate::progress::estimate_text(qualifier, e.seconds(cases), e.relative, e.cores),
        e.per_case * threads as f64
    )
}

/// Exit code of a run stopped by a signal: "interrupted, resume me".
pub const EXIT_INTERRUPTED: i32 = 75;

/// Signals closer together than this count as one: `timeout -s INT` and a
/// terminal deliver SIGINT to both the process and its group.
const SIGNAL_WINDOW: std::time::Duration = std::time::Duration::from_secs(1);

/// SIGTERM or Ctrl-C: stop taking chunks and let those in flight finish for
/// `grace` seconds; a second signal (more than [`SIGNAL_WINDOW`] after the
/// first), or the end of the grace period, abandons them (their temporary
/// files are removed). Finished parts are whole files, so the run resumes
/// exactly where it stopped.
fn install_stop_handler(
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    resume_line: std::sync::Arc<std::sync::Mutex<String>>,
    out_dir: std::sync::Arc<std::sync::Mutex<Option<PathBuf>>>,
    grace: u64,
) {
    let first: std::sync::Arc<std::sync::Mutex<Option<std::time::Instant>>> = Default::default();
    let _ = ctrlc::set_handler(move || {
        use std::sync::atomic::Ordering;
        let abandon = {
            let resume_line = resume_line.clone();
            let out_dir = out_dir.clone();
            move |why: &str| {
                if let Some(dir) = out_dir.lock().unwrap_or_else(|e| e.into_inner()).as_ref() {
                    armsweep_study::remove_own_temporaries(dir);
                }
                let line = resume_line
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .clone();
                if line.is_empty() {
                    eprintln!("\ninterrupted ({why}) before any case ran");
                } else {
                    eprintln!("\ninterrupted ({why}): every finished part is kept; continue with\n  {line}");
                }
                std::process::exit(EXIT_INTERRUPTED);
            }
        };
        let mut at = first.lock().unwrap_or_else(|e| e.into_inner());
        match *at {
            Some(t) if t.elapsed() < SIGNAL_WINDOW => return,
            Some(_) => abandon("second signal"),
            None => *at = Some(std::time::Instant::now()),
        }
        drop(at);
        stop.store(true, Ordering::SeqCst);
        eprintln!("\nstopping: no new chunks; the chunks in flight get {grace} s to finish (a second signal stops at once)");
        std::thread::spawn(move || {
            std::thread::sleep(std::time::Duration::from_secs(grace));
            abandon("grace period over");
        });
    });
}

/// A results folder must be creatable and writable: a read-only place is an
/// unusable path (exit 2), found before any work.
fn writable_folder(dir: &Path) -> Result<(), CliError> {
    let unusable = |e: std::io::Error| {
        CliError::Input(format!(
            "{}: cannot write results there ({e}); choose a folder you can write",
            dir.display()
        ))
    };
    std::fs::create_dir_all(dir).map_err(unusable)?;
    let probe = dir.join(format!(".armsweep-write-test-{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(unusable)?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// `--shard I/N` or `auto` (from Slurm's array variables).
pub fn parse_shard(arg: Option<&str>) -> Result<Shard, CliError> {
    let Some(arg) = arg else {
        return Ok(Shard::WHOLE);
    };
    let bad = |why: String| CliError::Input(format!("--shard {arg}: {why}"));
    let (index, count) = if arg == "auto" {
        let var = |name: &str| {
            std::env::var(name).ok().map(|v| {
                v.trim()
                    .parse::<u64>()
                    .map_err(|_| bad(format!("{name} = `{v}` is not a whole number")))
            })
        };
        let id = var("SLURM_ARRAY_TASK_ID").transpose()?.ok_or_else(|| {
            bad(
                "not inside a Slurm job array (SLURM_ARRAY_TASK_ID is unset); give --shard I/N"
                    .into(),
            )
        })?;
        let count = var("SLURM_ARRAY_TASK_COUNT")
            .transpose()?
            .ok_or_else(|| bad("SLURM_ARRAY_TASK_COUNT is unset".into()))?;
        let min = var("SLURM_ARRAY_TASK_MIN").transpose()?.unwrap_or(0);
        (
            id.checked_sub(min).ok_or_else(|| {
                bad(format!(
                    "task id {id} is below SLURM_ARRAY_TASK_MIN = {min}"
                ))
            })?,
            count,
        )
    } else {
        let (i, n) = arg
            .split_once('/')
            .ok_or_else(|| bad("write I/N, e.g. --shard 0/8, or --shard auto".into()))?;
        let num = |x: &str| {
            x.trim()
                .parse::<u64>()
                .map_err(|_| bad(format!("`{x}` is not a whole number")))
        };
        (num(i)?, num(n)?)
    };
    if count == 0 || index >= count {
        return Err(bad(format!("shard {index} of {count}: need 0 <= I < N")));
    }
    Ok(Shard { index, count })
}

pub fn run(
    file: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    (resume, force, quiet): (bool, bool, bool),
    shard: Option<&str>,
    grace: u64,
) -> Result<(), CliError> {
    // The signal handler first, so that a SIGTERM in the first milliseconds
    // (while the study loads) still ends in exit 75, not 143.
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let resume_line = std::sync::Arc::new(std::sync::Mutex::new(String::new()));
    let out_for_signal = std::sync::Arc::new(std::sync::Mutex::new(None::<PathBuf>));
    install_stop_handler(
        stop.clone(),
        resume_line.clone(),
        out_for_signal.clone(),
        grace,
    );
    let shard = parse_shard(shard)?;
    let threads = crate::threads_or_all(threads)?;
    let s = load(file)?;
    let out_dir = out.unwrap_or_else(|| PathBuf::from("results").join(&s.name));
    crate::app::usable_output_dir(&out_dir)?;
    writable_folder(&out_dir)?;
    let resume_text = format!(
        "armsweep run {} --out {}{} --resume",
        shell_word(&file.display().to_string()),
        shell_word(&out_dir.display().to_string()),
        if shard.count > 1 {
            format!(" --shard {}/{}", shard.index, shard.count)
        } else {
            String::new()
        }
    );
    *resume_line.lock().unwrap_or_else(|e| e.into_inner()) = resume_text.clone();
    *out_for_signal.lock().unwrap_or_else(|e| e.into_inner()) = Some(out_dir.clone());
    let resume_line = resume_text;
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        threads,
        resume,
        force,
        calibrate: !quiet,
        shard,
        stop: Some(stop),
    };
    let summary = armsweep_study::run(&s, &opts, &Shown::new(quiet)).map_err(|e| {
        let text = match run_hint(&e) {
            Some(hint) => format!("{e}: {hint}"),
            None => e.to_string(),
        };
        if e.is_input() {
            CliError::Input(text)
        } else {
            CliError::Runtime(text)
        }
    })?;
    if summary.interrupted {
        eprintln!(
            "interrupted: {} cases ran, every finished part is kept; continue with\n  {resume_line}",
            summary.ran
        );
        return Err(CliError::Exit(EXIT_INTERRUPTED));
    }
    if summary.owned_chunks == 0 {
        eprintln!(
            "shard {}/{}: the study has {} chunk{}, none of them this shard's; nothing to do",
            shard.index,
            shard.count,
            summary.total_chunks,
            if summary.total_chunks == 1 { "" } else { "s" }
        );
        return Ok(());
    }
    if !quiet {
        let secs = summary.wall.as_secs_f64();
        let c = summary.counts;
        eprintln!(
            "done: {} cases run in {} ({:.0} cases/s; ok {}, diverged {}, error {}){}",
            summary.ran,
            human_duration(secs),
            summary.ran as f64 / secs.max(1e-9),
            c.ok,
            c.diverged,
            c.error,
            if summary.skipped_done > 0 {
                format!(", {} were already done", summary.skipped_done)
            } else {
                String::new()
            }
        );
        if summary.undersampled > 0 {
            eprintln!(
                "warning: in {} of these cases trajectory.omega is above pi/control.period: the controller samples \
                 the path too coarsely to follow it, and their figures describe aliasing",
                summary.undersampled
            );
        }
        if summary.amplifying > 0 {
            eprintln!(
                "warning: in {} of these cases the RK4 prediction amplifies the controller's fastest mode \
                 (column prediction_amplification > 1) and their errors may measure the predictor rather than the arm; \
                 a smaller control.prediction_step or control.prediction_method = \"linear\" avoids it (docs/model.md section 6)",
                summary.amplifying
            );
        }
        if s.search.is_some() {
            let root = armsweep_study::search_root(&out_dir, shard);
            eprintln!(
                "results: {} rows in {}/round-*/part-*.parquet, one folder per search round ({}); `armsweep match {}` reads the bands with the study's criterion",
                summary.rows,
                root.display(),
                armsweep_study::search_record(&root).map_or(String::new(), |r| format!("{} rounds", r.rounds)),
                shell_word(&out_dir.display().to_string())
            );
            eprintln!(
                "read them: {}",
                in_folder(&out_dir, |d| {
                    format!("python -c \"import polars as pl; print(pl.read_parquet('{d}/**/part-*.parquet'))\"")
                })
            );
            eprintln!(
                "       or: {}",
                in_folder(&out_dir, |d| {
                    format!("duckdb -c \"SELECT search_round, count(*) FROM '{d}/**/part-*.parquet' GROUP BY search_round\"")
                })
            );
            return Ok(());
        }
        if shard.count > 1 {
            eprintln!(
                "results: this shard's {} parts hold {} rows, in {}/part-*.parquet beside the other shards' (`armsweep status {}` tells how far the whole study is)",
                summary.owned_chunks,
                summary.rows,
                out_dir.display(),
                shell_word(&out_dir.display().to_string())
            );
        } else {
            eprintln!(
                "results: {} rows in {}/part-*.parquet (_manifest.json and _study.toml beside them)",
                summary.rows,
                out_dir.display()
            );
        }
        eprintln!(
            "read them: {}",
            in_folder(&out_dir, |d| {
                format!("duckdb -c \"SELECT status, count(*), avg(msqerr1) FROM '{d}/part-*.parquet' GROUP BY status\"")
            })
        );
        eprintln!(
            "       or: {}",
            in_folder(&out_dir, |d| format!(
                "python -c \"import polars as pl; print(pl.read_parquet('{d}/part-*.parquet'))\""
            ))
        );
    }
    Ok(())
}

/// A printed command that reads the folder `dir` (`command(d)` names it as
/// `d` inside its quotes): with the path in place when it is a plain shell
/// word, else run in the folder (`cd 'DIR' && …`), so that pasting it runs
/// what it says whatever the folder's name holds (quotes, `$`, spaces).
fn in_folder(dir: &Path, command: impl Fn(&str) -> String) -> String {
    let d = dir.display().to_string();
    if shell_word(&d) == d {
        command(&d)
    } else {
        format!("cd {} && {}", shell_word(&d), command("."))
    }
}

/// `armsweep status DIR [--json]`.
pub fn status(dirs: &[PathBuf], json: bool, quick: bool, per_shard: bool) -> Result<(), CliError> {
    if let [dir] = dirs {
        if let Some(st) = armsweep_study::search_status(dir, quick) {
            return search_status(&st.map_err(|e| CliError::Input(e.to_string()))?, json);
        }
    }
    let st =
        armsweep_study::folders_status(dirs, quick).map_err(|e| CliError::Input(e.to_string()))?;
    let ranges = |r: &[(u64, u64)]| -> Vec<String> {
        r.iter()
            .map(|(a, b)| {
                if a == b {
                    a.to_string()
                } else {
                    format!("{a}-{b}")
                }
            })
            .collect()
    };
    let done: u64 = st.shards.iter().map(|s| s.chunks_done).sum();
    let cases: u64 = st.shards.iter().map(|s| s.cases_done).sum();
    if json {
        let shards: Vec<serde_json::Value> = st
            .shards
            .iter()
            .map(|s| {
                serde_json::json!({
                    "shard": s.shard.map(|x| format!("{}/{}", x.index, x.count)),
                    "chunks": s.chunks,
                    "chunks_done": s.chunks_done,
                    "cases_done": s.cases_done,
                    "ok": s.ok,
                    "diverged": s.diverged,
                    "error": s.error,
                    "missing_chunks": ranges(&s.missing),
                    "finished": s.finished,
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "study": st.study_name,
                "total_cases": st.total_cases,
                "chunk_size": st.chunk_size,
                "chunks": st.chunks,
                "chunks_done": done,
                "cases_done": cases,
                "complete": st.complete(),
                "shards": shards,
                "invalid_parts": st.invalid.iter().map(|(n, w)| serde_json::json!({"part": n, "why": w})).collect::<Vec<_>>(),
                "newest_activity_unix": st.newest_activity,
                "changed_inputs": st.changed_inputs.iter().map(|(f, w)| serde_json::json!({"file": f, "why": w})).collect::<Vec<_>>(),
            }))
            .expect("JSON of plain data")
        );
    } else {
        println!(
            "study `{}`: {} cases in {} chunks of {}; {} of {} chunks done ({} cases){}",
            visible(&st.study_name),
            st.total_cases,
            st.chunks,
            st.chunk_size,
            done,
            st.chunks,
            cases,
            if st.complete() { ", complete" } else { "" }
        );
        // Many shards: a summary, the full table with --shards.
        if st.shards.len() > 1 && !per_shard {
            print_shard_summary(&st, &ranges);
        }
        for s in st
            .shards
            .iter()
            .filter(|_| st.shards.len() == 1 || per_shard)
        {
            let name = s.shard.map_or("whole run".to_string(), |x| {
                format!("shard {}/{}", x.index, x.count)
            });
            let missing = ranges(&s.missing);
            println!(
                "  {name}: {}/{} chunks, {} cases (ok {}, diverged {}, error {}){}{}",
                s.chunks_done,
                s.chunks,
                s.cases_done,
                s.ok,
                s.diverged,
                s.error,
                if s.finished { ", finished" } else { "" },
                if missing.is_empty() {
                    String::new()
                } else {
                    format!("; missing chunks {}", first_of(&missing, 8))
                }
            );
        }
        for (name, why) in &st.invalid {
            println!("  invalid part {}: {}", visible(name), visible(why));
        }
        print_changed_inputs(&st.changed_inputs);
        let age = armsweep_study::now().saturating_sub(st.newest_activity);
        println!("newest activity {} ago", human_duration(age as f64));
    }
    if st.complete() {
        Ok(())
    } else {
        Err(CliError::Exit(1))
    }
}

/// The input files that changed since a folder's run read them: its rows
/// stay one version's, and `--resume` refuses to continue it.
fn print_changed_inputs(changed: &[(String, String)]) {
    for (file, why) in changed {
        println!(
            "  input file {} {why}: the rows are the version the run read, and a resume of a study that reads this file is refused",
            visible(file)
        );
    }
}

/// Inclusive chunk ranges as text (`3`, `5-9`).
type ShowRanges<'a> = &'a dyn Fn(&[(u64, u64)]) -> Vec<String>;

/// The first `n` of `items` joined by commas, and how many more.
fn first_of(items: &[String], n: usize) -> String {
    let shown = items[..n.min(items.len())].join(", ");
    match items.len().saturating_sub(n) {
        0 => shown,
        more => format!("{shown} and {more} more"),
    }
}

/// The shards of a sharded folder in a few lines: how many are complete, in
/// progress, not started, or hold an invalid part, and the missing chunks of
/// all of them merged into ranges.
fn print_shard_summary(st: &armsweep_study::FolderStatus, ranges: ShowRanges) {
    let count = st.shards.len() as u64;
    // Shards owning an invalid part.
    let mut invalid: Vec<u64> = st
        .invalid
        .iter()
        .filter_map(|(name, _)| {
            let file = std::path::Path::new(name)
                .file_name()?
                .to_string_lossy()
                .into_owned();
            match armsweep_study::folder::classify(&file) {
                armsweep_study::folder::Entry::Part(k) => Some(k % count),
                _ => None,
            }
        })
        .collect();
    invalid.sort_unstable();
    invalid.dedup();
    let complete = st
        .shards
        .iter()
        .filter(|s| s.chunks_done == s.chunks)
        .count();
    let not_started = st
        .shards
        .iter()
        .filter(|s| !s.started && s.chunks_done == 0 && s.chunks > 0)
        .count();
    let in_progress = st.shards.len() - complete - not_started;
    println!(
        "  {count} shards: {complete} complete, {in_progress} in progress or stopped, {not_started} not started{}",
        if invalid.is_empty() {
            String::new()
        } else {
            format!(", {} holding an invalid part", invalid.len())
        }
    );
    let missing = ranges(&st.missing_chunks());
    if !missing.is_empty() {
        println!("  missing chunks: {}", first_of(&missing, 12));
    }
    println!("  (`armsweep status DIR --shards` lists every shard)");
}

/// `armsweep status` of a `[search]`'s folder: rounds done per shard.
fn search_status(st: &armsweep_study::SearchStatus, json: bool) -> Result<(), CliError> {
    let cases = |r: &armsweep_study::SearchRootStatus| -> u64 {
        r.rounds
            .iter()
            .flat_map(|x| &x.status.shards)
            .map(|s| s.cases_done)
            .sum()
    };
    let done = |r: &armsweep_study::SearchRootStatus| {
        r.rounds.iter().filter(|x| x.status.complete()).count()
    };
    if json {
        let roots: Vec<serde_json::Value> = st
            .roots
            .iter()
            .map(|r| {
                serde_json::json!({
                    "shard": format!("{}/{}", r.shard.index, r.shard.count),
                    "rounds": r.rounds.len(),
                    "rounds_done": done(r),
                    "cases_done": cases(r),
                    "finished": r.finished,
                    "invalid_parts": r.rounds.iter().flat_map(|x| x.status.invalid.iter().map(move |(n, w)| serde_json::json!({"round": x.round, "part": n, "why": w}))).collect::<Vec<_>>(),
                })
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "study": st.study_name,
                "search": true,
                "shards": st.shards,
                "shards_started": st.roots.len(),
                "complete": st.complete(),
                "roots": roots,
                "stray_parts": st.strays.iter().map(|(n, w)| serde_json::json!({"path": n, "why": w})).collect::<Vec<_>>(),
            }))
            .expect("JSON of plain data")
        );
    } else {
        let finished = st.roots.iter().filter(|r| r.finished).count();
        println!(
            "study `{}` (band search): {finished} of {} shard{} finished, {} cases evaluated{}",
            visible(&st.study_name),
            st.shards,
            if st.shards == 1 { "" } else { "s" },
            st.roots.iter().map(cases).sum::<u64>(),
            if st.complete() { ", complete" } else { "" }
        );
        for r in &st.roots {
            let name = if r.shard.count == 1 {
                "whole run".to_string()
            } else {
                format!("shard {}/{}", r.shard.index, r.shard.count)
            };
            println!(
                "  {name}: {} of {} rounds complete, {} cases{}",
                done(r),
                r.rounds.len(),
                cases(r),
                if r.finished {
                    ", finished (every edge bracketed)"
                } else {
                    ", not finished: resume with `armsweep run STUDY --out DIR --resume`"
                }
            );
            for x in &r.rounds {
                for (n, why) in &x.status.invalid {
                    println!(
                        "  invalid part round-{:02}/{}: {}",
                        x.round,
                        visible(n),
                        visible(why)
                    );
                }
            }
        }
        for (n, why) in &st.strays {
            println!("  stray file {}: {}", visible(n), visible(why));
        }
        if let Some(first) = st.roots.iter().flat_map(|r| &r.rounds).next() {
            print_changed_inputs(&first.status.changed_inputs);
        }
        if (st.roots.len() as u64) < st.shards {
            println!(
                "  {} shard{} not started",
                st.shards - st.roots.len() as u64,
                if st.shards - st.roots.len() as u64 == 1 {
                    ""
                } else {
                    "s"
                }
            );
        }
    }
    if st.complete() {
        Ok(())
    } else {
        Err(CliError::Exit(1))
    }
}

/// `armsweep expand FILE --layout [N]`: the results folder `run` will write.
pub fn layout(file: &Path, shards: u64) -> Result<(), CliError> {
    if shards == 0 {
        return Err(CliError::Input(
            "--layout 0: give the number of shards (1 or more)".into(),
        ));
    }
    let s = load(file)?;
    if s.search.is_some() {
        return Err(CliError::Input(format!(
            "{}: a `[search]` study has no fixed layout (each round's cases depend on the last); its folder holds round-RR/ folders (shard-IIII-of-NNNN/round-RR/ per shard), and `expand --count` gives round 0 and the most cases",
            file.display()
        )));
    }
    let total = s.total().expect("a loaded study has a size");
    let chunk = armsweep_study::chunk_size(total);
    let parts = total.div_ceil(chunk);
    let last = total - (parts - 1) * chunk;
    println!("study `{}`: {total} cases", s.name);
    if parts == 1 {
        println!("parts: 1 file part-00000.parquet, {total} cases");
    } else {
        println!(
            "parts: {parts} files part-00000.parquet ... part-{:05}.parquet, {chunk} cases each (the last {last})",
            parts - 1
        );
    }
    if shards > 1 {
        // Parts k with k mod shards = i, counted (a sample of 10^18 cases
        // has 10^13 parts).
        let per = |i: u64| parts / shards + u64::from(i < parts % shards);
        let writes = if parts > shards {
            format!("part-00000, part-{shards:05}, ...")
        } else {
            "part-00000".to_string()
        };
        println!(
            "shards: {shards}, each with {} or {} parts; shard 0 writes {writes}",
            per(shards - 1),
            per(0),
        );
    }
    println!(
        "side files: _study.toml and {}",
        if shards > 1 {
            format!("_manifest.shard-IIII-of-{shards:04}.json per shard")
        } else {
            "_manifest.json".to_string()
        }
    );
    Ok(())
}

/// Which flags of `armsweep run` get past a refusal (the library says what
/// is wrong; the command line says what to type).
fn run_hint(e: &RunError) -> Option<String> {
    Some(match e {
        RunError::ForeignResults { resume: true, .. } => {
            "restore the study file, or start afresh with --force or another --out".into()
        }
        RunError::ForeignResults { .. } => {
            "use --force to overwrite them or --out for another folder".into()
        }
        RunError::InputChanged { .. } => "or start afresh with --force".into(),
        RunError::AlreadyThere { .. } => {
            "add --resume to continue them, or --force to start again".into()
        }
        RunError::OtherShardCount { theirs, .. } => {
            format!("use --shard I/{theirs}, or another --out")
        }
        RunError::ForceWithShard { .. } => {
            "--force with --shard cannot be used there: empty the folder first, or choose another --out".into()
        }
        RunError::OtherSchema { .. } => {
            "rerun with --force (recomputes every case) or choose another --out".into()
        }
        _ => return None,
    })
}
