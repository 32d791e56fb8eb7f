//! The `armsweep` command line: argument definitions, dispatch, exit codes.

use std::path::PathBuf;

use clap::{Parser, Subcommand};

use crate::{analysis, dynamics, params, simulate, study};
use armsweep_study::params::{parse_assignment, ParamError, Settings};

/// A failed command: bad input (exit code 2) or a failure while working (1).
#[derive(Debug)]
pub enum CliError {
    Input(String),
    Runtime(String),
    /// Stop without a message (e.g. stdout closed by `| head`).
    Quiet,
    /// Stop with this exit code; the message has been printed already.
    Exit(i32),
}

impl From<ParamError> for CliError {
    fn from(e: ParamError) -> Self {
        CliError::Input(e.to_string())
    }
}

impl CliError {
    pub fn exit_code(&self) -> i32 {
        match self {
            CliError::Input(_) => 2,
            CliError::Runtime(_) => 1,
            CliError::Quiet => 0,
            CliError::Exit(code) => *code,
        }
    }

    pub fn message(&self) -> &str {
        match self {
            CliError::Input(m) | CliError::Runtime(m) => m,
            CliError::Quiet | CliError::Exit(_) => "",
        }
    }
}

const ABOUT: &str = "Design-space studies of robot manipulators driven by DC motors.

One case: a rigid serial arm with DC motors (or ideal torque sources), a controller that
linearises its model about the desired trajectory every period T, discretises it exactly
and applies the one-step optimal law with state-and-control prediction, and an RK4 plant.
Results: MSQERR1/MSQERR2 (mean squared joint position/velocity error), peak commands,
saturation and actuator bandwidths. See docs/model.md for the definitions.";

const EXAMPLES: &str = "Examples:
  armsweep simulate --set payload_error=0.1
  armsweep simulate --set actuator=ideal --set control.period=0.025 --json
  armsweep simulate --set motor.gear_ratio=20,40 --trace trace.parquet
  armsweep dynamics --set robot=puma560 --set robot.payload=0 --q 0,0,0,0,0,0
  armsweep params

Exit codes:
  0    success (a case that diverges or fails is a result, not a failure;
       a closed output pipe, as in `armsweep params | head`, ends quietly)
  1    a failure while working (disk full, an I/O error on a usable path)
  2    bad input: arguments, --set values, study files, or an output path
       that cannot be used (a missing folder, a file where a folder is needed)
  75   interrupted by SIGTERM or Ctrl-C: `run` finished the chunks in flight (or
       abandoned them after --grace), kept every whole part, and printed the
       --resume line that continues it";

#[derive(Parser, Debug)]
#[command(name = "armsweep", version, about = ABOUT, after_help = EXAMPLES)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

/// `--set KEY=VALUE`, shared by the commands that take parameters.
#[derive(clap::Args, Debug, Clone)]
pub struct SetArgs {
    /// Set a parameter, e.g. `--set control.period=0.025`, `--set motor.gear_ratio=20,40`
    /// (per-joint values: one number for every joint or a comma-separated list).
    /// Repeatable. `armsweep params` lists every KEY with its unit and default.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

impl SetArgs {
    /// Parses every `--set` into settings; a key given twice is an error.
    pub fn settings(&self) -> Result<Settings, CliError> {
        let mut settings = Settings::new();
        for s in &self.set {
            let (spec, value) = parse_assignment(s)?;
            if settings.insert(spec.name, value).is_some() {
                return Err(CliError::Input(format!(
                    "`{}`: set more than once; give it once",
                    spec.name
                )));
            }
        }
        Ok(settings)
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one case and report its figures of merit.
    ///
    /// Every parameter not given keeps its default (docs/model.md: planar2r, DC motors,
    /// T = T2 = 0.05 s, T1 = 0.001 s, t_f = pi s, delay 1 with prediction).
    #[command(
        after_help = "Examples:\n  armsweep simulate --set payload_error=0.1\n  armsweep simulate --set payload_error=0.1 --set actuator=ideal --json\n  armsweep simulate --set plant.inductance=true --trace run.csv"
    )]
    Simulate {
        #[command(flatten)]
        set: SetArgs,
        /// Print one JSON object (figures, resolved parameters) instead of the summary.
        #[arg(long)]
        json: bool,
        /// Write the time series (t, q, qd, q_d, qd_d, u per joint, every integration
        /// step) to FILE; `.csv` or `.parquet` picks the format.
        #[arg(long, value_name = "FILE")]
        trace: Option<std::path::PathBuf>,
    },
    /// Print the rigid linkage's M(q), C(q, qd) and gravity torques at one state.
    ///
    /// Motors are excluded; the payload (robot.payload) is included as a point mass at
    /// the tool point. Use it to check a robot definition against other tools.
    #[command(
        after_help = "Examples:\n  armsweep dynamics --q 0.3,-0.5 --qd 1,0\n  armsweep dynamics --set robot=puma560 --set robot.payload=0 --q 0,0,0,0,0,0 --json\n  (a list starting with a minus needs `=`: --q=-0.5,1.0)"
    )]
    Dynamics {
        #[command(flatten)]
        set: SetArgs,
        /// Joint positions [rad], comma-separated, one per joint.
        #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
        q: String,
        /// Joint velocities [rad/s], comma-separated (default: all zero).
        #[arg(long, value_name = "LIST", allow_hyphen_values = true)]
        qd: Option<String>,
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
    /// List the cases a study file expands to, without running them.
    ///
    /// Prints CSV (case_id and every varying parameter) on stdout, or writes it to
    /// --out (.csv or .parquet). The file is checked first: a bad one is refused with
    /// file:line:column and exit code 2.
    Expand {
        /// The study file (TOML).
        file: std::path::PathBuf,
        /// Print only how many cases pass the `where` filters.
        #[arg(long)]
        count: bool,
        /// Write the cases to FILE (.csv or .parquet) instead of stdout.
        #[arg(long, value_name = "FILE")]
        out: Option<std::path::PathBuf>,
        /// Print how `run` will lay the study out (part size, part files, shares of N
        /// shards) without running or expanding it.
        #[arg(long, value_name = "SHARDS", num_args = 0..=1, default_missing_value = "1", conflicts_with_all = ["count", "out"])]
        layout: Option<u64>,
    },
    /// Run every case of a study on all cores and write Parquet results.
    ///
    /// Results go to results/<study name>/ (part-NNNNN.parquet, _manifest.json, a copy of
    /// the study file). Interrupted runs continue with --resume: finished parts are kept,
    /// the cases that were in flight run again, and every case appears exactly once.
    #[command(
        after_help = "Examples:\n  armsweep run studies/examples/quickstart.toml\n  armsweep run studies/examples/quickstart.toml --resume\n  armsweep run my.toml --out /data/sweep --threads 2 --quiet"
    )]
    Run {
        /// The study file (TOML).
        file: std::path::PathBuf,
        /// Output folder (default: results/<study name>).
        #[arg(long, value_name = "DIR")]
        out: Option<std::path::PathBuf>,
        /// Worker threads (default, or 0: all cores). Results are identical for any count.
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Continue an interrupted run of the same study file.
        #[arg(long)]
        resume: bool,
        /// Overwrite results already in the output folder.
        #[arg(long, conflicts_with = "resume")]
        force: bool,
        /// No progress output or summary.
        #[arg(long)]
        quiet: bool,
        /// Run only shard I of N (0-based): chunk k belongs to shard k mod N, so any
        /// layout gives the same rows. Shards write into one folder, each with its own
        /// manifest. `auto` takes I and N from SLURM_ARRAY_TASK_ID / _COUNT (/ _MIN).
        #[arg(long, value_name = "I/N|auto")]
        shard: Option<String>,
        /// On SIGTERM or Ctrl-C: seconds to let the chunks in flight finish before
        /// abandoning them (a second signal stops at once). Then exit 75: resume me.
        #[arg(long, value_name = "SECONDS", default_value_t = 60)]
        grace: u64,
    },
    /// Run a study on a Slurm cluster: a job array of shards plus a finishing job.
    ///
    /// Writes DIR/_slurm/array.sbatch, whose task line is
    /// `armsweep run STUDY --out DIR --shard auto --threads $SLURM_CPUS_PER_TASK --resume`
    /// (exec'd, so Slurm's SIGTERM reaches armsweep: it finishes the chunks in flight and
    /// exits 75; a requeued task continues). The array has --requeue and
    /// --signal=B:TERM@<grace+30>. DIR/_slurm/finish.sbatch runs after the array
    /// (--dependency=afterany) and does `armsweep status DIR && armsweep report DIR`.
    /// Without --submit it prints the sbatch line; with it, it submits both. It times a
    /// few cases first, prints the expected time per task and warns when --time is short.
    ///
    /// The whole flow: `armsweep slurm STUDY --tasks 64 --time 02:00:00 --submit`, then
    /// `armsweep status DIR` (exit 0 when complete); after a failure, resubmit the same
    /// array script: every task resumes. Read DIR with polars or DuckDB as usual.
    #[command(
        after_help = "Example:\n  armsweep slurm studies/bandwidth/matching.toml --tasks 8 --cpus-per-task 4 --time 01:00:00 --submit"
    )]
    Slurm(crate::slurm::SlurmArgs),
    /// Serve the RRR case study's web app on 127.0.0.1 until Ctrl-C.
    ///
    /// One case at a time, from the browser: a planar 3R (or 2R) arm, its target as joint
    /// angles or as the tip's radius and angle, motors, T, T2, gear ratio, Vmax and payload
    /// error; Run simulates it and animates the arm (desired pose as a ghost, tip path),
    /// with X_T, Y_T and the joint angles, joint and tip errors and voltages against time,
    /// MSQERR1/2, final error and saturated periods. The figures are exactly those of
    /// `armsweep simulate --json` with the same settings. The page and its chart library
    /// are inside the binary: nothing is fetched. The API is `POST /api/simulate` with
    /// `{"set": {KEY: VALUE, ...}}` (docs/gui.md); one request may take at most 10^6
    /// integration steps.
    #[command(after_help = "Examples:
  armsweep gui                # prints http://127.0.0.1:8765/
  armsweep gui --port 0 --open
  armsweep gui --root ~/arms   # requests may name robot=ur5/ur5.urdf below ~/arms only
  curl -s -X POST http://127.0.0.1:8765/api/simulate -H 'Content-Type: application/json' -d '{\"set\": {\"robot\": \"planar3r\", \"trajectory.kind\": \"tip\"}}'")]
    Gui {
        /// Port on 127.0.0.1; 0 picks a free one (the URL printed says which).
        #[arg(long, default_value_t = 8765)]
        port: u16,
        /// Also open the page in the desktop's browser (xdg-open or open).
        #[arg(long)]
        open: bool,
        /// The folder whose URDF and catalogue files requests may name (relative paths are
        /// relative to it); any path outside it is refused. Default: the working folder.
        #[arg(long, value_name = "DIR")]
        root: Option<std::path::PathBuf>,
    },
    /// How far a results folder is: cases done per shard, status counts, missing chunks.
    ///
    /// Reads the folder's manifests (a whole run's, or every shard's) and checks every
    /// file in it: each part must carry this study's identity for its chunk (study hash,
    /// chunk, case-id range, row count), match the checksum written with it and decode
    /// page by page, so status reads every byte of the folder (about as long as reading it
    /// into a dataframe; --quick checks footers and the status column only). A chunk
    /// present twice, or a file that dataset readers would take for data, is reported.
    /// Exit code 0 only when readers would see every case exactly once, 1 while the
    /// folder is incomplete or holds an invalid file, 2 for a folder that is not a
    /// study's results (or an edited manifest).
    #[command(
        after_help = "Examples:\n  armsweep status results/matching\n  armsweep status results/big --json\n  armsweep status results/big --quick"
    )]
    Status {
        /// The results folder; several folders (shards run each with its own --out)
        /// are taken together as one study.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Print one JSON object instead of the summary.
        #[arg(long)]
        json: bool,
        /// Check footers and the status column only (no checksum, no full decode).
        #[arg(long)]
        quick: bool,
        /// One line per shard (by default a sharded folder is summarised:
        /// shards complete, in progress, not started, and the missing chunks).
        #[arg(long)]
        shards: bool,
    },
    /// Print the JSON Schema of study files (or, with --results, the results columns).
    ///
    /// Point your editor at it for completion and checking of study files, e.g. a first
    /// line `#:schema ./schemas/study.schema.json` (Even Better TOML / taplo). The
    /// checked-in copies under schemas/ are regenerated with
    /// `armsweep schema > schemas/study.schema.json`,
    /// `armsweep schema --results > schemas/results.md` and
    /// `armsweep schema --params > schemas/parameters.md`.
    Schema {
        /// Print the markdown description of the results columns instead.
        #[arg(long)]
        results: bool,
        /// Print the markdown description of `match --out`'s band columns instead.
        #[arg(long, conflicts_with = "results")]
        bands: bool,
        /// Print the markdown table of every parameter instead (schemas/parameters.md).
        #[arg(long, conflicts_with_all = ["results", "bands"])]
        params: bool,
    },
    /// Figures (SVG, PNG) and markdown tables from a results folder.
    ///
    /// With --x: one figure of --y (default msqerr1) against --x, one line per value of
    /// --by and one panel per value of --facet (comma-separated keys). Without: what the
    /// study file's `[report]` table declares (figures, and a comparison table such as
    /// table1.md beside the paper's numbers), or, for a study without one, a figure that
    /// follows the sweep: the swept parameter with most values on x, the next as lines
    /// (at most 12), every other swept one as panels (at most 12; what does not fit is
    /// averaged over, and the table says so); [derive]d parameters are never lines. Only
    /// cases with status ok count; cases sharing x, line and panel are averaged.
    /// Keys are parameter names (control.period) or column names (bandwidth_loaded_j1).
    #[command(
        after_help = "Examples:\n  armsweep report results/fig4 --out results/paper/fig4\n  armsweep report results/quickstart --x trajectory.omega --y msqerr1 --by actuator,control.period\n  armsweep report results/motors-moves --x motor.gear_ratio --y max_position_error --by motor.model --facet trajectory.move_time"
    )]
    Report {
        /// The results folder (from `armsweep run`).
        dir: PathBuf,
        /// Where to write figures and report.md (default: DIR/_report, which dataset readers skip).
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// The parameter on the x axis.
        #[arg(long, value_name = "KEY")]
        x: Option<String>,
        /// The metric on the y axis (default msqerr1).
        #[arg(long, value_name = "COLUMN")]
        y: Option<String>,
        /// One line per value of these (comma-separated).
        #[arg(long, value_name = "KEYS")]
        by: Option<String>,
        /// One panel (small multiple) per value of these (comma-separated).
        #[arg(long, value_name = "KEYS")]
        facet: Option<String>,
        /// Force a log (or, with false, linear) x axis; default: log when the values are
        /// positive and span at least 20×.
        #[arg(long, value_name = "BOOL")]
        log_x: Option<bool>,
        /// Force a log or linear y axis (same default rule).
        #[arg(long, value_name = "BOOL")]
        log_y: Option<bool>,
    },
    /// Actuator-bandwidth matching: the band of supply values that meets a threshold.
    ///
    /// For each value of --demand (e.g. trajectory.omega) and each group of --by, which
    /// tested values of --supply (e.g. motor.bandwidth, bandwidth_loaded_j1 or
    /// motor.gear_ratio) pass: all their cases finish ok with METRIC <= THRESHOLD and no
    /// saturated period (unless --allow-saturation). The passing values form a band,
    /// band_low..band_high; an edge at the first or last value tested is censored, and
    /// fail_below / fail_above say why the neighbours fail (saturation, metric, diverged,
    /// error, or the first --require condition failed). Prints the table, writes --out (.csv or .parquet, typed columns listed by
    /// `armsweep schema --bands`) and draws a band plot and one feasibility map per group.
    ///
    /// On the folder of a study with `[search]` no flag is needed: supply, metric, threshold,
    /// saturation and requirements come from the study, the demand is its `demand` (default
    /// the grid axis with the most values) and --by its other axes; a flag given overrides.
    #[command(
        after_help = "Examples:\n  armsweep match results/matching_search\n  armsweep match results/matching --demand trajectory.omega --supply motor.bandwidth \\\n      --metric msqerr1 --threshold 1e-4 --by motor.gear_ratio --out bands.csv --figure bands\n  armsweep match DIR --demand trajectory.omega --supply motor.gear_ratio --metric msqerr1 \\\n      --threshold 1e-4 --by motor.model --require 'max(current_ratio_rms_j*) <= 1'"
    )]
    Match(crate::analysis::MatchArgs),
    /// The best passing design per demand value: the case that minimises a column.
    ///
    /// For each value of --demand (e.g. trajectory.move_time) and each group of --by, the
    /// case with the smallest --minimise (motor.gear_ratio, a catalogue column such as
    /// motor_price_j1, peak_voltage_j1, ...) among those that pass: status ok, no saturated
    /// period (unless --allow-saturation), METRIC <= THRESHOLD when --metric is given, and
    /// every --require condition. Ties go to the lowest case_id. Each case stands alone:
    /// put a condition every design must survive (payload_error) in --by, or use `match`.
    /// Prints the table, each answer followed by the command that reruns it and, for the
    /// planar arms' moves, the GUI page that opens it; --out writes the table (.csv or
    /// .parquet, typed).
    #[command(
        after_help = "Example:\n  armsweep best results/motors-moves --demand trajectory.move_time \\\n      --minimise motor_price_j1 --metric max_position_error --threshold 0.01 \\\n      --require 'max(current_ratio_rms_j*) <= 1' --out best.csv"
    )]
    Best(crate::analysis::BestArgs),
    /// Measure end-to-end throughput: M default-parameter cases on N threads.
    ///
    /// Every case predicts with the paper's T2 = T (one RK4 step per period, not the
    /// default T/10), as the figures of docs/performance.md were measured.
    /// The cases vary only payload_error and the plant side, as a real sweep does (so
    /// controller schedules are shared); `--mix distinct` gives every case its own
    /// controller (gear ratio and period vary), the honest worst case. With N > 1 the
    /// 1-thread figure and the scaling are measured too. The last line is `X cases/s`.
    #[command(
        after_help = "Examples:\n  armsweep bench --threads 2\n  armsweep bench --threads 2 --mix distinct\n  armsweep bench --robot puma560 --cases 1000"
    )]
    Bench {
        /// Worker threads (default, or 0: all cores).
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Cases per measurement.
        #[arg(long, value_name = "M", default_value_t = 10000)]
        cases: usize,
        /// Built-in robot, or a URDF file (FILE.urdf).
        #[arg(long, value_name = "NAME", default_value = "planar2r")]
        robot: String,
        /// `shared` (default sweep) or `distinct` (no schedule sharing).
        #[arg(long, value_name = "MIX", default_value = "shared", value_parser = ["shared", "distinct"])]
        mix: String,
    },
    /// List every parameter with its type, unit, default, allowed range and meaning.
    Params {
        /// Print JSON instead of the table.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Simulate { set, json, trace } => {
            simulate::run(&set.settings()?, json, trace.as_deref())
        }
        Command::Dynamics { set, q, qd, json } => {
            dynamics::run(&set.settings()?, &q, qd.as_deref(), json)
        }
        Command::Params { json } => params::run(json),
        Command::Schema {
            results,
            bands,
            params,
        } => {
            if params {
                print!("{}", armsweep_study::schema::parameters_markdown());
            } else if results {
                print!("{}", armsweep_study::schema::results_markdown());
            } else if bands {
                print!("{}", armsweep_report::frontier::bands_markdown());
            } else {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&armsweep_study::schema::study_schema())
                        .expect("JSON")
                );
            }
            Ok(())
        }
        Command::Report {
            dir,
            out,
            x,
            y,
            by,
            facet,
            log_x,
            log_y,
        } => analysis::report(analysis::ReportArgs {
            dir,
            out,
            x,
            y,
            by,
            facet,
            log_x,
            log_y,
        }),
        Command::Match(args) => analysis::matching(args),
        Command::Best(args) => analysis::best(args),
        Command::Bench {
            threads,
            cases,
            robot,
            mix,
        } => bench(threads, cases, &robot, &mix),
        Command::Expand {
            file,
            layout: Some(shards),
            ..
        } => study::layout(&file, shards),
        Command::Expand {
            file, count, out, ..
        } => study::expand(&file, count, out.as_deref()),
        Command::Status {
            dirs,
            json,
            quick,
            shards,
        } => study::status(&dirs, json, quick, shards),
        Command::Gui { port, open, root } => crate::gui::serve(port, open, root),
        Command::Slurm(args) => crate::slurm::slurm(args),
        Command::Run {
            file,
            out,
            threads,
            resume,
            force,
            quiet,
            shard,
            grace,
        } => study::run(
            &file,
            out,
            threads,
            (resume, force, quiet),
            shard.as_deref(),
            grace,
        ),
    }
}

fn bench(threads: Option<usize>, cases: usize, robot: &str, mix: &str) -> Result<(), CliError> {
    use crate::bench::{run, Mix};
    // Beyond this a measurement takes hours and its block list alone gigabytes.
    const MAX_BENCH_CASES: usize = 100_000_000;
    if cases == 0 || cases > MAX_BENCH_CASES {
        return Err(CliError::Input(format!(
            "--cases {cases}: give 1 to {MAX_BENCH_CASES} (10,000 cases measure in seconds)"
        )));
    }
    let joints = if armsweep_study::robots::is_urdf(robot) {
        armsweep_study::robots::urdf_robot(std::path::Path::new(robot), None)
            .map_err(|e| CliError::Input(format!("--robot {robot}: {e}")))?
            .dof()
    } else {
        match armsweep_study::robots::builtin(robot) {
            Some(r) => r.dof(),
            None => {
                return Err(CliError::Input(format!(
                    "--robot {robot}: unknown; built in: {}, or a URDF file (FILE.urdf)",
                    armsweep_study::robots::BUILTIN_ROBOTS.join(", ")
                )))
            }
        }
    };
    let mix = if mix == "distinct" {
        Mix::Distinct
    } else {
        Mix::Shared
    };
    let cores = cores();
    let threads = threads_or_all(threads)?;
    println!(
        "armsweep bench: {robot}, {} mix, {cases} cases per measurement, {cores} cores",
        if mix == Mix::Distinct {
            "distinct"
        } else {
            "shared"
        }
    );
    let (isa, lanes) = armsweep_study::batch_isa();
    println!(
        "lanes: {lanes} x f64 on {} (cases sharing a schedule run {lanes} at a time; docs/performance.md)",
        isa.as_str()
    );
    // The design's exponential for this state size (the motor-side state,
    // 2 per joint; inputs plus the drift column).
    let states = 2 * joints;
    println!(
        "designs: {} ({states} states; docs/performance.md, \"faer and the hand kernels\")",
        armsweep_core::ExpmPath::production(states, joints + 1).as_str()
    );
    let report = |r: &crate::bench::BenchResult| {
        println!(
            "{} thread{}: {:.0} cases/s ({:.2} s; schedules designed {}, reused {}; cases not ok {})",
            r.threads,
            if r.threads == 1 { "" } else { "s" },
            r.rate(),
            r.wall.as_secs_f64(),
            r.cache.1,
            r.cache.0,
            r.not_ok
        );
    };
    let one = if threads > 1 {
        let r = run(robot, mix, cases, 1).map_err(CliError::Input)?;
        report(&r);
        Some(r)
    } else {
        None
    };
    let r = run(robot, mix, cases, threads).map_err(CliError::Input)?;
    report(&r);
    if let Some(one) = one {
        println!(
            "scaling 1 -> {threads} threads: {:.2}x",
            r.rate() / one.rate()
        );
    }
    println!("{:.0} cases/s", r.rate());
    Ok(())
}

/// The machine's cores (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// An output folder the user named must be a folder, or not exist yet (it is
/// created with its parents): anything else is bad input (exit 2).
pub fn usable_output_dir(dir: &std::path::Path) -> Result<(), CliError> {
    if dir.exists() && !dir.is_dir() {
        return Err(CliError::Input(format!(
            "{} is a file, not a folder: choose a folder for the output",
            dir.display()
        )));
    }
    Ok(())
}

/// An output file the user named must go into an existing folder, and must
/// not be a folder itself: anything else is bad input (exit 2).
pub fn usable_output_file(file: &std::path::Path) -> Result<(), CliError> {
    let parent = file
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(std::path::Path::new("."));
    if !parent.is_dir() {
        return Err(CliError::Input(format!(
            "{}: the folder {} does not exist: create it first or choose another path",
            file.display(),
            parent.display()
        )));
    }
    if file.is_dir() {
        return Err(CliError::Input(format!(
            "{} is a folder: give a file name",
            file.display()
        )));
    }
    Ok(())
}

/// `path` made absolute with symbolic links resolved as far as it exists
/// (the rest, not yet created, appended as given).
fn resolved(path: &std::path::Path) -> PathBuf {
    let absolute = std::env::current_dir()
        .map(|d| d.join(path))
        .unwrap_or_else(|_| path.to_path_buf());
    let mut existing = absolute.as_path();
    let mut rest = Vec::new();
    loop {
        if let Ok(c) = existing.canonicalize() {
            let mut out = c;
            for part in rest.iter().rev() {
                out.push(part);
            }
            return out;
        }
        match (existing.parent(), existing.file_name()) {
            (Some(parent), Some(name)) => {
                rest.push(name.to_os_string());
                existing = parent;
            }
            _ => return absolute,
        }
    }
}

/// An output written by `report` or `match` must not land inside the
/// results folder `dir` where dataset readers would take it for data
/// (`pd.read_parquet(DIR)` fails on a PNG; `DIR/*.parquet` counts a bands
/// table as results): inside it, only names starting with `_` (or `.`),
/// which readers skip, are accepted.
pub fn outside_results(
    dir: &std::path::Path,
    output: &std::path::Path,
    flag: &str,
) -> Result<(), CliError> {
    let (dir_r, out_r) = (resolved(dir), resolved(output));
    if let Ok(inside) = out_r.strip_prefix(&dir_r) {
        let first = inside
            .components()
            .next()
            .map(|c| c.as_os_str().to_string_lossy().into_owned());
        match first {
            Some(name) if name.starts_with('_') || name.starts_with('.') => {}
            _ => {
                return Err(CliError::Input(format!(
                    "{flag} {}: inside the results folder {}, where dataset readers would take it for results; write it elsewhere, or under a name starting with `_` (e.g. {}/_{}), which readers skip",
                    output.display(),
                    dir.display(),
                    dir.display(),
                    first.unwrap_or_else(|| "report".into())
                )))
            }
        }
    }
    Ok(())
}

/// The most worker threads taken per core: more only adds overhead (and
/// 100,000 threads exhaust the process's memory for stacks).
pub const MAX_THREADS_PER_CORE: usize = 16;

/// `--threads N`: N threads; none given, or 0, means every core. More than
/// [`MAX_THREADS_PER_CORE`] per core is refused.
pub fn threads_or_all(threads: Option<usize>) -> Result<usize, CliError> {
    let cores = cores();
    match threads {
        None | Some(0) => Ok(cores),
        Some(n) if n > MAX_THREADS_PER_CORE * cores => Err(CliError::Input(format!(
            "--threads {n}: this machine has {cores} core{}; give at most {} ({MAX_THREADS_PER_CORE} per core), or 0 for one per core",
            if cores == 1 { "" } else { "s" },
            MAX_THREADS_PER_CORE * cores
        ))),
        Some(n) => Ok(n),
    }
}
