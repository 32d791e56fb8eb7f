//! Eigenvalues of a small real matrix (up to 2·MAX_DOF = 24 rows), for the
//! prediction diagnostic of docs/model.md section 6: balancing, reduction to
//! upper Hessenberg form by stabilised elementary similarity transforms, then
//! Francis double-shift QR (the EISPACK `balanc`/`elmhes`/`hqr` sequence).
//!
//! No allocation: the caller passes the matrix as a scratch slice it may
//! destroy and a fixed-size output. Only eigenvalues are computed.

use crate::num::Real;
use crate::num::{per_isa, Isa, Lane, Lanes, LANES, MASK_LANES};
use crate::MAX_DOF;

/// Largest matrix side [`eigenvalues_in_place`] accepts.
pub const MAX_EIGEN_DIM: usize = 2 * MAX_DOF;

/// The QR iteration did not converge (30·max(n, 10) sweeps on one eigenvalue), or the
/// matrix held a non-finite entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[error("the eigenvalue iteration did not converge (or the matrix is not finite)")]
pub struct NoConvergence;

/// The eigenvalues of the row-major `n`×`n` matrix `a` as (re, im) pairs in
/// `out[..n]`, in no particular order; complex pairs appear as conjugates.
/// `a` is destroyed.
pub fn eigenvalues_in_place(
    n: usize,
    a: &mut [f64],
    out: &mut [(f64, f64); MAX_EIGEN_DIM],
) -> Result<(), NoConvergence> {
    assert!(n <= MAX_EIGEN_DIM && a.len() >= n * n);
    if a[..n * n].iter().any(|v| !v.is_finite()) {
        return Err(NoConvergence);
    }
    balance(n, a);
    hessenberg(n, a);
    hessenberg_qr(n, a, out)
}

/// The eigenvalue of largest modulus, as (re, im) with im ≥ 0. `a` is
/// destroyed.
///
/// Fast path: `B = A^64` by six normalised squarings (then `A^256`) is, to
/// the ratio `(|λ_2| / |λ_1|)^64`, the projector onto the dominant eigenvector (or the
/// dominant complex pair's real plane); its largest column `v` gives λ by a
/// Rayleigh quotient, or the pair from the two-term recurrence
/// `A²v = α A v + β v`. The candidate is accepted only if its residual is
/// below 1e-9 ‖A‖ ‖v‖ (a sharper test for λ than the 1 % the figure needs);
/// otherwise (moduli too close to separate) the full QR iteration decides.
pub fn largest_eigenvalue(
    n: usize,
    a: &[f64],
    ws: &mut EigenWorkspace,
) -> Result<(f64, f64), NoConvergence> {
    assert!(n <= ws.dim && a.len() >= n * n);
    let a = &a[..n * n];
    if a.iter().any(|v| !v.is_finite()) {
        return Err(NoConvergence);
    }
    if let Some(l) = dominant_by_powers(n, a, ws) {
        return Ok(l);
    }
    largest_by_qr(n, a, ws)
}

/// The eigenvalue of largest modulus by the full QR iteration (the fallback
/// of the fast path).
fn largest_by_qr(
    n: usize,
    a: &[f64],
    ws: &mut EigenWorkspace,
) -> Result<(f64, f64), NoConvergence> {
    let work = &mut ws.p[..n * n];
    work.copy_from_slice(a);
    let mut all = [(0.0, 0.0); MAX_EIGEN_DIM];
    eigenvalues_in_place(n, work, &mut all)?;
    let mut best = (0.0f64, 0.0f64);
    let mut best_modulus = -1.0;
    for &(re, im) in &all[..n] {
        let m = re * re + im * im;
        if m > best_modulus {
            best_modulus = m;
            best = (re, im.abs());
        }
    }
    Ok(best)
}

/// Scratch for [`largest_eigenvalue`], for matrices of up to `dim` rows.
pub struct EigenWorkspace {
    dim: usize,
    p: Vec<f64>,
    q: Vec<f64>,
}

impl EigenWorkspace {
    pub fn new(dim: usize) -> Self {
        assert!(dim <= MAX_EIGEN_DIM);
        EigenWorkspace {
            dim,
            p: vec![0.0; dim * dim],
            q: vec![0.0; dim * dim],
        }
    }
}

/// `y = A x` for row-major `a` (n×n).
#[inline]
fn mat_vec(n: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    for i in 0..n {
        let row = &a[i * n..(i + 1) * n];
        let mut s = 0.0;
        for j in 0..n {
            s += row[j] * x[j];
        }
        y[i] = s;
    }
}

fn dot(x: &[f64], y: &[f64]) -> f64 {
    x.iter().zip(y).map(|(a, b)| a * b).sum()
}

/// `p ← p^(2^squarings)` for row-major n×n `p` (entries at most 1), scaled
/// to a largest entry of 1 after every second squaring and the last; false
/// on underflow to zero or overflow. Fixed-size kernels for the state sizes of 1 to 6 joints, where
/// the loops unroll without bounds checks.
fn normalised_power(n: usize, squarings: usize, p: &mut [f64], q: &mut [f64]) -> bool {
    match n {
        2 => normalised_power_fixed::<2>(squarings, p),
        4 => normalised_power_fixed::<4>(squarings, p),
        6 => normalised_power_fixed::<6>(squarings, p),
        8 => normalised_power_fixed::<8>(squarings, p),
        10 => normalised_power_fixed::<10>(squarings, p),
        12 => normalised_power_fixed::<12>(squarings, p),
        _ => {
            for _ in 0..squarings {
                for i in 0..n {
                    for j in 0..n {
                        let mut s = 0.0;
                        for k in 0..n {
                            s += p[i * n + k] * p[k * n + j];
                        }
                        q[i * n + j] = s;
                    }
                }
                let mut m: f64 = 0.0;
                for v in q.iter() {
                    if v.abs() > m {
                        m = v.abs();
                    }
                }
                if !(m > 0.0) || !m.is_finite() {
                    return false;
                }
                let inv = 1.0 / m;
                for (d, s) in p.iter_mut().zip(q.iter()) {
                    *d = s * inv;
                }
            }
            true
        }
    }
}

fn normalised_power_fixed<const N: usize>(squarings: usize, p: &mut [f64]) -> bool {
    normalised_power_lanes::<f64, N>(squarings, p) == 0
}

/// [`normalised_power_fixed`] for one matrix per lane: returns the lanes
/// that failed (their values are then meaningless); every other lane holds
/// exactly what the scalar function gives its matrix.
#[inline(always)]
fn normalised_power_lanes<T: Lane, const N: usize>(squarings: usize, p: &mut [T]) -> u32 {
    let all = if T::WIDTH >= MASK_LANES {
        u32::MAX
    } else {
        (1u32 << T::WIDTH) - 1
    };
    let mut failed = 0u32;
    let mut a = [[T::zero(); N]; N];
    for (row, src) in a.iter_mut().zip(p.chunks_exact(N)) {
        row.copy_from_slice(src);
    }
    for s in 0..squarings {
        let mut b = [[T::zero(); N]; N];
        for i in 0..N {
            for k in 0..N {
                let aik = a[i][k];
                for j in 0..N {
                    b[i][j] += aik * a[k][j];
                }
            }
        }
        // Normalise after every second squaring (and the last): entries of a
        // normalised matrix squared twice stay below N^3, far from overflow.
        if s % 2 == 1 || s + 1 == squarings {
            let mut m = T::zero();
            for row in &b {
                for v in row {
                    let x = v.abs();
                    m = T::select(x.greater(m), x, m);
                }
            }
            failed |= m.not_positive_finite();
            if failed == all {
                return failed;
            }
            let inv = T::cst(1.0) / m;
            for i in 0..N {
                for j in 0..N {
                    a[i][j] = b[i][j] * inv;
                }
            }
        } else {
            a = b;
        }
    }
    for (row, dst) in a.iter().zip(p.chunks_exact_mut(N)) {
        dst.copy_from_slice(row);
    }
    failed
}

per_isa! {
    /// [`normalised_power_lanes`] at the fixed size `n` (2, 4, …, 12).
    fn powers / powers_avx2 / powers_avx512 [] (n: usize, squarings: usize, p: &mut [Lanes<LANES>]) -> u32 {
        match n {
            2 => normalised_power_lanes::<Lanes<LANES>, 2>(squarings, p),
            4 => normalised_power_lanes::<Lanes<LANES>, 4>(squarings, p),
            6 => normalised_power_lanes::<Lanes<LANES>, 6>(squarings, p),
            8 => normalised_power_lanes::<Lanes<LANES>, 8>(squarings, p),
            10 => normalised_power_lanes::<Lanes<LANES>, 10>(squarings, p),
            _ => normalised_power_lanes::<Lanes<LANES>, 12>(squarings, p),
        }
    }
}

/// Scratch for [`largest_eigenvalue_lanes`].
pub struct EigenLanesWorkspace {
    dim: usize,
    isa: Isa,
    scalar: EigenWorkspace,
    /// One lane's matrix and one lane's normalised power.
    a: Vec<f64>,
    power: Vec<f64>,
    p: Vec<Lanes<LANES>>,
}

impl EigenLanesWorkspace {
    /// Scratch for matrices of up to `dim` rows on the instruction set
    /// `isa` (the same bits on every one). Panics if the processor lacks it.
    pub fn with_isa(dim: usize, isa: Isa) -> Self {
        assert!(isa.available(), "this processor has no {}", isa.as_str());
        EigenLanesWorkspace {
            dim,
            isa,
            scalar: EigenWorkspace::new(dim),
            a: vec![0.0; dim * dim],
            power: vec![0.0; dim * dim],
            p: vec![Lanes::default(); dim * dim],
        }
    }
}

/// [`largest_eigenvalue`] of the first `lanes` lanes' matrices of `a` (lane
/// l of each entry is matrix l, row-major n×n), into `out[..lanes]`: the
/// normalised powers run in lanes, the projector's eigenvalue and any QR
/// fallback lane by lane, so each result is bit for bit the scalar one.
pub fn largest_eigenvalue_lanes(
    n: usize,
    a: &[Lanes<LANES>],
    lanes: usize,
    ws: &mut EigenLanesWorkspace,
    out: &mut [Result<(f64, f64), NoConvergence>],
) {
    assert!(n <= ws.dim && a.len() >= n * n && lanes <= LANES && out.len() >= lanes);
    let a = &a[..n * n];
    let one_lane = |ws: &mut EigenLanesWorkspace, l: usize| {
        for (x, v) in ws.a.iter_mut().zip(a) {
            *x = v.0[l];
        }
    };
    // Lanes for the planar arms' sizes; at 12 (6-joint arms) the 12×12
    // lane arrays spill and lane by lane was faster (puma560 distinct mix
    // 160 against 184 cases/s).
    if !matches!(n, 2 | 4 | 6) {
        for (l, o) in out.iter_mut().enumerate().take(lanes) {
            one_lane(ws, l);
            *o = largest_eigenvalue(n, &ws.a[..n * n], &mut ws.scalar);
        }
        return;
    }
    // Lanes still open, and those whose powers failed (straight to QR).
    let mut open = 0u32;
    let mut norm = Lanes::<LANES>::default();
    for v in a {
        norm = norm.max(v.abs());
    }
    for (l, o) in out.iter_mut().enumerate().take(lanes) {
        if a.iter().any(|v| !v.0[l].is_finite()) {
            *o = Err(NoConvergence);
        } else if norm.0[l] == 0.0 {
            *o = Ok((0.0, 0.0));
        } else {
            open |= 1 << l;
        }
    }
    let inv = Lanes::cst(1.0) / norm;
    let p = &mut ws.p[..n * n];
    for (d, s) in p.iter_mut().zip(a) {
        *d = *s * inv;
    }
    let mut to_qr = 0u32;
    for squarings in [6, 2] {
        if open == 0 {
            break;
        }
        let failed = match ws.isa {
            // SAFETY: `ws.isa` is an instruction set this processor has
            // (`Isa::detect`).
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => unsafe { powers_avx512(n, squarings, p) },
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => unsafe { powers_avx2(n, squarings, p) },
            _ => powers(n, squarings, p),
        };
        to_qr |= open & failed;
        open &= !failed;
        for (l, o) in out.iter_mut().enumerate().take(lanes) {
            if open >> l & 1 == 0 {
                continue;
            }
            for (x, v) in ws.a.iter_mut().zip(a) {
                *x = v.0[l];
            }
            for (x, v) in ws.power.iter_mut().zip(p.iter()) {
                *x = v.0[l];
            }
            if let Some(found) =
                dominant_from_projector(n, &ws.a[..n * n], norm.0[l], &ws.power[..n * n])
            {
                *o = Ok(found);
                open &= !(1 << l);
            }
        }
    }
    to_qr |= open;
    for (l, o) in out.iter_mut().enumerate().take(lanes) {
        if to_qr >> l & 1 == 1 {
            one_lane(ws, l);
            *o = largest_by_qr(n, &ws.a[..n * n], &mut ws.scalar);
        }
    }
}

/// The fast path of [`largest_eigenvalue`]; `None` when its residual test
/// fails at `A^64` and again at `A^256`.
fn dominant_by_powers(n: usize, a: &[f64], ws: &mut EigenWorkspace) -> Option<(f64, f64)> {
    let norm = a.iter().map(|v| v.abs()).fold(0.0, f64::max);
    if norm == 0.0 {
        return Some((0.0, 0.0));
    }
    let (p, q) = (&mut ws.p[..n * n], &mut ws.q[..n * n]);
    let inv = 1.0 / norm;
    for (d, s) in p.iter_mut().zip(a) {
        *d = s * inv;
    }
    for squarings in [6, 2] {
        if !normalised_power(n, squarings, p, q) {
            return None; // nilpotent-like or overflow: let QR decide
        }
        if let Some(l) = dominant_from_projector(n, a, norm, p) {
            return Some(l);
        }
    }
    None
}

/// The dominant eigenvalue of `a` from `p`, a normalised high power of `a`,
/// if its residual test passes.
fn dominant_from_projector(n: usize, a: &[f64], norm: f64, p: &[f64]) -> Option<(f64, f64)> {
    const TOLERANCE: f64 = 1e-9;
    // The column of largest norm.
    let mut best_col = 0;
    let mut best_norm = -1.0;
    for j in 0..n {
        let c: f64 = (0..n).map(|i| p[i * n + j] * p[i * n + j]).sum();
        if c > best_norm {
            best_norm = c;
            best_col = j;
        }
    }
    let mut v = [0.0; MAX_EIGEN_DIM];
    for i in 0..n {
        v[i] = p[i * n + best_col];
    }
    let v = &v[..n];
    let (mut av, mut aav) = ([0.0; MAX_EIGEN_DIM], [0.0; MAX_EIGEN_DIM]);
    mat_vec(n, a, v, &mut av[..n]);
    mat_vec(n, a, &av[..n], &mut aav[..n]);
    let (av, aav) = (&av[..n], &aav[..n]);
    let vv = dot(v, v);
    let v_norm = vv.sqrt();
    // A real dominant eigenvalue: the Rayleigh quotient.
    let rho = dot(v, av) / vv;
    let residual: f64 = v
        .iter()
        .zip(av)
        .map(|(x, y)| (y - rho * x).powi(2))
        .sum::<f64>()
        .sqrt();
    if residual <= TOLERANCE * norm * v_norm {
        return Some((rho, 0.0));
    }
    // A dominant pair: least squares for A²v = α Av + β v (2×2 normal equations).
    let (g11, g12, g22) = (dot(av, av), dot(av, v), vv);
    let (r1, r2) = (dot(av, aav), dot(v, aav));
    let det = g11 * g22 - g12 * g12;
    if !(det > 1e-12 * g11 * g22) {
        return None;
    }
    let alpha = (r1 * g22 - r2 * g12) / det;
    let beta = (g11 * r2 - g12 * r1) / det;
    let residual: f64 = (0..n)
        .map(|i| (aav[i] - alpha * av[i] - beta * v[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    if !(residual <= TOLERANCE * norm * norm * v_norm) {
        return None;
    }
    // Roots of λ² - α λ - β.
    let disc = 0.25 * alpha * alpha + beta;
    if disc < 0.0 {
        Some((0.5 * alpha, (-disc).sqrt()))
    } else {
        // Two real roots: the larger in modulus (the pair spans two real modes
        // of equal modulus, e.g. ±λ).
        let root = 0.5 * alpha + (disc.sqrt()).copysign(alpha);
        Some((root, 0.0))
    }
}

/// Diagonal similarity by powers of 2 so that row and column norms match
/// (exact in floating point; improves the accuracy of the QR iteration).
fn balance(n: usize, a: &mut [f64]) {
    const RADIX: f64 = 2.0;
    let mut done = false;
    while !done {
        done = true;
        for i in 0..n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in 0..n {
                if j != i {
                    c += a[j * n + i].abs();
                    r += a[i * n + j].abs();
                }
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                let inv = 1.0 / f;
                for j in 0..n {
                    a[i * n + j] *= inv;
                    a[j * n + i] *= f;
                }
            }
        }
    }
}

/// Reduction to upper Hessenberg form by Gaussian elimination with pivoting
/// (similarity transforms). Entries below the subdiagonal are left as
/// garbage; [`hessenberg_qr`] never reads them.
fn hessenberg(n: usize, a: &mut [f64]) {
    for m in 1..n.saturating_sub(1) {
        let mut x: f64 = 0.0;
        let mut pivot = m;
        for j in m..n {
            if a[j * n + m - 1].abs() > x.abs() {
                x = a[j * n + m - 1];
                pivot = j;
            }
        }
        if pivot != m {
            for j in (m - 1)..n {
                a.swap(pivot * n + j, m * n + j);
            }
            for j in 0..n {
                a.swap(j * n + pivot, j * n + m);
            }
        }
        if x != 0.0 {
            for i in (m + 1)..n {
                let mut y = a[i * n + m - 1];
                if y != 0.0 {
                    y /= x;
                    a[i * n + m - 1] = y;
                    for j in m..n {
                        a[i * n + j] -= y * a[m * n + j];
                    }
                    for j in 0..n {
                        a[j * n + m] += y * a[j * n + i];
                    }
                }
            }
        }
    }
}

/// Francis double-shift QR on an upper Hessenberg matrix (destroyed).
fn hessenberg_qr(
    n: usize,
    a: &mut [f64],
    out: &mut [(f64, f64); MAX_EIGEN_DIM],
) -> Result<(), NoConvergence> {
    let idx = |i: usize, j: usize| i * n + j;
    let mut norm = 0.0;
    for i in 0..n {
        for j in i.saturating_sub(1)..n {
            norm += a[idx(i, j)].abs();
        }
    }
    // `nn` is one past the last row of the active block (0-based: rows < nn).
    let mut nn = n;
    let mut shift = 0.0;
    while nn >= 1 {
        let mut its = 0;
        loop {
            let last = nn - 1;
            // Look for a single small subdiagonal element.
            let mut l = last;
            while l >= 1 {
                let mut s = a[idx(l - 1, l - 1)].abs() + a[idx(l, l)].abs();
                if s == 0.0 {
                    s = norm;
                }
                if a[idx(l, l - 1)].abs() <= f64::EPSILON * s {
                    a[idx(l, l - 1)] = 0.0;
                    break;
                }
                l -= 1;
            }
            let x = a[idx(last, last)];
            if l == last {
                // One root found.
                out[last] = (x + shift, 0.0);
                nn -= 1;
                break;
            }
            let y = a[idx(last - 1, last - 1)];
            let w = a[idx(last, last - 1)] * a[idx(last - 1, last)];
            if l + 1 == last {
                // Two roots found.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                let x = x + shift;
                if q >= 0.0 {
                    let z = p + z.copysign(p);
                    out[last - 1] = (x + z, 0.0);
                    out[last] = (if z != 0.0 { x - w / z } else { x + z }, 0.0);
                } else {
                    out[last - 1] = (x + p, z);
                    out[last] = (x + p, -z);
                }
                nn -= 2;
                break;
            }
            if its == 30 * n.max(10) {
                return Err(NoConvergence);
            }
            let (mut x, mut y, mut w) = (x, y, w);
            if its > 0 && its % 10 == 0 {
                // Exceptional shift (every tenth sweep, as LAPACK's dlahqr).
                shift += x;
                for i in 0..nn {
                    a[idx(i, i)] -= x;
                }
                let s = a[idx(last, last - 1)].abs() + a[idx(last - 1, last - 2)].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Look for two consecutive small subdiagonal elements.
            let mut m = last - 2;
            let (mut p, mut q, mut r);
            loop {
                let z = a[idx(m, m)];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[idx(m + 1, m)] + a[idx(m, m + 1)];
                q = a[idx(m + 1, m + 1)] - z - rr - ss;
                r = a[idx(m + 2, m + 1)];
                let inv = 1.0 / (p.abs() + q.abs() + r.abs());
                p *= inv;
                q *= inv;
                r *= inv;
                if m == l {
                    break;
                }
                let u = a[idx(m, m - 1)].abs() * (q.abs() + r.abs());
                let v =
                    p.abs() * (a[idx(m - 1, m - 1)].abs() + z.abs() + a[idx(m + 1, m + 1)].abs());
                if u <= f64::EPSILON * v {
                    break;
                }
                m -= 1;
            }
            for i in (m + 2)..nn {
                a[idx(i, i - 2)] = 0.0;
                if i != m + 2 {
                    a[idx(i, i - 3)] = 0.0;
                }
            }
            // Double QR step on rows l..nn and columns m..nn.
            let mut scale = 0.0;
            for k in m..last {
                if k != m {
                    p = a[idx(k, k - 1)];
                    q = a[idx(k + 1, k - 1)];
                    r = if k != last - 1 {
                        a[idx(k + 2, k - 1)]
                    } else {
                        0.0
                    };
                    scale = p.abs() + q.abs() + r.abs();
                    if scale != 0.0 {
                        let inv = 1.0 / scale;
                        p *= inv;
                        q *= inv;
                        r *= inv;
                    }
                }
                let s = (p * p + q * q + r * r).sqrt().copysign(p);
                if s == 0.0 {
                    continue;
                }
                if k == m {
                    if l != m {
                        a[idx(k, k - 1)] = -a[idx(k, k - 1)];
                    }
                } else {
                    a[idx(k, k - 1)] = -s * scale;
                }
                p += s;
                let inv_s = 1.0 / s;
                let (xk, yk, zk) = (p * inv_s, q * inv_s, r * inv_s);
                let inv_p = 1.0 / p;
                q *= inv_p;
                r *= inv_p;
                for j in k..nn {
                    let mut pp = a[idx(k, j)] + q * a[idx(k + 1, j)];
                    if k != last - 1 {
                        pp += r * a[idx(k + 2, j)];
                        a[idx(k + 2, j)] -= pp * zk;
                    }
                    a[idx(k + 1, j)] -= pp * yk;
                    a[idx(k, j)] -= pp * xk;
                }
                let top = nn.min(k + 4);
                for i in l..top {
                    let mut pp = xk * a[idx(i, k)] + yk * a[idx(i, k + 1)];
                    if k != last - 1 {
                        pp += zk * a[idx(i, k + 2)];
                        a[idx(i, k + 2)] -= pp * r;
                    }
                    a[idx(i, k + 1)] -= pp * q;
                    a[idx(i, k)] -= pp;
                }
            }
            if l >= last - 1 {
                break;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic pseudo-random sequence in [-1, 1).
    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    fn sorted(mut v: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
        v.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        v
    }

    fn reference(n: usize, a: &[f64]) -> Vec<(f64, f64)> {
        let m = faer::Mat::from_fn(n, n, |i, j| a[i * n + j]);
        let ev = m.eigenvalues().unwrap();
        sorted(ev.iter().map(|c| (c.re, c.im)).collect())
    }

    #[test]
    fn agrees_with_faer_on_random_matrices() {
        let mut seed = 7;
        for n in 1..=MAX_EIGEN_DIM {
            for trial in 0..20 {
                // Mixed scales, as a DC-motor model's A has.
                let a: Vec<f64> = (0..n * n)
                    .map(|i| lcg(&mut seed) * 10f64.powi(((i + trial) % 5) as i32 - 1))
                    .collect();
                let expected = reference(n, &a);
                let mut work = a.clone();
                let mut out = [(0.0, 0.0); MAX_EIGEN_DIM];
                eigenvalues_in_place(n, &mut work, &mut out).unwrap();
                let got = sorted(out[..n].to_vec());
                let scale: f64 = a.iter().map(|v| v.abs()).sum::<f64>();
                for (g, e) in got.iter().zip(&expected) {
                    let err = (g.0 - e.0).hypot(g.1 - e.1);
                    assert!(
                        err <= 1e-9 * scale,
                        "n={n} trial={trial}: {got:?} vs {expected:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn lanes_give_each_matrix_the_scalar_bits() {
        // Random matrices of every size (fixed sizes batch, others go lane by
        // lane), and lanes that take each exit: the zero matrix, a nilpotent
        // one (its powers vanish: QR), a rotation (a dominant pair), ±1 on
        // the diagonal (moduli tied: QR), a non-finite entry, and idle lanes.
        let mut seed = 5;
        let mut sws = EigenWorkspace::new(MAX_EIGEN_DIM);
        let mut each_isa: Vec<EigenLanesWorkspace> = [Isa::Baseline, Isa::Avx2, Isa::Avx512]
            .into_iter()
            .filter(|isa| isa.available())
            .map(|isa| EigenLanesWorkspace::with_isa(MAX_EIGEN_DIM, isa))
            .collect();
        for n in 1..=MAX_EIGEN_DIM {
            for trial in 0..6 {
                let mut mats: Vec<Vec<f64>> = (0..LANES)
                    .map(|l| {
                        (0..n * n)
                            .map(|i| lcg(&mut seed) * 10f64.powi(((i + l + trial) % 5) as i32 - 1))
                            .collect()
                    })
                    .collect();
                if trial == 1 {
                    mats[0].iter_mut().for_each(|v| *v = 0.0);
                    mats[1]
                        .iter_mut()
                        .enumerate()
                        .for_each(|(i, v)| *v = if i % n == i / n + 1 { 1.0 } else { 0.0 });
                    mats[2].iter_mut().enumerate().for_each(|(i, v)| {
                        let (r, c) = (i / n, i % n);
                        *v = if r ^ 1 == c && r / 2 < n / 2 {
                            if r < c {
                                2.0
                            } else {
                                -2.0
                            }
                        } else {
                            0.0
                        }
                    });
                    mats[3].iter_mut().enumerate().for_each(|(i, v)| {
                        let (r, c) = (i / n, i % n);
                        *v = if r == c {
                            if r % 2 == 0 {
                                1.0
                            } else {
                                -1.0
                            }
                        } else {
                            0.0
                        }
                    });
                    mats[4][n * n / 2] = f64::NAN;
                }
                let lanes = if trial == 2 { 5 } else { LANES };
                let a: Vec<Lanes<LANES>> = (0..n * n)
                    .map(|i| Lanes(std::array::from_fn(|l| mats[l][i])))
                    .collect();
                for ws in &mut each_isa {
                    let mut out = [Ok((0.0, 0.0)); LANES];
                    largest_eigenvalue_lanes(n, &a, lanes, ws, &mut out);
                    for l in 0..lanes {
                        let alone = largest_eigenvalue(n, &mats[l], &mut sws);
                        let bits = |r: Result<(f64, f64), NoConvergence>| {
                            r.map(|(x, y)| (x.to_bits(), y.to_bits()))
                        };
                        assert_eq!(
                            bits(out[l]),
                            bits(alone),
                            "n={n} trial={trial} lane {l} {:?}",
                            ws.isa
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn largest_agrees_with_faer_whichever_path_decides() {
        let mut seed = 11;
        let (mut fast, mut total) = (0, 0);
        for n in 1..=MAX_EIGEN_DIM {
            for trial in 0..40 {
                let a: Vec<f64> = (0..n * n)
                    .map(|i| lcg(&mut seed) * 10f64.powi(((i + trial) % 5) as i32 - 1))
                    .collect();
                let expected = reference(n, &a)
                    .into_iter()
                    .max_by(|p, q| p.0.hypot(p.1).total_cmp(&q.0.hypot(q.1)))
                    .unwrap();
                let modulus = expected.0.hypot(expected.1);
                let mut ws = EigenWorkspace::new(n);
                if dominant_by_powers(n, &a, &mut ws).is_some() {
                    fast += 1;
                }
                total += 1;
                let (re, im) = largest_eigenvalue(n, &a, &mut ws)
                    .unwrap_or_else(|e| panic!("n={n} trial={trial}: {e}"));
                assert!(
                    (re - expected.0).abs() + (im - expected.1.abs()).abs() <= 1e-7 * modulus,
                    "n={n} trial={trial}: ({re}, {im}) vs {expected:?}"
                );
            }
        }
        // Both paths are exercised.
        assert!(
            fast > total / 10 && fast < total,
            "{fast} of {total} by powers"
        );
    }

    #[test]
    fn close_moduli_fall_back_to_qr() {
        // A = S D S^-1 with eigenvalues 2.001, ±2i and 0.1: no power of A
        // separates the three dominant ones, so the QR iteration must decide.
        use faer::linalg::solvers::Solve;
        let s = faer::Mat::from_fn(4, 4, |i, j| {
            if i == j {
                2.0
            } else {
                0.3 * (i + 2 * j) as f64 / 7.0
            }
        });
        let d = faer::Mat::from_fn(4, 4, |i, j| match (i, j) {
            (0, 0) => 2.001,
            (1, 2) => 2.0,
            (2, 1) => -2.0,
            (3, 3) => 0.1,
            _ => 0.0,
        });
        let sd = &s * &d;
        // A = (S D) S^-1, i.e. Aᵀ = S^-ᵀ (S D)ᵀ.
        let at = s.transpose().partial_piv_lu().solve(sd.transpose());
        let a: Vec<f64> = (0..16).map(|k| at[(k % 4, k / 4)]).collect();
        let mut ws = EigenWorkspace::new(4);
        assert_eq!(dominant_by_powers(4, &a, &mut ws), None);
        let (re, im) = largest_eigenvalue(4, &a, &mut ws).unwrap();
        assert!((re - 2.001).abs() < 1e-10 && im == 0.0, "{re} {im}");
    }

    #[test]
    fn closed_forms() {
        // Rotation generator: ±i w. Companion of (s+1)(s+2)(s+3).
        let w = 3.5;
        let a = [0.0, w, -w, 0.0];
        assert_eq!(
            largest_eigenvalue(2, &a, &mut EigenWorkspace::new(2)).unwrap(),
            (0.0, w)
        );
        let c = [0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -6.0, -11.0, -6.0];
        let (re, im) = largest_eigenvalue(3, &c, &mut EigenWorkspace::new(3)).unwrap();
        assert!((re + 3.0).abs() < 1e-9 && im == 0.0, "{re} {im}");
        // A damped oscillator block beside a fast real pole: [[0,1],[-k,-c]] ⊕ [-400].
        let (k, cd) = (100.0, 4.0);
        let m = [0.0, 1.0, 0.0, -k, -cd, 0.0, 0.0, 0.0, -400.0];
        let (re, im) = largest_eigenvalue(3, &m, &mut EigenWorkspace::new(3)).unwrap();
        assert!((re + 400.0).abs() < 1e-10 && im == 0.0);
        let m2 = [0.0, 1.0, -k, -cd];
        let (re, im) = largest_eigenvalue(2, &m2, &mut EigenWorkspace::new(2)).unwrap();
        assert!((re + 2.0).abs() < 1e-12 && (im - 96f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_is_an_error() {
        let a = [1.0, f64::NAN, 0.0, 1.0];
        assert_eq!(
            largest_eigenvalue(2, &a, &mut EigenWorkspace::new(2)),
            Err(NoConvergence)
        );
    }
}
