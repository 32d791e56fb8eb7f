//! Physics invariants of the rigid-linkage algorithms (issue 2).
#![allow(clippy::needless_range_loop)] // index loops mirror the formulas

mod common;
use common::{bias, mass};

use armsweep_core::dynamics::crba;
use armsweep_core::dynamics::{dh_chain, Chain, DhConvention, DhLink, MAX_DOF};
use armsweep_core::dynamics::{kinetic_energy, potential_energy};
use armsweep_core::dynamics::{rnea, Gravity};
use armsweep_core::Rk4;
use armsweep_core::{cholesky_in_place, cholesky_solve};
use armsweep_study::robots::builtin;

/// A small deterministic generator (SplitMix64) for test states.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E3779B97F4A7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58476D1CE4E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D049BB133111EB);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }
    fn vec(&mut self, n: usize, a: f64) -> Vec<f64> {
        (0..n).map(|_| self.uniform(-a, a)).collect()
    }
}

fn chain(name: &str, payload: Option<f64>) -> Chain {
    let r = builtin(name).unwrap();
    let n = r.dof();
    r.chain(payload.unwrap_or(r.payload), &vec![0.0; n], &vec![0.0; n])
}

/// docs/model.md section 1's closed form for planar2r (payload folded into link 2).
fn closed_form_2r(q: &[f64], qd: &[f64], mp: f64) -> ([f64; 4], [f64; 2]) {
    let (l1, l2, m1, m2, lc1, lc2, i1, i2, g) = (0.5, 0.4, 6.0, 3.0, 0.25, 0.20, 0.125, 0.04, 9.81);
    let m2p = m2 + mp;
    let lc2p = (m2 * lc2 + mp * l2) / m2p;
    let i2p = i2 + m2 * (lc2 - lc2p).powi(2) + mp * (l2 - lc2p).powi(2);
    let c2 = q[1].cos();
    let m11 = m1 * lc1 * lc1 + i1 + m2p * (l1 * l1 + lc2p * lc2p + 2.0 * l1 * lc2p * c2) + i2p;
    let m12 = m2p * (lc2p * lc2p + l1 * lc2p * c2) + i2p;
    let m22 = m2p * lc2p * lc2p + i2p;
    let h = m2p * l1 * lc2p * q[1].sin();
    let c1 = -h * qd[1] * qd[1] - 2.0 * h * qd[0] * qd[1]
        + (m1 * lc1 + m2p * l1) * g * q[0].cos()
        + m2p * lc2p * g * (q[0] + q[1]).cos();
    let cc2 = h * qd[0] * qd[0] + m2p * lc2p * g * (q[0] + q[1]).cos();
    ([m11, m12, m12, m22], [c1, cc2])
}

#[test]
fn planar2r_agrees_with_the_closed_form_to_1e_12() {
    let mut rng = Rng(1);
    for mp in [0.0, 1.5, 4.0] {
        let c = chain("planar2r", Some(mp));
        for _ in 0..50 {
            let (q, qd) = (rng.vec(2, 3.0), rng.vec(2, 5.0));
            let (m_ref, c_ref) = closed_form_2r(&q, &qd, mp);
            let m = mass(&c, &q);
            let b = bias(&c, &q, &qd, Gravity::On);
            for k in 0..4 {
                assert!(
                    (m[k] - m_ref[k]).abs() < 1e-12,
                    "M[{k}] {} vs {}",
                    m[k],
                    m_ref[k]
                );
            }
            for k in 0..2 {
                assert!(
                    (b[k] - c_ref[k]).abs() < 1e-12,
                    "C[{k}] {} vs {}",
                    b[k],
                    c_ref[k]
                );
            }
        }
    }
}

#[test]
fn modified_dh_description_of_planar2r_agrees_with_the_closed_form() {
    // Craig's convention: row i holds a_{i-1}; frames sit at the joints, so the
    // centres of mass are at +lc along x of their own frame. Payload 0 (the
    // last frame's origin is joint 2, not the tip).
    let link = |a: f64, m: f64, lc: f64, i: f64| DhLink {
        a,
        alpha: 0.0,
        d: 0.0,
        offset: 0.0,
        mass: m,
        com: [lc, 0.0, 0.0],
        inertia: [[0.0; 3], [0.0; 3], [0.0, 0.0, i]],
    };
    let c = dh_chain(
        DhConvention::Modified,
        &[link(0.0, 6.0, 0.25, 0.125), link(0.5, 3.0, 0.20, 0.04)],
        &[0.0, 0.0],
    )
    .with_gravity([0.0, -9.81, 0.0]);
    let mut rng = Rng(2);
    for _ in 0..20 {
        let (q, qd) = (rng.vec(2, 3.0), rng.vec(2, 5.0));
        let (m_ref, c_ref) = closed_form_2r(&q, &qd, 0.0);
        let m = mass(&c, &q);
        let b = bias(&c, &q, &qd, Gravity::On);
        for k in 0..4 {
            assert!((m[k] - m_ref[k]).abs() < 1e-12);
        }
        for k in 0..2 {
            assert!((b[k] - c_ref[k]).abs() < 1e-12);
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let mut rng = Rng(3);
    for name in ["planar2r", "planar3r", "puma560"] {
        let c = chain(name, None);
        let n = c.dof();
        for _ in 0..50 {
            let q = rng.vec(n, 3.2);
            let m = mass(&c, &q);
            for i in 0..n {
                for j in 0..n {
                    assert!(
                        (m[i * n + j] - m[j * n + i]).abs() < 1e-14,
                        "{name}: asymmetric"
                    );
                }
            }
            let mut l = m.clone();
            assert!(
                cholesky_in_place(n, &mut l).is_ok(),
                "{name}: M not positive definite at {q:?}"
            );
        }
    }
}

#[test]
fn crba_agrees_with_rnea_under_unit_accelerations() {
    let mut rng = Rng(4);
    for name in ["planar3r", "puma560"] {
        let c = chain(name, None);
        let n = c.dof();
        for _ in 0..20 {
            let q = rng.vec(n, 3.0);
            let m = mass(&c, &q);
            for j in 0..n {
                let mut e = vec![0.0; n];
                e[j] = 1.0;
                let mut col = vec![0.0; n];
                rnea(&c, &q, &vec![0.0; n], &e, Gravity::Off, &mut col);
                for i in 0..n {
                    assert!(
                        (m[i * n + j] - col[i]).abs() < 1e-12,
                        "{name} M[{i},{j}] {} vs {}",
                        m[i * n + j],
                        col[i]
                    );
                }
            }
        }
    }
}

#[test]
fn gravity_torque_is_the_gradient_of_potential_energy() {
    let mut rng = Rng(5);
    for name in ["planar2r", "planar3r", "puma560"] {
        let c = chain(name, None);
        let n = c.dof();
        for _ in 0..10 {
            let q = rng.vec(n, 3.0);
            let g = bias(&c, &q, &vec![0.0; n], Gravity::On);
            for j in 0..n {
                let h = 1e-6;
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[j] += h;
                qm[j] -= h;
                let grad = (potential_energy(&c, &qp) - potential_energy(&c, &qm)) / (2.0 * h);
                assert!(
                    (g[j] - grad).abs() < 1e-6 * (1.0 + grad.abs()),
                    "{name} joint {j}: {} vs {}",
                    g[j],
                    grad
                );
            }
        }
    }
}

#[test]
fn puma560_gravity_at_zero_matches_the_published_values() {
    let c = chain("puma560", Some(0.0));
    let g = bias(&c, &[0.0; 6], &[0.0; 6], Gravity::On);
    let expected = [0.0, 37.48, 0.249, 0.0, 0.0, 0.0];
    for j in 0..6 {
        assert!(
            (g[j] - expected[j]).abs() < 5e-3,
            "joint {}: {} vs {}",
            j + 1,
            g[j],
            expected[j]
        );
    }
}

/// Pinocchio 4.1.0's RNEA and ABA for the same Puma 560 (no payload, no
/// motors) at the fixed state of benches/pinocchio/puma560.cpp, as that
/// program printed them (`bash benches/pinocchio/run.sh`).
#[test]
#[allow(clippy::excessive_precision)] // as Pinocchio printed them (%.17g)
fn puma560_agrees_with_pinocchio() {
    let c = chain("puma560", Some(0.0));
    let q = [0.1, -0.4, 0.7, 0.3, -0.9, 1.2];
    let qd = [0.5, -0.2, 0.3, -0.6, 0.4, 0.1];
    let qdd = [-0.3, 0.8, 0.2, 0.5, -0.7, 0.9];
    let tau = [3.0, -20.0, 5.0, 0.2, -0.1, 0.05];
    let pin_rnea = [
        -0.91691264962513996,
        33.597995711619639,
        -2.0453672228834696,
        -0.0016022845557409791,
        0.017672161141465505,
        3.0428811356150353e-05,
    ];
    let pin_aba = [
        4.1147828729895153,
        -34.730837513678054,
        33.898267048994818,
        89.132693743068401,
        -162.01409352785467,
        1191.0220613756112,
    ];
    let mut t = [0.0; 6];
    rnea(&c, &q, &qd, &qdd, Gravity::On, &mut t);
    let close = |a: &[f64], b: &[f64], what: &str| {
        let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for j in 0..6 {
            assert!(
                (a[j] - b[j]).abs() <= 1e-12 * scale,
                "{what} joint {}: {} vs Pinocchio {}",
                j + 1,
                a[j],
                b[j]
            );
        }
    };
    close(&t, &pin_rnea, "RNEA");
    // Forward dynamics M^-1 (tau - C) by CRBA, RNEA and a Cholesky solve.
    let mut m = mass(&c, &q);
    let b = bias(&c, &q, &qd, Gravity::On);
    let mut acc: Vec<f64> = (0..6).map(|j| tau[j] - b[j]).collect();
    cholesky_in_place(6, &mut m).unwrap();
    cholesky_solve(6, &m, &mut acc);
    close(&acc, &pin_aba, "forward dynamics");
}

#[test]
fn velocity_product_terms_vanish_at_rest_and_friction_adds_linearly() {
    let r = builtin("planar3r").unwrap();
    let friction = [0.3, 0.2, 0.1];
    let c = r.chain(0.5, &friction, &[0.0; 3]);
    let c0 = r.chain(0.5, &[0.0; 3], &[0.0; 3]);
    let (q, qd) = ([0.3, -0.7, 1.1], [0.5, -1.0, 2.0]);
    let with = bias(&c, &q, &qd, Gravity::Off);
    let without = bias(&c0, &q, &qd, Gravity::Off);
    for j in 0..3 {
        assert!((with[j] - without[j] - friction[j] * qd[j]).abs() < 1e-12);
    }
    // Doubling qd quadruples the (gravity-free, frictionless) velocity terms.
    let qd2: Vec<f64> = qd.iter().map(|v| 2.0 * v).collect();
    let doubled = bias(&c0, &q, &qd2, Gravity::Off);
    for j in 0..3 {
        assert!((doubled[j] - 4.0 * without[j]).abs() < 1e-11);
    }
}

/// Largest energy drift of a frictionless, unforced arm over 1 s of RK4 at step h.
fn energy_drift(c: &Chain, q0: &[f64], h: f64) -> f64 {
    let n = c.dof();
    let energy =
        |x: &[f64]| kinetic_energy(&mass(c, &x[..n]), &x[n..]) + potential_energy(c, &x[..n]);
    let mut x: Vec<f64> = q0
        .iter()
        .copied()
        .chain(std::iter::repeat_n(0.0, n))
        .collect();
    let e0 = energy(&x);
    let mut rk = Rk4::new(2 * n);
    let steps = (1.0 / h).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        let failed = rk.step(&mut x, h, &mut |s: &[f64], d: &mut [f64]| {
            let (q, qd) = s.split_at(n);
            let mut m = [0.0; MAX_DOF * MAX_DOF];
            crba(c, q, &mut m[..n * n]);
            let mut acc = [0.0; MAX_DOF];
            rnea(c, q, qd, &vec![0.0; n], Gravity::On, &mut acc[..n]);
            acc[..n].iter_mut().for_each(|a| *a = -*a);
            cholesky_in_place(n, &mut m[..n * n]).unwrap();
            cholesky_solve(n, &m[..n * n], &mut acc[..n]);
            d[..n].copy_from_slice(qd);
            d[n..].copy_from_slice(&acc[..n]);
            0
        });
        assert_eq!(failed, 0);
        worst = worst.max((energy(&x) - e0).abs() / e0.abs().max(1.0));
    }
    worst
}

#[test]
fn energy_is_conserved_to_the_integrators_order() {
    for (name, q0) in [
        ("planar2r", vec![0.3, 0.5]),
        ("planar3r", vec![0.2, -0.4, 0.9]),
        ("puma560", vec![0.1, 0.5, -0.3, 0.4, 0.6, 0.2]),
    ] {
        let c = chain(name, None);
        let coarse = energy_drift(&c, &q0, 2e-3);
        let fine = energy_drift(&c, &q0, 1e-3);
        assert!(fine < 1e-7, "{name}: relative drift {fine:e} at h = 1 ms");
        // At least fourth order: halving h cuts the drift by >= ~16 (RK4's energy
        // error may converge faster over a short run; wrong dynamics would not converge).
        assert!(
            coarse / fine > 12.0,
            "{name}: drift ratio {} ({coarse:e} / {fine:e})",
            coarse / fine
        );
    }
}

#[test]
fn planar_fast_path_agrees_with_the_spatial_algorithms() {
    use armsweep_core::dynamics::Dual;
    use armsweep_core::dynamics::{planar_chain, PlanarLink, MAX_DOF};
    use armsweep_core::dynamics::{planar_path as planar, Planar};
    let mut rng = Rng(6);
    // The built-in arms, and chains of 1, 5 and MAX_DOF links: the one
    // kernel at every size the dispatch instantiates.
    let mut chains: Vec<(String, armsweep_core::dynamics::Chain)> = ["planar2r", "planar3r"]
        .iter()
        .map(|name| {
            let r = builtin(name).unwrap();
            let n = r.dof();
            let friction: Vec<f64> = (0..n).map(|i| 0.1 * i as f64).collect();
            (
                name.to_string(),
                r.chain(r.payload, &friction, &vec![0.0; n]),
            )
        })
        .collect();
    for n in [1, 5, MAX_DOF] {
        let links: Vec<PlanarLink> = (0..n)
            .map(|i| PlanarLink {
                length: 0.3 + 0.05 * i as f64,
                mass: 2.0 - 0.1 * i as f64,
                com: 0.1 + 0.02 * i as f64,
                inertia: 0.02 + 0.001 * i as f64,
            })
            .collect();
        let friction: Vec<f64> = (0..n).map(|i| 0.05 * i as f64).collect();
        chains.push((format!("{n}-link planar"), planar_chain(&links, &friction)));
    }
    for (name, c) in &chains {
        let n = c.dof();
        let pl = Planar::of(c).expect("planar arms are detected");
        for _ in 0..30 {
            let (q, qd, qdd) = (rng.vec(n, 3.0), rng.vec(n, 5.0), rng.vec(n, 20.0));
            let (mut a, mut b) = (vec![0.0; n], vec![0.0; n]);
            rnea(c, &q, &qd, &qdd, Gravity::On, &mut a);
            planar::rnea(&pl, &q, &qd, &qdd, true, &mut b);
            for i in 0..n {
                assert!(
                    (a[i] - b[i]).abs() < 1e-12 * (1.0 + a[i].abs()),
                    "{name} tau {i}"
                );
            }
            let (ma, mut mb) = (mass(c, &q), vec![0.0; n * n]);
            planar::mass(&pl, &q, &mut mb);
            for k in 0..n * n {
                assert!((ma[k] - mb[k]).abs() < 1e-12, "{name} M {k}");
            }
            // Derivatives through dual numbers agree too.
            let dq: Vec<Dual> = q
                .iter()
                .enumerate()
                .map(|(i, v)| Dual::new(*v, if i == 0 { 1.0 } else { 0.0 }))
                .collect();
            let dqd: Vec<Dual> = qd.iter().map(|v| Dual::new(*v, 0.0)).collect();
            let dqdd: Vec<Dual> = qdd.iter().map(|v| Dual::new(*v, 0.0)).collect();
            let (mut da, mut db) = (vec![Dual::default(); n], vec![Dual::default(); n]);
            rnea(c, &dq, &dqd, &dqdd, Gravity::On, &mut da);
            planar::rnea(&pl, &dq, &dqd, &dqdd, true, &mut db);
            for i in 0..n {
                assert!(
                    (da[i].eps - db[i].eps).abs() < 1e-11 * (1.0 + da[i].eps.abs()),
                    "{name} dtau/dq1 {i}"
                );
            }
        }
    }
    // Spatial arms are not mistaken for planar ones.
    assert!(Planar::of(&chain("puma560", None)).is_none());
}

#[test]
fn fast_forward_dynamics_match_the_general_path() {
    // The planar kernel, and the fused spatial one (puma560, 6 joints; the
    // Panda from URDF, 7 joints with axes rotated onto z: one trig pass
    // shared by RNEA and CRBA) against the general RNEA, CRBA and Cholesky.
    let panda = format!(
        "robot={}/robots/panda/panda.urdf",
        env!("CARGO_MANIFEST_DIR")
    );
    for sets in [
        &[panda.as_str()][..],
        &[panda.as_str(), "actuator=ideal", "robot.friction=0.1"],
        &["robot=planar2r"][..],
        &["robot=planar3r"],
        &["robot=planar2r", "actuator=ideal"],
        &["robot=planar3r", "actuator=ideal", "robot.friction=0.2"],
        &["robot=puma560"],
        &[
            "robot=puma560",
            "actuator=ideal",
            "robot.friction=0.1",
            "payload_error=0.3",
        ],
    ] {
        let model = common::case(sets).plant;
        assert_eq!(model.is_planar(), sets[0].contains("planar"));
        assert_eq!(model.is_fused_spatial(), !model.is_planar());
        let general = model.clone().without_fast_path();
        let n = model.dof();
        let mut rng = Rng(7);
        for _ in 0..30 {
            let s = model.scale(0);
            let x: Vec<f64> = rng
                .vec(n, 3.0 * s)
                .into_iter()
                .chain(rng.vec(n, 5.0 * s))
                .collect();
            let u = rng.vec(n, 30.0);
            let (mut a, mut b) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
            model.forward(&x, &u, &mut a).unwrap();
            general.forward(&x, &u, &mut b).unwrap();
            for i in 0..2 * n {
                assert!(
                    (a[i] - b[i]).abs() < 1e-10 * (1.0 + b[i].abs()),
                    "{sets:?} xdot[{i}] {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }
}

#[test]
fn the_fused_spatial_kernel_takes_every_joint_count_up_to_twelve() {
    // Spatial DH chains of 1 to 12 joints with twisted axes and offset
    // centres of mass: the fused kernel (instantiated per joint count)
    // against the general RNEA, CRBA and Cholesky.
    use armsweep_core::{Actuation, DynModel};
    use std::f64::consts::FRAC_PI_2;
    let mut rng = Rng(12);
    for n in 1..=MAX_DOF {
        let links: Vec<DhLink> = (0..n)
            .map(|i| DhLink {
                a: rng.uniform(0.05, 0.4),
                alpha: [0.0, FRAC_PI_2, -FRAC_PI_2, 0.7][i % 4],
                d: rng.uniform(-0.2, 0.2),
                offset: rng.uniform(-1.0, 1.0),
                mass: rng.uniform(0.5, 5.0),
                com: [
                    rng.uniform(-0.1, 0.1),
                    rng.uniform(-0.1, 0.1),
                    rng.uniform(-0.1, 0.1),
                ],
                inertia: [[0.05, 0.001, 0.0], [0.001, 0.04, 0.002], [0.0, 0.002, 0.03]],
            })
            .collect();
        let c = dh_chain(DhConvention::Standard, &links, &vec![0.05; n]);
        let model = DynModel::new(c, Actuation::Ideal);
        assert!(!model.is_planar() && model.is_fused_spatial(), "{n} joints");
        let general = model.clone().without_fast_path();
        assert!(!general.is_fused_spatial());
        for _ in 0..10 {
            let x: Vec<f64> = rng.vec(n, 3.0).into_iter().chain(rng.vec(n, 4.0)).collect();
            let u = rng.vec(n, 20.0);
            let (mut a, mut b) = (vec![0.0; 2 * n], vec![0.0; 2 * n]);
            model.forward(&x, &u, &mut a).unwrap();
            general.forward(&x, &u, &mut b).unwrap();
            let scale = b.iter().fold(1.0f64, |m, v| m.max(v.abs()));
            for i in 0..2 * n {
                assert!(
                    (a[i] - b[i]).abs() < 1e-10 * scale,
                    "{n} joints, xdot[{i}] {} vs {}",
                    a[i],
                    b[i]
                );
            }
        }
    }
}
