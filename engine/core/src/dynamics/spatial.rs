//! 3-vector and 3×3 helpers for the rigid-body algorithms. Matrices are
//! row-major `[[f64; 3]; 3]`; vectors may hold any [`Real`].

use crate::num::Real;

pub type Mat3 = [[f64; 3]; 3];
pub type Vec3<T> = [T; 3];

pub const IDENTITY: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

#[inline(always)]
pub fn zero3<T: Real>() -> Vec3<T> {
    [T::zero(); 3]
}

#[inline(always)]
pub fn cst3<T: Real>(v: [f64; 3]) -> Vec3<T> {
    [T::cst(v[0]), T::cst(v[1]), T::cst(v[2])]
}

#[inline(always)]
pub fn add<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
pub fn scale<T: Real>(a: Vec3<T>, k: T) -> Vec3<T> {
    [a[0] * k, a[1] * k, a[2] * k]
}

#[inline(always)]
pub fn cross<T: Real>(a: Vec3<T>, b: Vec3<T>) -> Vec3<T> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `a × b` where `a` is a plain constant vector.
#[inline(always)]
pub fn cross_c<T: Real>(a: [f64; 3], b: Vec3<T>) -> Vec3<T> {
    [
        b[2].scale(a[1]) - b[1].scale(a[2]),
        b[0].scale(a[2]) - b[2].scale(a[0]),
        b[1].scale(a[0]) - b[0].scale(a[1]),
    ]
}

/// `m · v` for a constant matrix.
#[inline(always)]
pub fn mul_c<T: Real>(m: &Mat3, v: Vec3<T>) -> Vec3<T> {
    [
        v[0].scale(m[0][0]) + v[1].scale(m[0][1]) + v[2].scale(m[0][2]),
        v[0].scale(m[1][0]) + v[1].scale(m[1][1]) + v[2].scale(m[1][2]),
        v[0].scale(m[2][0]) + v[1].scale(m[2][1]) + v[2].scale(m[2][2]),
    ]
}

/// `mᵀ · v` for a constant matrix.
#[inline(always)]
pub fn mul_ct<T: Real>(m: &Mat3, v: Vec3<T>) -> Vec3<T> {
    [
        v[0].scale(m[0][0]) + v[1].scale(m[1][0]) + v[2].scale(m[2][0]),
        v[0].scale(m[0][1]) + v[1].scale(m[1][1]) + v[2].scale(m[2][1]),
        v[0].scale(m[0][2]) + v[1].scale(m[1][2]) + v[2].scale(m[2][2]),
    ]
}

/// Rotate by `Rz(q)`: returns `Rz(q) v` given `c = cos q`, `s = sin q`.
#[inline(always)]
pub fn rz<T: Real>(c: T, s: T, v: Vec3<T>) -> Vec3<T> {
    [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
}

/// `Rz(q)ᵀ v`.
#[inline(always)]
pub fn rz_t<T: Real>(c: T, s: T, v: Vec3<T>) -> Vec3<T> {
    [c * v[0] + s * v[1], c * v[1] - s * v[0], v[2]]
}

pub fn matmul3(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = (0..3).map(|k| a[i][k] * b[k][j]).sum();
        }
    }
    r
}

pub fn transpose3(a: &Mat3) -> Mat3 {
    let mut r = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            r[i][j] = a[j][i];
        }
    }
    r
}

pub fn rot_x(alpha: f64) -> Mat3 {
    let (s, c) = alpha.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

pub fn rot_z(theta: f64) -> Mat3 {
    let (s, c) = theta.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

pub fn mat_vec(m: &Mat3, v: [f64; 3]) -> [f64; 3] {
    mul_c(m, v)
}
