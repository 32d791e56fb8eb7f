//! Case parameters: the one table ([`PARAMS`]), typed values with their
//! parsing and checking, and resolution of explicit settings plus defaults
//! into an [`armsweep_core::CaseModel`].

mod assumptions;
mod cycle;
mod key;
mod resolve;
mod table;
mod value;

pub use cycle::{cycle_rms, rms_current_cycle, CycleTimes};
pub use key::{FromValue, Key};
pub use resolve::{
    integer_ratio, known_values, resolve, resolve_with, setting_or_plain_default, simulated_time,
    undersampled, Resolved, Settings,
};
pub use table::{
    closest, closest_among, did_you_mean, find, hint_among, DefaultValue, Kind, ParamSpec, Range,
    PARAMS,
};
pub use value::{check, parse, parse_assignment, spec, ParamError, Value};
