//! The one rule for what a body's mass and inertia may be (docs/model.md,
//! section 11), used by `[robot]` tables and URDF files alike.
//!
//! Refused is only what no body has: a negative or non-finite mass, a
//! tensor (about the centre of mass, kg m²) with a negative principal
//! moment, or principal moments that break the triangle inequality
//! (`I1 + I2 ≥ I3`). Both are checked to [`TOLERANCE`] of the body's
//! largest principal moment, since a thin rod (`0, I, I`) meets them
//! exactly and published tables round. A zero tensor (a point mass, a
//! massless frame) and a semidefinite one (a rod) are physical; whether
//! the arm as a whole can be moved is the mass matrix's question, checked
//! where the chain is built.

/// Relative tolerance of both checks, as a fraction of the largest
/// principal moment.
pub const TOLERANCE: f64 = 1e-6;

/// The eigenvalues of a symmetric 3×3 matrix, ascending (the closed form
/// of Smith 1961).
pub fn principal_moments(m: &[[f64; 3]; 3]) -> [f64; 3] {
    let p1 = m[0][1].powi(2) + m[0][2].powi(2) + m[1][2].powi(2);
    let q = (m[0][0] + m[1][1] + m[2][2]) / 3.0;
    if p1 == 0.0 {
        let mut d = [m[0][0], m[1][1], m[2][2]];
        d.sort_by(f64::total_cmp);
        return d;
    }
    let p2 = (m[0][0] - q).powi(2) + (m[1][1] - q).powi(2) + (m[2][2] - q).powi(2) + 2.0 * p1;
    let p = (p2 / 6.0).sqrt();
    let b = |i: usize, j: usize| (m[i][j] - if i == j { q } else { 0.0 }) / p;
    let det = b(0, 0) * (b(1, 1) * b(2, 2) - b(1, 2) * b(2, 1))
        - b(0, 1) * (b(1, 0) * b(2, 2) - b(1, 2) * b(2, 0))
        + b(0, 2) * (b(1, 0) * b(2, 1) - b(1, 1) * b(2, 0));
    let phi = (det / 2.0).clamp(-1.0, 1.0).acos() / 3.0;
    let hi = q + 2.0 * p * phi.cos();
    let lo = q + 2.0 * p * (phi + 2.0 * std::f64::consts::PI / 3.0).cos();
    [lo, 3.0 * q - hi - lo, hi]
}

/// Whether `mass` [kg] is one a body can have: finite and not negative
/// (0 is a massless frame). `None` if so, else why not and what would do.
pub fn impossible_mass(mass: f64) -> Option<String> {
    (!mass.is_finite() || mass < 0.0).then(|| {
        format!(
            "mass {} kg is not physical: a mass must be positive, or 0 for a massless frame",
            armsweep_core::shown(mass)
        )
    })
}

/// Whether an inertia tensor about the centre of mass [kg m²] is one a
/// body can have (see the module doc); `triangle` = false skips the
/// triangle inequality (for published tables that break it on purpose).
/// `None` if so, else why not and what would make it load.
pub fn impossible_inertia(m: &[[f64; 3]; 3], triangle: bool) -> Option<String> {
    if m.iter().flatten().any(|v| !v.is_finite()) {
        return Some("has a non-finite entry: give finite ixx … izz".into());
    }
    let e = principal_moments(m);
    let tol = TOLERANCE * e[2].abs();
    if e[0] < -tol {
        return Some(format!(
            "is not positive definite or semidefinite (principal moments {:.4e}, {:.4e}, {:.4e} kg m^2: one is negative, which no body has): check the signs of ixx … izz and that the products ixy, ixz, iyz are not too large for them; all 0 is a point mass",
            e[0], e[1], e[2]
        ));
    }
    if triangle && e[2] > e[0] + e[1] + tol {
        return Some(format!(
            "breaks the triangle inequality: principal moments {:.4e}, {:.4e}, {:.4e} kg m^2, the largest more than the sum of the other two, which no mass distribution has; published tables sometimes round to such values: raise the smaller moments until the largest is at most their sum",
            e[0], e[1], e[2]
        ));
    }
    None
}

/// The first joint (0-based) at which the chain's mass matrix at `q`
/// [rad] is singular — it moves no mass or inertia that the joints
/// before it do not already — or `None` if the matrix is positive
/// definite. A pivot of the Cholesky factorisation below 1e-12 of the
/// largest diagonal entry counts as singular (rounding leaves such
/// remainders where the exact pivot is 0).
pub fn singular_joint(chain: &armsweep_core::dynamics::Chain, q: &[f64]) -> Option<usize> {
    let n = chain.dof();
    let mut m = vec![0.0; n * n];
    armsweep_core::dynamics::crba(chain, q, &mut m);
    let diagonal: Vec<f64> = (0..n).map(|k| m[k * n + k]).collect();
    let largest = diagonal.iter().copied().fold(0.0, f64::max);
    if let Err(e) = armsweep_core::cholesky_in_place(n, &mut m) {
        return Some(e.pivot);
    }
    (0..n).find(|&k| {
        let pivot = m[k * n + k].powi(2);
        pivot.is_nan() || pivot <= 1e-12 * largest
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigenvalues_of_a_rotated_diagonal_are_its_diagonal() {
        // R diag(1, 2, 4) R^T for a rotation of 0.3 rad about z.
        let (c, s) = (0.3f64.cos(), 0.3f64.sin());
        let m = [
            [c * c + 2.0 * s * s, c * s * (1.0 - 2.0), 0.0],
            [c * s * (1.0 - 2.0), s * s + 2.0 * c * c, 0.0],
            [0.0, 0.0, 4.0],
        ];
        let e = principal_moments(&m);
        for (got, want) in e.iter().zip([1.0, 2.0, 4.0]) {
            assert!((got - want).abs() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn unphysical_bodies_are_named_and_physical_ones_pass() {
        let not_psd = [[0.01, 0.02, 0.0], [0.02, 0.01, 0.0], [0.0, 0.0, 0.01]];
        assert!(impossible_inertia(&not_psd, true)
            .unwrap()
            .contains("negative"));
        let neg = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]];
        assert!(impossible_inertia(&neg, false)
            .unwrap()
            .contains("negative"));
        let triangle = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.5]];
        assert!(impossible_inertia(&triangle, true)
            .unwrap()
            .contains("triangle"));
        assert_eq!(impossible_inertia(&triangle, false), None);
        // A thin rod (0, I, I), a point mass, and rounding within the
        // tolerance are possible.
        let rod = [[0.0, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
        assert_eq!(impossible_inertia(&rod, true), None);
        assert_eq!(impossible_inertia(&[[0.0; 3]; 3], true), None);
        let rounded = [[-1e-12, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
        assert_eq!(impossible_inertia(&rounded, true), None);
        let puma_link2 = [[0.13, 0.0, 0.0], [0.0, 0.524, 0.0], [0.0, 0.0, 0.539]];
        assert_eq!(impossible_inertia(&puma_link2, true), None);
        let nan = [[f64::NAN, 0.0, 0.0], [0.0, 0.1, 0.0], [0.0, 0.0, 0.1]];
        assert!(impossible_inertia(&nan, false)
            .unwrap()
            .contains("non-finite"));
        assert!(impossible_mass(-1.0).unwrap().contains("must be positive"));
        assert!(impossible_mass(f64::NAN).is_some());
        assert_eq!(impossible_mass(0.0), None);
    }
}
