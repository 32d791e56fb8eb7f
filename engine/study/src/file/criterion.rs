//! Whether one case passes a matching criterion, and if not why: the one
//! rule `armsweep match` applies to every case of a cell and a `[search]`
//! applies to every case it evaluates, so that a search's bisection and the
//! bands `match` reads off its results agree case for case.
//!
//! A case passes when its status is ok, it never saturated (unless
//! saturation is allowed), every requirement holds, and its metric is at
//! most the threshold. A failing case is blamed, in this order of
//! precedence, on: error, diverged, saturation, the first requirement it
//! fails, the metric.

use super::requirement::{CellValue, Requirement, RequirementError};

/// The outcome of one case (or of a cell: its worst case's).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Outcome {
    Pass,
    /// Ok and unsaturated, the metric above the threshold.
    Metric,
    /// Fails requirement `k` (0-based, in the order given), the first it
    /// fails; not saturated.
    Requirement(u8),
    /// Saturated (and saturation is not allowed).
    Saturation,
    Diverged,
    /// Ended in error (or a status that is not ok or diverged).
    Error,
}

impl Outcome {
    pub fn as_str(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Metric => "metric",
            Outcome::Requirement(_) => "requirement",
            Outcome::Saturation => "saturation",
            Outcome::Diverged => "diverged",
            Outcome::Error => "error",
        }
    }

    /// The reason in words: [`Outcome::as_str`], a requirement as
    /// `require EXPR` (its text from `require`).
    pub fn describe(self, require: &[Requirement]) -> String {
        match self {
            Outcome::Requirement(k) => match require.get(k as usize) {
                Some(r) => format!("require {}", r.text),
                None => "requirement".into(),
            },
            o => o.as_str().to_string(),
        }
    }

    /// The character of a printed cell strip: `#` pass, `.` metric, `s`
    /// saturation, `d` diverged, `e` error, `1`..`9` a requirement (`r`
    /// past the ninth).
    pub fn symbol(self) -> char {
        match self {
            Outcome::Pass => '#',
            Outcome::Metric => '.',
            Outcome::Requirement(k) if k < 9 => char::from(b'1' + k),
            Outcome::Requirement(_) => 'r',
            Outcome::Saturation => 's',
            Outcome::Diverged => 'd',
            Outcome::Error => 'e',
        }
    }
}

/// What a passing case meets.
#[derive(Clone, Debug)]
pub struct Criterion {
    /// The metric's results column (e.g. `msqerr1`).
    pub metric: String,
    /// The largest acceptable metric.
    pub threshold: f64,
    /// Saturated periods do not fail a case.
    pub allow_saturation: bool,
    /// Conditions every passing case also meets, in order.
    pub require: Vec<Requirement>,
}

/// One case's values, as [`Criterion::classify`] reads them.
pub struct CaseValues<'a, 'v> {
    /// The `status` column (`None` when null).
    pub status: Option<&'a str>,
    /// The metric (`None` when null).
    pub metric: Option<f64>,
    /// `saturated_periods` (NaN or `None` when unknown: counts as unsaturated).
    pub saturated: Option<f64>,
    /// Any column by name, for the requirements.
    pub value: &'a dyn Fn(&str) -> CellValue<'v>,
}

/// The one pass rule, which `match`, a `[search]` and `best` all apply to
/// a case: `status` (None when null), `saturated` (`saturated_periods`,
/// None or NaN when unknown: counted as unsaturated), `metric` (the value,
/// `None` when null, and the largest acceptable; None when no metric is
/// asked), `require` evaluated on the case's `value`s.
///
/// - not ok: [`Outcome::Diverged`] for `diverged`, else [`Outcome::Error`];
/// - ok but the metric is not a finite number (null, NaN, infinite): it
///   cannot be shown to pass, [`Outcome::Error`];
/// - saturated and saturation not allowed: [`Outcome::Saturation`];
/// - the first requirement that does not hold (a null fails it):
///   [`Outcome::Requirement`];
/// - the metric above the threshold: [`Outcome::Metric`]; else
///   [`Outcome::Pass`].
///
/// An error only when a requirement cannot be evaluated on the case's
/// values (a type error).
pub fn judge<'v>(
    status: Option<&str>,
    saturated: Option<f64>,
    allow_saturation: bool,
    metric: Option<(Option<f64>, f64)>,
    require: &[Requirement],
    value: &dyn Fn(&str) -> CellValue<'v>,
) -> Result<Outcome, RequirementError> {
    match status {
        Some("ok") => {}
        Some("diverged") => return Ok(Outcome::Diverged),
        _ => return Ok(Outcome::Error),
    }
    if metric.is_some_and(|(m, _)| !m.is_some_and(f64::is_finite)) {
        return Ok(Outcome::Error);
    }
    if !allow_saturation && saturated.is_some_and(|s| s > 0.0) {
        return Ok(Outcome::Saturation);
    }
    for (k, r) in require.iter().enumerate() {
        if !r.holds(value)? {
            return Ok(Outcome::Requirement(k.min(u8::MAX as usize) as u8));
        }
    }
    Ok(match metric {
        Some((Some(m), threshold)) if m > threshold => Outcome::Metric,
        _ => Outcome::Pass,
    })
}

impl Criterion {
    /// The case's outcome by [`judge`].
    pub fn classify(&self, case: &CaseValues) -> Result<Outcome, RequirementError> {
        judge(
            case.status,
            case.saturated,
            self.allow_saturation,
            Some((case.metric, self.threshold)),
            &self.require,
            case.value,
        )
    }

    /// The results columns the criterion reads besides `status` and
    /// `saturated_periods`: the metric, then every requirement's.
    pub fn columns(&self) -> Vec<String> {
        let mut out = vec![self.metric.clone()];
        for r in &self.require {
            for c in r.read_columns() {
                if !out.iter().any(|o| o == c) {
                    out.push(c.to_string());
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_is_error_diverged_saturation_requirement_metric() {
        let columns = vec!["peak_voltage_j1".to_string()];
        let c = Criterion {
            metric: "msqerr1".into(),
            threshold: 1e-4,
            allow_saturation: false,
            require: vec![Requirement::parse("peak_voltage_j1 <= 40", &columns).unwrap()],
        };
        let case = |status: Option<&'static str>, metric: f64, sat: f64, peak: f64| {
            let value = move |_: &str| CellValue::Num(peak);
            let v = CaseValues {
                status,
                metric: Some(metric),
                saturated: Some(sat),
                value: &value,
            };
            c.classify(&v).unwrap()
        };
        assert_eq!(case(Some("ok"), 1e-5, 0.0, 10.0), Outcome::Pass);
        assert_eq!(case(Some("ok"), 1e-3, 0.0, 10.0), Outcome::Metric);
        assert_eq!(case(Some("ok"), 1e-3, 0.0, 50.0), Outcome::Requirement(0));
        assert_eq!(case(Some("ok"), 1e-3, 2.0, 50.0), Outcome::Saturation);
        assert_eq!(
            case(Some("diverged"), f64::NAN, 0.0, 10.0),
            Outcome::Diverged
        );
        assert_eq!(case(Some("error"), f64::NAN, 0.0, 10.0), Outcome::Error);
        // An ok case without a metric cannot be shown to pass.
        assert_eq!(case(Some("ok"), f64::NAN, 0.0, 10.0), Outcome::Error);
        assert_eq!(case(None, 1e-5, 0.0, 10.0), Outcome::Error);
        // Nor one whose metric is null.
        let value = |_: &str| CellValue::Null;
        let null_metric = CaseValues {
            status: Some("ok"),
            metric: None,
            saturated: Some(0.0),
            value: &value,
        };
        assert_eq!(c.classify(&null_metric).unwrap(), Outcome::Error);
        assert!(
            Outcome::Error > Outcome::Diverged && Outcome::Saturation > Outcome::Requirement(3)
        );
        assert_eq!(
            Outcome::Requirement(0).describe(&c.require),
            "require peak_voltage_j1 <= 40"
        );
    }

    /// The one rule over every combination of status, saturation (and
    /// whether it is allowed), metric (finite below/above the threshold,
    /// NaN, null, infinite, none asked) and requirement (true, false, null),
    /// against the rule written out once more as a table.
    #[test]
    fn one_rule_for_every_combination() {
        let columns = vec!["x".to_string()];
        let require = vec![Requirement::parse("x <= 1", &columns).unwrap()];
        let statuses = [
            Some("ok"),
            Some("diverged"),
            Some("error"),
            Some("other"),
            None,
        ];
        let saturations = [Some(0.0), Some(3.0), Some(f64::NAN), None];
        let metrics = [
            Some(1e-5),
            Some(1e-3),
            Some(f64::NAN),
            Some(f64::INFINITY),
            None,
        ];
        // x = 0.5 holds, 2 fails, NaN is a null.
        let requirements = [Some(0.5), Some(2.0), None];
        let mut seen = std::collections::BTreeSet::new();
        for status in statuses {
            for saturated in saturations {
                for allow in [false, true] {
                    for metric in metrics {
                        for x in requirements {
                            let value = move |_: &str| CellValue::Num(x.unwrap_or(f64::NAN));
                            let got = judge(
                                status,
                                saturated,
                                allow,
                                metric.map(|m| (Some(m), 1e-4)),
                                &require,
                                &value,
                            )
                            .unwrap();
                            let expected = if status == Some("diverged") {
                                Outcome::Diverged
                            } else if status != Some("ok") || metric.is_some_and(|m| !m.is_finite())
                            {
                                Outcome::Error
                            } else if !allow && saturated == Some(3.0) {
                                Outcome::Saturation
                            } else if x != Some(0.5) {
                                Outcome::Requirement(0)
                            } else if metric == Some(1e-3) {
                                Outcome::Metric
                            } else {
                                Outcome::Pass
                            };
                            assert_eq!(
                                got, expected,
                                "{status:?} {saturated:?} allow={allow} {metric:?} {x:?}"
                            );
                            seen.insert(got);
                            // match's and a search's classify is the same rule.
                            if let Some(m) = metric {
                                let c = Criterion {
                                    metric: "m".into(),
                                    threshold: 1e-4,
                                    allow_saturation: allow,
                                    require: require.clone(),
                                };
                                let v = CaseValues {
                                    status,
                                    metric: Some(m),
                                    saturated,
                                    value: &value,
                                };
                                assert_eq!(c.classify(&v).unwrap(), got);
                            }
                        }
                    }
                }
            }
        }
        assert_eq!(seen.len(), 6, "every outcome is reached: {seen:?}");
    }
}
