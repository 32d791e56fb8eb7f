//! `armsweep simulate`: one case, a summary or JSON, optionally a trace.

use std::path::Path;

use super::CliError;
use armsweep_core::{Actuation, CaseOutcome, Strategy, TraceSink};
use armsweep_study::params::{resolve, Resolved, Settings};
use armsweep_study::{TableFormat, TraceFile};

pub fn run(settings: &Settings, as_json: bool, trace_path: Option<&Path>) -> Result<(), CliError> {
    if let Some(p) = trace_path {
        crate::app::usable_output_file(p)?;
        if TableFormat::from_path(p).is_none() {
            return Err(CliError::Input(format!(
                "--trace {}: the file name must end in .csv or .parquet",
                p.display()
            )));
        }
    }
    let resolved = resolve(settings)?;
    // Streamed to the file as the case runs: memory does not grow with its length.
    let mut trace = match trace_path {
        Some(p) => Some(
            TraceFile::create(
                p,
                &resolved.joint_names,
                resolved.planar_lengths.clone(),
                matches!(resolved.case.plant.actuation(), Actuation::DcMotor(_)),
                control_unit(&resolved),
            )
            .map_err(|e| CliError::Input(format!("--trace: {e}")))?,
        ),
        None => None,
    };
    let outcome = armsweep_core::run_case(
        &resolved.case,
        trace.as_mut().map(|t| t as &mut dyn TraceSink),
    );
    let trace_rows = match trace {
        Some(t) => Some(
            t.finish()
                .map_err(|e| CliError::Runtime(format!("writing the trace: {e}")))?,
        ),
        None => None,
    };
    if as_json {
        println!(
            "{}",
            serde_json::to_string_pretty(&armsweep_study::case_json(&resolved, &outcome))
                .expect("JSON of plain data")
        );
    } else {
        print_summary(&resolved, &outcome);
        if let (Some(rows), Some(p)) = (trace_rows, trace_path) {
            println!("trace: {rows} rows written to {}", p.display());
            let named: Vec<String> = (1..)
                .zip(&resolved.joint_names)
                .filter(|(j, name)| **name != format!("j{j}"))
                .map(|(j, name)| format!("j{j} = {name}"))
                .collect();
            if !named.is_empty() {
                println!("trace joints: {}", named.join(", "));
            }
        }
    }
    for w in armsweep_study::case_warnings(&resolved, &outcome) {
        eprintln!("warning: {w}");
    }
    Ok(())
}

fn control_unit(r: &Resolved) -> &'static str {
    match r.case.controller.actuation() {
        Actuation::Ideal => "N m",
        Actuation::DcMotor(_) => "V",
    }
}

fn list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}

fn print_summary(r: &Resolved, o: &CaseOutcome) {
    let c = &r.case;
    let robot = r
        .values
        .iter()
        .find(|(k, _)| *k == "robot")
        .map(|(_, v)| v.to_string())
        .unwrap_or_default();
    let actuator = if matches!(c.controller.actuation(), Actuation::Ideal) {
        "ideal actuators"
    } else {
        "DC motors"
    };
    let strategy = match c.control.strategy {
        Strategy::NoDelay => "delay 0".to_string(),
        Strategy::Predict if c.predicts_linearly() => {
            "delay 1 with linear prediction (Φ_k, Γ_k, d_k)".to_string()
        }
        Strategy::Predict => format!(
            "delay 1 with RK4 prediction (T2 = {} s)",
            c.control.prediction_step
        ),
        Strategy::Stale => "delay 1 without prediction".to_string(),
    };
    println!(
        "{robot}, {actuator}{}: {} periods of T = {} s, T1 = {} s, {strategy}",
        if c.plant_inductance {
            " (inductance in the plant)"
        } else {
            ""
        },
        c.periods,
        c.control.period,
        c.step
    );
    for note in &r.notes {
        println!("note: {note}");
    }
    for motor in armsweep_study::motor_lines(r) {
        println!("motor: {motor}");
    }
    println!(
        "status                  {}{}",
        o.status.as_str(),
        if o.message.is_empty() {
            String::new()
        } else {
            format!(": {}", o.message)
        }
    );
    println!("msqerr1                 {:.4e} rad^2", o.msqerr1);
    println!("msqerr2                 {:.4e} (rad/s)^2", o.msqerr2);
    println!("max position error      {:.4e} rad", o.max_position_error);
    if let Some(e) = o.final_tip_error {
        println!("final tip error         {e:.4e} m");
    }
    if let Some(e) = o.final_position_error {
        println!("final position error    {e:.4e} rad");
    }
    let ideal = matches!(r.case.plant.actuation(), armsweep_core::Actuation::Ideal);
    println!(
        "peak {}            {} {}",
        if ideal { "torque " } else { "voltage" },
        list(&o.peak_command),
        control_unit(r)
    );
    if !o.rms_current.is_empty() {
        println!("rms current             {} A", list(&o.rms_current));
        println!("peak current            {} A", list(&o.peak_current));
        if let Some(t) = armsweep_study::params::CycleTimes::of_values(&r.values) {
            let cycle = armsweep_study::params::rms_current_cycle(o, Some(t));
            let (shown, rounded) = (armsweep_core::shown, armsweep_core::rounded);
            let (sim, hold) = (rounded(t.simulated), rounded(t.cycle - t.simulated));
            let how = if t.holds() {
                format!(
                    "cycle {} s: t_sim = {sim} s, then {hold} s held at {} A",
                    shown(t.cycle),
                    list(&o.final_current)
                )
            } else {
                format!("cycle = t_sim = {sim} s, no hold")
            };
            println!("rms current over cycle  {} A ({how})", list(&cycle));
        }
    }
    // Against the joints' limits (a URDF arm's), "-" where a joint has none.
    if !o.position_limit_ratio.is_empty() {
        let ratios = |v: &[f64]| {
            v.iter()
                .map(|x| {
                    if x.is_nan() {
                        "-".to_string()
                    } else {
                        format!("{x:.4}")
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "position limit ratio    {}",
            ratios(&o.position_limit_ratio)
        );
        println!(
            "velocity limit ratio    {}",
            ratios(&o.velocity_limit_ratio)
        );
    }
    println!(
        "saturated periods       {} of {}",
        o.saturated_periods, c.periods
    );
    if let Some(a) = o.prediction_amplification {
        println!("prediction amplification {a:.4}");
    }
    println!(
        "bandwidth no-load       {} rad/s",
        list(&o.bandwidth_no_load)
    );
    println!(
        "bandwidth loaded        {} rad/s",
        list(&o.bandwidth_loaded)
    );
    println!(
        "bandwidth electrical    {} rad/s",
        list(&o.bandwidth_electrical)
    );
}
