//! Linearisation of the controller's model about a nominal point (docs/model.md
//! section 5): `Xdot ≈ A X + B u + w`, with exact Jacobians from forward-mode
//! dual numbers run through the model's inverse dynamics.
//!
//! With `u = inverse(X, acc)` and `∂u/∂acc = diag(1/g) Ms` (see
//! [`DynModel::mass`]), forward dynamics is `acc = Ms^-1 g ⊙ (u - bias(X))`,
//! so at the nominal point `∂acc/∂X = -Ms^-1 diag(g) ∂u/∂X` (acceleration
//! held at its nominal value) and `∂acc/∂u = Ms^-1 diag(g)`.

use crate::linalg::cholesky::{cholesky_lanes, cholesky_solve_lanes};
use crate::model::dyn_model::{DynModel, SingularMass};
use crate::num::Lane;
use crate::num::{Dual, Jet, Real};
use crate::MAX_DOF;

/// The affine model at one nominal point. Row-major: `a` is 2n×2n, `b` 2n×n.
#[derive(Clone, Debug)]
pub struct AffineModel {
    pub a: Vec<f64>,
    pub b: Vec<f64>,
    pub w: Vec<f64>,
    /// The nominal control `u0` (length n).
    pub u0: Vec<f64>,
}

impl AffineModel {
    pub fn zeros(n: usize) -> Self {
        AffineModel {
            a: vec![0.0; 4 * n * n],
            b: vec![0.0; 2 * n * n],
            w: vec![0.0; 2 * n],
            u0: vec![0.0; n],
        }
    }
}

/// Linearises `model` at state `x0 = [pos; vel]` with nominal model
/// acceleration `acc0`; `u0` is computed by inverse dynamics. No allocation.
///
/// Arms of 2, 3, 6 and 7 joints take every Jacobian column in one pass of
/// [`Jet`] numbers; other joint counts take one [`Dual`] pass per column
/// ([`linearise_each_direction`]). Both give the same bits.
pub fn linearise(
    model: &DynModel,
    x0: &[f64],
    acc0: &[f64],
    out: &mut AffineModel,
) -> Result<(), SingularMass> {
    match model.dof() {
        2 => linearise_in_one_pass::<4>(model, x0, acc0, out),
        3 => linearise_in_one_pass::<6>(model, x0, acc0, out),
        6 => linearise_in_one_pass::<12>(model, x0, acc0, out),
        7 => linearise_in_one_pass::<14>(model, x0, acc0, out),
        _ => linearise_each_direction(model, x0, acc0, out),
    }
}

/// [`linearise`] with `K = 2n` derivative directions in one inverse-dynamics
/// pass; `u0` is its value part.
fn linearise_in_one_pass<const K: usize>(
    model: &DynModel,
    x0: &[f64],
    acc0: &[f64],
    out: &mut AffineModel,
) -> Result<(), SingularMass> {
    let n = K / 2;
    debug_assert_eq!(model.dof(), n);
    let (pos, vel) = x0.split_at(n);
    let z = Jet::<K>::cst(0.0);
    let (mut jp, mut jv, mut ja, mut ju) = ([z; MAX_DOF], [z; MAX_DOF], [z; MAX_DOF], [z; MAX_DOF]);
    for j in 0..n {
        jp[j] = Jet::seeded(pos[j], j);
        jv[j] = Jet::seeded(vel[j], n + j);
        ja[j] = Jet::cst(acc0[j]);
    }
    model.inverse(&jp[..n], &jv[..n], &ja[..n], &mut ju[..n]);
    for i in 0..n {
        out.u0[i] = ju[i].re;
    }
    assemble(model, x0, acc0, |i, k| ju[i].eps[k], out)
}

/// [`linearise`] by one [`Dual`] inverse-dynamics pass per state direction
/// (any joint count).
pub fn linearise_each_direction(
    model: &DynModel,
    x0: &[f64],
    acc0: &[f64],
    out: &mut AffineModel,
) -> Result<(), SingularMass> {
    let n = model.dof();
    let nx = 2 * n;
    let (pos, vel) = x0.split_at(n);
    model.inverse(pos, vel, acc0, &mut out.u0);
    let mut dp = [Dual::default(); MAX_DOF];
    let mut dv = [Dual::default(); MAX_DOF];
    let mut da = [Dual::default(); MAX_DOF];
    for j in 0..n {
        da[j] = Dual::new(acc0[j], 0.0);
    }
    let mut du = [Dual::default(); MAX_DOF];
    // ∂u_i/∂X_k, column k at [k * MAX_DOF + i].
    let mut jac = [0.0; 2 * MAX_DOF * MAX_DOF];
    for k in 0..nx {
        for j in 0..n {
            dp[j] = Dual::new(pos[j], if k == j { 1.0 } else { 0.0 });
            dv[j] = Dual::new(vel[j], if k == n + j { 1.0 } else { 0.0 });
        }
        model.inverse(&dp[..n], &dv[..n], &da[..n], &mut du[..n]);
        for i in 0..n {
            jac[k * MAX_DOF + i] = du[i].eps;
        }
    }
    assemble(model, x0, acc0, |i, k| jac[k * MAX_DOF + i], out)
}

/// A, B and w from `u0` (already in `out`) and `du(i, k) = ∂u_i/∂X_k`.
#[inline(always)]
fn assemble(
    model: &DynModel,
    x0: &[f64],
    acc0: &[f64],
    du: impl Fn(usize, usize) -> f64,
    out: &mut AffineModel,
) -> Result<(), SingularMass> {
    let n = model.dof();
    let mut mass = [0.0; MAX_DOF * MAX_DOF];
    model.mass(&x0[..n], &mut mass[..n * n]);
    let AffineModel { a, b, w, u0 } = out;
    let bad = assemble_from_mass(
        n,
        &mut mass[..n * n],
        |i| model.input_gain(i),
        du,
        x0,
        acc0,
        u0,
        (a, b, w),
    );
    if bad == 0 {
        Ok(())
    } else {
        Err(SingularMass)
    }
}

/// The assembly of a linearisation, for one point (`f64`) or one per lane:
/// from the model-state mass matrix `mass` (n×n, factored here in place),
/// the input gains, `du(i, k) = ∂u_i/∂X_k` and `u0`, writes
/// `A = [[0, I], [-Ms^-1 diag(g) ∂u/∂X]]`, `B = [[0], [Ms^-1 diag(g)]]` and
/// `w = f(x0, u0) - A x0 - B u0` (sums in order from -0.0, as
/// `Iterator::sum` does). Returns the lanes whose mass matrix is not
/// positive definite (their output is meaningless).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn assemble_from_mass<T: Lane>(
    n: usize,
    mass: &mut [T],
    gain: impl Fn(usize) -> T,
    du: impl Fn(usize, usize) -> T,
    x0: &[T],
    acc0: &[T],
    u0: &[T],
    (a, b, w): (&mut [T], &mut [T], &mut [T]),
) -> u32 {
    let nx = 2 * n;
    let vel = &x0[n..];
    let bad = cholesky_lanes(n, mass);
    a.iter_mut().for_each(|v| *v = T::zero());
    b.iter_mut().for_each(|v| *v = T::zero());
    for i in 0..n {
        a[i * nx + n + i] = T::cst(1.0); // d(pos)/dt = vel
    }
    let mut col = [T::zero(); MAX_DOF];
    for k in 0..nx {
        for i in 0..n {
            col[i] = -gain(i) * du(i, k);
        }
        cholesky_solve_lanes(n, mass, &mut col[..n]);
        for i in 0..n {
            a[(n + i) * nx + k] = col[i];
        }
    }
    for k in 0..n {
        col[..n].iter_mut().for_each(|v| *v = T::zero());
        col[k] = gain(k);
        cholesky_solve_lanes(n, mass, &mut col[..n]);
        for i in 0..n {
            b[(n + i) * n + k] = col[i];
        }
    }
    // w = f(x0, u0) - A x0 - B u0, with f(x0, u0) = [vel; acc0].
    for i in 0..nx {
        let f = if i < n { vel[i] } else { acc0[i - n] };
        let mut ax = T::cst(-0.0);
        for k in 0..nx {
            ax += a[i * nx + k] * x0[k];
        }
        let mut bu = T::cst(-0.0);
        for k in 0..n {
            bu += b[i * n + k] * u0[k];
        }
        w[i] = f - ax - bu;
    }
    bad
}
