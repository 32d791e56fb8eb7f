//! `armsweep expand` and `armsweep run`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use arrow::array::{ArrayRef, StringArray, UInt64Array};
use arrow::datatypes::{DataType, Field, Schema};
use arrow::record_batch::RecordBatch;

use super::CliError;
use armsweep::params::Value;
use armsweep::runner::{self, RunError, RunOptions};
use armsweep::study::{self, Study};

fn load(file: &Path) -> Result<Study, CliError> {
    study::load(file).map_err(|e| CliError::Input(e.to_string()))
}

/// The names of the parameters that vary, in expansion order.
fn varying(s: &Study) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = s
        .grid
        .iter()
        .chain(s.zips.iter().flatten())
        .map(|a| a.spec.name)
        .collect();
    if let Some(sm) = &s.sample {
        v.extend(sm.params.iter().map(|p| p.spec.name));
    }
    v.extend(s.derive.iter().map(|d| d.spec.name));
    v
}

pub fn expand(file: &Path, count: bool, out: Option<&Path>) -> Result<(), CliError> {
    let s = load(file)?;
    let total = s.total().expect("validated");
    if count {
        let mut kept = 0u64;
        for id in 0..total {
            if s.case(id).map_err(CliError::Runtime)?.is_some() {
                kept += 1;
            }
        }
        println!("{kept}");
        return Ok(());
    }
    let names = varying(&s);
    let mut ids = Vec::new();
    let mut cols: Vec<Vec<String>> = vec![Vec::new(); names.len()];
    let mut emit_csv: Box<dyn Write> = match out {
        Some(p) if p.extension().is_some_and(|e| e == "parquet") => Box::new(std::io::sink()),
        Some(p) if p.extension().is_some_and(|e| e == "csv") => Box::new(std::io::BufWriter::new(
            std::fs::File::create(p)
                .map_err(|e| CliError::Runtime(format!("{}: {e}", p.display())))?,
        )),
        Some(p) => {
            return Err(CliError::Input(format!(
                "--out {}: the file name must end in .csv or .parquet",
                p.display()
            )))
        }
        None => Box::new(std::io::BufWriter::new(std::io::stdout().lock())),
    };
    let parquet = out.is_some_and(|p| p.extension().is_some_and(|e| e == "parquet"));
    let header: Vec<String> = std::iter::once("case_id".to_string())
        .chain(names.iter().map(|n| n.replace('.', "_")))
        .collect();
    // A closed pipe (`| head`) ends the listing quietly.
    let werr = |e: std::io::Error| {
        if e.kind() == std::io::ErrorKind::BrokenPipe {
            CliError::Quiet
        } else {
            CliError::Runtime(e.to_string())
        }
    };
    if !parquet {
        writeln!(emit_csv, "{}", header.join(",")).map_err(werr)?;
    }
    for id in 0..total {
        let Some(settings) = s.case(id).map_err(CliError::Runtime)? else {
            continue;
        };
        let cells: Vec<String> = names
            .iter()
            .map(|n| settings.get(n).map(cell).unwrap_or_default())
            .collect();
        if parquet {
            ids.push(id);
            for (c, v) in cols.iter_mut().zip(cells) {
                c.push(v);
            }
        } else {
            writeln!(emit_csv, "{id},{}", cells.join(",")).map_err(werr)?;
        }
    }
    emit_csv.flush().map_err(werr)?;
    if let (true, Some(p)) = (parquet, out) {
        let mut fields = vec![Field::new("case_id", DataType::UInt64, false)];
        fields.extend(
            header[1..]
                .iter()
                .map(|h| Field::new(h, DataType::Utf8, false)),
        );
        let schema = Arc::new(Schema::new(fields));
        let mut arrays: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from(ids))];
        arrays.extend(
            cols.into_iter()
                .map(|c| Arc::new(StringArray::from(c)) as ArrayRef),
        );
        let batch = RecordBatch::try_new(schema.clone(), arrays)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        let f = std::fs::File::create(p)
            .map_err(|e| CliError::Runtime(format!("{}: {e}", p.display())))?;
        let mut w = parquet::arrow::ArrowWriter::try_new(f, schema, None)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        w.write(&batch)
            .map_err(|e| CliError::Runtime(e.to_string()))?;
        w.close().map_err(|e| CliError::Runtime(e.to_string()))?;
    }
    Ok(())
}

fn cell(v: &Value) -> String {
    match v {
        Value::List(l) => format!(
            "\"{}\"",
            l.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(";")
        ),
        other => other.to_string(),
    }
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
    let threads = super::threads_or_all(threads);
    let opts = RunOptions {
        out_dir: out_dir.clone(),
        threads,
        resume,
        force,
        quiet,
    };
    let summary = runner::run(&s, &opts).map_err(|e| match e {
        RunError::Input(m) => CliError::Input(m),
        RunError::Runtime(m) => CliError::Runtime(m),
    })?;
    if !quiet {
        let secs = summary.wall.as_secs_f64();
        eprintln!(
            "done: {} cases run in {} ({:.0} cases/s; ok {}, diverged {}, error {}){}",
            summary.ran,
            runner::human(secs),
            summary.ran as f64 / secs.max(1e-9),
            summary.ok,
            summary.diverged,
            summary.error,
            if summary.skipped_done > 0 {
                format!(", {} were already done", summary.skipped_done)
            } else {
                String::new()
            }
        );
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
