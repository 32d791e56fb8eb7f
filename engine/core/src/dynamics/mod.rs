//! Rigid-linkage dynamics (docs/model.md, section 1): the chain description
//! (planar, standard and modified DH), recursive Newton–Euler inverse
//! dynamics, the composite-rigid-body mass matrix, the planar fast path,
//! kinematics and energies, generic over the numbers of `num` (dual
//! numbers differentiate them). Imports only `num`.

mod chain;
mod crba;
mod kinematics;
mod planar;
mod rnea;
mod spatial;
mod spatial_kernel;

pub use crate::num::{Dual, Jet, Real, Scale};
pub use chain::{
    add_point_inertia, dh_chain, planar_chain, Body, Chain, DhConvention, DhLink, JointFrame,
    PlanarLink, GRAVITY, MAX_DOF,
};
pub use crba::crba;
pub use kinematics::{body_poses, kinetic_energy, potential_energy, tool_position};
pub use planar::{bias_and_mass, Planar};
pub(crate) use planar::{
    bias_and_mass_two as planar_two_link, with_joints, Kinematics as PlanarKinematics,
};
pub use rnea::{rnea, Gravity};
pub use spatial::{mat_vec, matmul3, transpose3, Mat3, IDENTITY};
pub(crate) use spatial_kernel::bias_and_mass_lanes as spatial_bias_and_mass;
pub use spatial_kernel::Spatial;

/// The planar algorithms by name (`planar::rnea`, `planar::mass`), beside the spatial ones.
pub mod planar_path {
    pub use super::planar::{bias_and_mass, mass, rnea};
}
