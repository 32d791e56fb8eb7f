//! What the study's expression language adds to the evaluator it is built
//! on (evalexpr), the same for `where`, `[derive]`, requirements
//! (`--require`, `[search] require`): docs/expressions.md.
//!
//! - Numbers compare as numbers: `==` and `!=` between an integer and a
//!   float compare their values (`saturated_periods == 0` holds for a
//!   count of 0 however the column stores it).
//! - `NAME_j*` stands for every joint's value of a per-joint name, reduced
//!   by `max(…)`, `min(…)`, `sum(…)` or tested joint by joint by
//!   `all(…)` / `any(…)`. A bare `NAME_j*` is refused.

use evalexpr::{
    build_operator_tree, ContextWithMutableFunctions, DefaultNumericTypes, EvalexprError, Function,
    HashMapContext, Node, Operator, Value as EValue,
};

type Tree = Node<DefaultNumericTypes>;
type Val = EValue<DefaultNumericTypes>;

/// The identifier `NAME_j*` becomes inside the evaluator.
pub(crate) const STAR_SUFFIX: &str = "_j__each";

/// `text` with every `NAME_j*` (outside string literals) written as
/// `NAME_j__each`, and the distinct NAMEs in order of appearance.
pub(crate) fn rewrite_stars(text: &str) -> (String, Vec<String>) {
    let mut out = String::with_capacity(text.len() + 8);
    let mut stems: Vec<String> = Vec::new();
    let mut in_string = false;
    let mut escaped = false;
    let mut ident = String::new();
    let ident_char = |c: char| c.is_alphanumeric() || c == '_' || c == '.' || c == ':';
    for c in text.chars() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        if ident_char(c) {
            ident.push(c);
            out.push(c);
            continue;
        }
        if c == '*' && ident.len() > 2 && ident.ends_with("_j") {
            let stem = ident[..ident.len() - 2].to_string();
            out.push_str("__each");
            if !stems.contains(&stem) {
                stems.push(stem);
            }
            ident.clear();
            continue;
        }
        ident.clear();
        if c == '"' {
            in_string = true;
        }
        out.push(c);
    }
    (out, stems)
}

/// The stem of a rewritten star identifier (`NAME` of `NAME_j__each`).
pub(crate) fn star_stem(id: &str) -> Option<&str> {
    id.strip_suffix(STAR_SUFFIX)
}

/// One `all(…)` or `any(…)` of a tree: its argument, evaluated joint by
/// joint, the node replaced by a variable that holds the verdict.
#[derive(Clone, Debug)]
pub(crate) struct Each {
    pub var: String,
    pub any: bool,
    pub tree: Tree,
}

const REDUCERS: &[&str] = &["max", "min", "sum"];

/// Prepares a parsed tree: `==`/`!=` made numeric, `all`/`any` taken out
/// into [`Each`]es. Refuses a star outside a reducer, and an `all`/`any`
/// without a star or inside another.
pub(crate) fn prepare(tree: &mut Tree) -> Result<Vec<Each>, String> {
    check_stars(tree, false, false)?;
    numeric_equality(tree);
    let mut each = Vec::new();
    take_each(tree, &mut each);
    Ok(each)
}

fn is_star(node: &Tree) -> Option<&str> {
    match node.operator() {
        Operator::VariableIdentifierRead { identifier } => star_stem(identifier),
        _ => None,
    }
}

fn function_name(node: &Tree) -> Option<&str> {
    match node.operator() {
        Operator::FunctionIdentifier { identifier } => Some(identifier),
        _ => None,
    }
}

/// `in_reducer`: the node is an argument of max/min/sum (through
/// parentheses and commas); `in_each`: it is inside an all/any.
fn check_stars(node: &Tree, in_reducer: bool, in_each: bool) -> Result<(), String> {
    if let Some(stem) = is_star(node) {
        if !in_reducer && !in_each {
            return Err(format!(
                "`{stem}_j*` stands for every joint's value: wrap it in max(…), min(…), sum(…), all(…) or any(…), e.g. `max({stem}_j*) <= 1`"
            ));
        }
        return Ok(());
    }
    let name = function_name(node);
    if let Some(f @ ("all" | "any")) = name {
        if in_each {
            return Err(format!("`{f}(…)` inside another all/any: write them one after the other, joined with && or ||"));
        }
        if !node
            .iter_variable_identifiers()
            .any(|i| star_stem(i).is_some())
        {
            return Err(format!(
                "`{f}(…)` tests a condition joint by joint and needs a `NAME_j*` in it, e.g. `{f}(current_ratio_rms_j* <= 1)`"
            ));
        }
        for c in node.children() {
            check_stars(c, false, true)?;
        }
        return Ok(());
    }
    let reducer = name.is_some_and(|n| REDUCERS.contains(&n));
    if reducer
        && in_each
        && node
            .iter_variable_identifiers()
            .any(|i| star_stem(i).is_some())
    {
        return Err(format!(
            "`{}(…_j*)` inside all/any would be taken joint by joint, not over every joint: reduce it outside, e.g. `max(a_j*) <= min(b_j*)`, or compare joint by joint without it",
            name.unwrap_or_default()
        ));
    }
    let passes = matches!(node.operator(), Operator::RootNode | Operator::Tuple);
    for c in node.children() {
        check_stars(c, reducer || (passes && in_reducer), in_each)?;
    }
    Ok(())
}

fn template(text: &str, pick: impl Fn(&Operator<DefaultNumericTypes>) -> bool) -> Tree {
    let t = build_operator_tree::<DefaultNumericTypes>(text).expect("a valid template");
    find(&t, &pick).expect("the template holds it").clone()
}

fn find<'t>(
    node: &'t Tree,
    pick: &dyn Fn(&Operator<DefaultNumericTypes>) -> bool,
) -> Option<&'t Tree> {
    if pick(node.operator()) {
        return Some(node);
    }
    node.children().iter().find_map(|c| find(c, pick))
}

fn find_mut<'t>(
    node: &'t mut Tree,
    pick: &dyn Fn(&Operator<DefaultNumericTypes>) -> bool,
) -> Option<&'t mut Tree> {
    if pick(node.operator()) {
        return Some(node);
    }
    node.children_mut()
        .iter_mut()
        .find_map(|c| find_mut(c, pick))
}

/// Every `a == b` becomes `__eq(a, b)` (and `!=` `__ne`), which compare
/// an integer and a float by value.
fn numeric_equality(node: &mut Tree) {
    for c in node.children_mut() {
        numeric_equality(c);
    }
    let name = match node.operator() {
        Operator::Eq => "__eq",
        Operator::Neq => "__ne",
        _ => return,
    };
    let args = std::mem::take(node.children_mut());
    let mut call = template(&format!("{name}(a, b)"), |o| {
        matches!(o, Operator::FunctionIdentifier { .. })
    });
    let tuple = find_mut(&mut call, &|o| matches!(o, Operator::Tuple)).expect("two arguments");
    *tuple.children_mut() = args;
    *node = call;
}

/// Takes every all/any out of the tree, replacing each with a variable.
fn take_each(node: &mut Tree, out: &mut Vec<Each>) {
    if let Some(f @ ("all" | "any")) = function_name(node) {
        let any = f == "any";
        let var = format!("__each_{}", out.len());
        let mut arg = template("x", |o| matches!(o, Operator::RootNode));
        *arg.children_mut() = std::mem::take(node.children_mut());
        *node = template(&var, |o| {
            matches!(o, Operator::VariableIdentifierRead { .. })
        });
        out.push(Each {
            var,
            any,
            tree: arg,
        });
        return;
    }
    for c in node.children_mut() {
        take_each(c, out);
    }
}

/// Whether two values are equal, numbers by value.
fn equal(a: &Val, b: &Val) -> bool {
    match (a, b) {
        (EValue::Int(x), EValue::Float(y)) | (EValue::Float(y), EValue::Int(x)) => *x as f64 == *y,
        (EValue::Tuple(x), EValue::Tuple(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(a, b)| equal(a, b))
        }
        _ => a == b,
    }
}

/// What a value is, for `==`/`!=`: numbers (integer or float) compare with
/// numbers, text with text, true/false with true/false; a null (empty)
/// compares with anything (and is never equal).
fn kind(v: &Val) -> Option<&'static str> {
    match v {
        EValue::Int(_) | EValue::Float(_) => Some("a number"),
        EValue::String(_) => Some("text"),
        EValue::Boolean(_) => Some("true/false"),
        EValue::Tuple(_) => Some("a list"),
        _ => None,
    }
}

/// Refuses `==`/`!=` between values of different kinds (`motor.model ==
/// 60`, `saturated_periods == false`), which would otherwise be silently
/// unequal on every row.
fn same_kind(a: &Val, b: &Val, op: &str) -> Result<(), EvalexprError<DefaultNumericTypes>> {
    match (kind(a), kind(b)) {
        (Some(x), Some(y)) if x != y => Err(EvalexprError::CustomMessage(format!(
            "`{op}` compares {x} ({a}) with {y} ({b}), which are never equal: compare like with like (text in quotes, e.g. motor.model == \"M-60\"; counts with numbers, e.g. saturated_periods == 0)"
        ))),
        _ => Ok(()),
    }
}

/// The numbers of a reducer's arguments, tuples flattened.
fn numbers(v: &Val, out: &mut Vec<Val>) -> Result<(), EvalexprError<DefaultNumericTypes>> {
    match v {
        EValue::Tuple(t) => t.iter().try_for_each(|x| numbers(x, out)),
        EValue::Int(_) | EValue::Float(_) => {
            out.push(v.clone());
            Ok(())
        }
        other => Err(EvalexprError::expected_number(other.clone())),
    }
}

#[derive(Clone, Copy)]
enum Reduce {
    Max,
    Min,
    Sum,
}

/// max/min give the winning argument as it is (an integer stays one);
/// sum adds integers as integers, anything with a float as floats.
fn reduce(v: &Val, how: Reduce) -> Result<Val, EvalexprError<DefaultNumericTypes>> {
    let mut xs = Vec::new();
    numbers(v, &mut xs)?;
    let mut it = xs.into_iter();
    let Some(first) = it.next() else {
        return Err(EvalexprError::CustomMessage(
            "no values to reduce (every joint's value is null)".into(),
        ));
    };
    let num = |x: &Val| x.as_number().expect("a number");
    it.try_fold(first, |acc, x| match how {
        Reduce::Max => Ok(if num(&x) > num(&acc) { x } else { acc }),
        Reduce::Min => Ok(if num(&x) < num(&acc) { x } else { acc }),
        Reduce::Sum => match (&acc, &x) {
            (EValue::Int(a), EValue::Int(b)) => a
                .checked_add(*b)
                .map(EValue::Int)
                .ok_or_else(|| EvalexprError::CustomMessage("an integer sum overflowed".into())),
            _ => Ok(EValue::Float(num(&acc) + num(&x))),
        },
    })
}

/// The functions every expression context has: `__eq`/`__ne` (what `==`
/// and `!=` become) and the reducers `max`, `min`, `sum` (over numbers and
/// tuples of numbers, flattened; integers stay integers).
pub(crate) fn add_functions(ctx: &mut HashMapContext<DefaultNumericTypes>) {
    let pair = |v: &Val| -> Result<(Val, Val), EvalexprError<DefaultNumericTypes>> {
        let mut t = v.as_fixed_len_tuple(2)?;
        let b = t.pop().expect("two");
        let a = t.pop().expect("two");
        Ok((a, b))
    };
    let set = |ctx: &mut HashMapContext<DefaultNumericTypes>, name: &str, f| {
        ctx.set_function(name.to_string(), f)
            .expect("functions can be set");
    };
    set(
        ctx,
        "__eq",
        Function::new(move |v| {
            let (a, b) = pair(v)?;
            same_kind(&a, &b, "==").map(|()| EValue::Boolean(equal(&a, &b)))
        }),
    );
    set(
        ctx,
        "__ne",
        Function::new(move |v| {
            let (a, b) = pair(v)?;
            same_kind(&a, &b, "!=").map(|()| EValue::Boolean(!equal(&a, &b)))
        }),
    );
    set(ctx, "max", Function::new(|v| reduce(v, Reduce::Max)));
    set(ctx, "min", Function::new(|v| reduce(v, Reduce::Min)));
    set(ctx, "sum", Function::new(|v| reduce(v, Reduce::Sum)));
}

#[cfg(test)]
mod tests {
    use super::*;
    use evalexpr::ContextWithMutableVariables;

    fn eval(text: &str, vars: &[(&str, Val)]) -> Result<Val, String> {
        let (text, _) = rewrite_stars(text);
        let mut tree =
            build_operator_tree::<DefaultNumericTypes>(&text).map_err(|e| e.to_string())?;
        let each = prepare(&mut tree)?;
        assert!(each.is_empty());
        let mut ctx = HashMapContext::new();
        add_functions(&mut ctx);
        for (k, v) in vars {
            ctx.set_value(k.to_string(), v.clone()).unwrap();
        }
        tree.eval_with_context(&ctx).map_err(|e| e.to_string())
    }

    #[test]
    fn numbers_compare_as_numbers() {
        let t = EValue::Boolean(true);
        let f = EValue::Boolean(false);
        assert_eq!(eval("x == 0", &[("x", EValue::Float(0.0))]), Ok(t.clone()));
        assert_eq!(eval("x == 0.0", &[("x", EValue::Int(0))]), Ok(t.clone()));
        assert_eq!(eval("x != 0", &[("x", EValue::Float(0.0))]), Ok(f.clone()));
        assert_eq!(eval("x != 1", &[("x", EValue::Float(0.5))]), Ok(t.clone()));
        assert_eq!(
            eval("(x == 0) == true", &[("x", EValue::Float(0.0))]),
            Ok(t.clone())
        );
        assert_eq!(eval("\"a\" == \"a\"", &[]), Ok(t.clone()));
        // Text against a number is refused, not silently unequal.
        assert!(eval("\"a\" == 1", &[]).is_err());
        assert_eq!(eval("\"a\" != \"b\"", &[]), Ok(t.clone()));
        assert_eq!(eval("x != 1", &[("x", EValue::Float(1.0))]), Ok(f));
        assert_eq!(eval("1 + 2 == 3.0 && 2 > 1", &[]), Ok(t));
    }

    #[test]
    fn stars_are_rewritten_outside_strings_and_refused_bare() {
        assert_eq!(
            rewrite_stars("max(a_j*) <= 1 && b_j*2 > 0 && s == \"x_j*\""),
            (
                "max(a_j__each) <= 1 && b_j__each2 > 0 && s == \"x_j*\"".into(),
                vec!["a".into(), "b".into()]
            )
        );
        assert_eq!(rewrite_stars("a * b_j1*2").1, Vec::<String>::new());
        let refused = |text: &str| {
            let (text, _) = rewrite_stars(text);
            let mut tree = build_operator_tree::<DefaultNumericTypes>(&text).unwrap();
            prepare(&mut tree).unwrap_err()
        };
        assert!(refused("a_j* <= 1").contains("wrap it in max(…)"));
        assert!(refused("max(a_j* + 1) <= 1").contains("wrap it in max(…)"));
        assert!(refused("all(x <= 1)").contains("needs a `NAME_j*`"));
        assert!(refused("all(any(a_j* < 1))").contains("inside another"));
        // A reducer of every joint inside a joint-by-joint test is refused.
        assert!(refused("all(a_j* >= max(a_j*))").contains("would be taken joint by joint"));
        assert!(refused("any(a_j* >= sum(b_j*))").contains("would be taken joint by joint"));
    }

    #[test]
    fn equality_between_kinds_is_an_error_not_silently_false() {
        let mut ctx = HashMapContext::<DefaultNumericTypes>::new();
        add_functions(&mut ctx);
        let eval = |e: &str| evalexpr::eval_with_context(e, &ctx);
        assert_eq!(eval("__eq(3, 3.0)"), Ok(EValue::Boolean(true)));
        assert_eq!(eval("__ne(\"a\", \"b\")"), Ok(EValue::Boolean(true)));
        for bad in [
            "__eq(\"M-60\", 60)",
            "__ne(1, false)",
            "__eq(true, \"true\")",
        ] {
            let e = eval(bad).unwrap_err().to_string();
            assert!(e.contains("which are never equal"), "{bad}: {e}");
        }
    }

    #[test]
    fn reducers_flatten_and_keep_integers() {
        let tuple = EValue::Tuple(vec![EValue::Float(0.5), EValue::Float(1.5)]);
        assert_eq!(
            eval("max(a)", &[("a", tuple.clone())]),
            Ok(EValue::Float(1.5))
        );
        assert_eq!(
            eval("min(a, 0.2)", &[("a", tuple.clone())]),
            Ok(EValue::Float(0.2))
        );
        assert_eq!(eval("sum(a)", &[("a", tuple)]), Ok(EValue::Float(2.0)));
        assert_eq!(eval("sum(1, 2, 3)", &[]), Ok(EValue::Int(6)));
        assert_eq!(eval("max(1, 2.5)", &[]), Ok(EValue::Float(2.5)));
        assert_eq!(eval("max(3, 2)", &[]), Ok(EValue::Int(3)));
        assert!(eval("max(\"a\", 1)", &[]).is_err());
    }
}
