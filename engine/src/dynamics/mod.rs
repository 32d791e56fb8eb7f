//! Rigid-linkage dynamics: chain description, RNEA, CRBA, kinematics.

pub mod chain;
pub mod crba;
pub mod kinematics;
pub mod planar;
pub mod rnea;
pub mod scalar;
pub mod spatial;
pub mod trig;
