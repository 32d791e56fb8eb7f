//! One record batch of a results folder as typed columns: integers stay
//! integers, text stays text (a dictionary column is read through its
//! dictionary, never expanded), and a null stays a null ([`Cell::Null`]).

use arrow::array::{
    Array, ArrayRef, AsArray, BooleanArray, Float64Array, Int32Array, Int64Array, StringArray,
};
use arrow::datatypes::{DataType, Int32Type};

/// What a results column holds, as the readers see it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColumnKind {
    /// Whole numbers (`case_id`, `saturated_periods`, ...), read as `i64`.
    Int,
    /// Floating-point numbers, read as `f64`.
    Float,
    /// Text (plain or dictionary-encoded).
    Text,
    /// `true`/`false`.
    Bool,
}

impl ColumnKind {
    /// The kind a column of Arrow type `t` is read as (anything else is
    /// read as its text).
    pub fn of(t: &DataType) -> Self {
        match t {
            t if t.is_integer() => ColumnKind::Int,
            DataType::Float16 | DataType::Float32 | DataType::Float64 => ColumnKind::Float,
            DataType::Boolean => ColumnKind::Bool,
            _ => ColumnKind::Text,
        }
    }

    /// Numbers (integer or float).
    pub fn is_numeric(self) -> bool {
        matches!(self, ColumnKind::Int | ColumnKind::Float)
    }
}

/// One value of a results cell, borrowed from its batch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cell<'a> {
    Null,
    Int(i64),
    Num(f64),
    Text(&'a str),
    Bool(bool),
}

impl<'a> Cell<'a> {
    /// The value as a number: an integer or a float (a null, text or a
    /// boolean is none).
    pub fn as_f64(self) -> Option<f64> {
        match self {
            Cell::Int(i) => Some(i as f64),
            Cell::Num(x) => Some(x),
            _ => None,
        }
    }

    /// The value as text, when it is text.
    pub fn as_text(self) -> Option<&'a str> {
        match self {
            Cell::Text(s) => Some(s),
            _ => None,
        }
    }

    /// An owned copy (kept past its batch, e.g. a group's best row).
    pub fn to_owned(self) -> OwnedCell {
        match self {
            Cell::Null => OwnedCell::Null,
            Cell::Int(i) => OwnedCell::Int(i),
            Cell::Num(x) => OwnedCell::Num(x),
            Cell::Text(s) => OwnedCell::Text(s.to_string()),
            Cell::Bool(b) => OwnedCell::Bool(b),
        }
    }
}

/// A [`Cell`] that owns its text.
#[derive(Clone, Debug, PartialEq, Default)]
pub enum OwnedCell {
    #[default]
    Null,
    Int(i64),
    Num(f64),
    Text(String),
    Bool(bool),
}

impl OwnedCell {
    pub fn as_cell(&self) -> Cell<'_> {
        match self {
            OwnedCell::Null => Cell::Null,
            OwnedCell::Int(i) => Cell::Int(*i),
            OwnedCell::Num(x) => Cell::Num(*x),
            OwnedCell::Text(s) => Cell::Text(s),
            OwnedCell::Bool(b) => Cell::Bool(*b),
        }
    }
}

/// One column of a batch, typed.
#[derive(Clone, Debug)]
enum Typed {
    /// Not in this part.
    Missing,
    Int(Int64Array),
    Float(Float64Array),
    Text(StringArray),
    /// Keys into a dictionary of text.
    Dict(Int32Array, StringArray),
    Bool(BooleanArray),
}

impl Typed {
    fn of(a: &ArrayRef) -> Result<Self, arrow::error::ArrowError> {
        let cast = |t: &DataType| arrow::compute::cast(a, t);
        Ok(match ColumnKind::of(a.data_type()) {
            ColumnKind::Int => Typed::Int(cast(&DataType::Int64)?.as_primitive().clone()),
            ColumnKind::Float => Typed::Float(cast(&DataType::Float64)?.as_primitive().clone()),
            ColumnKind::Bool => Typed::Bool(a.as_boolean().clone()),
            ColumnKind::Text => match a.data_type() {
                DataType::Dictionary(_, _) => {
                    let d = cast(&DataType::Dictionary(
                        Box::new(DataType::Int32),
                        Box::new(DataType::Utf8),
                    ))?;
                    let d = d.as_dictionary::<Int32Type>();
                    Typed::Dict(d.keys().clone(), d.values().as_string::<i32>().clone())
                }
                _ => Typed::Text(cast(&DataType::Utf8)?.as_string::<i32>().clone()),
            },
        })
    }
}

/// Rows of a results folder, the columns a scan asked for in the order it
/// asked for them (a column a part lacks reads as nulls).
#[derive(Clone, Debug)]
pub struct Rows {
    len: usize,
    columns: Vec<Typed>,
}

impl Rows {
    /// `batch`'s columns `names`, typed.
    pub(crate) fn new(
        batch: &arrow::record_batch::RecordBatch,
        names: &[String],
    ) -> Result<Self, (String, arrow::error::ArrowError)> {
        let columns = names
            .iter()
            .map(|n| match batch.column_by_name(n) {
                Some(a) => Typed::of(a).map_err(|e| (n.clone(), e)),
                None => Ok(Typed::Missing),
            })
            .collect::<Result<_, _>>()?;
        Ok(Rows {
            len: batch.num_rows(),
            columns,
        })
    }

    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Row `i` of the `c`-th column asked for.
    #[inline]
    pub fn get(&self, c: usize, i: usize) -> Cell<'_> {
        match &self.columns[c] {
            Typed::Missing => Cell::Null,
            Typed::Int(a) if a.is_valid(i) => Cell::Int(a.value(i)),
            Typed::Float(a) if a.is_valid(i) => Cell::Num(a.value(i)),
            Typed::Text(a) if a.is_valid(i) => Cell::Text(a.value(i)),
            Typed::Dict(keys, values) if keys.is_valid(i) => {
                let k = keys.value(i) as usize;
                if k < values.len() && values.is_valid(k) {
                    Cell::Text(values.value(k))
                } else {
                    Cell::Null
                }
            }
            Typed::Bool(a) if a.is_valid(i) => Cell::Bool(a.value(i)),
            _ => Cell::Null,
        }
    }

    /// Whether every row of column `c` holds exactly `value` (a float by
    /// its bits, a null as a null).
    pub fn all_equal(&self, c: usize, value: Cell) -> bool {
        match (&self.columns[c], value) {
            (Typed::Float(a), Cell::Num(x)) if a.null_count() == 0 => {
                let bits = x.to_bits();
                a.values().iter().all(|v| v.to_bits() == bits)
            }
            (Typed::Int(a), Cell::Int(x)) if a.null_count() == 0 => {
                a.values().iter().all(|v| *v == x)
            }
            _ => (0..self.len).all(|i| self.get(c, i) == value),
        }
    }

    /// Row `i` of column `c` as a number ([`Cell::as_f64`]).
    #[inline]
    pub fn num(&self, c: usize, i: usize) -> Option<f64> {
        self.get(c, i).as_f64()
    }

    /// Row `i` of column `c` as text ([`Cell::as_text`]).
    #[inline]
    pub fn text(&self, c: usize, i: usize) -> Option<&str> {
        self.get(c, i).as_text()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use arrow::array::{DictionaryArray, UInt64Array};
    use arrow::record_batch::RecordBatch;
    use std::sync::Arc;

    #[test]
    fn types_and_nulls_survive_reading() {
        let status: DictionaryArray<Int32Type> =
            vec![Some("ok"), None, Some("error")].into_iter().collect();
        let batch = RecordBatch::try_from_iter([
            (
                "case_id",
                Arc::new(UInt64Array::from(vec![
                    Some(7),
                    Some(9_007_199_254_740_993),
                    None,
                ])) as ArrayRef,
            ),
            ("status", Arc::new(status) as ArrayRef),
            (
                "msqerr1",
                Arc::new(Float64Array::from(vec![Some(1e-5), None, Some(f64::NAN)])) as ArrayRef,
            ),
        ])
        .unwrap();
        let names: Vec<String> = ["status", "case_id", "msqerr1", "absent"]
            .map(String::from)
            .to_vec();
        let rows = Rows::new(&batch, &names).unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows.get(0, 0), Cell::Text("ok"));
        assert_eq!(rows.get(0, 1), Cell::Null);
        // An integer above 2^53 stays exact.
        assert_eq!(rows.get(1, 1), Cell::Int(9_007_199_254_740_993));
        assert_eq!(rows.get(1, 2), Cell::Null);
        assert_eq!(rows.get(2, 1), Cell::Null);
        assert!(matches!(rows.get(2, 2), Cell::Num(x) if x.is_nan()));
        assert_eq!(rows.get(3, 0), Cell::Null);
        assert_eq!(rows.num(1, 0), Some(7.0));
        assert_eq!(rows.text(1, 0), None);
        assert_eq!(rows.get(0, 2).to_owned().as_cell(), Cell::Text("error"));
    }
}
