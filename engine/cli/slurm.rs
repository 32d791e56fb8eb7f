//! `armsweep slurm`: a Slurm job array that runs a study as N shards into one
//! results folder, and a finishing job that checks and reports it. Slurm does
//! the distribution; each task is `armsweep run --shard auto --resume`, so a
//! requeued task continues where it stopped.

use std::path::{Path, PathBuf};

use crate::CliError;
use armsweep_study::load;
use armsweep_study::text::{describe, forbidden_char, is_forbidden, shell_quoted};

#[derive(clap::Args, Debug)]
pub struct SlurmArgs {
    /// The study file (TOML).
    pub file: PathBuf,
    /// Array tasks (shards).
    #[arg(long, value_name = "N")]
    pub tasks: u64,
    /// Results folder, shared by all tasks (default: results/<study name>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Time limit per task (HH:MM:SS or D-HH:MM:SS).
    #[arg(long, value_name = "HH:MM:SS")]
    pub time: Option<String>,
    /// Slurm partition for both jobs (`#SBATCH --partition`).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Slurm account charged for both jobs (`#SBATCH --account`).
    #[arg(long, value_name = "A")]
    pub account: Option<String>,
    /// CPUs (threads) per task.
    #[arg(long, value_name = "C", default_value_t = 1)]
    pub cpus_per_task: u64,
    /// Memory per task, as Slurm writes it (e.g. 4G).
    #[arg(long, value_name = "M")]
    pub mem: Option<String>,
    /// At most K tasks at once (`--array=0-(N-1)%K`).
    #[arg(long, value_name = "K")]
    pub max_running: Option<u64>,
    /// Seconds a stopped task lets its chunks in flight finish.
    #[arg(long, value_name = "SECONDS", default_value_t = 60)]
    pub grace: u64,
    /// Submit both jobs with sbatch and print their ids.
    #[arg(long)]
    pub submit: bool,
}

/// The longest `--time` taken: a year [s]. Slurm's own limits are far
/// below; anything longer is a typo.
const MAX_TIME_LIMIT: u64 = 366 * 86_400;
/// The longest `--grace` taken [s]: a day.
const MAX_GRACE: u64 = 86_400;
/// At most this many CPUs per task.
const MAX_CPUS_PER_TASK: u64 = 4096;

/// `HH:MM:SS` (or `MM:SS`, `MM`, `D-HH:MM:SS`, `D-HH`) in seconds, with
/// minutes and seconds below 60 and no overflow; `None` if malformed.
fn parse_time(t: &str) -> Option<u64> {
    let digits = |p: &str| -> Option<u64> {
        (!p.is_empty() && p.len() <= 9 && p.bytes().all(|b| b.is_ascii_digit()))
            .then(|| p.parse().ok())
            .flatten()
    };
    let (days, rest, with_days) = match t.split_once('-') {
        Some((d, r)) => (digits(d)?, r, true),
        None => (0, t, false),
    };
    let parts: Vec<u64> = rest.split(':').map(digits).collect::<Option<_>>()?;
    let (h, m, s) = match (parts.as_slice(), with_days) {
        ([h, m, s], _) => (*h, *m, *s),
        ([h, m], true) => (*h, *m, 0),
        ([h], true) => (*h, 0, 0),
        ([m, s], false) => (0, *m, *s),
        ([m], false) => (0, *m, 0),
        _ => return None,
    };
    // Slurm reads "90" as 90 minutes; with hours given, minutes and seconds are clock digits.
    if (parts.len() > 1 || with_days) && (m >= 60 || s >= 60) {
        return None;
    }
    days.checked_mul(86_400)?
        .checked_add(h.checked_mul(3600)?)?
        .checked_add(m.checked_mul(60)?)?
        .checked_add(s)
}

/// A value written into a batch script must stay on its line and in its
/// word: control characters (a newline would start a shell line and end
/// the `#SBATCH` header), invisible formatting characters (a
/// bidirectional override would show the script otherwise than it runs),
/// spaces, quotes, `#`, `\` and `$` are refused in names such as
/// `--partition`, `--account` and `--mem`.
fn script_word(flag: &str, value: &str) -> Result<(), CliError> {
    let bad = value
        .chars()
        .find(|c| is_forbidden(*c) || c.is_whitespace() || "'\"`$#\\;&|<>(){}".contains(*c));
    match bad {
        _ if value.is_empty() => Err(CliError::Input(format!("{flag}: give a value"))),
        Some(c) => Err(CliError::Input(format!(
            "{flag} {value:?}: {} is not allowed in a value written into the batch script (Slurm names are letters, digits and - _ . , : + @ % =)",
            describe(c)
        ))),
        None => Ok(()),
    }
}

/// A path written into a batch script: anything but control characters
/// (they would break the script's lines) and invisible formatting
/// characters (the script would not read as it runs); quoting takes care
/// of the rest.
fn script_path(flag: &str, path: &Path) -> Result<(), CliError> {
    let text = path.to_str().ok_or_else(|| {
        CliError::Input(format!(
            "{flag} {}: the path is not valid UTF-8, which a batch script cannot carry",
            path.display()
        ))
    })?;
    match forbidden_char(text) {
        Some(c) => Err(CliError::Input(format!(
            "{flag} {text:?}: {} in a path has no place in a batch script (it would break its lines, or show it otherwise than it runs); rename the folder",
            describe(c)
        ))),
        None => Ok(()),
    }
}

/// `dir/pattern` for an `#SBATCH --output=` line: in double quotes (sbatch
/// reads `\"` and `\\` inside them), with `%` in `dir` doubled so that
/// Slurm's filename patterns (`%A`, `%a`, `%j` in `pattern`) leave it alone.
fn sbatch_quote(dir: &Path, pattern: &str) -> String {
    let mut out = String::from("\"");
    for c in dir.display().to_string().chars() {
        match c {
            '"' | '\\' => {
                out.push('\\');
                out.push(c);
            }
            '%' => out.push_str("%%"),
            c => out.push(c),
        }
    }
    out.push('/');
    out.push_str(pattern);
    out.push('"');
    out
}

/// Seconds as Slurm's `D-HH:MM:SS`.
fn slurm_time(s: u64) -> String {
    let (d, h, m, s) = (s / 86_400, s / 3600 % 24, s / 60 % 60, s % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{s:02}")
    } else {
        format!("{h:02}:{m:02}:{s:02}")
    }
}

fn absolute(p: &Path) -> PathBuf {
    std::fs::canonicalize(p).unwrap_or_else(|_| {
        std::env::current_dir()
            .map(|d| d.join(p))
            .unwrap_or_else(|_| p.to_path_buf())
    })
}

fn quote(p: &Path) -> String {
    shell_quoted(&p.display().to_string())
}

pub fn slurm(a: SlurmArgs) -> Result<(), CliError> {
    if a.tasks == 0 {
        return Err(CliError::Input("--tasks must be at least 1".into()));
    }
    if a.cpus_per_task == 0 || a.cpus_per_task > MAX_CPUS_PER_TASK {
        return Err(CliError::Input(format!(
            "--cpus-per-task {}: give 1 to {MAX_CPUS_PER_TASK}",
            a.cpus_per_task
        )));
    }
    if a.max_running == Some(0) {
        return Err(CliError::Input(
            "--max-running 0 would never start a task: give at least 1, or leave it out".into(),
        ));
    }
    if a.grace > MAX_GRACE {
        return Err(CliError::Input(format!(
            "--grace {}: at most {MAX_GRACE} s (a day)",
            a.grace
        )));
    }
    // Slurm signals a task this long before its time limit.
    let lead = a.grace + 30;
    for (flag, value) in [
        ("--partition", &a.partition),
        ("--account", &a.account),
        ("--mem", &a.mem),
    ] {
        if let Some(v) = value {
            script_word(flag, v)?;
        }
    }
    script_path("the study file", &a.file)?;
    if let Some(o) = &a.out {
        script_path("--out", o)?;
    }
    let time_limit = match &a.time {
        Some(t) => {
            let limit = parse_time(t).filter(|s| *s <= MAX_TIME_LIMIT).ok_or_else(|| {
                CliError::Input(format!(
                    "--time {t:?}: write HH:MM:SS, MM:SS, MM or D-HH:MM:SS (minutes and seconds below 60, at most 366 days)"
                ))
            })?;
            if limit <= lead {
                return Err(CliError::Input(format!(
                    "--time {t}: a task is sent SIGTERM {lead} s (--grace {} + 30) before its time limit, so a limit of {limit} s leaves it no time to run; give a longer --time or a shorter --grace",
                    a.grace
                )));
            }
            Some(limit)
        }
        None => None,
    };
    let study = load(&a.file).map_err(|e| CliError::Input(e.to_string()))?;
    let out = absolute(
        &a.out
            .clone()
            .unwrap_or_else(|| PathBuf::from("results").join(&study.name)),
    );
    crate::app::usable_output_dir(&out)?;
    // A search's shards own cells and run their searches to the end; its
    // size is its most cases (cells × (initial + rounds × 2)).
    let search = study.search.as_ref();
    let total = match search {
        Some(s) => study.cells() * s.grid.max_cases(2),
        None => study.total().expect("a loaded study has a size"),
    };
    if let Some(cells) = search.map(|_| study.cells()).filter(|c| a.tasks > *c) {
        return Err(CliError::Input(format!(
            "--tasks {}: the search of study `{}` has {cells} cell{} (each task runs whole cells' searches), so at most {cells} tasks have work; give --tasks {cells} or fewer",
            a.tasks,
            study.name,
            if cells == 1 { "" } else { "s" },
        )));
    }
    let chunks = total.div_ceil(armsweep_study::chunk_size(total));
    if search.is_none() && a.tasks > chunks {
        return Err(CliError::Input(format!(
            "--tasks {}: study `{}` has {chunks} chunk{} (parts of {} cases; `armsweep expand {} --layout {}` shows them), so at most {chunks} tasks have work; give --tasks {chunks} or fewer",
            a.tasks,
            study.name,
            if chunks == 1 { "" } else { "s" },
            armsweep_study::chunk_size(total),
            a.file.display(),
            a.tasks
        )));
    }
    let scripts = out.join("_slurm");
    std::fs::create_dir_all(&scripts)
        .map_err(|e| CliError::Runtime(format!("{}: {e}", scripts.display())))?;
    let exe = std::env::current_exe()
        .map_err(|e| CliError::Runtime(format!("where is this armsweep binary? {e}")))?;
    script_path("this armsweep binary's path", &exe)?;
    let file = absolute(&a.file);
    script_path("the study file", &file)?;
    script_path("--out", &out)?;

    // Expected time per task, from cases drawn across the study timed now.
    let (per_case, uncertainty) = armsweep_study::case_time(&study);
    let per_task = per_case * total as f64 / (a.tasks as f64 * a.cpus_per_task as f64);

    let array = match a.max_running {
        Some(k) => format!("0-{}%{k}", a.tasks - 1),
        None => format!("0-{}", a.tasks - 1),
    };
    let mut head = vec![
        "#!/bin/bash".to_string(),
        match search {
            Some(_) => format!("# armsweep study `{}`: a band search of {} cells, at most {total} cases, in {} array tasks (generated by `armsweep slurm`).", study.name, study.cells(), a.tasks),
            None => format!("# armsweep study `{}`: {total} cases in {} array tasks (generated by `armsweep slurm`).", study.name, a.tasks),
        },
        format!("#SBATCH --job-name=armsweep-{}", study.name),
        format!("#SBATCH --array={array}"),
        "#SBATCH --requeue".to_string(),
        // B: the signal goes to the batch step's process, which is armsweep
        // itself because the task line below `exec`s it.
        format!("#SBATCH --signal=B:TERM@{lead}"),
        format!("#SBATCH --cpus-per-task={}", a.cpus_per_task),
        format!(
            "#SBATCH --output={}",
            sbatch_quote(&scripts, "task-%A_%a.out")
        ),
    ];
    if let Some(t) = time_limit {
        head.push(format!("#SBATCH --time={}", slurm_time(t)));
    }
    if let Some(p) = &a.partition {
        head.push(format!("#SBATCH --partition={p}"));
    }
    if let Some(acc) = &a.account {
        head.push(format!("#SBATCH --account={acc}"));
    }
    if let Some(m) = &a.mem {
        head.push(format!("#SBATCH --mem={m}"));
    }
    let array_script = format!(
        "{}\n\n# `exec` makes armsweep the batch step's process, so Slurm's SIGTERM (sent {} s\n# before the time limit, and on preemption) reaches it: it stops taking chunks,\n# lets those in flight finish for {} s, keeps every whole part and exits 75.\n# A requeued task reruns this same line and continues (--resume).\nexec {} run {} --out {} --shard auto --threads \"${{SLURM_CPUS_PER_TASK:-1}}\" --resume --quiet --grace {}\n",
        head.join("\n"),
        lead,
        a.grace,
        quote(&exe),
        quote(&file),
        quote(&out),
        a.grace
    );
    let mut finish_head = vec![
        "#!/bin/bash".to_string(),
        format!(
            "# After the array of study `{}`: check the folder, then report it.",
            study.name
        ),
        format!("#SBATCH --job-name=armsweep-{}-finish", study.name),
        format!(
            "#SBATCH --output={}",
            sbatch_quote(&scripts, "finish-%j.out")
        ),
    ];
    if let Some(p) = &a.partition {
        finish_head.push(format!("#SBATCH --partition={p}"));
    }
    if let Some(acc) = &a.account {
        finish_head.push(format!("#SBATCH --account={acc}"));
    }
    // A search's answer is its bands, read with the study's criterion.
    let reader = if search.is_some() { "match" } else { "report" };
    let finish_script = format!(
        "{}\n\n# status exits 0 only when every chunk is present and valid.\n{exe} status {out} && {exe} {reader} {out}\n",
        finish_head.join("\n"),
        exe = quote(&exe),
        out = quote(&out)
    );
    let array_path = scripts.join("array.sbatch");
    let finish_path = scripts.join("finish.sbatch");
    for (p, text) in [(&array_path, &array_script), (&finish_path, &finish_script)] {
        armsweep_study::write_text(p, text).map_err(|e| CliError::Runtime(e.to_string()))?;
    }
    println!(
        "study `{}`: {}{total} cases in {} tasks of {} CPU{}; expected {}{} per task ± {:.0} % ({:.2e} s per case, measured on this machine across the study)",
        study.name,
        if search.is_some() { "a band search of at most " } else { "" },
        a.tasks,
        a.cpus_per_task,
        if a.cpus_per_task == 1 { "" } else { "s" },
        if search.is_some() { "at most " } else { "" },
        crate::progress::human_duration(per_task),
        (100.0 * uncertainty).max(crate::progress::MIN_UNCERTAINTY_PERCENT),
        per_case
    );
    if let Some(limit) = time_limit {
        if per_task * 1.5 > limit as f64 {
            eprintln!(
                "warning: --time {} is less than 1.5 x the expected {} per task: tasks may time out (they resume when requeued, but raise --time or --tasks)",
                a.time.as_deref().unwrap_or_default(),
                crate::progress::human_duration(per_task)
            );
        }
    }
    println!(
        "wrote {} and {}",
        array_path.display(),
        finish_path.display()
    );
    let submit_line = format!(
        "jid=$(sbatch --parsable {}) && sbatch --dependency=afterany:$jid {}",
        quote(&array_path),
        quote(&finish_path)
    );
    if !a.submit {
        println!("submit with:\n  {submit_line}");
        println!("watch with:\n  {} status {}", quote(&exe), quote(&out));
        return Ok(());
    }
    let sbatch = |args: &[&str]| -> Result<String, CliError> {
        let o = std::process::Command::new("sbatch")
            .args(args)
            .output()
            .map_err(|e| {
                CliError::Runtime(format!("cannot run sbatch: {e} (is Slurm installed here?)"))
            })?;
        if !o.status.success() {
            return Err(CliError::Runtime(format!(
                "sbatch failed: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            )));
        }
        Ok(String::from_utf8_lossy(&o.stdout)
            .trim()
            .split(';')
            .next()
            .unwrap_or("")
            .to_string())
    };
    let jid = sbatch(&["--parsable", &array_path.display().to_string()])?;
    let fid = sbatch(&[
        "--parsable",
        &format!("--dependency=afterany:{jid}"),
        &finish_path.display().to_string(),
    ])?;
    println!("submitted array job {jid} and finishing job {fid}");
    println!("watch with:\n  {} status {}", quote(&exe), quote(&out));
    Ok(())
}
