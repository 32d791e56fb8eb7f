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

use super::load::{
    explain, is_malformed, one_expression, MAX_EXPRESSION_CHARS, MAX_EXPRESSION_DEPTH,
};
use super::report::resolve_column;
use crate::names::hint_among;

/// One value of a result column for a requirement: a number (NaN for null)
/// or text (None for null).
#[derive(Clone, Debug, PartialEq)]
pub enum CellValue<'a> {
    Num(f64),
    Text(Option<&'a str>),
}

/// A parsed requirement, its names resolved to columns.
#[derive(Clone, Debug)]
pub struct Requirement {
    /// The text as the user wrote it.
    pub text: String,
    tree: Node<DefaultNumericTypes>,
    /// (name in the expression, the column it reads), one per distinct name.
    names: Vec<(String, String)>,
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
        let tree = build_operator_tree::<DefaultNumericTypes>(text)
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
        let mut names: Vec<(String, String)> = Vec::new();
        for id in tree.iter_variable_identifiers() {
            if names.iter().any(|(n, _)| n == id) {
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
        let r = Requirement {
            text: text.to_string(),
            tree,
            names,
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

    /// The columns the requirement reads.
    pub fn columns(&self) -> impl Iterator<Item = &str> {
        self.names.iter().map(|(_, c)| c.as_str())
    }

    /// Whether the requirement holds for one row, whose values `value`
    /// gives by column name. A null value makes it fail (`Ok(false)`).
    pub fn holds<'v>(
        &self,
        value: &dyn Fn(&str) -> CellValue<'v>,
    ) -> Result<bool, RequirementError> {
        for (_, column) in &self.names {
            match value(column) {
                CellValue::Num(x) if x.is_nan() => return Ok(false),
                CellValue::Text(None) => return Ok(false),
                _ => {}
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

    fn value<'v>(
        &self,
        value: &dyn Fn(&str) -> CellValue<'v>,
    ) -> Result<EValue<DefaultNumericTypes>, evalexpr::EvalexprError<DefaultNumericTypes>> {
        let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
        for (name, column) in &self.names {
            let v = match value(column) {
                CellValue::Num(x) => EValue::Float(x),
                CellValue::Text(s) => EValue::String(s.unwrap_or_default().to_string()),
            };
            ctx.set_value(name.clone(), v).expect("plain variables");
        }
        self.tree.eval_with_context(&ctx)
    }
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
}
