//! The controller's design, once per sampling period (docs/model.md,
//! sections 4–6): linearisation about the desired trajectory (one case, or
//! a batch in lanes), exact zero-order-hold discretisation, the gains and
//! feedforward of the one-step optimal law kept in a
//! [`Schedule`](schedule::Schedule), designs of eight cases at once, and the
//! cache that shares schedules between cases. Imports the layers below
//! (`num`, `linalg`, `dynamics`, `trajectory`, `model`), never `sim`.

pub(crate) mod batch;
pub(crate) mod cache;
pub(crate) mod discretise;
pub(crate) mod linearise;
pub(crate) mod linearise_lanes;
pub(crate) mod schedule;
