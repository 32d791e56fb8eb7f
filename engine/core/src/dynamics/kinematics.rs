//! Forward kinematics and the energies used by the physics tests and the
//! tool-point output.

use super::chain::{Chain, MAX_DOF};
use super::spatial::{mat_vec, matmul3, rot_z, Mat3, IDENTITY};

/// World pose (rotation, origin [m]) of every body frame.
pub fn body_poses(chain: &Chain, q: &[f64], poses: &mut [(Mat3, [f64; 3])]) {
    let mut r = IDENTITY;
    let mut p = [0.0; 3];
    for i in 0..chain.dof() {
        let j = &chain.joints[i];
        let o = mat_vec(&r, j.origin);
        p = [p[0] + o[0], p[1] + o[1], p[2] + o[2]];
        r = matmul3(&matmul3(&r, &j.rotation), &rot_z(q[i]));
        poses[i] = (r, p);
    }
}

/// Tool-point position in the world frame [m].
pub fn tool_position(chain: &Chain, q: &[f64]) -> [f64; 3] {
    let mut poses = [(IDENTITY, [0.0; 3]); MAX_DOF];
    body_poses(chain, q, &mut poses);
    let (r, p) = poses[chain.dof() - 1];
    let t = mat_vec(&r, chain.tool);
    [p[0] + t[0], p[1] + t[1], p[2] + t[2]]
}

/// Gravitational potential energy [J], zero at the base origin.
pub fn potential_energy(chain: &Chain, q: &[f64]) -> f64 {
    let mut poses = [(IDENTITY, [0.0; 3]); MAX_DOF];
    body_poses(chain, q, &mut poses);
    let g = chain.gravity;
    (0..chain.dof())
        .map(|i| {
            let (r, p) = poses[i];
            let c = mat_vec(&r, chain.bodies[i].com);
            let x = [p[0] + c[0], p[1] + c[1], p[2] + c[2]];
            -chain.bodies[i].mass * (g[0] * x[0] + g[1] * x[1] + g[2] * x[2])
        })
        .sum()
}

/// Kinetic energy `½ qdᵀ M qd` [J] given `M` (n×n row-major).
pub fn kinetic_energy(mass_matrix: &[f64], qd: &[f64]) -> f64 {
    let n = qd.len();
    let mut e = 0.0;
    for i in 0..n {
        for j in 0..n {
            e += qd[i] * mass_matrix[i * n + j] * qd[j];
        }
    }
    0.5 * e
}
