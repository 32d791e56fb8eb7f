//! Requirements on a case's results: `current_ratio_rms_j1 <= 1`, in the
//! study's expression language (the one `where` and `[derive]` use), over
//! result columns instead of parameters.
//!
//! Names are result columns (`peak_voltage_j2`) or parameter names that
//! resolve to one (`motor.gear_ratio` → `motor_gear_ratio`, a per-joint
//! parameter → its `_j1` column), as `report` and `match` keys do.
//!
//! A value that does not exist (a null: no current rating, ideal
//! actuators, a case that did not finish) makes the requirement fail: a
//! requirement is met only when it can be shown to hold.

use evalexpr::{
    build_operator_tree, ContextWithMutableVariables, DefaultNumericTypes, HashMapContext, Node,
    Value as EValue,
};

use super::expression::{add_functions, prepare, rewrite_stars, star_stem, Each};

use super::load::{
    explain, is_malformed, one_expression, MAX_EXPRESSION_CHARS, MAX_EXPRESSION_DEPTH,
};
use super::report::resolve_column;
use crate::names::hint_among;

/// One value of a result column for a requirement: a null, a number (a
/// NaN counts as a null), an integer (a column stored as one), or text
/// (None for null).
#[derive(Clone, Debug, PartialEq)]
pub enum CellValue<'a> {
    Null,
    Num(f64),
    Int(i64),
    Text(Option<&'a str>),
}

impl<'a> From<crate::results::rows::Cell<'a>> for CellValue<'a> {
    /// A results cell as a requirement reads it: empty text counts as a
    /// null, a boolean as its text (`true`/`false`).
    fn from(c: crate::results::rows::Cell<'a>) -> Self {
        use crate::results::rows::Cell;
        match c {
            Cell::Null => CellValue::Null,
            Cell::Int(i) => CellValue::Int(i),
            Cell::Num(x) => CellValue::Num(x),
            Cell::Text(s) => CellValue::Text((!s.is_empty()).then_some(s)),
            Cell::Bool(b) => CellValue::Text(Some(if b { "true" } else { "false" })),
        }
    }
}

impl CellValue<'_> {
    fn is_null(&self) -> bool {
        match self {
            CellValue::Null => true,
            CellValue::Num(x) => x.is_nan(),
            CellValue::Int(_) => false,
            CellValue::Text(s) => s.is_none(),
        }
    }

    fn value(&self) -> EValue<DefaultNumericTypes> {
        match self {
            CellValue::Null => EValue::Empty,
            CellValue::Num(x) => EValue::Float(*x),
            CellValue::Int(i) => EValue::Int(*i),
            CellValue::Text(s) => EValue::String(s.unwrap_or_default().to_string()),
        }
    }
}

/// A `NAME_j*` of a requirement: its per-joint columns, joint 1 first.
#[derive(Clone, Debug)]
struct Star {
    /// The identifier in the prepared tree (`NAME_j__each`).
    var: String,
    columns: Vec<String>,
}

/// A parsed requirement, its names resolved to columns.
#[derive(Clone, Debug)]
pub struct Requirement {
    /// The text as the user wrote it.
    pub text: String,
    tree: Node<DefaultNumericTypes>,
    /// (name in the expression, the column it reads), one per distinct name.
    names: Vec<(String, String)>,
    /// Every `NAME_j*`, and the `all(…)`/`any(…)` over them.
    stars: Vec<Star>,
    each: Vec<Each>,
    /// With stars: every per-joint column of the results and its joint
    /// (1-based), from which a row's joint count is read.
    probes: Vec<(usize, String)>,
}

/// Why a requirement was refused or could not be evaluated.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("requirement `{text}`: {message}")]
pub struct RequirementError {
    pub text: String,
    pub message: String,
}

impl Requirement {
    /// Parses `text` against the results' `columns`; an unknown name is
    /// refused with the closest column.
    pub fn parse(text: &str, columns: &[String]) -> Result<Self, RequirementError> {
        let refuse = |message: String| RequirementError {
            text: text.to_string(),
            message,
        };
        let chars = text.chars().count();
        if chars > MAX_EXPRESSION_CHARS {
            return Err(refuse(format!(
                "{chars} characters, more than the {MAX_EXPRESSION_CHARS} taken"
            )));
        }
        if text.trim().is_empty() {
            return Err(refuse(
                "empty: write a condition such as `current_ratio_rms_j1 <= 1`".into(),
            ));
        }
        if let Some(c) = crate::names::text::forbidden_char(text) {
            return Err(refuse(format!(
                "it holds {}: a requirement has no control characters or invisible formatting characters",
                crate::names::text::describe(c)
            )));
        }
        let (rewritten, _) = rewrite_stars(text);
        let mut tree = build_operator_tree::<DefaultNumericTypes>(&rewritten)
            .map_err(|e| refuse(format!("cannot read it: {}", explain(&e))))?;
        one_expression(&tree).map_err(|m| {
            refuse(format!(
                "{m} (one condition per requirement: give several, or join them with &&)"
            ))
        })?;
        let mut stack = vec![(&tree, 1usize)];
        while let Some((node, depth)) = stack.pop() {
            if depth > MAX_EXPRESSION_DEPTH {
                return Err(refuse(format!(
                    "more than {MAX_EXPRESSION_DEPTH} operators deep"
                )));
            }
            stack.extend(node.children().iter().map(|c| (c, depth + 1)));
        }
        let each = prepare(&mut tree).map_err(refuse)?;
        let mut names: Vec<(String, String)> = Vec::new();
        let mut stars: Vec<Star> = Vec::new();
        let ids: Vec<String> = tree
            .iter_variable_identifiers()
            .chain(each.iter().flat_map(|e| e.tree.iter_variable_identifiers()))
            .map(str::to_string)
            .collect();
        for id in &ids {
            let id = id.as_str();
            if id.starts_with("__each_")
                || names.iter().any(|(n, _)| n == id)
                || stars.iter().any(|s| s.var == id)
            {
                continue;
            }
            if let Some(stem) = star_stem(id) {
                let snake = stem.replace('.', "_");
                let joint_columns: Vec<String> = (1..)
                    .map(|j| format!("{snake}_j{j}"))
                    .take_while(|c| columns.contains(c))
                    .collect();
                if joint_columns.is_empty() {
                    let hint = hint_among(
                        &format!("{snake}_j1"),
                        columns_of(columns).map(String::as_str),
                    );
                    return Err(refuse(format!(
                        "`{stem}_j*` names no per-joint columns: there is no `{snake}_j1` in these results{hint} (see schemas/results.md)"
                    )));
                }
                stars.push(Star {
                    var: id.to_string(),
                    columns: joint_columns,
                });
                continue;
            }
            match resolve_column(id, columns) {
                Some(c) => names.push((id.to_string(), c.to_string())),
                None => {
                    let hint =
                        hint_among(&id.replace('.', "_"), columns.iter().map(String::as_str));
                    return Err(refuse(format!(
                        "`{id}` is not a column of these results{hint} (see schemas/results.md)"
                    )));
                }
            }
        }
        let probes = if stars.is_empty() {
            Vec::new()
        } else {
            columns
                .iter()
                .filter_map(|c| Some((joint_of(c)?, c.clone())))
                .collect()
        };
        let r = Requirement {
            text: text.to_string(),
            tree,
            names,
            stars,
            each,
            probes,
        };
        // A trial with every name at 1 finds what is not a condition
        // (`peak_voltage_j1 + 1`, `x <=`) before any case is read; type
        // errors are left to the rows, where the values are real.
        match r.value(&|_| CellValue::Num(1.0)) {
            Ok(EValue::Boolean(_)) => {}
            Ok(other) => return Err(refuse(not_a_condition(&other))),
            Err(e) if is_malformed(&e) => {
                return Err(refuse(format!("cannot read it: {}", explain(&e))));
            }
            Err(_) => {}
        }
        Ok(r)
    }

    /// The columns the requirement names (a `NAME_j*` every joint's).
    pub fn columns(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(|(_, c)| c.as_str()).chain(
            self.stars
                .iter()
                .flat_map(|s| s.columns.iter().map(String::as_str)),
        )
    }

    /// The columns evaluating it reads: [`Requirement::columns`], and with
    /// a `NAME_j*` every per-joint column (a row's joint count is the last
    /// joint with a value in any of them).
    pub fn read_columns(&self) -> impl Iterator<Item = &str> {
        self.columns()
            .chain(self.probes.iter().map(|(_, c)| c.as_str()))
    }

    /// The row's joint count: the last joint any per-joint column has a
    /// value for.
    fn joints<'v>(&self, value: &dyn Fn(&str) -> CellValue<'v>) -> usize {
        self.probes
            .iter()
            .filter(|(j, _)| *j > 0)
            .filter(|(_, c)| !value(c).is_null())
            .map(|(j, _)| *j)
            .max()
            .unwrap_or(0)
    }

    /// Whether the requirement holds for one row, whose values `value`
    /// gives by column name. A null value makes it fail (`Ok(false)`); a
    /// `NAME_j*` is null when the row has no joints or a joint within its
    /// count has no value (joints beyond the row's arm are skipped).
    pub fn holds<'v>(
        &self,
        value: &dyn Fn(&str) -> CellValue<'v>,
    ) -> Result<bool, RequirementError> {
        for (_, column) in &self.names {
            if value(column).is_null() {
                return Ok(false);
            }
        }
        if !self.stars.is_empty() {
            let n = self.joints(value);
            if n == 0 {
                return Ok(false);
            }
            for s in &self.stars {
                if s.columns.iter().take(n).any(|c| value(c).is_null()) {
                    return Ok(false);
                }
            }
        }
        self.eval(value)
    }

    fn eval<'v>(&self, value: &dyn Fn(&str) -> CellValue<'v>) -> Result<bool, RequirementError> {
        let refuse = |message: String| RequirementError {
            text: self.text.clone(),
            message,
        };
        match self.value(value) {
            Ok(EValue::Boolean(b)) => Ok(b),
            Ok(other) => Err(refuse(not_a_condition(&other))),
            Err(e) => Err(refuse(explain(&e))),
        }
    }

    /// A context with the row's values: plain names, and each `NAME_j*` as
    /// the tuple of its joints' values, or (`joint` given) as that joint's.
    fn context<'v>(
        &self,
        value: &dyn Fn(&str) -> CellValue<'v>,
        n: usize,
        joint: Option<usize>,
    ) -> HashMapContext<DefaultNumericTypes> {
        let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
        add_functions(&mut ctx);
        for (name, column) in &self.names {
            ctx.set_value(name.clone(), value(column).value())
                .expect("plain variables");
        }
        for s in &self.stars {
            let v = match joint {
                Some(j) => s
                    .columns
                    .get(j)
                    .map_or(EValue::Float(f64::NAN), |c| value(c).value()),
                None => EValue::Tuple(s.columns.iter().take(n).map(|c| value(c).value()).collect()),
            };
            ctx.set_value(s.var.clone(), v).expect("plain variables");
        }
        ctx
    }

    fn value<'v>(
        &self,
        value: &dyn Fn(&str) -> CellValue<'v>,
    ) -> Result<EValue<DefaultNumericTypes>, evalexpr::EvalexprError<DefaultNumericTypes>> {
        let n = if self.stars.is_empty() {
            0
        } else {
            self.joints(value).min(
                self.stars
                    .iter()
                    .map(|s| s.columns.len())
                    .max()
                    .unwrap_or(0),
            )
        };
        let mut ctx = self.context(value, n, None);
        for e in &self.each {
            let mut verdict = !e.any;
            for j in 0..n {
                let holds = e
                    .tree
                    .eval_with_context(&self.context(value, n, Some(j)))?
                    .as_boolean()?;
                if holds == e.any {
                    verdict = e.any;
                    break;
                }
            }
            ctx.set_value(e.var.clone(), EValue::Boolean(verdict))
                .expect("plain variables");
        }
        self.tree.eval_with_context(&ctx)
    }
}

/// The joint (1-based) of a per-joint column `NAME_jN`.
fn joint_of(column: &str) -> Option<usize> {
    let (_, n) = column.rsplit_once("_j")?;
    if n.is_empty() || !n.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    n.parse().ok()
}

fn columns_of(columns: &[String]) -> impl Iterator<Item = &String> {
    columns.iter().filter(|c| joint_of(c) == Some(1))
}

fn not_a_condition(got: &EValue<DefaultNumericTypes>) -> String {
    format!("gives {got}, not true or false: write a comparison such as `peak_voltage_j1 <= 40`")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn columns() -> Vec<String> {
        ["motor_gear_ratio", "current_ratio_rms_j1", "motor_model_j1"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn a_requirement_reads_columns_and_parameter_names() {
        let r = Requirement::parse(
            "current_ratio_rms_j1 <= 1 && motor.gear_ratio < 40",
            &columns(),
        )
        .unwrap();
        let row = |ratio: f64, gear: f64| {
            move |c: &str| match c {
                "current_ratio_rms_j1" => CellValue::Num(ratio),
                "motor_gear_ratio" => CellValue::Num(gear),
                _ => unreachable!("{c}"),
            }
        };
        assert!(r.holds(&row(0.9, 30.0)).unwrap());
        assert!(!r.holds(&row(1.1, 30.0)).unwrap());
        assert!(!r.holds(&row(0.9, 50.0)).unwrap());
        // A null never passes.
        assert!(!r.holds(&row(f64::NAN, 30.0)).unwrap());
        let text = Requirement::parse("motor_model_j1 == \"M-120\"", &columns()).unwrap();
        assert!(text.holds(&|_| CellValue::Text(Some("M-120"))).unwrap());
        assert!(!text.holds(&|_| CellValue::Text(Some("M-250"))).unwrap());
        assert!(!text.holds(&|_| CellValue::Text(None)).unwrap());
    }

    #[test]
    fn bad_requirements_are_refused_with_what_would_be_right() {
        let e = Requirement::parse("curent_ratio_rms_j1 <= 1", &columns()).unwrap_err();
        assert!(
            e.message.contains("did you mean `current_ratio_rms_j1`"),
            "{e}"
        );
        let e = Requirement::parse("current_ratio_rms_j1 + 1", &columns()).unwrap_err();
        assert!(e.message.contains("not true or false"), "{e}");
        let e = Requirement::parse("current_ratio_rms_j1 <=", &columns()).unwrap_err();
        assert!(e.message.contains("operand"), "{e}");
        assert!(Requirement::parse("  ", &columns()).is_err());
    }

    #[test]
    fn a_requirement_is_one_expression() {
        let refusal = |text: &str| Requirement::parse(text, &columns()).unwrap_err().message;
        // `a; b` would apply `b` alone.
        let e = refusal("current_ratio_rms_j1 > 1e9; current_ratio_rms_j1 >= 0");
        assert!(e.contains("`;` chains expressions"), "{e}");
        let e = refusal("current_ratio_rms_j1 <= 1;");
        assert!(e.contains("`;`"), "{e}");
        let e = refusal("current_ratio_rms_j1 = 1");
        assert!(e.contains("comparison is `==`"), "{e}");
        let e = refusal("current_ratio_rms_j1 += 1");
        assert!(e.contains("assignment"), "{e}");
        let e = refusal("current_ratio_rms_j1 <= 1, motor_gear_ratio < 40");
        assert!(e.contains("`,` outside a function"), "{e}");
        let e = refusal("(current_ratio_rms_j1 <= 1, true)");
        assert!(e.contains("`,` outside a function"), "{e}");
        let e = refusal("current_ratio_rms_j1 <= 1 && motor_model_j1 == \"M\u{202e}06\"");
        assert!(
            e.contains("bidirectional formatting character U+202E"),
            "{e}"
        );
        // A function's arguments are a tuple, and stay allowed.
        let r = Requirement::parse(
            "math::pow(current_ratio_rms_j1, 2) <= 1 && if(motor_gear_ratio > 30, true, false)",
            &columns(),
        )
        .unwrap();
        let row = |c: &str| match c {
            "current_ratio_rms_j1" => CellValue::Num(0.5),
            _ => CellValue::Num(40.0),
        };
        assert!(r.holds(&row).unwrap());
    }

    /// A row of per-joint columns: `ratio` holds joint j's value (None a
    /// null); `gear_jN` says how many joints the row's arm has.
    fn joint_row(ratio: Vec<Option<f64>>, joints: usize) -> impl Fn(&str) -> CellValue<'static> {
        move |c: &str| {
            let j: usize = c.rsplit_once("_j").unwrap().1.parse().unwrap();
            if c.starts_with("gear") {
                return CellValue::Num(if j <= joints { 30.0 } else { f64::NAN });
            }
            CellValue::Num(ratio.get(j - 1).copied().flatten().unwrap_or(f64::NAN))
        }
    }

    #[test]
    fn a_star_is_every_joint_of_the_row() {
        let columns: Vec<String> = (1..=3)
            .flat_map(|j| [format!("ratio_j{j}"), format!("gear_j{j}")])
            .collect();
        let star = Requirement::parse("max(ratio_j*) <= 1", &columns).unwrap();
        let all = Requirement::parse("all(ratio_j* <= 1)", &columns).unwrap();
        let any = Requirement::parse("any(ratio_j* > 1) == false", &columns).unwrap();
        let sum =
            Requirement::parse("sum(ratio_j*) < 2.5 && min(ratio_j*) >= 0", &columns).unwrap();
        let long2 = Requirement::parse("ratio_j1 <= 1 && ratio_j2 <= 1", &columns).unwrap();
        let long3 = Requirement::parse("ratio_j1 <= 1 && ratio_j2 <= 1 && ratio_j3 <= 1", &columns)
            .unwrap();
        assert_eq!(
            star.columns().collect::<Vec<_>>(),
            ["ratio_j1", "ratio_j2", "ratio_j3"]
        );
        let values = [None, Some(0.2), Some(0.9), Some(1.0), Some(1.1)];
        for joints in [2, 3] {
            for a in values {
                for b in values {
                    for c in values {
                        // Beyond the arm's joints the columns are null.
                        let c = if joints == 2 { None } else { c };
                        let row = joint_row(vec![a, b, c], joints);
                        let long = if joints == 2 { &long2 } else { &long3 };
                        let expected = long.holds(&row).unwrap();
                        let what = format!("{joints} joints, {a:?} {b:?} {c:?}");
                        assert_eq!(star.holds(&row).unwrap(), expected, "{what}");
                        assert_eq!(all.holds(&row).unwrap(), expected, "{what}");
                        assert_eq!(any.holds(&row).unwrap(), expected, "{what}");
                        let total: Option<f64> = [a, b, c].iter().take(joints).copied().sum();
                        assert_eq!(
                            sum.holds(&row).unwrap(),
                            total.is_some_and(|t| t < 2.5),
                            "{what}"
                        );
                    }
                }
            }
        }
        // No joints with a value at all: a null, which fails.
        assert!(!star.holds(&joint_row(vec![], 0)).unwrap());
    }

    #[test]
    fn stars_are_refused_where_they_mean_nothing() {
        let columns = vec!["ratio_j1".to_string(), "ratio_j2".to_string()];
        let e = Requirement::parse("ratio_j* <= 1", &columns).unwrap_err();
        assert!(
            e.message
                .contains("wrap it in max(…), min(…), sum(…), all(…) or any(…)"),
            "{e}"
        );
        let e = Requirement::parse("max(ratoi_j*) <= 1", &columns).unwrap_err();
        assert!(
            e.message.contains("no `ratoi_j1`") && e.message.contains("`ratio_j1`"),
            "{e}"
        );
    }

    #[test]
    fn integers_and_floats_compare_as_numbers() {
        let columns = vec!["saturated_periods".to_string(), "x".to_string()];
        for text in [
            "saturated_periods == 0",
            "saturated_periods == 0.0",
            "x == 0",
            "x != 1",
        ] {
            let r = Requirement::parse(text, &columns).unwrap();
            assert!(r.holds(&|_| CellValue::Int(0)).unwrap(), "{text}");
            assert!(r.holds(&|_| CellValue::Num(0.0)).unwrap(), "{text}");
            assert!(!r.holds(&|_| CellValue::Num(1.0)).unwrap(), "{text}");
        }
    }
}
