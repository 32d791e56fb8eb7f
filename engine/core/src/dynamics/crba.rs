//! Composite-rigid-body algorithm for the joint-space inertia matrix `M(q)`.

use super::chain::{Chain, MAX_DOF};
use super::spatial::{cross, mat_vec, matmul3, rot_z, transpose3, Mat3};

/// A rigid body's mass, first moment `h = m c` and inertia about the frame
/// origin, all in one frame.
#[derive(Clone, Copy)]
struct Composite {
    mass: f64,
    h: [f64; 3],
    inertia_origin: Mat3,
}

/// Writes `M(q)` (n×n, row-major, symmetric) into `m`. No allocation.
pub fn crba(chain: &Chain, q: &[f64], m: &mut [f64]) {
    let n = chain.dof();
    debug_assert!(n <= MAX_DOF && q.len() == n && m.len() == n * n);
    // Pose of each body's frame in its parent's frame.
    let mut rot = [[[0.0; 3]; 3]; MAX_DOF];
    for i in 0..n {
        rot[i] = matmul3(&chain.joints[i].rotation, &rot_z(q[i]));
    }
    let mut comp = [Composite {
        mass: 0.0,
        h: [0.0; 3],
        inertia_origin: [[0.0; 3]; 3],
    }; MAX_DOF];
    for i in (0..n).rev() {
        let b = &chain.bodies[i];
        let mut c = Composite {
            mass: b.mass,
            h: [b.mass * b.com[0], b.mass * b.com[1], b.mass * b.com[2]],
            inertia_origin: b.inertia,
        };
        super::chain::add_point_inertia(&mut c.inertia_origin, b.mass, b.com);
        if i + 1 < n {
            let child = comp[i + 1];
            let (r, p) = (&rot[i + 1], chain.joints[i + 1].origin);
            let rh = mat_vec(r, child.h);
            let ri = matmul3(&matmul3(r, &child.inertia_origin), &transpose3(r));
            let pg = p[0] * rh[0] + p[1] * rh[1] + p[2] * rh[2];
            let pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
            for a in 0..3 {
                for bb in 0..3 {
                    let delta = if a == bb { 1.0 } else { 0.0 };
                    // Shift of the origin by p: m(|p|^2 1 - p pᵀ) + 2(p·g) 1 - g pᵀ - p gᵀ, g = R h.
                    c.inertia_origin[a][bb] +=
                        ri[a][bb] + child.mass * (pp * delta - p[a] * p[bb]) + 2.0 * pg * delta
                            - rh[a] * p[bb]
                            - p[a] * rh[bb];
                }
                c.h[a] += child.mass * p[a] + rh[a];
            }
            c.mass += child.mass;
        }
        comp[i] = c;
    }
    for i in 0..n {
        // Spatial force of composite i under unit motion about z_i, in frame i.
        let c = &comp[i];
        let mut moment = [
            c.inertia_origin[0][2],
            c.inertia_origin[1][2],
            c.inertia_origin[2][2],
        ];
        let mut force = cross([0.0, 0.0, 1.0], c.h);
        m[i * n + i] = moment[2];
        let mut j = i;
        while j > 0 {
            let (r, p) = (&rot[j], chain.joints[j].origin);
            force = mat_vec(r, force);
            let rm = mat_vec(r, moment);
            let pf = cross(p, force);
            moment = [rm[0] + pf[0], rm[1] + pf[1], rm[2] + pf[2]];
            j -= 1;
            m[i * n + j] = moment[2];
            m[j * n + i] = moment[2];
        }
    }
}
