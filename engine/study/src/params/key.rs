//! Typed handles on the parameter table. A [`Key`] names a row of
//! [`PARAMS`] and carries the Rust type of its value (`f64` for a number,
//! `Vec<f64>` for a per-joint value, `i64`, `bool`, `String` for a choice).
//! Keys are built in `const` items or `const { }` blocks, so a misspelt
//! name, or a type the row's kind does not have, stops the build instead of
//! panicking at run time.
//!
//! The table's own cross-references ("same as" defaults) are checked the
//! same way, when the crate is compiled.

use std::marker::PhantomData;

use super::table::{DefaultValue, Kind, ParamSpec, PARAMS};
use super::value::Value;

/// A row of [`PARAMS`] whose values are `T`s.
///
/// ```
/// use armsweep_study::params::Key;
/// const PERIOD: Key<f64> = Key::float("control.period");
/// assert_eq!(PERIOD.spec().unit, "s");
/// ```
///
/// A name the table does not have does not compile:
///
/// ```compile_fail
/// use armsweep_study::params::Key;
/// const PERIOD: Key<f64> = Key::float("control.perod");
/// ```
///
/// Nor does a type the row's kind does not hold (`control.period` is one
/// number, not one per joint):
///
/// ```compile_fail
/// use armsweep_study::params::Key;
/// const PERIOD: Key<Vec<f64>> = Key::joints("control.period");
/// ```
pub struct Key<T> {
    index: usize,
    value: PhantomData<fn() -> T>,
}

impl<T> Clone for Key<T> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<T> Copy for Key<T> {}

impl<T> Key<T> {
    /// The row.
    pub const fn spec(self) -> &'static ParamSpec {
        &PARAMS[self.index]
    }

    /// The canonical dotted name.
    pub const fn name(self) -> &'static str {
        PARAMS[self.index].name
    }

    const fn checked(name: &str, kind_ok: bool) -> Self {
        assert!(kind_ok, "the parameter's kind does not hold this type");
        Key {
            index: index_of(name),
            value: PhantomData,
        }
    }
}

impl Key<f64> {
    /// A number parameter.
    pub const fn float(name: &str) -> Self {
        Self::checked(name, matches!(PARAMS[index_of(name)].kind, Kind::Float))
    }
}

impl Key<Vec<f64>> {
    /// A per-joint parameter (resolved to one number per joint).
    pub const fn joints(name: &str) -> Self {
        Self::checked(name, matches!(PARAMS[index_of(name)].kind, Kind::PerJoint))
    }
}

impl Key<i64> {
    /// An integer parameter.
    pub const fn int(name: &str) -> Self {
        Self::checked(name, matches!(PARAMS[index_of(name)].kind, Kind::Int))
    }
}

impl Key<bool> {
    /// A true/false parameter.
    pub const fn flag(name: &str) -> Self {
        Self::checked(name, matches!(PARAMS[index_of(name)].kind, Kind::Bool))
    }
}

impl Key<String> {
    /// A choice parameter (its value is one of the row's names), the
    /// robot (a name or a URDF path), or a URDF link's name.
    pub const fn choice(name: &str) -> Self {
        Self::checked(
            name,
            matches!(
                PARAMS[index_of(name)].kind,
                Kind::Choice(_) | Kind::Robot(_) | Kind::Link | Kind::Catalog | Kind::MotorModel
            ),
        )
    }
}

/// A resolved value as the key's type; `None` if it is another variant
/// (which the table's kinds and [`check`](super::check) rule out).
pub trait FromValue: Sized {
    fn from_value(value: Value) -> Option<Self>;
}

impl FromValue for f64 {
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::Float(x) => Some(x),
            _ => None,
        }
    }
}

impl FromValue for Vec<f64> {
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::List(v) => Some(v),
            _ => None,
        }
    }
}

impl FromValue for i64 {
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::Int(i) => Some(i),
            _ => None,
        }
    }
}

impl FromValue for bool {
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::Bool(b) => Some(b),
            _ => None,
        }
    }
}

impl FromValue for String {
    fn from_value(value: Value) -> Option<Self> {
        match value {
            Value::Text(t) => Some(t),
            _ => None,
        }
    }
}

const fn same(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

/// Whether `name` is one of `names` (at compile time).
pub(super) const fn among(name: &str, names: &[&str]) -> bool {
    let mut i = 0;
    while i < names.len() {
        if same(names[i], name) {
            return true;
        }
        i += 1;
    }
    false
}

/// The row of `name`; evaluated at compile time, a name not in the table
/// is a build error.
const fn index_of(name: &str) -> usize {
    let mut i = 0;
    while i < PARAMS.len() {
        if same(PARAMS[i].name, name) {
            return i;
        }
        i += 1;
    }
    panic!("not a parameter of the table (params/table.rs)")
}

/// Every "same as" default names a row of the table, of the same kind, and
/// every "divided from" default a number row, from a number row.
const _: () = {
    let mut i = 0;
    while i < PARAMS.len() {
        match PARAMS[i].default {
            DefaultValue::SameAs(other) => {
                let j = index_of(other);
                let same_kind = matches!(
                    (PARAMS[i].kind, PARAMS[j].kind),
                    (Kind::Float, Kind::Float) | (Kind::PerJoint, Kind::PerJoint)
                );
                assert!(same_kind, "a \"same as\" default of another kind");
            }
            DefaultValue::DividedFrom(other, divisor) => {
                let j = index_of(other);
                let numbers =
                    matches!((PARAMS[i].kind, PARAMS[j].kind), (Kind::Float, Kind::Float));
                assert!(
                    numbers && divisor > 0,
                    "a \"divided from\" default must divide a number by a positive whole number"
                );
            }
            _ => {}
        }
        i += 1;
    }
};
