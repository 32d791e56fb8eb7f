//! Parsing and checking a study file, with `file:line:column` for every problem.

use std::path::Path;

use evalexpr::{build_operator_tree, DefaultNumericTypes};
use toml::de::{DeArray, DeTable, DeValue};
use toml::Spanned;

use super::location::Location;
use super::{
    fnv1a_hex, sampling, Axis, Derived, Filter, Sample, SampleMethod, SampledParam, Study,
    StudyError, DEFAULT_MAX_CASES,
};
use crate::names::shown;
use crate::params::{
    check, closest_among, did_you_mean, hint_among, Kind, ParamSpec, Settings, Value, PARAMS,
};

const TABLES: &[&str] = &[
    "study", "base", "grid", "zip", "sample", "search", "derive", "robot", "motors", "report",
];
const STUDY_KEYS: &[&str] = &["name", "description", "seed", "max_cases", "where"];

pub(crate) struct Ctx<'a> {
    file: &'a Path,
    text: &'a str,
    /// Read the files the study names (URDF robots) and resolve its cases:
    /// when the study is loaded to run, not when a results folder's copy is
    /// read for its report ([`parse_copy`]).
    check_files: bool,
    /// The URDF files the study names, as (offset of the value, the value
    /// as written, the path relative to the study file's folder): read
    /// once the whole file is parsed, with the study's `robot.tip_link`.
    urdf_files: std::cell::RefCell<Vec<(usize, String, std::path::PathBuf)>>,
}

impl Ctx<'_> {
    pub(super) fn err(&self, offset: usize, message: impl Into<String>) -> StudyError {
        StudyError::new(self.file, Location::of(self.text, offset), message)
    }
}

/// Reads and checks the study at `path`: a regular file of at most
/// [`crate::input::MAX_STUDY_BYTES`].
pub fn load(path: &Path) -> Result<Study, StudyError> {
    let at0 = Location { line: 1, column: 1 };
    let bytes = crate::input::read_bounded(path, crate::input::MAX_STUDY_BYTES)
        .map_err(|e| StudyError::new(path, at0, format!("cannot read the study file: {e}")))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let off = e.utf8_error().valid_up_to();
        StudyError::new(
            path,
            Location::of(std::str::from_utf8(&e.as_bytes()[..off]).unwrap_or(""), off),
            "not a text file (invalid UTF-8): a study file is TOML text",
        )
    })?;
    parse_checked(path, &text, true)
}

/// The first `(i, j)`, `i < j < n`, whose `key`s are equal (one pass with
/// a hash map: an axis may have millions of values). Keys are the values'
/// exact `Debug` text (`f64` prints round-trip digits).
fn first_repeat(n: usize, key: impl Fn(usize) -> String) -> Option<(usize, usize)> {
    let mut seen = std::collections::HashMap::with_capacity(n);
    for j in 0..n {
        if let Some(&i) = seen.get(&key(j)) {
            return Some((i, j));
        }
        seen.insert(key(j), j);
    }
    None
}

/// The longest study name taken (it names the output folder; file systems
/// take 255 bytes per name).
pub const MAX_NAME_CHARS: usize = 100;

/// Parses and checks study `text` (named `file` in messages), reading the
/// URDF files it names (relative to `file`'s folder).
pub fn parse(file: &Path, text: &str) -> Result<Study, StudyError> {
    parse_checked(file, text, true)
}

/// Parses a results folder's copy of its study (`_study.toml`) for its
/// declarations, axes and filters, without reading the files it names or
/// resolving its cases: the run that wrote the copy checked them, and the
/// copy's relative paths point nowhere from the results folder.
pub fn parse_copy(file: &Path, text: &str) -> Result<Study, StudyError> {
    parse_checked(file, text, false)
}

fn parse_checked(file: &Path, text: &str, check_files: bool) -> Result<Study, StudyError> {
    let cx = Ctx {
        file,
        text,
        check_files,
        urdf_files: Default::default(),
    };
    if text.trim().is_empty() {
        return Err(cx.err(0, "the study file is empty; it needs at least `[study] name = \"...\"` (see studies/examples/quickstart.toml)"));
    }
    if text.contains('\0') {
        return Err(cx.err(
            text.find('\0').unwrap(),
            "not a text file (NUL byte): a study file is TOML text",
        ));
    }
    let root = DeTable::parse(text).map_err(|e| {
        let off = e.span().map(|s| s.start).unwrap_or(0);
        let msg = e
            .message()
            .lines()
            .next()
            .unwrap_or("invalid TOML")
            .to_string();
        cx.err(off, format!("TOML syntax error: {msg}"))
    })?;
    let root = root.get_ref();

    for (k, v) in root.iter() {
        if !TABLES.contains(&k.get_ref().as_ref()) {
            let hint = closest_among(k.get_ref(), TABLES.iter().copied())
                .first()
                .map(|c| format!("; did you mean `[{c}]`?"))
                .unwrap_or_default();
            let key: &str = k.get_ref();
            let is_param = PARAMS
                .iter()
                .any(|p| p.name == key || p.name.starts_with(&format!("{key}.")));
            let what = if is_param {
                format!("`{}` at the top level: parameters go in `[base]`, `[grid]`, `[[zip]]` or `[sample]`", k.get_ref())
            } else {
                format!(
                    "unknown table `{}`{hint} (allowed: {})",
                    k.get_ref(),
                    TABLES.join(", ")
                )
            };
            return Err(cx.err(v.span().start.min(k.span().start), what));
        }
    }

    // [study]
    let study_t = match root.get("study") {
        Some(v) => table(&cx, v, "[study]")?,
        None => return Err(cx.err(0, "missing `[study]` with `name = \"...\"`")),
    };
    for (k, _) in study_t.iter() {
        if !STUDY_KEYS.contains(&k.get_ref().as_ref()) {
            let hint = hint_among(k.get_ref(), STUDY_KEYS.iter().copied());
            return Err(cx.err(
                k.span().start,
                format!(
                    "unknown key `{}` in [study]{hint} (allowed: {})",
                    k.get_ref(),
                    STUDY_KEYS.join(", ")
                ),
            ));
        }
    }
    let name = match study_t.get("name") {
        Some(v) => string(&cx, v, "[study] name")?,
        None => return Err(cx.err(0, "`[study]` needs `name = \"...\"` (letters, digits, - and _; it names the output folder)")),
    };
    let name_span = study_t.get("name").unwrap().span().start;
    if name.len() > MAX_NAME_CHARS {
        return Err(cx.err(name_span, format!("[study] name has {} characters; it names the output folder, so at most {MAX_NAME_CHARS}", name.len())));
    }
    if name.is_empty()
        || name.starts_with(['-', '.'])
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(cx.err(name_span, format!("[study] name `{name}` is not a plain identifier: use letters, digits, - and _ only (no path separators, dots or spaces), e.g. \"my_study\"")));
    }
    let description = match study_t.get("description") {
        Some(v) => string(&cx, v, "[study] description")?,
        None => String::new(),
    };
    let seed = match study_t.get("seed") {
        Some(v) => non_negative_int(&cx, v, "[study] seed")?,
        None => 0,
    };
    let max_cases = match study_t.get("max_cases") {
        Some(v) => {
            let n = non_negative_int(&cx, v, "[study] max_cases")?.max(1);
            if n > MAX_STUDY_CASES {
                return Err(cx.err(v.span().start, format!("[study] max_cases = {n}: at most {} (10^12) cases make one study: `run` writes its cases as parts of at most 65,536 into one folder, and 10^12 of them are 15 million files; split the study into several", crate::names::grouped(MAX_STUDY_CASES))));
            }
            n
        }
        None => DEFAULT_MAX_CASES,
    };

    // [base]
    let mut base = Settings::new();
    let mut origin: std::collections::BTreeMap<&'static str, usize> = Default::default();
    if let Some(v) = root.get("base") {
        let mut entries = Vec::new();
        flatten(&cx, table(&cx, v, "[base]")?, "", &mut entries, false)?;
        for (spec, key_off, val) in entries {
            if let Some(prev) = origin.get(spec.name) {
                let p = Location::of(cx.text, *prev);
                return Err(cx.err(key_off, format!("`{}` is set twice in [base] (also at line {}, perhaps spelled another way: quoted, dotted or in a sub-table); give it once", spec.name, p.line)));
            }
            let value = convert(&cx, val)
                .map_err(|e| cx.err(val.span().start, format!("`{}`: {}", spec.name, e.message)))
                .and_then(|x| {
                    check(spec, x).map_err(|e| cx.err(val.span().start, e.to_string()))
                })?;
            let value = urdf_value(&cx, spec, val.span().start, value)?;
            base.insert(spec.name, value);
            origin.insert(spec.name, key_off);
        }
    }
    let mut taken = |cx: &Ctx,
                     spec: &'static ParamSpec,
                     off: usize,
                     place: &str|
     -> Result<(), StudyError> {
        if let Some(prev) = origin.insert(spec.name, off) {
            let p = Location::of(cx.text, prev);
            return Err(cx.err(off, format!("`{}` is set twice (also at line {}): a parameter is either a base value or one axis; remove one ({place})", spec.name, p.line)));
        }
        Ok(())
    };

    // [grid]. `budget` is how many values the next axis may have before
    // the product exceeds max_cases: ranges are counted against it before
    // they are made, so no study can allocate beyond its limit.
    let mut budget = max_cases;
    let mut grid = Vec::new();
    if let Some(v) = root.get("grid") {
        let mut entries = Vec::new();
        flatten(&cx, table(&cx, v, "[grid]")?, "", &mut entries, true)?;
        for (spec, key_off, val) in entries {
            taken(&cx, spec, key_off, "[grid]")?;
            let values = axis_values(&cx, spec, val, (budget, max_cases))?;
            // A repeated value would run the same cases twice under two case ids.
            if let Some((i, j)) = first_repeat(values.len(), |i| format!("{:?}", values[i])) {
                return Err(cx.err(
                    key_off,
                    format!(
                        "axis `{}` repeats the value {} (values {} and {}){}: give each value once",
                        spec.name,
                        values[j],
                        i + 1,
                        j + 1,
                        if matches!(val.get_ref(), DeValue::Table(_)) {
                            "; the range's step is below the numbers' resolution"
                        } else {
                            ""
                        }
                    ),
                ));
            }
            budget /= values.len().max(1) as u64;
            grid.push(Axis { spec, values });
        }
    }

    // [[zip]]
    let mut zips = Vec::new();
    if let Some(v) = root.get("zip") {
        let groups: Vec<&Spanned<DeValue>> = match v.get_ref() {
            DeValue::Array(a) => a.iter().collect(),
            DeValue::Table(_) => vec![v],
            _ => {
                return Err(cx.err(
                    v.span().start,
                    "`zip` must be tables: write `[[zip]]` followed by axes of equal length",
                ))
            }
        };
        for g in groups {
            let mut entries = Vec::new();
            flatten(&cx, table(&cx, g, "[[zip]]")?, "", &mut entries, true)?;
            let mut group: Vec<Axis> = Vec::new();
            for (spec, key_off, val) in entries {
                taken(&cx, spec, key_off, "[[zip]]")?;
                let axis = Axis {
                    spec,
                    values: axis_values(&cx, spec, val, (budget, max_cases))?,
                };
                if let Some(first) = group.first() {
                    if first.values.len() != axis.values.len() {
                        return Err(cx.err(key_off, format!("zipped axes advance together and need equal lengths: `{}` has {} values, `{}` has {}", axis.spec.name, axis.values.len(), first.spec.name, first.values.len())));
                    }
                }
                group.push(axis);
            }
            if let Some(first) = group.first() {
                // Zipped axes may repeat values, but not whole rows.
                let row = |i: usize| {
                    group
                        .iter()
                        .map(|a| format!("{:?}", a.values[i]))
                        .collect::<Vec<_>>()
                        .join("\u{1f}")
                };
                if let Some((i, j)) = first_repeat(first.values.len(), row) {
                    return Err(cx.err(
                        g.span().start,
                        format!("this `[[zip]]` repeats its row {} as row {} (every zipped axis has the same value in both): give each combination once", i + 1, j + 1),
                    ));
                }
                budget /= first.values.len().max(1) as u64;
            }
            if group.is_empty() {
                return Err(cx.err(
                    g.span().start,
                    "an empty `[[zip]]`: give two or more axes of equal length",
                ));
            }
            zips.push(group);
        }
    }

    // [sample]
    let sample = match root.get("sample") {
        None => None,
        Some(v) => Some(sample(
            &cx,
            table(&cx, v, "[sample]")?,
            (seed, budget),
            &mut taken,
        )?),
    };

    // [search]: one supply parameter bisected per cell, instead of sampled.
    let search = match root.get("search") {
        None => None,
        Some(v) => {
            if let Some(s) = root.get("sample") {
                return Err(cx.err(
                    s.span().start.min(v.span().start),
                    "`[sample]` and `[search]` do not go together: a search bisects one supply value per cell of the grid; put the sampled parameters on [grid] axes, or run the sample as its own study",
                ));
            }
            let axes: Vec<&'static str> = grid
                .iter()
                .chain(zips.iter().flatten())
                .map(|a| a.spec.name)
                .collect();
            Some(super::search_table::parse(&cx, v, &mut taken, &axes)?)
        }
    };

    // [derive]
    let mut derive = Vec::new();
    if let Some(v) = root.get("derive") {
        let mut entries = Vec::new();
        flatten(&cx, table(&cx, v, "[derive]")?, "", &mut entries, false)?;
        for (spec, key_off, val) in entries {
            taken(&cx, spec, key_off, "[derive]")?;
            let expression = string(&cx, val, spec.name)?;
            let tree = expression_tree(&cx, val.span().start, &expression)?;
            derive.push(Derived {
                spec,
                expression,
                tree,
            });
        }
    }

    // where = [...]
    let mut filters = Vec::new();
    if let Some(v) = study_t.get("where") {
        let items: Vec<&Spanned<DeValue>> = match v.get_ref() {
            DeValue::Array(a) => a.iter().collect(),
            DeValue::String(_) => vec![v],
            _ => return Err(cx.err(v.span().start, "`where` must be a list of expressions, e.g. where = [\"control.prediction_step <= control.period\"]")),
        };
        for item in items {
            let expression = string(&cx, item, "where")?;
            let tree = expression_tree(&cx, item.span().start, &expression)?;
            filters.push(Filter { expression, tree });
        }
    }

    // [robot] + [motors]: the study's own arm; or `[robot] urdf = "…"`, the
    // table form of `robot = "FILE.urdf"` with its optional keys.
    let urdf_table = root
        .get("robot")
        .filter(|r| matches!(r.get_ref(), DeValue::Table(t) if t.get("urdf").is_some()));
    if let Some(r) = urdf_table {
        if let Some(m) = root.get("motors") {
            return Err(cx.err(m.span().start, "`[motors]` goes with a `[robot]` of links; a URDF arm's motors are motor.* parameters in [base] or on axes"));
        }
        for (spec, value) in urdf_robot_table(&cx, r)? {
            if let Some(off) = origin.get(spec.name) {
                return Err(cx.err(
                    *off,
                    format!(
                        "`{}` is set here and in `[robot]` (line {}): give it once",
                        spec.name,
                        Location::of(cx.text, r.span().start).line
                    ),
                ));
            }
            base.insert(spec.name, value);
            origin.insert(spec.name, r.span().start);
        }
    }
    let robot = match root.get("robot").filter(|_| urdf_table.is_none()) {
        Some(r) => {
            let def = super::robot::parse(&cx, r, root.get("motors"))?;
            if let Some(off) = origin.get("robot") {
                return Err(cx.err(*off, format!("`robot` is set here and `[robot]` defines `{}`: the study's own robot is used when `robot` is unset; remove one", def.name)));
            }
            Some(def)
        }
        None => {
            if let Some(m) = root.get("motors") {
                return Err(cx.err(m.span().start, "`[motors]` belongs to a `[robot]` table; to change a built-in robot's motors set motor.* parameters in [base] or on axes"));
            }
            None
        }
    };

    // [report]: parsed now, its names checked once the columns are known.
    let report = root
        .get("report")
        .map(|r| super::report::parse(&cx, r))
        .transpose()?;

    if cx.check_files {
        check_urdf_files(
            &cx,
            &base,
            origin.get("robot.tip_link").copied(),
            &grid,
            &zips,
        )?;
    }
    let mut study = Study {
        report: None,
        robot,
        name,
        description,
        seed,
        max_cases,
        base,
        grid,
        zips,
        sample,
        search: None,
        derive,
        filters,
        text: text.to_string(),
        hash: fnv1a_hex(canonical(text).as_bytes()),
        inputs: Vec::new(),
    };
    if cx.check_files {
        pin_inputs(&mut study, text);
    }
    // The search's plan is there for validation; its metric and
    // requirements are checked once the columns are known.
    let search_decl = search.inspect(|d| study.search = Some(d.search.clone()));
    if cx.check_files {
        super::expand::validate(&study).map_err(|invalid| {
            let off = match (&invalid.expression, invalid.key) {
                (Some(e), _) => text.find(e.as_str()).unwrap_or(0),
                (None, Some(key)) => origin_offset(text, key),
                (None, None) => 0,
            };
            cx.err(off, invalid.message)
        })?;
    }
    if report.is_some() || search_decl.is_some() {
        let columns: Vec<String> = study
            .results_layout()
            .schema()
            .fields()
            .iter()
            .map(|f| f.name().clone())
            .collect();
        if let Some((decl, refs)) = report {
            super::report::check_names(&cx, &refs, &columns)?;
            study.report = Some(decl);
        }
        if let Some(d) = search_decl {
            study.search = Some(super::search_table::resolve(&cx, d, &columns)?);
        }
    }
    Ok(study)
}

/// Records the input files `study` read (its URDF arms and catalogues, as
/// this process read them: [`crate::robots::pinned`]) and folds their
/// hashes into the study's: a results folder written with one version of a
/// file is another study's to a run with another version. A study that
/// reads no file keeps the hash of its text alone.
fn pin_inputs(study: &mut Study, text: &str) {
    use crate::input::{MAX_CATALOG_BYTES, MAX_URDF_BYTES};
    let urdf = study.robot_files().into_iter().map(|p| (p, MAX_URDF_BYTES));
    let catalogs = study
        .motor_catalogs()
        .into_iter()
        .map(|p| (p, MAX_CATALOG_BYTES));
    // (A file that cannot be read is refused where the study names it.)
    study.inputs = urdf
        .chain(catalogs)
        .filter_map(|(p, limit)| {
            let hash = crate::robots::pinned::read(Path::new(&p), limit).ok()?.hash;
            Some((p, hash))
        })
        .collect();
    if !study.inputs.is_empty() {
        let mut identity = canonical(text);
        for (_, hash) in &study.inputs {
            identity.push('\n');
            identity.push_str(hash);
        }
        study.hash = fnv1a_hex(identity.as_bytes());
    }
}

/// The study's content without comments, spacing or number spelling: the
/// parsed TOML as JSON, key order kept (it orders the axes; TOML writers
/// would move plain values ahead of tables and lose it).
/// Its hash names the study, so a comment does not block `--resume` while
/// any change of meaning does.
fn canonical(text: &str) -> String {
    toml::from_str::<toml::Table>(text)
        .ok()
        .and_then(|t| serde_json::to_string(&t).ok())
        .unwrap_or_else(|| text.to_string())
}

/// Best-effort location of a parameter's key in the text, for errors found
/// after parsing.
fn origin_offset(text: &str, key: &str) -> usize {
    let last = key.rsplit('.').next().unwrap_or(key);
    text.find(key).or_else(|| text.find(last)).unwrap_or(0)
}

pub(super) fn table<'a, 'i>(
    cx: &Ctx,
    v: &'a Spanned<DeValue<'i>>,
    what: &str,
) -> Result<&'a DeTable<'i>, StudyError> {
    match v.get_ref() {
        DeValue::Table(t) => Ok(t),
        other => Err(cx.err(
            v.span().start,
            format!("{what} must be a table, got a {}", other.type_str()),
        )),
    }
}

pub(super) fn string(cx: &Ctx, v: &Spanned<DeValue>, what: &str) -> Result<String, StudyError> {
    match v.get_ref() {
        DeValue::String(s) => Ok(s.to_string()),
        other => Err(cx.err(
            v.span().start,
            format!("`{what}` must be a string, got a {}", other.type_str()),
        )),
    }
}

pub(super) fn non_negative_int(
    cx: &Ctx,
    v: &Spanned<DeValue>,
    what: &str,
) -> Result<u64, StudyError> {
    match convert(cx, v)? {
        Value::Int(i) if i >= 0 => Ok(i as u64),
        // TOML's `5e9` is a float: say so, or "got 5000000000" reads as an
        // integer refused.
        Value::Float(f) if f >= 0.0 && f.fract() == 0.0 && f < i64::MAX as f64 => Err(cx.err(
            v.span().start,
            format!("`{what}` must be a non-negative integer, got {}, a float: write it as an integer, e.g. {}", shown(f), crate::names::grouped(f as u64)),
        )),
        other => Err(cx.err(
            v.span().start,
            format!("`{what}` must be a non-negative integer, got {other}"),
        )),
    }
}

/// Walks nested/dotted keys into canonical parameter names. With `axes`, a
/// table that is not a parameter's range is descended; otherwise only tables.
fn flatten<'a, 'i>(
    cx: &Ctx,
    t: &'a DeTable<'i>,
    prefix: &str,
    out: &mut Vec<(&'static ParamSpec, usize, &'a Spanned<DeValue<'i>>)>,
    axes: bool,
) -> Result<(), StudyError> {
    for (k, v) in t.iter() {
        let name = if prefix.is_empty() {
            k.get_ref().to_string()
        } else {
            format!("{prefix}.{}", k.get_ref())
        };
        let is_range = matches!(v.get_ref(), DeValue::Table(t) if t.get("start").is_some() || t.get("min").is_some());
        // `robot` is a parameter and the prefix of others: `robot.payload = …`
        // arrives as `robot = { payload = … }`, a table to descend into.
        let prefix_table = matches!(v.get_ref(), DeValue::Table(_))
            && !(axes && is_range)
            && PARAMS
                .iter()
                .any(|p| p.name.starts_with(&format!("{name}.")));
        if let Some(spec) = PARAMS.iter().find(|p| p.name == name) {
            if !prefix_table {
                out.push((spec, k.span().start, v));
                continue;
            }
        }
        match v.get_ref() {
            DeValue::Table(inner)
                if !(axes && is_range)
                    && PARAMS
                        .iter()
                        .any(|p| p.name.starts_with(&format!("{name}."))) =>
            {
                flatten(cx, inner, &name, out, axes)?
            }
            _ => {
                let hint = did_you_mean(&name);
                let robot_hint = if name.starts_with("robot.")
                    && !name.contains("payload")
                    && !name.contains("friction")
                {
                    " (a robot of your own goes in a `[robot]` table with `[motors]`)"
                } else {
                    ""
                };
                return Err(cx.err(k.span().start, format!("unknown parameter `{name}`{hint}{robot_hint} (`armsweep params` lists every parameter)")));
            }
        }
    }
    Ok(())
}

/// A TOML value as a parameter value (arrays of numbers become per-joint lists).
pub(super) fn convert(cx: &Ctx, v: &Spanned<DeValue>) -> Result<Value, StudyError> {
    let at = v.span().start;
    Ok(match v.get_ref() {
        DeValue::String(s) => Value::Text(s.to_string()),
        DeValue::Boolean(b) => Value::Bool(*b),
        DeValue::Integer(i) => {
            let digits = i.as_str().replace('_', "");
            let digits = digits
                .trim_start_matches("0x")
                .trim_start_matches("0o")
                .trim_start_matches("0b");
            Value::Int(
                i64::from_str_radix(digits, i.radix())
                    .map_err(|_| cx.err(at, format!("integer `{}` out of range", i.as_str())))?,
            )
        }
        DeValue::Float(f) => {
            let t = f.as_str().replace('_', "");
            Value::Float(
                t.parse::<f64>()
                    .map_err(|_| cx.err(at, format!("bad number `{t}`")))?,
            )
        }
        // A list of names (motor.model per joint) is one text, comma-separated.
        DeValue::Array(a)
            if !a.is_empty() && a.iter().all(|x| matches!(x.get_ref(), DeValue::String(_))) =>
        {
            Value::Text(
                a.iter()
                    .map(|x| match x.get_ref() {
                        DeValue::String(s) => s.to_string(),
                        _ => unreachable!("all strings"),
                    })
                    .collect::<Vec<_>>()
                    .join(","),
            )
        }
        DeValue::Array(a) => Value::List(numbers(cx, a)?),
        other => {
            return Err(cx.err(
                at,
                format!(
                    "expected a number, string, boolean or list of numbers, got a {}",
                    other.type_str()
                ),
            ))
        }
    })
}

fn numbers(cx: &Ctx, a: &DeArray) -> Result<Vec<f64>, StudyError> {
    a.iter()
        .map(|x| match convert(cx, x)? {
            Value::Int(i) => Ok(i as f64),
            Value::Float(f) => Ok(f),
            other => Err(cx.err(
                x.span().start,
                format!("a per-joint list holds numbers, got {other}"),
            )),
        })
        .collect()
}

/// An axis: a list of values or a range table.
fn axis_values(
    cx: &Ctx,
    spec: &'static ParamSpec,
    v: &Spanned<DeValue>,
    limit: (u64, u64),
) -> Result<Vec<Value>, StudyError> {
    let values: Vec<(usize, Value)> = match v.get_ref() {
        DeValue::Array(a) => {
            if a.is_empty() {
                return Err(cx.err(
                    v.span().start,
                    format!("axis `{}` is empty: give at least one value", spec.name),
                ));
            }
            if a.len() as u64 > MAX_AXIS_VALUES {
                return Err(cx.err(
                    v.span().start,
                    format!("axis `{}` has {} values, more than the {MAX_AXIS_VALUES} one axis takes: cross two axes, or sample the parameter in `[sample]`", spec.name, a.len()),
                ));
            }
            a.iter()
                .map(|x| Ok((x.span().start, convert(cx, x)?)))
                .collect::<Result<_, StudyError>>()?
        }
        DeValue::Table(t) => range(cx, spec, t, v.span().start, limit)?
            .into_iter()
            .map(|x| (v.span().start, Value::Float(x)))
            .collect(),
        other => {
            return Err(cx.err(v.span().start, format!("axis `{}` must be a list `[a, b, ...]` or a range `{{ start, stop, num }}` / `{{ start, stop, step }}`, got a {}", spec.name, other.type_str())));
        }
    };
    let values: Vec<(usize, Value)> = values
        .into_iter()
        .map(|(off, x)| {
            let x = match (spec.kind, x) {
                (Kind::Int, Value::Float(f)) if f.fract() == 0.0 => Value::Int(f as i64),
                (_, x) => x,
            };
            check(spec, x)
                .map_err(|e| cx.err(off, e.to_string()))
                .and_then(|x| urdf_value(cx, spec, off, x))
                .map(|x| (off, x))
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(values.into_iter().map(|(_, x)| x).collect())
}

/// A `robot` value naming a URDF file, taken relative to the study file's
/// folder and read now, so that a file armsweep cannot simulate is the
/// study's error at the value (exit 2), not every case's.
fn urdf_value(cx: &Ctx, spec: &ParamSpec, off: usize, v: Value) -> Result<Value, StudyError> {
    match (spec.kind, &v) {
        (Kind::Robot(_), Value::Text(p)) if crate::robots::is_urdf(p) => {
            let path = Path::new(p);
            let full = if path.is_absolute() {
                path.to_path_buf()
            } else {
                cx.file.parent().unwrap_or(Path::new("")).join(path)
            };
            let recorded = recorded_path(cx, off, "robot", p, &full)?;
            cx.urdf_files
                .borrow_mut()
                .push((off, p.clone(), full.clone()));
            Ok(Value::Text(recorded))
        }
        // A motor catalogue: relative to the study file, read now.
        (Kind::Catalog, Value::Text(p)) => {
            let path = Path::new(p);
            let full = if path.is_absolute() {
                path.to_path_buf()
            } else {
                cx.file.parent().unwrap_or(Path::new("")).join(path)
            };
            if cx.check_files {
                crate::robots::catalog::cached(&full)
                    .map_err(|e| cx.err(off, format!("`motor.catalog = \"{p}\"`: {e}")))?;
            }
            // The absolute path where the file is there to resolve it.
            let full = std::fs::canonicalize(&full).unwrap_or(full);
            Ok(Value::Text(recorded_path(
                cx,
                off,
                "motor.catalog",
                p,
                &full,
            )?))
        }
        _ => Ok(v),
    }
}

/// The text the results record for the file `written` (`key = "written"`
/// at `off`) resolves to, `full`: refused when it is not UTF-8 or holds a
/// control or invisible formatting character (the study's folder may), as
/// `--set` refuses such a path, so that every recorded path reruns its case
/// (`armsweep best`'s `rerun:` commands name it).
fn recorded_path(
    cx: &Ctx,
    off: usize,
    key: &str,
    written: &str,
    full: &Path,
) -> Result<String, StudyError> {
    let text = full.to_str().ok_or_else(|| {
        cx.err(
            off,
            format!("`{key} = \"{written}\"` resolves to {}, which is not valid UTF-8: the results record the path as text; move the file or the study to a folder whose name is UTF-8", full.display()),
        )
    })?;
    match crate::names::text::forbidden_char(text) {
        Some(c) => Err(cx.err(
            off,
            format!(
                "`{key} = \"{written}\"` resolves to {text:?}, which holds {}: a path armsweep records has no control characters or invisible formatting characters; rename the folder",
                crate::names::text::describe(c)
            ),
        )),
        None => Ok(text.to_string()),
    }
}

/// Reads every URDF file the study names, with the study's
/// `robot.tip_link` (from `[base]` or `[robot]`), so that a file armsweep
/// cannot simulate is the study's error at its value (exit 2). A tip link
/// on an axis is checked value by value when the study is validated.
fn check_urdf_files(
    cx: &Ctx,
    base: &Settings,
    tip_offset: Option<usize>,
    grid: &[Axis],
    zips: &[Vec<Axis>],
) -> Result<(), StudyError> {
    const TIP: &str = "robot.tip_link";
    if grid
        .iter()
        .chain(zips.iter().flatten())
        .any(|a| a.spec.name == TIP)
    {
        return Ok(());
    }
    let tip = match base.get(TIP) {
        Some(Value::Text(t)) => Some(t.as_str()),
        _ => None,
    };
    for (off, written, full) in cx.urdf_files.borrow().iter() {
        crate::robots::urdf_robot(full, tip).map_err(|e| {
            // A link the file lacks is the tip link's line; anything else the file's.
            match tip_offset.filter(|_| e.message.contains("robot.tip_link = ")) {
                Some(at) => cx.err(at, format!("`robot.tip_link` with `{written}`: {e}")),
                None => cx.err(*off, format!("`robot = \"{written}\"`: {e}")),
            }
        })?;
    }
    Ok(())
}

/// `[robot] urdf = "FILE.urdf"` with optional `tip_link` and `payload`: the
/// base values it stands for.
fn urdf_robot_table(
    cx: &Ctx,
    r: &Spanned<DeValue>,
) -> Result<Vec<(&'static ParamSpec, Value)>, StudyError> {
    let DeValue::Table(t) = r.get_ref() else {
        unreachable!("only a table has an `urdf` key");
    };
    let mut out = Vec::new();
    for (k, v) in t.iter() {
        let (name, what) = match k.get_ref().as_ref() {
            "urdf" => ("robot", "a URDF file's path"),
            "tip_link" => ("robot.tip_link", "a link's name"),
            "payload" => ("robot.payload", "a mass [kg]"),
            other => {
                let hint = hint_among(other, ["urdf", "tip_link", "payload"].into_iter());
                return Err(cx.err(k.span().start, format!("`[robot] {other}`: a URDF robot table takes urdf, tip_link and payload{hint}; the arm's links come from the file")));
            }
        };
        let spec = crate::params::find(name).expect("a parameter of the table");
        let value = convert(cx, v)
            .map_err(|e| {
                cx.err(
                    v.span().start,
                    format!("`[robot] {}`: {}", k.get_ref(), e.message),
                )
            })
            .and_then(|x| {
                check(spec, x).map_err(|e| {
                    cx.err(
                        v.span().start,
                        format!("`[robot] {}` ({what}): {e}", k.get_ref()),
                    )
                })
            })?;
        if name == "robot" && !matches!(&value, Value::Text(p) if crate::robots::is_urdf(p)) {
            return Err(cx.err(
                v.span().start,
                "`[robot] urdf` must be a URDF file's path, ending in .urdf",
            ));
        }
        let value = urdf_value(cx, spec, v.span().start, value)?;
        out.push((spec, value));
    }
    Ok(out)
}

pub(super) fn number_field(
    cx: &Ctx,
    t: &DeTable,
    key: &str,
    at: usize,
) -> Result<Option<f64>, StudyError> {
    match t.get(key) {
        None => Ok(None),
        Some(v) => match convert(cx, v)? {
            Value::Int(i) => Ok(Some(i as f64)),
            Value::Float(f) if f.is_finite() => Ok(Some(f)),
            other => Err(cx.err(
                v.span().start.max(at),
                format!("`{key}` must be a finite number, got {other}"),
            )),
        },
    }
}

/// The most cases a study may have, whatever its `max_cases`: its folder
/// holds them as parts of at most 65,536 cases, and the run lists its parts
/// (10^12 cases are 15 million parts).
pub const MAX_STUDY_CASES: u64 = 1_000_000_000_000;

/// The most values one axis takes: its values are held in memory for the
/// whole run (about 150 bytes each while the study loads). Studies denser
/// than this cross several axes or sample (`[sample]`).
pub const MAX_AXIS_VALUES: u64 = 10_000_000;

/// `{ start, stop, num [, scale = "log"] }` or `{ start, stop, step }`.
/// A range's values, counted before any is made: a range longer than the
/// budget the axes before it leave (`limit` = (budget, the study's
/// max_cases)), or than [`MAX_AXIS_VALUES`], is refused in constant memory.
fn range(
    cx: &Ctx,
    spec: &ParamSpec,
    t: &DeTable,
    at: usize,
    (budget, max_cases): (u64, u64),
) -> Result<Vec<f64>, StudyError> {
    let too_many = |count: f64| {
        cx.err(
            at,
            format!(
                "the range for `{}` has {} values: alone or with the axes before it, the study would have more than max_cases = {max_cases} cases; shrink the range or raise `[study] max_cases`",
                spec.name,
                shown(count.round())
            ),
        )
    };
    let too_long = |count: f64| {
        cx.err(
            at,
            format!(
                "the range for `{}` has {} values, more than the {MAX_AXIS_VALUES} one axis takes (an axis's values are held in memory): use a coarser range, cross two axes, or sample the parameter in `[sample]` (method = \"random\" holds no table)",
                spec.name,
                shown(count.round())
            ),
        )
    };
    for (k, _) in t.iter() {
        if !["start", "stop", "num", "step", "scale"].contains(&k.get_ref().as_ref()) {
            return Err(cx.err(k.span().start, format!("unknown range key `{}`: a range is {{ start, stop, num }}, {{ start, stop, num, scale = \"log\" }} or {{ start, stop, step }}", k.get_ref())));
        }
    }
    let (Some(start), Some(stop)) = (
        number_field(cx, t, "start", at)?,
        number_field(cx, t, "stop", at)?,
    ) else {
        return Err(cx.err(
            at,
            format!("range for `{}` needs `start` and `stop`", spec.name),
        ));
    };
    let log = match t.get("scale") {
        None => false,
        Some(v) => match v.get_ref() {
            DeValue::String(s) if s.as_ref() == "log" => true,
            DeValue::String(s) if s.as_ref() == "linear" => false,
            _ => return Err(cx.err(v.span().start, "`scale` is \"linear\" or \"log\"")),
        },
    };
    match (
        number_field(cx, t, "num", at)?,
        number_field(cx, t, "step", at)?,
    ) {
        (Some(num), None) => {
            if num < 1.0 || num.fract() != 0.0 {
                return Err(cx.err(
                    at,
                    format!("`num` must be a positive integer, got {}", shown(num)),
                ));
            }
            if num > budget as f64 {
                return Err(too_many(num));
            }
            if num > MAX_AXIS_VALUES as f64 {
                return Err(too_long(num));
            }
            let num = num as usize;
            if log && (start <= 0.0 || stop <= 0.0) {
                return Err(cx.err(
                    at,
                    format!(
                        "a log range needs start > 0 and stop > 0, got {} and {}",
                        shown(start),
                        shown(stop)
                    ),
                ));
            }
            Ok((0..num)
                .map(|i| {
                    let f = if num == 1 {
                        0.0
                    } else {
                        i as f64 / (num - 1) as f64
                    };
                    if log {
                        start * (stop / start).powf(f)
                    } else {
                        start + (stop - start) * f
                    }
                })
                .collect())
        }
        (None, Some(step)) => {
            if log {
                return Err(cx.err(at, "`scale = \"log\"` goes with `num`, not `step`"));
            }
            if step == 0.0 || (stop - start) * step < 0.0 {
                return Err(cx.err(
                    at,
                    format!(
                        "`step` = {} never reaches stop = {} from start = {}",
                        shown(step),
                        shown(stop),
                        shown(start)
                    ),
                ));
            }
            let count = ((stop - start) / step + 1e-9).floor() + 1.0;
            if count.is_nan() || count > budget as f64 {
                return Err(too_many(count));
            }
            if count > MAX_AXIS_VALUES as f64 {
                return Err(too_long(count));
            }
            Ok((0..count as usize)
                .map(|i| start + step * i as f64)
                .collect())
        }
        _ => Err(cx.err(
            at,
            format!(
                "range for `{}` needs exactly one of `num` or `step`",
                spec.name
            ),
        )),
    }
}

/// `[sample]`; `budget` is how many cases the other axes leave within
/// `max_cases`, checked before anything is sized by `count`.
fn sample(
    cx: &Ctx,
    t: &DeTable,
    (seed, budget): (u64, u64),
    taken: &mut impl FnMut(&Ctx, &'static ParamSpec, usize, &str) -> Result<(), StudyError>,
) -> Result<Sample, StudyError> {
    let method = match t.get("method") {
        None => SampleMethod::LatinHypercube,
        Some(v) => match v.get_ref() {
            DeValue::String(s) if s.as_ref() == "lhs" => SampleMethod::LatinHypercube,
            DeValue::String(s) if s.as_ref() == "random" => SampleMethod::Random,
            _ => {
                return Err(cx.err(
                    v.span().start,
                    "`method` is \"lhs\" (Latin hypercube) or \"random\"",
                ))
            }
        },
    };
    let count = match t.get("count") {
        Some(v) => non_negative_int(cx, v, "[sample] count")?,
        None => return Err(cx.err(0, "`[sample]` needs `count = N`")),
    };
    if count == 0 {
        return Err(cx.err(
            t.get("count").unwrap().span().start,
            "`[sample] count` must be at least 1",
        ));
    }
    if count > budget {
        return Err(cx.err(
            t.get("count").unwrap().span().start,
            format!("`[sample] count = {count}` with the study's other axes makes more than max_cases cases (at most {budget} samples fit): lower the count or raise `[study] max_cases`"),
        ));
    }
    let mut rest = DeTable::default();
    for (k, v) in t.iter() {
        if k.get_ref() != "method" && k.get_ref() != "count" {
            rest.insert(k.clone(), v.clone());
        }
    }
    let mut entries = Vec::new();
    flatten(cx, &rest, "", &mut entries, true)?;
    let mut params = Vec::new();
    for (spec, key_off, v) in entries {
        taken(cx, spec, key_off, "[sample]")?;
        if !matches!(spec.kind, Kind::Float | Kind::PerJoint) {
            return Err(cx.err(
                key_off,
                format!(
                    "`{}` is not a number and cannot be sampled; put it on a [grid] axis",
                    spec.name
                ),
            ));
        }
        let tt = table(cx, v, spec.name)?;
        let (Some(min), Some(max)) = (
            number_field(cx, tt, "min", key_off)?,
            number_field(cx, tt, "max", key_off)?,
        ) else {
            return Err(cx.err(
                v.span().start,
                format!(
                    "sampled `{}` needs {{ min, max }} (and optionally scale = \"log\")",
                    spec.name
                ),
            ));
        };
        let log = matches!(tt.get("scale").map(|s| s.get_ref()), Some(DeValue::String(s)) if s.as_ref() == "log");
        // (min and max are finite here, so `min >= max` is the whole test.)
        if min >= max || (log && min <= 0.0) {
            return Err(cx.err(
                v.span().start,
                format!(
                    "sampled `{}` needs min < max{}, got {} and {}",
                    spec.name,
                    if log { " and min > 0 (log scale)" } else { "" },
                    shown(min),
                    shown(max)
                ),
            ));
        }
        for x in [min, max] {
            check(spec, Value::Float(x)).map_err(|e| cx.err(v.span().start, e.to_string()))?;
        }
        params.push(SampledParam {
            spec,
            min,
            max,
            log,
        });
    }
    let lhs = if method == SampleMethod::LatinHypercube {
        // The table is held for the whole run: bounded before it is made.
        let count_at = t.get("count").unwrap().span().start;
        let bytes = sampling::lhs_bytes(params.len(), count);
        let gib = |b: u64| b as f64 / (1u64 << 30) as f64;
        if bytes > sampling::MAX_LHS_BYTES {
            return Err(cx.err(count_at, format!(
                "`[sample] count = {count}` with {} sampled parameter{} needs a Latin hypercube table of {:.1} GiB (count × parameters × 8 bytes), more than the {:.0} GiB armsweep holds: lower the count, or use method = \"random\", which holds no table",
                params.len(),
                if params.len() == 1 { "" } else { "s" },
                gib(bytes),
                gib(sampling::MAX_LHS_BYTES)
            )));
        }
        sampling::latin_hypercube(seed, params.len(), count as usize).map_err(|e| {
            cx.err(count_at, format!(
                "`[sample] count = {count}`: the Latin hypercube table of {:.1} GiB cannot be had ({e}): lower the count, or use method = \"random\", which holds no table",
                gib(bytes)
            ))
        })?
    } else {
        Vec::new()
    };
    Ok(Sample {
        method,
        count,
        params,
        lhs,
    })
}

/// The longest `where` or `[derive]` expression taken [characters].
pub const MAX_EXPRESSION_CHARS: usize = 2_000;
/// The deepest expression tree taken (operators inside operators).
pub const MAX_EXPRESSION_DEPTH: usize = 64;

fn expression_tree(
    cx: &Ctx,
    at: usize,
    expression: &str,
) -> Result<evalexpr::Node<DefaultNumericTypes>, StudyError> {
    // Bounded before parsing: evaluation recurses over the tree, and a
    // worker thread's stack is finite.
    let chars = expression.chars().count();
    if chars > MAX_EXPRESSION_CHARS {
        return Err(cx.err(
            at,
            format!("the expression has {chars} characters, more than the {MAX_EXPRESSION_CHARS} taken: split it into several `where` entries or `[derive]` steps"),
        ));
    }
    let mut nesting = 0usize;
    for c in expression.chars() {
        match c {
            '(' => nesting += 1,
            ')' => nesting = nesting.saturating_sub(1),
            _ => {}
        }
        if nesting > MAX_EXPRESSION_DEPTH {
            return Err(cx.err(
                at,
                format!("the expression nests parentheses more than {MAX_EXPRESSION_DEPTH} deep"),
            ));
        }
    }
    if let Some(c) = crate::names::text::forbidden_char(expression) {
        return Err(cx.err(
            at,
            format!(
                "the expression holds {}: an expression has no control characters or invisible formatting characters",
                crate::names::text::describe(c)
            ),
        ));
    }
    let (rewritten, _) = super::expression::rewrite_stars(expression);
    let mut tree = build_operator_tree::<DefaultNumericTypes>(&rewritten).map_err(|e| {
        cx.err(
            at,
            format!("cannot read the expression `{expression}`: {}", explain(&e)),
        )
    })?;
    one_expression(&tree).map_err(|m| {
        cx.err(
            at,
            format!("`{expression}`: {m} (one `where` entry per condition, or conditions joined with &&)"),
        )
    })?;
    let mut stack = vec![(&tree, 1usize)];
    while let Some((node, depth)) = stack.pop() {
        if depth > MAX_EXPRESSION_DEPTH {
            return Err(cx.err(
                at,
                format!("the expression is more than {MAX_EXPRESSION_DEPTH} operators deep: split it into several `where` entries or `[derive]` steps"),
            ));
        }
        stack.extend(node.children().iter().map(|c| (c, depth + 1)));
    }
    let each = super::expression::prepare(&mut tree)
        .map_err(|m| cx.err(at, format!("`{expression}`: {m}")))?;
    if !each.is_empty() {
        return Err(cx.err(
            at,
            format!("`{expression}`: all(…) and any(…) are for requirements on results; over a per-joint parameter use max(…) or min(…), e.g. `max(motor.gear_ratio_j*) <= 50`"),
        ));
    }
    for id in tree.iter_variable_identifiers() {
        if let Some(stem) = super::expression::star_stem(id) {
            if !PARAMS
                .iter()
                .any(|p| p.name == stem && matches!(p.kind, crate::params::Kind::PerJoint))
            {
                let per_joint = PARAMS
                    .iter()
                    .filter(|p| matches!(p.kind, crate::params::Kind::PerJoint))
                    .map(|p| p.name);
                let hint = hint_among(stem, per_joint);
                return Err(cx.err(
                    at,
                    format!("expression `{expression}`: `{stem}_j*` needs a per-joint parameter, and `{stem}` is not one{hint}"),
                ));
            }
            continue;
        }
        if !PARAMS.iter().any(|p| p.name == id) {
            let hint = hint_among(id, PARAMS.iter().map(|p| p.name));
            return Err(cx.err(
                at,
                format!("expression `{expression}` uses unknown parameter `{id}`{hint}"),
            ));
        }
    }
    // A trial evaluation with every parameter at 1 finds incomplete
    // expressions (`payload_error <= `) here, at the expression, rather than
    // in the first case that evaluates it. Type errors are left to the cases,
    // where parameters have their real values.
    let mut trial = evalexpr::HashMapContext::<DefaultNumericTypes>::new();
    super::expression::add_functions(&mut trial);
    for id in tree.iter_variable_identifiers() {
        use evalexpr::ContextWithMutableVariables;
        let one = evalexpr::Value::Float(1.0);
        let v = match super::expression::star_stem(id) {
            Some(_) => evalexpr::Value::Tuple(vec![one]),
            None => one,
        };
        let _ = trial.set_value(id.to_string(), v);
    }
    if let Err(e) = tree.eval_with_context(&trial) {
        if is_malformed(&e) {
            return Err(cx.err(
                at,
                format!("cannot read the expression `{expression}`: {}", explain(&e)),
            ));
        }
    }
    Ok(tree)
}

/// Refuses what makes an expression more than one expression: `;`, which
/// chains expressions of which only the last counts (`a; b` would apply
/// `b` alone), an assignment (`=`, `+=`, ...: a comparison is `==`), and a
/// tuple (`a, b`) anywhere but as a function's arguments.
pub(super) fn one_expression(tree: &evalexpr::Node<DefaultNumericTypes>) -> Result<(), String> {
    use evalexpr::Operator as O;
    // (node, whether it is a function's argument list: the child of a
    // function, through parentheses).
    let mut stack = vec![(tree, false)];
    while let Some((node, arguments)) = stack.pop() {
        let refusal = match node.operator() {
            O::Chain => Some("`;` chains expressions and only the last would count"),
            O::Assign => Some("`=` assigns a value (a comparison is `==`)"),
            O::AddAssign
            | O::SubAssign
            | O::MulAssign
            | O::DivAssign
            | O::ModAssign
            | O::ExpAssign
            | O::AndAssign
            | O::OrAssign => Some("an assignment (`+=`, `-=`, ...) is not an expression"),
            O::Tuple if !arguments => {
                Some("`,` outside a function's arguments makes a list of expressions")
            }
            _ => None,
        };
        if let Some(r) = refusal {
            return Err(format!("{r}: write one expression"));
        }
        let passes = match node.operator() {
            O::FunctionIdentifier { .. } => true,
            O::RootNode => arguments,
            _ => false,
        };
        stack.extend(node.children().iter().map(|c| (c, passes)));
    }
    Ok(())
}

/// Whether an evaluation error says the expression itself is malformed (an
/// operand or argument missing, an unknown function) rather than that a
/// value has the wrong type.
pub(super) fn is_malformed(e: &evalexpr::EvalexprError<DefaultNumericTypes>) -> bool {
    use evalexpr::EvalexprError as E;
    matches!(
        e,
        E::WrongOperatorArgumentAmount { .. }
            | E::WrongFunctionArgumentAmount { .. }
            | E::FunctionIdentifierNotFound(_)
            | E::AppendedToLeafNode
            | E::PrecedenceViolation
            | E::MissingOperatorOutsideOfBrace
    )
}

/// An expression evaluator's error in the project's words.
pub(super) fn explain(e: &evalexpr::EvalexprError<DefaultNumericTypes>) -> String {
    use evalexpr::EvalexprError as E;
    match e {
        E::WrongOperatorArgumentAmount { expected, actual } => format!(
            "an operator needs {expected} operand{} and has {actual}: is a value missing?",
            if *expected == 1 { "" } else { "s" }
        ),
        E::WrongFunctionArgumentAmount { expected, actual } => format!(
            "a function takes {}..={} arguments and got {actual}",
            expected.start(),
            expected.end()
        ),
        E::FunctionIdentifierNotFound(f) => format!(
            "there is no function `{f}` (math functions are written math::sqrt, math::ln, math::pow, ...)"
        ),
        E::VariableIdentifierNotFound(v) => {
            format!("`{v}` has no value in this case: give it in [base] or on an axis")
        }
        E::UnmatchedLBrace | E::UnmatchedRBrace => "the parentheses do not match".into(),
        E::UnmatchedDoubleQuote => "a string is not closed with \"".into(),
        E::ExpectedNumber { actual } | E::ExpectedFloat { actual } | E::ExpectedInt { actual } => {
            format!("{actual} is not a number")
        }
        E::ExpectedBoolean { actual } => format!("{actual} is not true or false"),
        E::WrongTypeCombination { operator, actual } => format!(
            "`{operator:?}` cannot combine {}",
            actual
                .iter()
                .map(|t| format!("{t:?}").to_lowercase())
                .collect::<Vec<_>>()
                .join(" and ")
        ),
        E::AppendedToLeafNode | E::PrecedenceViolation | E::MissingOperatorOutsideOfBrace => {
            "two values or operators in a row where one was expected".into()
        }
        other => {
            let t = other.to_string();
            let mut c = t.chars();
            match c.next() {
                Some(f) => f.to_lowercase().chain(c).collect(),
                None => t,
            }
        }
    }
}
