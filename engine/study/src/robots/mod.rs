//! Robot definitions as data: kinematics, inertial parameters, payload,
//! friction and motors. The built-in benchmark arms are docs/model.md section 10
//! and `puma560.md`.

pub mod catalog;
pub mod default_motors;
pub mod inertia;
pub mod pinned;
pub mod units;
pub mod urdf;

use std::f64::consts::FRAC_PI_2;

use armsweep_core::dynamics::{dh_chain, planar_chain, Chain, DhConvention, DhLink, PlanarLink};
use armsweep_core::Motor;

/// How the links are described.
#[derive(Clone, Debug, PartialEq)]
pub enum Kinematics {
    Planar(Vec<PlanarLink>),
    Dh(DhConvention, Vec<DhLink>),
    /// A URDF file's chain ([`urdf`]).
    Urdf(Box<urdf::UrdfArm>),
}

/// A robot with its default payload and motors.
#[derive(Clone, Debug, PartialEq)]
pub struct RobotDef {
    pub name: String,
    pub kinematics: Kinematics,
    /// Default payload [kg], a point mass at the tool point.
    pub payload: f64,
    pub motors: Vec<Motor>,
    /// Per joint, where its default motor came from, in a sentence
    /// (`simulate`'s notes, the manifest).
    pub motor_origins: Vec<String>,
    /// Default trajectory velocity amplitude A_v per joint [rad/s]: one the
    /// robot's motors follow at the default frequency without saturating
    /// (and, for a URDF arm, within its limits).
    pub velocity_amplitude: Vec<f64>,
}

/// The names `robot = ...` accepts.
pub const BUILTIN_ROBOTS: &[&str] = &["planar2r", "planar3r", "puma560"];

impl RobotDef {
    pub fn dof(&self) -> usize {
        match &self.kinematics {
            Kinematics::Planar(l) => l.len(),
            Kinematics::Dh(_, l) => l.len(),
            Kinematics::Urdf(arm) => arm.chain.dof(),
        }
    }

    /// The joints' names, root to tip: a URDF's own, `j1`, `j2`, … otherwise.
    pub fn joint_names(&self) -> Vec<String> {
        match &self.kinematics {
            Kinematics::Urdf(arm) => arm.joint_names.clone(),
            _ => (1..=self.dof()).map(|j| format!("j{j}")).collect(),
        }
    }

    /// A URDF arm with armsweep's defaults ([`default_motors::urdf_defaults`],
    /// docs/model.md section 11): one generic DC motor per joint, geared for
    /// the joint's `<limit velocity>` and sized for its `<limit effort>` (or
    /// from the arm where the file gives none); no payload; a velocity
    /// amplitude of at most 1 rad/s that keeps within the limits.
    pub fn from_urdf(arm: urdf::UrdfArm) -> RobotDef {
        let defaults = default_motors::urdf_defaults(&arm);
        RobotDef {
            name: arm.name.clone(),
            kinematics: Kinematics::Urdf(Box::new(arm)),
            payload: 0.0,
            motors: defaults.motors,
            motor_origins: defaults.motor_origins,
            velocity_amplitude: defaults.velocity_amplitude,
        }
    }

    /// What armsweep assumed for this robot's defaults, in sentences: per
    /// joint, where its default motor came from, and for a URDF arm the
    /// link the chain ends at and the tool point's offset.
    pub fn assumptions(&self) -> Vec<String> {
        let mut out = motor_sentences(&self.joint_names(), &self.motor_origins);
        out.extend(self.chain_assumptions());
        out
    }

    /// What armsweep assumed of the linkage, in sentences: for a URDF arm,
    /// the link the chain ends at (the tool point) and the joints it locked;
    /// nothing for other robots.
    pub fn chain_assumptions(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Kinematics::Urdf(arm) = &self.kinematics {
            let t = arm.chain.tool();
            out.push(format!(
                "tool point (where robot.payload sits): the origin of link `{}`, at ({}, {}, {}) m in the last joint's frame",
                arm.tip_link,
                armsweep_core::shown(t[0]),
                armsweep_core::shown(t[1]),
                armsweep_core::shown(t[2]),
            ));
            if !arm.locked.is_empty() {
                out.push(format!(
                    "locked at 0 and merged into their parents: {}",
                    arm.locked.join(", ")
                ));
            }
            // A joint whose <limit> leaves it no range (lower = upper, or no
            // lower and upper at all): the defaults hold it still.
            for (name, l) in arm.joint_names.iter().zip(&arm.limits) {
                if let Some(l) = l.filter(|l| l.lower == l.upper) {
                    out.push(format!(
                        "{name}: its <limit> gives no position range (lower = upper = {} rad; missing lower and upper read as 0): the default trajectory holds it still there (amplitude 0, joint moves start and end at it); give lower < upper to move it",
                        armsweep_core::shown(l.lower)
                    ));
                }
            }
        }
        out
    }

    /// The default centre of sinusoids [rad]: 0 for built-in and declared
    /// arms; for a URDF arm the middle of each joint's `<limit>` (0 for a
    /// joint without one, or a continuous joint without position limits).
    pub fn default_centre(&self) -> Vec<f64> {
        match &self.kinematics {
            Kinematics::Urdf(arm) => arm
                .limits
                .iter()
                .map(|l| default_motors::centre(l.as_ref()))
                .collect(),
            _ => vec![0.0; self.dof()],
        }
    }

    /// Link lengths [m] of a planar arm (`None` for DH arms).
    pub fn planar_lengths(&self) -> Option<Vec<f64>> {
        match &self.kinematics {
            Kinematics::Planar(l) => Some(l.iter().map(|l| l.length).collect()),
            Kinematics::Dh(..) | Kinematics::Urdf(_) => None,
        }
    }

    /// Default start pose of joint and tip moves [rad]: for planar arms
    /// `[0.5, -1, 0.5, 0, …]` (elbow up, away from the straight-arm
    /// singularity), for DH arms zeros, for URDF arms the middle of each
    /// joint's limits.
    pub fn default_start(&self) -> Vec<f64> {
        self.pose_or(&[0.5, -1.0, 0.5], 0.0)
    }

    /// Default target pose of joint moves [rad]: `[1.2, -0.6, -0.6, 0, …]`
    /// for planar arms, 0.5 for every joint of DH arms, 0.5 rad from the
    /// middle of each URDF joint's limits (towards the upper one).
    pub fn default_target(&self) -> Vec<f64> {
        self.pose_or(&[1.2, -0.6, -0.6], 0.5)
    }

    fn pose_or(&self, planar: &[f64], dh: f64) -> Vec<f64> {
        let n = self.dof();
        match &self.kinematics {
            Kinematics::Planar(_) => (0..n)
                .map(|j| planar.get(j).copied().unwrap_or(0.0))
                .collect(),
            Kinematics::Dh(..) => vec![dh; n],
            Kinematics::Urdf(arm) => self
                .default_centre()
                .iter()
                .zip(&arm.limits)
                .map(|(c, l)| match l {
                    Some(l) => (c + dh).clamp(l.lower, l.upper),
                    None => c + dh,
                })
                .collect(),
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
            Kinematics::Urdf(arm) => {
                let c = &arm.chain;
                Chain::from_frames(
                    c.joints().to_vec(),
                    c.bodies().to_vec(),
                    friction.to_vec(),
                    c.gravity(),
                    c.tool(),
                )
                .with_scaled_bodies(scale)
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

/// Whether a `robot` value names a URDF file rather than a built-in robot:
/// it ends in `.urdf` in any case (`.URDF`), or in `.xacro` (which
/// [`urdf::load`] refuses with how to expand it).
pub fn is_urdf(value: &str) -> bool {
    let lower = value.to_ascii_lowercase();
    lower.ends_with(".urdf") || lower.ends_with(".xacro")
}

/// The URDF arm at `path`, its chain ending at `tip_link` if given
/// (`robot.tip_link`), with armsweep's default motors
/// ([`RobotDef::from_urdf`]). Each (file, tip link) is read once per
/// process: a sweep resolves thousands of cases of one arm, and every case
/// sees the same file, even if it changes on disk during the run.
pub fn urdf_robot(
    path: &std::path::Path,
    tip_link: Option<&str>,
) -> Result<RobotDef, urdf::UrdfError> {
    let key = (canonical(path), tip_link.map(str::to_string));
    URDF_ARMS.get_or_load(key, || urdf::load(path, tip_link).map(RobotDef::from_urdf))
}

/// A path made absolute where the file is there to resolve it (so one file
/// named two ways is one cache entry).
pub(crate) fn canonical(path: &std::path::Path) -> std::path::PathBuf {
    std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf())
}

/// The URDF arms made, by (file, tip link).
type UrdfKey = (std::path::PathBuf, Option<String>);
static URDF_ARMS: FileCache<UrdfKey, RobotDef, urdf::UrdfError> = FileCache::new();

/// Forgets every input file this process read and what was made of it, so
/// that the next use reads each file again: for a process that outlives
/// edits of its files (the GUI, once per request). A run never calls it,
/// so every case of a sweep sees one version of each file.
pub fn forget_input_files() {
    pinned::forget();
    URDF_ARMS.clear();
    catalog::forget();
}

/// What a process made of its input files (URDF arms, motor catalogues),
/// each made once from the bytes [`pinned`] keeps: every case of a sweep
/// sees one version of a file even if it changes on disk during the run.
/// A failure is not kept, so a file fixed after a refusal is read again.
pub(crate) struct FileCache<K, T, E>(
    std::sync::OnceLock<std::sync::Mutex<std::collections::HashMap<K, T>>>,
    std::marker::PhantomData<fn() -> E>,
);

impl<K: std::hash::Hash + Eq, T: Clone, E> FileCache<K, T, E> {
    pub(crate) const fn new() -> Self {
        FileCache(std::sync::OnceLock::new(), std::marker::PhantomData)
    }

    /// Forgets every value stored.
    pub(crate) fn clear(&self) {
        if let Some(map) = self.0.get() {
            map.lock().unwrap_or_else(|p| p.into_inner()).clear();
        }
    }

    /// The value stored for `key`, or `load()`'s, stored if it is `Ok`.
    pub(crate) fn get_or_load(&self, key: K, load: impl FnOnce() -> Result<T, E>) -> Result<T, E> {
        let map = self.0.get_or_init(Default::default);
        if let Some(hit) = map.lock().unwrap_or_else(|p| p.into_inner()).get(&key) {
            return Ok(hit.clone());
        }
        let loaded = load()?;
        Ok(map
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .entry(key)
            .or_insert(loaded)
            .clone())
    }
}

/// "motor of JOINT: SENTENCE" per joint, or one "motor of every joint:
/// SENTENCE" when every joint has the same (a built-in robot's own motors,
/// one catalogue row for all).
pub fn motor_sentences(joints: &[String], sentences: &[String]) -> Vec<String> {
    match sentences.split_first() {
        Some((first, rest)) if joints.len() > 1 && rest.iter().all(|s| s == first) => {
            vec![format!("motor of every joint: {first}")]
        }
        _ => joints
            .iter()
            .zip(sentences)
            .map(|(joint, s)| format!("motor of {joint}: {s}"))
            .collect(),
    }
}

/// The sentence of every motor of a built-in robot: its own.
fn builtin_origins(name: &str, n: usize) -> Vec<String> {
    vec![format!("{name}'s own motor (docs/model.md section 10)"); n]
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
        motor_origins: builtin_origins("planar2r", 2),
        velocity_amplitude: vec![4.0; 2],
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
        motor_origins: builtin_origins("planar3r", 3),
        velocity_amplitude: vec![4.0; 3],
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
        motor_origins: builtin_origins("puma560", 6),
        velocity_amplitude: vec![1.0; 6],
    }
}
