//! `armsweep expand` and `armsweep run`.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::progress::Shown;
use crate::CliError;
use armsweep_study::{human_duration, CaseError, RunOptions, Study, TableFormat};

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
        CliError::Runtime(e.to_string())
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
    if count {
        let mut kept = 0u64;
        for id in 0..s.total().expect("a loaded study has a size") {
            if s.case(id)?.is_some() {
                kept += 1;
            }
        }
        println!("{kept}");
        return Ok(());
    }
    if let (Some(p), Some(format)) = (out, format) {
        let n = s
            .write_listing(p, format)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        eprintln!("{n} cases written to {}", p.display());
        return Ok(());
    }
    let mut w = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(w, "{}", s.listing_header().join(",")).map_err(write_err)?;
    s.for_each_listed::<CliError>(|id, cells| {
        writeln!(w, "{id},{}", cells.join(",")).map_err(write_err)
    })?;
    w.flush().map_err(write_err)
}

pub fn run(
    file: &Path,
    out: Option<PathBuf>,
    threads: Option<usize>,
    resume: bool,
    force: bool,
    quiet: bool,
) -> Result<(), CliError> {
    let s = load(file)?;
    let out_dir = out.unwrap_or_else(|| PathBuf::from("results").join(&s.name));
    crate::app::usable_output_dir(&out_dir)?;
    let threads = crate::threads_or_all(threads);
    // Ctrl-C: finished parts are on disk and a part in progress is a
    // temporary file, so the run can be continued; say how.
    let resume_line = format!(
        "armsweep run {} --out {} --resume",
        file.display(),
        out_dir.display()
    );
    let _ = ctrlc::set_handler(move || {
        eprintln!("\ninterrupted: every finished part is kept; continue with\n  {resume_line}");
        std::process::exit(130);
    });
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        threads,
        resume,
        force,
        calibrate: !quiet,
    };
    let summary = armsweep_study::run(&s, &opts, &Shown::new(quiet)).map_err(|e| {
        if e.is_input() {
            CliError::Input(e.to_string())
        } else {
            CliError::Runtime(e.to_string())
        }
    })?;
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
        eprintln!(
            "results: {} rows in {}/part-*.parquet (_manifest.json and _study.toml beside them)",
            summary.rows,
            out_dir.display()
        );
        eprintln!("read them: duckdb -c \"SELECT status, count(*), avg(msqerr1) FROM '{}/part-*.parquet' GROUP BY status\"", out_dir.display());
        eprintln!("       or: python -c \"import polars as pl; print(pl.read_parquet('{}/part-*.parquet'))\"", out_dir.display());
    }
    Ok(())
}
