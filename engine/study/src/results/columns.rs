//! The results table: column layout, units, and one part's row buffer.

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use arrow::array::{
    ArrayRef, BooleanArray, DictionaryArray, Float64Array, Int64Array, StringArray, UInt32Array,
    UInt64Array,
};
use arrow::datatypes::{DataType, Field, Int32Type, Schema};
use arrow::record_batch::RecordBatch;

use armsweep_core::CaseOutcome;

use crate::params::{Kind, Value, PARAMS};
use crate::results::output::WriteError;

/// Bumped whenever a column is added, removed or changes meaning, or a
/// default changes what a study file means (11: control.prediction_step
/// defaults to control.period / 10; 12: `robot_file`; 13:
/// `position_limit_ratio_jN` and `velocity_limit_ratio_jN`, the motion
/// against a URDF arm's joint limits; 14: `trajectory.cycle_time` and
/// `rms_current_cycle_jN`, and `current_ratio_rms_jN` is the cycle's rms
/// over `motor.i_cont`, equal to before when the cycle is left unset).
pub const SCHEMA_VERSION: u32 = 14;

/// The column, and the key of [`ResultRow::values`], of the URDF file a
/// case's arm came from: its absolute path (the `robot` column holds the
/// file's `<robot name>`, which two files can share); null for a built-in
/// robot or a study's own `[robot]` table.
pub const ROBOT_FILE: &str = "robot_file";

/// The per-joint metric columns, with their units.
const JOINT_METRICS: &[(&str, &str)] = &[
    ("peak_voltage", "V"),
    ("peak_torque", "N m"),
    ("bandwidth_no_load", "rad/s"),
    ("bandwidth_loaded", "rad/s"),
    ("bandwidth_electrical", "rad/s"),
    ("rms_current", "A"),
    ("peak_current", "A"),
    ("rms_current_cycle", "A"),
    ("current_ratio_rms", "-"),
    ("current_ratio_peak", "-"),
    ("position_limit_ratio", "-"),
    ("velocity_limit_ratio", "-"),
];

/// One case's row.
pub struct ResultRow {
    pub case_id: u64,
    /// Resolved parameters (table order) when the case resolved; for a case
    /// that failed to resolve, its settings and plain defaults. Either way,
    /// [`ROBOT_FILE`] with the URDF file's path when the arm is one.
    pub values: Option<Vec<(&'static str, Value)>>,
    pub outcome: CaseOutcome,
    pub wall_time_us: u64,
    /// The `[search]` round that evaluated the case (0 the coarse one);
    /// `None` outside a search.
    pub search_round: Option<u32>,
    /// Whether the trajectory's frequency is above pi/T (not a column: the
    /// run counts these cases for its summary).
    pub undersampled: bool,
}

/// The row's case has ideal actuators (torque sources: no motor).
fn is_ideal(row: &HashMap<&'static str, &Value>) -> bool {
    matches!(row.get("actuator"), Some(Value::Text(a)) if a == "ideal")
}

/// Column layout for studies of up to `joints` joints.
pub struct Results {
    pub joints: usize,
    /// The catalogue's extra columns, `motor_<column>_jN`, written last.
    pub catalog_columns: Vec<CatalogColumn>,
    schema: Arc<Schema>,
}

/// An extra column of the study's motor catalogues (price, mass, part
/// number), carried into the results per joint as `{stem}_jN`.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogColumn {
    /// The catalogue's header (lower case, without its unit).
    pub header: String,
    /// `motor_` and the header in snake case.
    pub stem: String,
    /// From the header's brackets; "-" when none.
    pub unit: String,
    /// Every value in every catalogue that has the column is a number (or
    /// empty): the column is float64; otherwise text.
    pub numeric: bool,
}

impl CatalogColumn {
    /// The extra columns of `catalogs`, in order of first appearance, each
    /// results column once: headers of two catalogues that make one stem
    /// (`part number`, `Part-Number`) are one column (a column numeric in
    /// one catalogue and text in another is text). A catalogue's own
    /// headers make distinct stems: it is refused otherwise.
    pub fn of<'c>(
        catalogs: impl IntoIterator<Item = &'c crate::robots::catalog::Catalog>,
    ) -> Vec<CatalogColumn> {
        let mut out: Vec<CatalogColumn> = Vec::new();
        for cat in catalogs {
            for (k, header) in cat.extra_columns.iter().enumerate() {
                let numeric = cat.motors.iter().all(|m| {
                    m.extra[k].trim().is_empty() || m.extra[k].trim().parse::<f64>().is_ok()
                });
                let unit = match cat.extra_units[k].as_str() {
                    "" => "-".to_string(),
                    u => u.to_string(),
                };
                let stem = crate::robots::catalog::Catalog::extra_column_stem(header);
                match out.iter_mut().find(|c| c.stem == stem) {
                    Some(c) => {
                        c.numeric &= numeric;
                        if c.unit == "-" {
                            c.unit = unit;
                        }
                    }
                    None => out.push(CatalogColumn {
                        header: header.clone(),
                        stem,
                        unit,
                        numeric,
                    }),
                }
            }
        }
        out
    }
}

fn param_columns(joints: usize) -> Vec<(String, DataType, &'static str, usize)> {
    // (column, type, unit, index into PARAMS)
    let mut out = Vec::new();
    for (i, p) in PARAMS.iter().enumerate() {
        let stem = p.column();
        match p.kind {
            Kind::Float => out.push((stem, DataType::Float64, p.unit, i)),
            Kind::Int => out.push((stem, DataType::Int64, p.unit, i)),
            Kind::Bool => out.push((stem, DataType::Boolean, p.unit, i)),
            Kind::Choice(_) | Kind::Robot(_) | Kind::Link | Kind::Catalog | Kind::MotorModel => out
                .push((
                    stem,
                    DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                    p.unit,
                    i,
                )),
            Kind::PerJoint => {
                for j in 1..=joints {
                    out.push((format!("{stem}_j{j}"), DataType::Float64, p.unit, i));
                }
            }
        }
    }
    out
}

impl Results {
    /// The layout without catalogue columns.
    pub fn new(joints: usize) -> Self {
        Self::with_catalog_columns(joints, Vec::new())
    }

    /// The layout with `catalog_columns` after the fixed columns.
    pub fn with_catalog_columns(joints: usize, catalog_columns: Vec<CatalogColumn>) -> Self {
        let mut fields = vec![with_unit(
            Field::new("case_id", DataType::UInt64, false),
            "-",
        )];
        for (name, ty, unit, _) in param_columns(joints) {
            fields.push(with_unit(Field::new(name, ty, true), unit));
        }
        for (name, unit) in [
            ("msqerr1", "rad^2"),
            ("msqerr2", "(rad/s)^2"),
            ("max_position_error", "rad"),
        ] {
            fields.push(with_unit(Field::new(name, DataType::Float64, true), unit));
        }
        for (name, unit) in [("final_tip_error", "m"), ("final_position_error", "rad")] {
            fields.push(with_unit(Field::new(name, DataType::Float64, true), unit));
        }
        for (stem, unit) in JOINT_METRICS {
            for j in 1..=joints {
                fields.push(with_unit(
                    Field::new(format!("{stem}_j{j}"), DataType::Float64, true),
                    unit,
                ));
            }
        }
        fields.push(with_unit(
            Field::new("saturated_periods", DataType::UInt32, false),
            "periods",
        ));
        fields.push(with_unit(
            Field::new("prediction_amplification", DataType::Float64, true),
            "-",
        ));
        fields.push(with_unit(
            Field::new(
                "status",
                DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                false,
            ),
            "-",
        ));
        fields.push(with_unit(Field::new("message", DataType::Utf8, true), "-"));
        fields.push(with_unit(
            Field::new("wall_time_us", DataType::UInt64, false),
            "us",
        ));
        fields.push(with_unit(
            Field::new("search_round", DataType::UInt32, true),
            "-",
        ));
        fields.push(with_unit(
            Field::new(
                ROBOT_FILE,
                DataType::Dictionary(Box::new(DataType::Int32), Box::new(DataType::Utf8)),
                true,
            ),
            "-",
        ));
        for c in &catalog_columns {
            let ty = if c.numeric {
                DataType::Float64
            } else {
                DataType::Utf8
            };
            for j in 1..=joints {
                fields.push(with_unit(
                    Field::new(format!("{}_j{j}", c.stem), ty.clone(), true),
                    &c.unit,
                ));
            }
        }
        let units: std::collections::BTreeMap<&str, &str> = fields
            .iter()
            .map(|f| (f.name().as_str(), f.metadata()["unit"].as_str()))
            .collect();
        let metadata = HashMap::from([
            (
                "armsweep.units".to_string(),
                serde_json::to_string(&units).unwrap(),
            ),
            (
                "armsweep.schema_version".to_string(),
                SCHEMA_VERSION.to_string(),
            ),
            (
                "armsweep.version".to_string(),
                env!("CARGO_PKG_VERSION").to_string(),
            ),
        ]);
        debug_assert_eq!(
            duplicate_name(fields.iter().map(|f| f.name().as_str())),
            None,
            "a results column is named twice"
        );
        Results {
            joints,
            catalog_columns,
            schema: Arc::new(Schema::new_with_metadata(fields, metadata)),
        }
    }

    pub fn schema(&self) -> &Arc<Schema> {
        &self.schema
    }

    /// `(column, unit)` for every column, in order.
    pub fn units(&self) -> Vec<(String, String)> {
        self.schema
            .fields()
            .iter()
            .map(|f| {
                (
                    f.name().clone(),
                    f.metadata().get("unit").cloned().unwrap_or_default(),
                )
            })
            .collect()
    }

    /// The rows as one Arrow batch.
    pub fn batch<'a>(&self, rows: &'a [ResultRow]) -> RecordBatch {
        let n = self.joints;
        let mut cols: Vec<ArrayRef> = vec![Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| r.case_id),
        ))];
        let lookup: Vec<HashMap<&'static str, &'a Value>> = rows
            .iter()
            .map(|r| {
                r.values
                    .as_ref()
                    .map(|v| v.iter().map(|(k, v)| (*k, v)).collect())
                    .unwrap_or_default()
            })
            .collect();
        let mut previous = usize::MAX;
        let mut j = 0;
        for (_, ty, _, pi) in param_columns(n) {
            // j: the joint index within a per-joint group of columns.
            j = if pi == previous { j + 1 } else { 0 };
            previous = pi;
            let spec = &PARAMS[pi];
            // A motor's parameters play no part with ideal actuators: null.
            let motor = spec.name.starts_with("motor.") || spec.name.starts_with("plant.motor.");
            let get = |row: &HashMap<&'static str, &'a Value>| -> Option<&'a Value> {
                if motor && is_ideal(row) {
                    return None;
                }
                row.get(spec.name).copied()
            };
            let col: ArrayRef = match (&ty, spec.kind) {
                (_, Kind::PerJoint) => Arc::new(Float64Array::from_iter(lookup.iter().map(|r| {
                    match get(r) {
                        // NaN stands for a value a joint lacks (a catalogue
                        // row's empty rating): null.
                        Some(Value::List(v)) => v.get(j).copied().filter(|x| !x.is_nan()),
                        Some(Value::Float(x)) => Some(*x),
                        _ => None,
                    }
                }))),
                (DataType::Float64, _) => {
                    Arc::new(Float64Array::from_iter(lookup.iter().map(|r| {
                        match get(r) {
                            Some(Value::Float(x)) => Some(*x),
                            _ => None,
                        }
                    })))
                }
                (DataType::Int64, _) => {
                    Arc::new(Int64Array::from_iter(lookup.iter().map(|r| match get(r) {
                        Some(Value::Int(x)) => Some(*x),
                        _ => None,
                    })))
                }
                (DataType::Boolean, _) => {
                    Arc::new(BooleanArray::from_iter(lookup.iter().map(|r| {
                        match get(r) {
                            Some(Value::Bool(x)) => Some(*x),
                            _ => None,
                        }
                    })))
                }
                _ => Arc::new(
                    lookup
                        .iter()
                        .map(|r| match get(r) {
                            Some(Value::Text(s)) => Some(s.as_str()),
                            _ => None,
                        })
                        .collect::<DictionaryArray<Int32Type>>(),
                ),
            };
            cols.push(col);
        }
        // A figure that does not exist is null, never NaN: the errors of a
        // case that did not finish, per-joint figures it lacks.
        let ok = |r: &ResultRow| r.outcome.status == armsweep_core::Status::Ok;
        let figure = |g: fn(&CaseOutcome) -> f64| -> ArrayRef {
            Arc::new(Float64Array::from_iter(
                rows.iter()
                    .map(|r| Some(g(&r.outcome)).filter(|x| ok(r) && !x.is_nan())),
            ))
        };
        cols.push(figure(|o| o.msqerr1));
        cols.push(figure(|o| o.msqerr2));
        cols.push(figure(|o| o.max_position_error));
        let optional = |g: fn(&CaseOutcome) -> Option<f64>| -> ArrayRef {
            Arc::new(Float64Array::from_iter(
                rows.iter().map(|r| g(&r.outcome).filter(|x| !x.is_nan())),
            ))
        };
        cols.push(optional(|o| o.final_tip_error));
        cols.push(optional(|o| o.final_position_error));
        // The peak command is a voltage with DC motors and a torque with
        // ideal actuators: one column each, null in the other's rows.
        type PerJoint = fn(&CaseOutcome) -> &Vec<f64>;
        let command: PerJoint = |o| &o.peak_command;
        let per: [(PerJoint, Option<bool>); 7] = [
            (command, Some(false)),
            (command, Some(true)),
            (|o| &o.bandwidth_no_load, Some(false)),
            (|o| &o.bandwidth_loaded, Some(false)),
            (|o| &o.bandwidth_electrical, Some(false)),
            (|o| &o.rms_current, None),
            (|o| &o.peak_current, None),
        ];
        for (g, only_ideal) in per {
            for j in 0..n {
                cols.push(Arc::new(Float64Array::from_iter(
                    rows.iter().zip(&lookup).map(|(r, row)| {
                        if only_ideal.is_some_and(|want| is_ideal(row) != want) {
                            return None;
                        }
                        // Not finite: Ra/La without inductance, a diverged
                        // case's command; neither is a figure.
                        g(&r.outcome).get(j).copied().filter(|x| x.is_finite())
                    }),
                )));
            }
        }
        // The rms current over the cycle (trajectory.cycle_time; the
        // simulated rms when the cycle is the simulated time).
        let cycle: Vec<Vec<f64>> = rows
            .iter()
            .zip(&lookup)
            .map(|(r, row)| {
                let times = crate::params::CycleTimes::of(|k| row.get(k).copied());
                crate::params::rms_current_cycle(&r.outcome, times)
            })
            .collect();
        for j in 0..n {
            cols.push(Arc::new(Float64Array::from_iter(
                cycle
                    .iter()
                    .map(|c| c.get(j).copied().filter(|x| x.is_finite())),
            )));
        }
        // The currents against the motors' ratings: null without a rating
        // (or a current: ideal actuators); the thermal one over the cycle.
        let rating =
            |row: &HashMap<&'static str, &'a Value>, key: &str, j: usize| match row.get(key) {
                Some(Value::List(v)) => v.get(j).copied().filter(|x| !x.is_nan()),
                _ => None,
            };
        let peak: Vec<&Vec<f64>> = rows.iter().map(|r| &r.outcome.peak_current).collect();
        let cycle: Vec<&Vec<f64>> = cycle.iter().collect();
        for (current, key) in [(&cycle, "motor.i_cont"), (&peak, "motor.i_peak")] {
            for j in 0..n {
                cols.push(Arc::new(Float64Array::from_iter(
                    current
                        .iter()
                        .zip(&lookup)
                        .map(|(c, row)| Some(c.get(j)? / rating(row, key, j)?)),
                )));
            }
        }
        // The motion against the joints' limits: null where a joint has
        // none (every joint of a built-in arm) or the case is not ok.
        let limits: [PerJoint; 2] = [|o| &o.position_limit_ratio, |o| &o.velocity_limit_ratio];
        for g in limits {
            for j in 0..n {
                cols.push(Arc::new(Float64Array::from_iter(rows.iter().map(|r| {
                    g(&r.outcome).get(j).copied().filter(|x| x.is_finite())
                }))));
            }
        }
        cols.push(Arc::new(UInt32Array::from_iter_values(
            rows.iter().map(|r| r.outcome.saturated_periods),
        )));
        cols.push(optional(|o| o.prediction_amplification));
        cols.push(Arc::new(
            rows.iter()
                .map(|r| r.outcome.status.as_str())
                .collect::<DictionaryArray<Int32Type>>(),
        ));
        cols.push(Arc::new(StringArray::from_iter(rows.iter().map(|r| {
            Some(r.outcome.message.as_str()).filter(|m| !m.is_empty())
        }))));
        cols.push(Arc::new(UInt64Array::from_iter_values(
            rows.iter().map(|r| r.wall_time_us),
        )));
        cols.push(Arc::new(UInt32Array::from_iter(
            rows.iter().map(|r| r.search_round),
        )));
        cols.push(Arc::new(
            lookup
                .iter()
                .map(|r| match r.get(ROBOT_FILE) {
                    Some(Value::Text(p)) => Some(p.as_str()),
                    _ => None,
                })
                .collect::<DictionaryArray<Int32Type>>(),
        ));
        if !self.catalog_columns.is_empty() {
            self.push_catalog_columns(&lookup, &mut cols);
        }
        RecordBatch::try_new(self.schema.clone(), cols).expect("columns match the schema")
    }

    /// The catalogue columns of `rows`: each joint's motor's value, null
    /// where the case names no catalogue motor, the joint does not exist, or
    /// the catalogue lacks the column or leaves it empty.
    fn push_catalog_columns(
        &self,
        lookup: &[HashMap<&'static str, &Value>],
        cols: &mut Vec<ArrayRef>,
    ) {
        use crate::robots::catalog::{cached, Catalog};
        let mut catalogs: HashMap<&str, Option<Arc<Catalog>>> = HashMap::new();
        // Per row: the catalogue and each joint's motor row index.
        let motors: Vec<Option<(&str, Vec<usize>)>> = lookup
            .iter()
            .map(|row| {
                let (Some(Value::Text(path)), Some(Value::Text(model))) =
                    (row.get("motor.catalog"), row.get("motor.model"))
                else {
                    return None;
                };
                let joints = match row.get("motor.ra") {
                    Some(Value::List(v)) => v.len(),
                    _ => 1,
                };
                let cat = catalogs
                    .entry(path.as_str())
                    .or_insert_with(|| cached(Path::new(path)).ok())
                    .as_ref()?;
                let names: Vec<&str> = model.split(',').collect();
                let index = (0..joints)
                    .map(|j| {
                        let name = names[if names.len() == 1 {
                            0
                        } else {
                            j.min(names.len() - 1)
                        }];
                        cat.position(name)
                    })
                    .collect::<Option<Vec<usize>>>()?;
                Some((path.as_str(), index))
            })
            .collect();
        for c in &self.catalog_columns {
            // Per catalogue, its column of this stem, if it has one.
            let column: HashMap<&str, usize> = catalogs
                .iter()
                .filter_map(|(path, cat)| {
                    let cat = cat.as_ref()?;
                    let k = cat
                        .extra_columns
                        .iter()
                        .position(|h| Catalog::extra_column_stem(h) == c.stem)?;
                    Some((*path, k))
                })
                .collect();
            for j in 0..self.joints {
                let value = |m: &Option<(&str, Vec<usize>)>| -> Option<String> {
                    let (path, index) = m.as_ref()?;
                    let cat = catalogs.get(path)?.as_ref()?;
                    let k = *column.get(path)?;
                    let v = cat.motors[*index.get(j)?].extra[k].trim();
                    (!v.is_empty()).then(|| v.to_string())
                };
                let col: ArrayRef = if c.numeric {
                    Arc::new(Float64Array::from_iter(
                        motors.iter().map(|m| value(m)?.parse::<f64>().ok()),
                    ))
                } else {
                    Arc::new(StringArray::from_iter(motors.iter().map(value)))
                };
                cols.push(col);
            }
        }
    }

    /// Writes `rows` to `path` as one zstd Parquet part with statistics,
    /// its identity and checksum ([`super::part`]), atomically. Units and
    /// versions travel in the schema's metadata.
    pub fn write_part(
        &self,
        path: &Path,
        rows: &[ResultRow],
        identity: &super::part::PartIdentity,
    ) -> Result<(), WriteError> {
        super::part::write_part(path, &self.batch(rows), identity)
    }
}

/// The first name two of `fields` share: Parquet readers (polars, pandas,
/// pyarrow) refuse a file that has one.
fn duplicate_name<'f>(names: impl IntoIterator<Item = &'f str>) -> Option<&'f str> {
    let mut seen = std::collections::HashSet::new();
    names.into_iter().find(|name| !seen.insert(*name))
}

fn with_unit(f: Field, unit: &str) -> Field {
    f.with_metadata(HashMap::from([("unit".to_string(), unit.to_string())]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robots::catalog::parse;

    const HEAD: &str = "name,ra,la,ki,kb,jm";

    fn names(r: &Results) -> impl Iterator<Item = &str> {
        r.schema().fields().iter().map(|f| f.name().as_str())
    }
    const ROW: &str = "A,1,0,0.1,0.1,1e-5";

    #[test]
    fn no_layout_names_a_column_twice() {
        for joints in 1..=armsweep_core::dynamics::MAX_DOF {
            let r = Results::new(joints);
            assert_eq!(duplicate_name(names(&r)), None, "{joints} joints");
        }
        assert_eq!(duplicate_name(["a", "b", "a"]), Some("a"));
    }

    #[test]
    fn a_catalogue_column_cannot_take_a_column_armsweep_writes() {
        // Every `motor_*` column of the fixed layout, as a catalogue's extra
        // header ("ra." is not the known `ra`, and makes `motor_ra`).
        let fixed = Results::new(2);
        let mut stems: Vec<String> = fixed
            .schema()
            .fields()
            .iter()
            .filter_map(|f| f.name().strip_prefix("motor_"))
            .map(|n| n.strip_suffix("_j1").or(n.strip_suffix("_j2")).unwrap_or(n))
            .map(str::to_string)
            .collect();
        stems.dedup();
        assert!(stems.len() > 5, "{stems:?}");
        for stem in stems {
            let text = format!("{HEAD},{stem}.\n{ROW},1\n");
            let e = parse(&text, "m.csv").unwrap_err().to_string();
            assert!(e.contains("armsweep writes itself"), "{stem}: {e}");
        }
    }

    #[test]
    fn headers_that_normalise_alike_are_one_column() {
        let text = format!("{HEAD},a b,a-b\n{ROW},1,2\n");
        let e = parse(&text, "m.csv").unwrap_err().to_string();
        assert!(
            e.starts_with("m.csv:1: columns 7 `a b` and 8 `a-b` would both be the results column `motor_a_b_jN`"),
            "{e}"
        );
        // Across two catalogues: one column, numeric only if both are.
        let one = parse(&format!("{HEAD},Part Number\n{ROW},12\n"), "1.csv").unwrap();
        let two = parse(&format!("{HEAD},part-number\n{ROW},X-1\n"), "2.csv").unwrap();
        let columns = CatalogColumn::of([&one, &two]);
        assert_eq!(columns.len(), 1, "{columns:?}");
        assert_eq!(
            (columns[0].stem.as_str(), columns[0].numeric),
            ("motor_part_number", false)
        );
        let layout = Results::with_catalog_columns(3, columns);
        assert_eq!(duplicate_name(names(&layout)), None);
    }
}
