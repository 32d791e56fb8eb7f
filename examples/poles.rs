//! Poles of the controller's linearised model (planar2r, Kg = 30,
//! w = 0.7349 rad/s, t = 0.3 s) for several motor bandwidths: why the
//! prediction step T2 must resolve the fastest one (docs/paper.md).
//!
//!     cargo run --release --example poles
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas
use armsweep_core::desired_state;
use armsweep_core::{linearise, AffineModel};
use armsweep_study::params::{parse_assignment, resolve, Settings};
fn main() {
    for bw in [
        "",
        "motor.bandwidth=100",
        "motor.bandwidth=958",
        "motor.bandwidth=3000",
    ] {
        let mut s = Settings::new();
        for a in [
            "payload_error=0.1",
            "motor.gear_ratio=30",
            "trajectory.omega=0.7349",
            bw,
        ] {
            if a.is_empty() {
                continue;
            }
            let (spec, v) = parse_assignment(a).unwrap();
            s.insert(spec.name, v);
        }
        let case = resolve(&s).unwrap().case;
        let m = &case.controller;
        let (mut x0, mut acc) = (vec![0.0; 4], vec![0.0; 2]);
        desired_state(m, &case.trajectory, 0.3, &mut x0, &mut acc);
        let mut lin = AffineModel::zeros(2);
        linearise(m, &x0, &acc, &mut lin).unwrap();
        let a = faer::Mat::from_fn(4, 4, |i, j| lin.a[i * 4 + j]);
        let ev = a.eigenvalues().unwrap();
        let fastest = ev.iter().map(|z| z.re).fold(0.0f64, f64::min);
        let z = fastest * case.control.period;
        let r = 1.0 + z + z * z / 2.0 + z * z * z / 6.0 + z * z * z * z / 24.0;
        println!(
            "{:22} poles {:?}  fastest x T = {z:.2}, one RK4 step multiplies it by {r:.2} (exact: {:.3})",
            if bw.is_empty() { "default motors" } else { bw },
            ev.iter().map(|p| format!("{:.1}{:+.1}i", p.re, p.im)).collect::<Vec<_>>(),
            z.exp()
        );
    }
}
