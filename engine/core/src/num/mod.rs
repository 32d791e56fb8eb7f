//! Numbers: the scalar trait and its dual and jet numbers
//! ([`Real`], [`Dual`], [`Jet`]), [`Lanes`] of several cases in lockstep,
//! the instruction sets and per-ISA copies ([`Isa`], `per_isa!`), and the
//! sine and cosine every lane computes alike, and how messages show a
//! number ([`shown`]). The bottom layer: it imports
//! nothing else from the crate.

mod isa;
mod lanes;
mod scalar;
mod shown;
pub(crate) mod trig;

pub(crate) use isa::per_isa;
pub use isa::Isa;
pub use lanes::{Lane, Lanes, LANES, MASK_LANES};
pub use scalar::{Dual, Jet, Real, Scale};
pub use shown::{rounded, shown};
