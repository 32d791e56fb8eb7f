//! Streaming expansion: `case_id` → the case's settings, without ever
//! materialising the product. Filters and derived parameters are applied per case.

use evalexpr::{ContextWithMutableVariables, DefaultNumericTypes, HashMapContext, Value as EValue};

use super::sampling::stream;
use super::{CaseError, SampleMethod, Study};
use crate::params::{check, find, setting_or_plain_default, Settings, Value};

/// How many first cases `validate` resolves in full.
const VALIDATE_FIRST: u64 = 2000;

impl Study {
    /// The size of each dimension of the product, slowest first.
    fn radices(&self) -> Vec<u64> {
        let mut r: Vec<u64> = self.grid.iter().map(|a| a.values.len() as u64).collect();
        r.extend(
            self.zips
                .iter()
                .map(|g| g.first().map_or(1, |a| a.values.len() as u64)),
        );
        if let Some(s) = &self.sample {
            r.push(s.count);
        }
        if let Some(s) = &self.search {
            r.push(s.grid.points().unwrap_or(u64::MAX));
        }
        r
    }

    /// Cells of the grid and zip axes: every combination of their values
    /// (a search's supply and a sample's index are not counted).
    pub fn cells(&self) -> u64 {
        let n = self.grid.len() + self.zips.len();
        self.radices()[..n]
            .iter()
            .fold(1u64, |acc, r| acc.saturating_mul(*r))
    }

    /// A search's case id of fine point `j` in `cell`: `cell · P + j`, `P`
    /// the points of the supply's fine grid (docs/paper.md, "Band search").
    pub fn search_case_id(&self, cell: u64, j: u64) -> u64 {
        let points = self
            .search
            .as_ref()
            .and_then(|s| s.grid.points())
            .unwrap_or(1);
        cell * points + j
    }

    /// The coarse round of a search for the cells `owns` keeps, ascending
    /// (empty without `[search]`).
    pub fn search_coarse_round(&self, owns: impl Fn(u64) -> bool) -> Vec<u64> {
        self.search_coarse_cases(owns).collect()
    }

    /// The case ids of [`search_coarse_round`](Self::search_coarse_round)
    /// one by one, in constant memory (a raised `max_cases` lets the round
    /// outgrow memory).
    pub fn search_coarse_cases<'a>(
        &'a self,
        owns: impl Fn(u64) -> bool + 'a,
    ) -> impl Iterator<Item = u64> + 'a {
        let (initial, levels) = self
            .search
            .as_ref()
            .map_or((0, 0), |s| (s.grid.initial, s.grid.levels));
        let cells = if initial == 0 { 0 } else { self.cells() };
        (0..cells)
            .filter(move |c| owns(*c))
            .flat_map(move |c| (0..initial).map(move |k| self.search_case_id(c, k << levels)))
    }

    /// Cases in the full product (before `where`); `None` on overflow.
    pub fn total(&self) -> Option<u64> {
        self.radices()
            .into_iter()
            .try_fold(1u64, |acc, r| acc.checked_mul(r))
    }

    /// The case's settings, or `None` if a `where` filter drops it.
    pub fn case(&self, id: u64) -> Result<Option<Settings>, CaseError> {
        let mut settings = self.base.clone();
        let radices = self.radices();
        let mut digits = vec![0u64; radices.len()];
        let mut rest = id;
        for (d, r) in digits.iter_mut().zip(&radices).rev() {
            *d = rest % r;
            rest /= r;
        }
        let mut d = digits.into_iter();
        for axis in &self.grid {
            let i = d.next().unwrap() as usize;
            settings.insert(axis.spec.name, axis.values[i].clone());
        }
        for group in &self.zips {
            let i = d.next().unwrap() as usize;
            for axis in group {
                settings.insert(axis.spec.name, axis.values[i].clone());
            }
        }
        if let Some(s) = &self.search {
            let j = d.next().unwrap();
            settings.insert(s.supply.name, Value::Float(s.grid.value(j)));
        }
        if let Some(s) = &self.sample {
            let i = d.next().unwrap();
            for (dim, p) in s.params.iter().enumerate() {
                let u = match s.method {
                    SampleMethod::LatinHypercube => s.lhs[dim][i as usize],
                    SampleMethod::Random => stream(self.seed, dim as u64, i).unit(),
                };
                let x = if p.log {
                    p.min * (p.max / p.min).powf(u)
                } else {
                    p.min + (p.max - p.min) * u
                };
                settings.insert(p.spec.name, Value::Float(x));
            }
        }
        if self.derive.is_empty() && self.filters.is_empty() {
            return Ok(Some(settings));
        }
        let mut ctx = context(&settings);
        for dv in &self.derive {
            let v = dv
                .tree
                .eval_with_context(&ctx)
                .map_err(|e| CaseError::DeriveFailed {
                    name: dv.spec.name,
                    expression: dv.expression.clone(),
                    cause: super::load::explain(&e),
                })?;
            let value = match v {
                EValue::Float(f) => Value::Float(f),
                EValue::Int(i) => Value::Int(i),
                EValue::Boolean(b) => Value::Bool(b),
                EValue::String(s) => Value::Text(s),
                other => {
                    return Err(CaseError::DeriveNotAValue {
                        name: dv.spec.name,
                        expression: dv.expression.clone(),
                        got: shown_value(&other),
                    })
                }
            };
            let value = check(dv.spec, value).map_err(|source| CaseError::DeriveBadValue {
                expression: dv.expression.clone(),
                source,
            })?;
            set(&mut ctx, dv.spec.name, &value);
            settings.insert(dv.spec.name, value);
        }
        for f in &self.filters {
            match f.tree.eval_with_context(&ctx) {
                Ok(EValue::Boolean(true)) => {}
                Ok(EValue::Boolean(false)) => return Ok(None),
                Ok(other) => {
                    return Err(CaseError::FilterNotBool {
                        expression: f.expression.clone(),
                        got: shown_value(&other),
                    })
                }
                Err(e) => {
                    return Err(CaseError::FilterFailed {
                        expression: f.expression.clone(),
                        cause: super::load::explain(&e),
                    })
                }
            }
        }
        Ok(Some(settings))
    }
}

/// An expression's value as a message shows it (a float as
/// [`crate::names::shown`] does: `1e300`, not 301 digits).
fn shown_value(v: &EValue) -> String {
    match v {
        EValue::Float(f) => crate::names::shown(*f),
        other => other.to_string(),
    }
}

fn set(ctx: &mut HashMapContext<DefaultNumericTypes>, name: &str, v: &Value) {
    let ev = match v {
        Value::Float(f) => EValue::Float(*f),
        Value::Int(i) => EValue::Int(*i),
        Value::Bool(b) => EValue::Boolean(*b),
        Value::Text(s) => EValue::String(s.clone()),
        Value::List(_) => return, // per-joint lists are not usable in expressions
    };
    ctx.set_value(name.to_string(), ev)
        .expect("plain variables");
}

/// Expression variables: explicit settings, else literal table defaults;
/// a per-joint parameter's values also as `NAME_j*` (one value for every
/// joint counts once); the language's functions (docs/expressions.md).
fn context(settings: &Settings) -> HashMapContext<DefaultNumericTypes> {
    let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
    super::expression::add_functions(&mut ctx);
    for spec in crate::params::PARAMS {
        if let Some(v) = setting_or_plain_default(settings, spec) {
            set(&mut ctx, spec.name, &v);
            if matches!(spec.kind, crate::params::Kind::PerJoint) {
                let each = match &v {
                    Value::List(l) => l.iter().map(|x| EValue::Float(*x)).collect(),
                    Value::Float(x) => vec![EValue::Float(*x)],
                    Value::Int(i) => vec![EValue::Int(*i)],
                    _ => continue,
                };
                ctx.set_value(
                    format!("{}{}", spec.name, super::expression::STAR_SUFFIX),
                    EValue::Tuple(each),
                )
                .expect("plain variables");
            }
        }
    }
    ctx
}

/// A study that fails [`validate`]: the parameter to blame (when one is) and
/// what is wrong; the loader turns it into a located [`super::StudyError`].
pub(super) struct Invalid {
    pub key: Option<&'static str>,
    /// The `where` or `[derive]` expression to blame, if one is.
    pub expression: Option<String>,
    pub message: String,
}

fn invalid(key: Option<&'static str>, message: String) -> Invalid {
    Invalid {
        key,
        expression: None,
        message,
    }
}

impl From<CaseError> for Invalid {
    fn from(e: CaseError) -> Self {
        let expression = match &e {
            CaseError::DeriveFailed { expression, .. }
            | CaseError::DeriveNotAValue { expression, .. }
            | CaseError::DeriveBadValue { expression, .. }
            | CaseError::FilterNotBool { expression, .. }
            | CaseError::FilterFailed { expression, .. } => expression.clone(),
        };
        Invalid {
            key: None,
            expression: Some(expression),
            message: e.to_string(),
        }
    }
}

/// Checks a study before anything runs: its size, every axis value against
/// the base, the first cases in full, and that some case survives the filters.
pub(super) fn validate(study: &Study) -> Result<(), Invalid> {
    if let Some(search) = &study.search {
        let most = study.cells().saturating_mul(search.grid.max_cases(2));
        if study.total().is_none() || most > study.max_cases {
            return Err(invalid(
                Some(search.supply.name),
                format!(
                    "the search can take {most} cases or more ({} cells × ({} coarse points + {} rounds × 2 edges)), more than max_cases = {}: shrink an axis, lower `initial`, loosen `tolerance` or raise `[study] max_cases`",
                    study.cells(),
                    search.grid.initial,
                    search.grid.rounds(),
                    study.max_cases
                ),
            ));
        }
    }
    let total = study.total().filter(|t| *t <= study.max_cases || study.search.is_some()).ok_or_else(|| {
        let size = study.total().map(|t| t.to_string()).unwrap_or_else(|| "more than 2^64".into());
        invalid(None, format!("the study has {size} cases, more than max_cases = {}: shrink an axis or raise `[study] max_cases`", study.max_cases))
    })?;
    // Each axis value on its own, the others at their first value.
    let first = study.case(0)?;
    let mut base = study.base.clone();
    for a in study.grid.iter().chain(study.zips.iter().flatten()) {
        base.insert(a.spec.name, a.values[0].clone());
    }
    // Every axis at its first value: a failure here is the key's own (a
    // base value, or an axis's first value), named at its own line.
    study
        .resolve(&base)
        .map_err(|e| invalid(find_key(&e.key), e.to_string()))?;
    for axis in study.grid.iter().chain(study.zips.iter().flatten()) {
        for v in &axis.values {
            let mut s = base.clone();
            s.insert(axis.spec.name, v.clone());
            study.resolve(&s).map_err(|e| {
                // The first values resolve: this value of this axis is to blame.
                let what = if e.key == axis.spec.name {
                    format!("on axis `{}` = {v}: {e}", axis.spec.name)
                } else {
                    format!(
                        "on axis `{}` = {v} (the other axes at their first values): {e}",
                        axis.spec.name
                    )
                };
                invalid(Some(axis.spec.name), what)
            })?;
        }
    }
    if let Some(s) = first {
        study
            .resolve(&s)
            .map_err(|e| invalid(find_key(&e.key), e.to_string()))?;
    }
    let mut survivors = 0u64;
    // A search's cases to check are its coarse round's.
    let ids: Box<dyn Iterator<Item = u64>> = if study.search.is_some() {
        Box::new(study.search_coarse_cases(|_| true))
    } else {
        Box::new(0..total)
    };
    for id in ids {
        if let Some(s) = study.case(id)? {
            if survivors < VALIDATE_FIRST {
                study
                    .resolve(&s)
                    .map_err(|e| invalid(find_key(&e.key), format!("case {id}: {e}")))?;
            }
            survivors += 1;
            if survivors >= VALIDATE_FIRST {
                break;
            }
        }
    }
    if survivors == 0 {
        return Err(invalid(
            None,
            format!("the `where` filters remove every one of the {total} cases: nothing would run"),
        ));
    }
    Ok(())
}

fn find_key(key: &str) -> Option<&'static str> {
    find(key).map(|s| s.name)
}
