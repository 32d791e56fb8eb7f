//! The rigid linkage in the one form every algorithm here uses.
//!
//! Whatever the user's description (planar links, standard or modified DH),
//! joint `i` is "a fixed transform from body `i-1`'s frame, then a rotation
//! `Rz(q_i)`". Body `i`'s frame `J_i` therefore has its origin on joint `i`'s
//! axis and its z axis along it; mass, centre of mass and inertia are expressed
//! in `J_i`. Gravity and the base are body 0 (the world frame).

use super::spatial::{self, Mat3};

pub use crate::MAX_DOF;

/// The fixed part of joint `i`: the pose of the (not yet rotated) joint frame
/// in the parent body's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct JointFrame {
    /// Rotation of the joint frame in the parent frame.
    pub rotation: Mat3,
    /// Origin of the joint frame in the parent frame [m].
    pub origin: [f64; 3],
}

/// Inertial parameters of one body, in its own frame `J_i`.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// Mass [kg].
    pub mass: f64,
    /// Centre of mass [m].
    pub com: [f64; 3],
    /// Inertia tensor about the centre of mass [kg m^2].
    pub inertia: Mat3,
}

/// A serial chain of revolute joints ready for RNEA/CRBA. Built by
/// [`planar_chain`] or [`dh_chain`]; its fields are read-only outside this
/// crate, since the planar fast path and the schedule cache are derived from
/// them.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub(crate) joints: Vec<JointFrame>,
    pub(crate) bodies: Vec<Body>,
    /// Link-side viscous friction `b_j` [N m s/rad], part of `C(q, qd)`.
    pub(crate) friction: Vec<f64>,
    /// Gravity acceleration vector in the world frame [m/s^2].
    pub(crate) gravity: [f64; 3],
    /// The tool point in the last body's frame [m] (where a payload sits).
    pub(crate) tool: [f64; 3],
}

impl Chain {
    /// A chain from its parts, for descriptions other than planar links and
    /// DH tables (a URDF's joints): joint `i` is `joints[i]` (the pose of the
    /// unrotated joint frame in body `i-1`'s frame) followed by `Rz(q_i)`;
    /// `bodies[i]` is body `i`'s inertial parameters in that rotated frame;
    /// `gravity` is in the world (body 0) frame [m/s^2] and `tool` in the last
    /// body's frame [m]. Panics unless there are 1 to [`MAX_DOF`] joints, one
    /// body and one friction coefficient per joint.
    pub fn from_frames(
        joints: Vec<JointFrame>,
        bodies: Vec<Body>,
        friction: Vec<f64>,
        gravity: [f64; 3],
        tool: [f64; 3],
    ) -> Chain {
        let n = joints.len();
        assert!(
            (1..=MAX_DOF).contains(&n),
            "{n} joints: 1 to {MAX_DOF} allowed"
        );
        assert!(
            bodies.len() == n && friction.len() == n,
            "one body and friction per joint"
        );
        Chain {
            joints,
            bodies,
            friction,
            gravity,
            tool,
        }
    }

    /// The same chain with every body's mass and inertia scaled by
    /// `scale(j)` (centres of mass unchanged).
    pub fn with_scaled_bodies(mut self, scale: impl Fn(usize) -> f64) -> Self {
        for (j, body) in self.bodies.iter_mut().enumerate() {
            let s = scale(j);
            body.mass *= s;
            body.inertia.iter_mut().flatten().for_each(|v| *v *= s);
        }
        self
    }

    /// Number of joints n.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }

    /// The fixed part of every joint.
    pub fn joints(&self) -> &[JointFrame] {
        &self.joints
    }

    /// Inertial parameters of every body, in its own frame.
    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    /// Link-side viscous friction per joint [N m s/rad].
    pub fn friction(&self) -> &[f64] {
        &self.friction
    }

    /// Gravity in the world frame [m/s^2].
    pub fn gravity(&self) -> [f64; 3] {
        self.gravity
    }

    /// The tool point in the last body's frame [m].
    pub fn tool(&self) -> [f64; 3] {
        self.tool
    }

    /// The same chain under another gravity vector [m/s^2] (world frame).
    pub fn with_gravity(mut self, gravity: [f64; 3]) -> Self {
        self.gravity = gravity;
        self
    }

    /// Adds a point mass `mass` [kg] rigidly at the tool point, folding it into
    /// the last body's mass, centre of mass and inertia (parallel-axis theorem).
    pub fn add_point_mass_at_tool(&mut self, mass: f64) {
        if mass == 0.0 {
            return;
        }
        let tool = self.tool;
        let body = self
            .bodies
            .last_mut()
            .expect("a chain has at least one body");
        let total = body.mass + mass;
        let mut com = [0.0; 3];
        for k in 0..3 {
            com[k] = (body.mass * body.com[k] + mass * tool[k]) / total;
        }
        let mut inertia = body.inertia;
        add_point_inertia(&mut inertia, body.mass, sub(body.com, com));
        add_point_inertia(&mut inertia, mass, sub(tool, com));
        body.mass = total;
        body.com = com;
        body.inertia = inertia;
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `inertia += m (|r|^2 1 - r rᵀ)`: a point mass `m` at offset `r`.
pub fn add_point_inertia(inertia: &mut Mat3, m: f64, r: [f64; 3]) {
    let r2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
    for i in 0..3 {
        for j in 0..3 {
            let delta = if i == j { r2 } else { 0.0 };
            inertia[i][j] += m * (delta - r[i] * r[j]);
        }
    }
}

/// Which Denavit–Hartenberg convention a table uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DhConvention {
    /// Distal: frame i reached from i-1 by `Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i)`.
    Standard,
    /// Proximal (Craig): `Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(q_i) Tz(d_i)`; row i
    /// holds `a_{i-1}`, `alpha_{i-1}`, `d_i`.
    Modified,
}

/// One DH row plus the link's inertial data, expressed in DH link frame i.
#[derive(Clone, Debug, PartialEq)]
pub struct DhLink {
    pub a: f64,
    pub alpha: f64,
    pub d: f64,
    /// Constant added to the joint variable: `theta_i = q_i + offset` [rad].
    pub offset: f64,
    pub mass: f64,
    pub com: [f64; 3],
    pub inertia: Mat3,
}

/// One link of a planar arm moving in the vertical x–y plane.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanarLink {
    /// Length [m].
    pub length: f64,
    /// Mass [kg].
    pub mass: f64,
    /// Distance of the centre of mass from the joint, along the link [m].
    pub com: f64,
    /// Inertia about the centre of mass, about the plane's normal [kg m^2].
    pub inertia: f64,
}

/// Standard gravity [m/s^2] as docs/model.md uses it.
pub const GRAVITY: f64 = 9.81;

/// A planar arm: `q_1` from +x, `q_i` relative to the previous link, gravity
/// along -y, the tool at the tip of the last link.
pub fn planar_chain(links: &[PlanarLink], friction: &[f64]) -> Chain {
    let dh: Vec<DhLink> = links
        .iter()
        .map(|l| DhLink {
            a: l.length,
            alpha: 0.0,
            d: 0.0,
            offset: 0.0,
            mass: l.mass,
            // DH frame i sits at the link's tip, x along the link.
            com: [l.com - l.length, 0.0, 0.0],
            inertia: [[0.0; 3], [0.0; 3], [0.0, 0.0, l.inertia]],
        })
        .collect();
    let mut chain = dh_chain(DhConvention::Standard, &dh, friction);
    chain.gravity = [0.0, -GRAVITY, 0.0];
    chain
}

/// A spatial arm from a DH table; gravity along -z of the base frame, the tool
/// at the last frame's origin.
pub fn dh_chain(convention: DhConvention, links: &[DhLink], friction: &[f64]) -> Chain {
    let n = links.len();
    let mut joints = Vec::with_capacity(n);
    let mut bodies = Vec::with_capacity(n);
    // Pose of DH frame i in J_i: (rotation, origin).
    let mut prev_dh_in_body: (Mat3, [f64; 3]) = (spatial::IDENTITY, [0.0; 3]);
    for link in links {
        let offset_rot = spatial::rot_z(link.offset);
        let (joint, dh_in_body) = match convention {
            DhConvention::Standard => {
                // Joint i rotates about z_{i-1}; J_i = frame i-1 rotated by theta_i.
                let joint = JointFrame {
                    rotation: spatial::matmul3(&prev_dh_in_body.0, &offset_rot),
                    origin: prev_dh_in_body.1,
                };
                (joint, (spatial::rot_x(link.alpha), [link.a, 0.0, link.d]))
            }
            DhConvention::Modified => {
                let r = spatial::matmul3(&prev_dh_in_body.0, &spatial::rot_x(link.alpha));
                let shift = spatial::mat_vec(&r, [link.a, 0.0, 0.0]);
                let p = prev_dh_in_body.1;
                let joint = JointFrame {
                    rotation: spatial::matmul3(&r, &offset_rot),
                    origin: [p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]],
                };
                (joint, (spatial::IDENTITY, [0.0, 0.0, link.d]))
            }
        };
        let (r, p) = dh_in_body;
        let c = spatial::mat_vec(&r, link.com);
        let inertia = spatial::matmul3(
            &spatial::matmul3(&r, &link.inertia),
            &spatial::transpose3(&r),
        );
        bodies.push(Body {
            mass: link.mass,
            com: [p[0] + c[0], p[1] + c[1], p[2] + c[2]],
            inertia,
        });
        joints.push(joint);
        prev_dh_in_body = dh_in_body;
    }
    Chain {
        joints,
        bodies,
        friction: friction.to_vec(),
        gravity: [0.0, 0.0, -GRAVITY],
        tool: prev_dh_in_body.1,
    }
}
