//! One case as data: DC [`Motor`](actuator::Motor)s, the dynamic model of arm
//! plus actuators ([`DynModel`](dyn_model::DynModel): the controller's and
//! the plant's), and the whole case ([`CaseModel`](case::CaseModel): both
//! models, the trajectory, the control settings). Imports `num`, `linalg`,
//! `dynamics` and `trajectory`.

pub(crate) mod actuator;
pub(crate) mod case;
pub(crate) mod dyn_model;
