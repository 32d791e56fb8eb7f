//! `armsweep dynamics`: M(q), C(q, qd) and gravity of the rigid linkage.

use serde_json::json;

use super::CliError;
use armsweep_core::dynamics::{crba, rnea, Gravity};
use armsweep_study::params::{resolve, Resolved, Settings};

fn parse_list(flag: &str, text: &str, n: usize) -> Result<Vec<f64>, CliError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|s| {
            let s = s.trim();
            s.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| CliError::Input(format!("--{flag}: `{s}` is not a finite number")))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != n {
        return Err(CliError::Input(format!(
            "--{flag}: got {} value{}; the robot has {n} joints, give {n} comma-separated numbers",
            v.len(),
            if v.len() == 1 { "" } else { "s" }
        )));
    }
    Ok(v)
}

fn robot_name(r: &Resolved) -> String {
    r.values
        .iter()
        .find(|(k, _)| *k == "robot")
        .map_or_else(String::new, |(_, v)| v.to_string())
}

pub fn run(settings: &Settings, q: &str, qd: Option<&str>, as_json: bool) -> Result<(), CliError> {
    let resolved = resolve(settings)?;
    let chain = resolved.case.controller.chain();
    let n = chain.dof();
    let q = parse_list("q", q, n)?;
    let qd = match qd {
        Some(t) => parse_list("qd", t, n)?,
        None => vec![0.0; n],
    };
    let mut m = vec![0.0; n * n];
    crba(chain, &q, &mut m);
    let mut bias = vec![0.0; n];
    rnea(chain, &q, &qd, &vec![0.0; n], Gravity::On, &mut bias);
    let mut gravity = vec![0.0; n];
    rnea(
        chain,
        &q,
        &vec![0.0; n],
        &vec![0.0; n],
        Gravity::On,
        &mut gravity,
    );
    let rows: Vec<Vec<f64>> = m.chunks(n).map(|r| r.to_vec()).collect();
    let joints = &resolved.joint_names;
    if as_json {
        let out = json!({ "robot": robot_name(&resolved), "joints": joints, "q": q, "qd": qd,
            "mass_matrix": rows, "bias": bias, "gravity": gravity });
        println!("{}", serde_json::to_string_pretty(&out).unwrap());
    } else {
        println!("robot: {} ({n} joints)", robot_name(&resolved));
        println!("chain: {}", joints.join(", "));
        println!("mass_matrix [kg m^2]:");
        for r in &rows {
            println!(
                "  {}",
                r.iter()
                    .map(|x| format!("{x:>14.8}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            );
        }
        let fmt = |v: &[f64]| {
            v.iter()
                .map(|x| format!("{x:.8}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!("bias C(q, qd) [N m]:  {}", fmt(&bias));
        println!("gravity g(q) [N m]:   {}", fmt(&gravity));
    }
    Ok(())
}
