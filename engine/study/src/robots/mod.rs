//! Robot definitions as data: kinematics, inertial parameters, payload,
//! friction and motors. The built-in benchmark arms are docs/model.md section 10
//! and `puma560.md`.

use std::f64::consts::FRAC_PI_2;

use armsweep_core::dynamics::{dh_chain, planar_chain, Chain, DhConvention, DhLink, PlanarLink};
use armsweep_core::Motor;

/// How the links are described.
#[derive(Clone, Debug, PartialEq)]
pub enum Kinematics {
    Planar(Vec<PlanarLink>),
    Dh(DhConvention, Vec<DhLink>),
}

/// A robot with its default payload and motors.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDef {
    pub name: String,
    pub kinematics: Kinematics,
    /// Default payload [kg], a point mass at the tool point.
    pub payload: f64,
    pub motors: Vec<Motor>,
    /// Default trajectory velocity amplitude A_v [rad/s]: one the robot's
    /// motors follow at the default frequency without saturating.
    pub velocity_amplitude: f64,
}

/// The names `robot = ...` accepts.
pub const BUILTIN_ROBOTS: &[&str] = &["planar2r", "planar3r", "puma560"];

impl RobotDef {
    pub fn dof(&self) -> usize {
        match &self.kinematics {
            Kinematics::Planar(l) => l.len(),
            Kinematics::Dh(_, l) => l.len(),
        }
    }

    /// Link lengths [m] of a planar arm (`None` for DH arms).
    pub fn planar_lengths(&self) -> Option<Vec<f64>> {
        match &self.kinematics {
            Kinematics::Planar(l) => Some(l.iter().map(|l| l.length).collect()),
            Kinematics::Dh(..) => None,
        }
    }

    /// Default start pose of joint and tip moves [rad]: for planar arms
    /// `[0.5, -1, 0.5, 0, …]` (elbow up, away from the straight-arm
    /// singularity), for DH arms zeros.
    pub fn default_start(&self) -> Vec<f64> {
        self.pose_or_zeros(&[0.5, -1.0, 0.5], 0.0)
    }

    /// Default target pose of joint moves [rad]: `[1.2, -0.6, -0.6, 0, …]`
    /// for planar arms, 0.5 for every joint of DH arms.
    pub fn default_target(&self) -> Vec<f64> {
        self.pose_or_zeros(&[1.2, -0.6, -0.6], 0.5)
    }

    fn pose_or_zeros(&self, planar: &[f64], dh: f64) -> Vec<f64> {
        let n = self.dof();
        match &self.kinematics {
            Kinematics::Planar(_) => (0..n)
                .map(|j| planar.get(j).copied().unwrap_or(0.0))
                .collect(),
            Kinematics::Dh(..) => vec![dh; n],
        }
    }

    /// The linkage with link masses (and inertias) scaled by `1 + mass_error[j]`,
    /// link-side friction `friction`, and a point payload `payload` [kg].
    pub fn chain(&self, payload: f64, friction: &[f64], mass_error: &[f64]) -> Chain {
        let scale = |j: usize| 1.0 + mass_error.get(j).copied().unwrap_or(0.0);
        let mut chain = match &self.kinematics {
            Kinematics::Planar(links) => {
                let links: Vec<PlanarLink> = links
                    .iter()
                    .enumerate()
                    .map(|(j, l)| PlanarLink {
                        mass: l.mass * scale(j),
                        inertia: l.inertia * scale(j),
                        ..l.clone()
                    })
                    .collect();
                planar_chain(&links, friction)
            }
            Kinematics::Dh(conv, links) => {
                let links: Vec<DhLink> = links
                    .iter()
                    .enumerate()
                    .map(|(j, l)| {
                        let s = scale(j);
                        let mut l = l.clone();
                        l.mass *= s;
                        l.inertia.iter_mut().flatten().for_each(|v| *v *= s);
                        l
                    })
                    .collect();
                dh_chain(*conv, &links, friction)
            }
        };
        chain.add_point_mass_at_tool(payload);
        chain
    }
}

fn motor(ra: f64, la: f64, k: f64, jm: f64, bm: f64, kg: f64, vmax: f64) -> Motor {
    Motor {
        ra,
        la,
        ki: k,
        kb: k,
        jm,
        bm,
        kg,
        vmax,
    }
}

/// A built-in robot by name.
pub fn builtin(name: &str) -> Option<RobotDef> {
    match name {
        "planar2r" => Some(planar2r()),
        "planar3r" => Some(planar3r()),
        "puma560" => Some(puma560()),
        _ => None,
    }
}

fn planar2r() -> RobotDef {
    RobotDef {
        name: "planar2r".into(),
        kinematics: Kinematics::Planar(vec![
            PlanarLink {
                length: 0.5,
                mass: 6.0,
                com: 0.25,
                inertia: 0.125,
            },
            PlanarLink {
                length: 0.4,
                mass: 3.0,
                com: 0.20,
                inertia: 0.04,
            },
        ]),
        payload: 1.5,
        motors: vec![
            motor(1.0, 2e-3, 0.25, 2e-4, 1e-4, 30.0, 48.0),
            motor(1.5, 2e-3, 0.15, 1e-4, 5e-5, 30.0, 48.0),
        ],
        velocity_amplitude: 4.0,
    }
}

fn planar3r() -> RobotDef {
    let link = |l: f64, m: f64| PlanarLink {
        length: l,
        mass: m,
        com: l / 2.0,
        inertia: m * l * l / 12.0,
    };
    RobotDef {
        name: "planar3r".into(),
        kinematics: Kinematics::Planar(vec![link(0.4, 4.0), link(0.3, 2.5), link(0.2, 1.0)]),
        payload: 0.5,
        motors: vec![
            motor(1.0, 2e-3, 0.25, 2e-4, 1e-4, 30.0, 48.0),
            motor(1.5, 2e-3, 0.15, 1e-4, 5e-5, 30.0, 48.0),
            motor(2.0, 2e-3, 0.1, 5e-5, 2e-5, 30.0, 48.0),
        ],
        velocity_amplitude: 4.0,
    }
}

fn puma560() -> RobotDef {
    let diag = |x: f64, y: f64, z: f64| [[x, 0.0, 0.0], [0.0, y, 0.0], [0.0, 0.0, z]];
    let row = |a: f64, d: f64, alpha: f64, mass: f64, com: [f64; 3], inertia| DhLink {
        a,
        alpha,
        d,
        offset: 0.0,
        mass,
        com,
        inertia,
    };
    let links = vec![
        row(
            0.0,
            0.67183,
            FRAC_PI_2,
            0.0,
            [0.0, 0.0, 0.0],
            diag(0.0, 0.35, 0.0),
        ),
        row(
            0.4318,
            0.0,
            0.0,
            17.4,
            [-0.3638, 0.006, 0.2275],
            diag(0.13, 0.524, 0.539),
        ),
        row(
            0.0203,
            0.15005,
            -FRAC_PI_2,
            4.8,
            [-0.0203, -0.0141, 0.070],
            diag(0.066, 0.086, 0.0125),
        ),
        row(
            0.0,
            0.4318,
            FRAC_PI_2,
            0.82,
            [0.0, 0.019, 0.0],
            diag(1.8e-3, 1.3e-3, 1.8e-3),
        ),
        row(
            0.0,
            0.0,
            -FRAC_PI_2,
            0.34,
            [0.0, 0.0, 0.0],
            diag(0.3e-3, 0.4e-3, 0.3e-3),
        ),
        row(
            0.0,
            0.0,
            0.0,
            0.09,
            [0.0, 0.0, 0.032],
            diag(0.15e-3, 0.15e-3, 0.04e-3),
        ),
    ];
    let big = |kg: f64, bm: f64| motor(2.1, 2e-3, 0.22, 2.0e-4, bm, kg, 40.0);
    let small = |kg: f64, bm: f64| motor(6.7, 2e-3, 0.075, 3.3e-5, bm, kg, 40.0);
    RobotDef {
        name: "puma560".into(),
        kinematics: Kinematics::Dh(DhConvention::Standard, links),
        payload: 2.5,
        motors: vec![
            big(62.6111, 1.48e-3),
            big(107.815, 8.17e-4),
            big(53.7063, 1.38e-3),
            small(76.0364, 7.12e-5),
            small(71.923, 8.26e-5),
            small(76.686, 3.67e-5),
        ],
        // At 4 rad/s the 40 V supply clips 59 of 63 periods; at 1 rad/s none.
        velocity_amplitude: 1.0,
    }
}
