//! Linear algebra on small row-major slices, allocation-free with
//! caller-owned workspaces: Cholesky factorisation and SPD solves, the
//! largest eigenvalue (power iteration with a QR fallback), and the matrix
//! exponential, dense (faer) and augmented (the zero-order-hold shape).
//! Imports only `num`.

pub(crate) mod cholesky;
pub(crate) mod eigen;
pub(crate) mod expm;
pub(crate) mod expm_augmented;
