//! A motor catalogue: a CSV file of real motors, one per row, read by
//! header (docs/model.md, "A motor catalogue").
//!
//! ```text
//! # comment lines start with #
//! name,ra,la,ki,kb,jm,bm,i_cont,i_peak,price
//! RE40-148877,0.299,8.2e-5,0.0302,0.0302,1.42e-5,,5.77,80.2,420
//! ```
//!
//! Columns: `name`, `ra` [ohm], `la` [H], `ki` [N m/A], `kb`
//! [V s/rad] or `kn` [rad/s/V] (the speed constant, kb = 1/kn), `jm`
//! [kg m^2], `bm` [N m s/rad], `i_cont` and `i_peak` [A]; or `k` for a
//! motor whose ki and kb are one constant (SI), in place of `ki` and
//! `kb`. A header without brackets is in SI; one with a unit in brackets
//! (`ki [mNm/A]`, grammar in [`super::units`]) is converted to SI, and a
//! unit that is unknown or does not fit the column is refused at the
//! header's line. `la`, `bm`,
//! `i_cont` and `i_peak` may be empty (0 for `la` and `bm`, no rating for
//! the currents); `ra`, `ki`, `kb` and `jm` must be positive numbers.
//! Other columns (price, mass, part number) are kept as text with the
//! motor, and their units; the results carry them as `motor_<column>_jN`
//! ([`Catalog::extra_column_stem`]). Fields may be double-quoted (`"a, b"`, `""` for a quote).

use std::collections::HashMap;
use std::path::Path;
use std::sync::Arc;

use super::units::{self, Dimension, Unit};

/// One catalogue motor.
#[derive(Clone, Debug, PartialEq)]
pub struct CatalogMotor {
    pub name: String,
    /// 1-based line of its row.
    pub line: usize,
    /// [ohm].
    pub ra: f64,
    /// [H]; 0 when not given.
    pub la: f64,
    /// [N m/A].
    pub ki: f64,
    /// [V s/rad].
    pub kb: f64,
    /// [kg m^2].
    pub jm: f64,
    /// [N m s/rad]; 0 when not given.
    pub bm: f64,
    /// Continuous current rating [A], when given.
    pub i_cont: Option<f64>,
    /// Peak current rating [A], when given.
    pub i_peak: Option<f64>,
    /// The other columns' values, in `Catalog::extra_columns` order.
    pub extra: Vec<String>,
}

/// A catalogue file's motors.
#[derive(Clone, Debug, PartialEq)]
pub struct Catalog {
    /// The file, as given.
    pub file: String,
    pub motors: Vec<CatalogMotor>,
    /// Headers beyond the known columns, in file order.
    pub extra_columns: Vec<String>,
    /// Their units (the text in brackets, "" when none), same order.
    pub extra_units: Vec<String>,
    /// The units the known columns were given in, for those with brackets,
    /// in file order (the motors' values are in SI).
    pub column_units: Vec<ColumnUnit>,
    /// Motor name → its index in `motors`.
    by_name: HashMap<String, usize>,
}

/// Why a catalogue cannot be used: where, and what would be right.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{file}{}: {message}", line.map(|l| format!(":{l}")).unwrap_or_default())]
pub struct CatalogError {
    pub file: String,
    /// 1-based line at fault, when one is.
    pub line: Option<usize>,
    pub message: String,
}

/// A known column's unit as the header gave it.
#[derive(Clone, Debug, PartialEq)]
pub struct ColumnUnit {
    /// The column (`ki`).
    pub column: &'static str,
    /// The text in brackets (`mNm/A`).
    pub text: String,
    pub unit: Unit,
}

/// Why a header that is not a known column reads as one (so a motor
/// constant would silently travel as an extra column instead): its unit in
/// parentheses (`la (mH)`), or the name spelled with separators or without
/// them (`b_m`, `icont`, `I-Peak`). `None` for a known column itself and for
/// every other header.
fn lookalike(header: &str, as_written: &str) -> Option<String> {
    let known = |name: &str| COLUMNS.iter().map(|c| c.0).find(|c| *c == name);
    if known(header).is_some() {
        return None;
    }
    if let (Some((stem, _)), Some((_, rest))) = (header.split_once('('), as_written.split_once('('))
    {
        if let Some(col) = known(stem.trim()) {
            let unit = rest.trim_end().trim_end_matches(')').trim();
            return Some(format!("header `{as_written}` is the motor column `{col}` with its unit in parentheses: write `{col} [{unit}]` (units go in brackets)"));
        }
    }
    let squeezed: String = header
        .chars()
        .filter(|c| !matches!(c, '_' | '-' | ' '))
        .collect();
    COLUMNS
        .iter()
        .map(|c| c.0)
        .find(|c| c.replace('_', "") == squeezed)
        .map(|col| format!("header `{as_written}` reads as the motor column `{col}`: write `{col}` (or give your own column another name)"))
}

/// The known columns: name, whether a value is required (in a row, when
/// the column is present), whether it must be positive (otherwise
/// non-negative).
const COLUMNS: [(&str, bool, bool); 11] = [
    ("name", true, false),
    ("ra", true, true),
    ("la", false, false),
    ("ki", true, true),
    ("kb", true, true),
    ("jm", true, true),
    ("bm", false, false),
    ("i_cont", false, true),
    ("i_peak", false, true),
    ("kn", true, true),
    ("k", true, true),
];
const KI: usize = 3;
const KB: usize = 4;
const KN: usize = 9;
const K: usize = 10;

/// Per known column (after `name`): the dimensions its unit may have, what
/// it takes in words, and a header for an example.
fn column_kind(k: usize) -> (&'static [Dimension], &'static str, &'static str) {
    match k {
        1 => (&[Dimension::OHM], "a resistance (ohm)", "ra [mOhm]"),
        2 => (&[Dimension::HENRY], "an inductance (H)", "la [mH]"),
        KI => (
            &[Dimension::TORQUE_CONSTANT],
            "a torque constant (N m/A)",
            "ki [mNm/A]",
        ),
        KB => (
            &[Dimension::BACK_EMF_CONSTANT],
            "a back-EMF constant (V s/rad)",
            "kb [mV/rpm]",
        ),
        5 => (&[Dimension::INERTIA], "an inertia (kg m^2)", "jm [g cm^2]"),
        6 => (
            &[Dimension::VISCOUS_FRICTION],
            "a viscous friction (N m s/rad)",
            "bm [mNm/krpm]",
        ),
        7 | 8 => (&[Dimension::A], "a current (A)", "i_cont [mA]"),
        KN => (
            &[Dimension::SPEED_CONSTANT],
            "a speed constant (rad/s/V)",
            "kn [rpm/V]",
        ),
        _ => (
            &[Dimension::TORQUE_CONSTANT, Dimension::BACK_EMF_CONSTANT],
            "a torque constant (N m/A) or back-EMF constant (V s/rad), one number in SI",
            "k [mNm/A]",
        ),
    }
}

/// The unit of known column `k` from its raw header `raw` (`ki [mNm/A]`):
/// none without brackets (SI), or what is wrong.
fn column_unit(k: usize, raw: &str) -> Result<Option<Unit>, String> {
    let Some((_, rest)) = raw.split_once('[') else {
        return Ok(None);
    };
    let col = COLUMNS[k].0;
    let (takes_dims, takes, example) = column_kind(k);
    let takes = format!("`{col}` takes {takes}, e.g. `{example}`");
    let Some((text, after)) = rest.split_once(']') else {
        return Err(format!(
            "header `{raw}`: the unit's `]` is missing; {takes}"
        ));
    };
    if !after.trim().is_empty() {
        return Err(format!(
            "header `{raw}`: `{}` after the unit's `]`; {takes}",
            after.trim()
        ));
    }
    let text = text.trim();
    let unit = units::parse(text).map_err(|e| format!("header `{raw}`: {e}; {takes}"))?;
    if !takes_dims.contains(&unit.dimension) {
        let is = unit
            .dimension
            .name()
            .map(str::to_string)
            .unwrap_or_else(|| format!("of dimension {}", unit.dimension.in_base_units()));
        let radian = takes_dims.iter().any(|d| d.0[..4] == unit.dimension.0[..4]);
        return Err(format!(
            "header `{raw}`: `{text}` is {is}, but {takes}{}",
            if radian {
                " (the two differ by the radian, which armsweep counts: a speed is rad/s, `rpm` is 2\u{3c0} rad/min)"
            } else {
                ""
            }
        ));
    }
    Ok(Some(unit))
}

/// The most motors (rows) a catalogue holds.
pub const MAX_MOTORS: usize = 100_000;
/// The most columns a catalogue has.
pub const MAX_COLUMNS: usize = 100;
/// The longest field [bytes of UTF-8].
pub const MAX_FIELD_BYTES: usize = 1_000;

/// Reads the catalogue at `path`: a regular file of at most
/// [`crate::input::MAX_CATALOG_BYTES`].
pub fn load(path: &Path) -> Result<Catalog, CatalogError> {
    let file = path.display().to_string();
    let bytes = super::pinned::read(path, crate::input::MAX_CATALOG_BYTES)
        .map(|p| p.bytes.to_vec())
        .map_err(|e| CatalogError {
            file: file.clone(),
            line: None,
            message: format!("cannot read the motor catalogue: {e}"),
        })?;
    let text = String::from_utf8(bytes).map_err(|_| CatalogError {
        file: file.clone(),
        line: None,
        message: "not a text file (invalid UTF-8): a motor catalogue is CSV text".into(),
    })?;
    parse(&text, &file)
}

/// Splits one CSV line into fields (double quotes group, `""` is a quote).
fn fields(line: &str) -> Result<Vec<String>, String> {
    let mut out = Vec::new();
    let mut field = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                field.push('"');
            }
            ('"', true) => quoted = false,
            ('"', false) if field.trim().is_empty() => {
                field.clear();
                quoted = true;
            }
            (',', false) => out.push(std::mem::take(&mut field).trim().to_string()),
            (c, _) => field.push(c),
        }
    }
    if quoted {
        return Err("a quoted field is not closed (a `\"` is missing)".into());
    }
    out.push(field.trim().to_string());
    Ok(out)
}

/// Parses catalogue text; `file` names it in errors.
pub fn parse(text: &str, file: &str) -> Result<Catalog, CatalogError> {
    let err = |line: Option<usize>, message: String| CatalogError {
        file: file.to_string(),
        line,
        message,
    };
    // A byte-order mark, as spreadsheet programs write one, is no part of the header.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let Some((header_line, header)) = rows.next() else {
        return Err(err(
            None,
            format!(
                "the catalogue is empty: it needs a header row ({}) and one row per motor",
                names()
            ),
        ));
    };
    let raw_header = fields(header).map_err(|m| err(Some(header_line), m))?;
    if raw_header.len() > MAX_COLUMNS {
        return Err(err(
            Some(header_line),
            format!(
                "the header has {} columns, more than the {MAX_COLUMNS} a catalogue may have",
                raw_header.len()
            ),
        ));
    }
    within_field_limit(&raw_header).map_err(|m| err(Some(header_line), m))?;
    visible_text(&raw_header).map_err(|m| err(Some(header_line), m))?;
    let header: Vec<String> = raw_header
        .iter()
        .map(|h| {
            // `ra [ohm]` names the column `ra`.
            let stem = h.split('[').next().unwrap_or("").trim();
            stem.to_ascii_lowercase()
        })
        .collect();
    if let Some((i, m)) = header
        .iter()
        .enumerate()
        .find_map(|(i, h)| lookalike(h, raw_header[i].trim()).map(|m| (i, m)))
    {
        return Err(err(Some(header_line), format!("column {}: {m}", i + 1)));
    }
    let mut index = [usize::MAX; COLUMNS.len()];
    for (k, (col, _, _)) in COLUMNS.iter().enumerate() {
        match header.iter().position(|h| h == col) {
            Some(i) => index[k] = i,
            None if matches!(*col, "name" | "ra" | "jm") => {
                return Err(err(
                    Some(header_line),
                    format!(
                        "the header has no `{col}` column; a catalogue's columns are {}",
                        names()
                    ),
                ))
            }
            None => {}
        }
    }
    let has = |k: usize| index[k] != usize::MAX;
    let constants = if has(K) {
        let both: Vec<&str> = [KI, KB, KN]
            .into_iter()
            .filter(|&k| has(k))
            .map(|k| COLUMNS[k].0)
            .collect();
        if !both.is_empty() {
            return Err(err(
                Some(header_line),
                format!(
                    "the header has `k` (one constant for ki and kb) and `{}`: give `k` alone, or `ki` with one of `kb` and `kn`",
                    both.join("`, `")
                ),
            ));
        }
        Ok(())
    } else if !has(KI) {
        Err(format!(
            "the header has no `ki` column (the torque constant, N m/A), nor `k` (one constant for ki and kb); a catalogue's columns are {}",
            names()
        ))
    } else if has(KB) && has(KN) {
        Err("the header has both `kb` and `kn`: give the back-EMF constant once, as `kb` [V s/rad] or as the speed constant `kn` [rpm/V] (kb = 1/kn)".to_string())
    } else if !has(KB) && !has(KN) {
        Err(format!(
            "the header has no `kb` column (the back-EMF constant, V s/rad), nor `kn` (the speed constant, e.g. `kn [rpm/V]`); a catalogue's columns are {}",
            names()
        ))
    } else {
        Ok(())
    };
    constants.map_err(|m| err(Some(header_line), m))?;
    let mut unit = [None; COLUMNS.len()];
    let mut column_units = Vec::new();
    for (k, (col, _, _)) in COLUMNS.iter().enumerate().skip(1) {
        if has(k) {
            let raw = &raw_header[index[k]];
            unit[k] = column_unit(k, raw)
                .map_err(|m| err(Some(header_line), format!("column {}: {m}", index[k] + 1)))?;
            if let Some(u) = unit[k] {
                column_units.push((
                    index[k],
                    ColumnUnit {
                        column: col,
                        text: raw
                            .split_once('[')
                            .map_or("", |(_, r)| r)
                            .trim_end()
                            .trim_end_matches(']')
                            .trim()
                            .to_string(),
                        unit: u,
                    },
                ));
            }
        }
    }
    column_units.sort_by_key(|(i, _)| *i);
    let column_units: Vec<ColumnUnit> = column_units.into_iter().map(|(_, u)| u).collect();
    let mut seen: HashMap<&str, usize> = HashMap::with_capacity(header.len());
    for (i, h) in header.iter().enumerate() {
        if h.is_empty() {
            return Err(err(
                Some(header_line),
                format!("column {} has no name in the header", i + 1),
            ));
        }
        if let Some(j) = seen.insert(h, i) {
            return Err(err(
                Some(header_line),
                format!(
                    "the header names `{h}` twice (columns {} and {})",
                    j + 1,
                    i + 1
                ),
            ));
        }
    }
    let extra: Vec<usize> = (0..header.len())
        .filter(|&i| !COLUMNS.iter().any(|(c, _, _)| *c == header[i]))
        .collect();
    let extra_columns: Vec<String> = extra.iter().map(|&i| header[i].clone()).collect();
    let extra_units: Vec<String> = extra
        .iter()
        .map(|&i| {
            let h = &raw_header[i];
            h.split_once('[')
                .map(|(_, u)| u.trim_end().trim_end_matches(']').trim().to_string())
                .unwrap_or_default()
        })
        .collect();
    let mut stems: HashMap<String, usize> = HashMap::with_capacity(extra.len());
    for (&i, c) in extra.iter().zip(&extra_columns) {
        let stem = Catalog::extra_column_stem(c);
        if let Some(j) = stems.insert(stem.clone(), i) {
            return Err(err(
                Some(header_line),
                format!(
                    "columns {} `{}` and {} `{}` would both be the results column `{stem}_jN` (a column's name keeps its letters and digits): rename one",
                    j + 1,
                    raw_header[j],
                    i + 1,
                    raw_header[i]
                ),
            ));
        }
        if RESERVED.contains(&stem.as_str()) || stem == "motor_" {
            return Err(err(
                Some(header_line),
                format!(
                    "column {} `{c}` would be the results column `{stem}_jN`, which armsweep writes itself: rename it (e.g. `{c} (catalogue)`)",
                    i + 1
                ),
            ));
        }
    }
    let mut motors: Vec<CatalogMotor> = Vec::new();
    let mut by_name: HashMap<String, usize> = HashMap::new();
    for (line, row) in rows {
        if motors.len() == MAX_MOTORS {
            return Err(err(
                Some(line),
                format!("more than {MAX_MOTORS} motors, the most a catalogue holds: split it into several catalogues"),
            ));
        }
        let cells = fields(row).map_err(|m| err(Some(line), m))?;
        within_field_limit(&cells).map_err(|m| err(Some(line), m))?;
        visible_text(&cells).map_err(|m| err(Some(line), m))?;
        if cells.len() != header.len() {
            return Err(err(
                Some(line),
                format!(
                    "{} fields where the header has {}",
                    cells.len(),
                    header.len()
                ),
            ));
        }
        let cell = |k: usize| (index[k] != usize::MAX).then(|| cells[index[k]].as_str());
        let name = cell(0).unwrap_or_default().to_string();
        if name.is_empty() {
            return Err(err(Some(line), "the motor has no name".into()));
        }
        if name.contains(',') || name.chars().any(char::is_control) {
            return Err(err(
                Some(line),
                format!("motor name `{name}` holds a comma or a control character: motor.model lists names separated by commas, so a name cannot hold one"),
            ));
        }
        if let Some(&first) = by_name.get(&name) {
            return Err(err(
                Some(line),
                format!(
                    "motor `{name}` is listed twice (also at line {}): give each name once",
                    motors[first].line
                ),
            ));
        }
        by_name.insert(name.clone(), motors.len());
        let mut value = [None; COLUMNS.len()];
        for (k, (col, required, positive)) in COLUMNS.iter().enumerate().skip(1) {
            // A column the header leaves out (la, bm, a rating, the
            // constants' other spelling) has no value.
            let Some(text) = cell(k) else {
                continue;
            };
            if text.is_empty() {
                if *required {
                    return Err(err(
                        Some(line),
                        format!("motor `{name}` has no `{col}`: it is required"),
                    ));
                }
                continue;
            }
            let v: f64 = text.parse().map_err(|_| {
                err(
                    Some(line),
                    format!("motor `{name}`: `{col}` = `{text}` is not a number"),
                )
            })?;
            let ok = v.is_finite() && if *positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(err(
                    Some(line),
                    format!(
                        "motor `{name}`: `{col}` = {text} must be a finite {} number",
                        if *positive {
                            "positive"
                        } else {
                            "non-negative"
                        }
                    ),
                ));
            }
            // In SI: the header's unit, and kb = 1/kn.
            let si = unit[k].map_or(v, |u| u.to_si_written(text, v));
            let si = if k == KN { 1.0 / si } else { si };
            let ok = si.is_finite() && if *positive { si > 0.0 } else { si >= 0.0 };
            if !ok {
                let name_si = if k == KN { "kb = 1/kn" } else { col };
                return Err(err(
                    Some(line),
                    format!(
                        "motor `{name}`: `{col}` = {text} is {name_si} = {si:e} in SI, out of range: a finite {} number",
                        if *positive { "positive" } else { "non-negative" }
                    ),
                ));
            }
            value[k] = Some(si);
        }
        let at = |k: usize| value[k].unwrap_or(0.0);
        let (ki, kb) = match value[K] {
            Some(k) => (k, k),
            None => (at(KI), value[KB].or(value[KN]).unwrap_or(0.0)),
        };
        motors.push(CatalogMotor {
            name,
            line,
            ra: at(1),
            la: at(2),
            ki,
            kb,
            jm: at(5),
            bm: at(6),
            i_cont: value[7],
            i_peak: value[8],
            extra: extra.iter().map(|&i| cells[i].clone()).collect(),
        });
    }
    if motors.is_empty() {
        return Err(err(
            Some(header_line),
            "the catalogue has a header and no motor: add one row per motor".into(),
        ));
    }
    Ok(Catalog {
        file: file.to_string(),
        motors,
        extra_columns,
        extra_units,
        column_units,
        by_name,
    })
}

/// Refuses a field longer than [`MAX_FIELD_BYTES`].
fn within_field_limit(cells: &[String]) -> Result<(), String> {
    match cells.iter().position(|c| c.len() > MAX_FIELD_BYTES) {
        Some(i) => Err(format!(
            "field {} is {} bytes long, more than the {MAX_FIELD_BYTES} a catalogue's field may be",
            i + 1,
            cells[i].len()
        )),
        None => Ok(()),
    }
}

/// The `motor_*` result columns armsweep writes itself (parameters and
/// ratings), which a catalogue's extra column may not take.
const RESERVED: &[&str] = &[
    "motor_bandwidth",
    "motor_gear_ratio",
    "motor_vmax",
    "motor_model",
    "motor_catalog",
    "motor_ra",
    "motor_la",
    "motor_ki",
    "motor_kb",
    "motor_jm",
    "motor_bm",
    "motor_i_cont",
    "motor_i_peak",
];

/// Refuses a field holding a control or invisible formatting character
/// ([`crate::names::text::forbidden_char`]): catalogue text reaches the
/// results, reports and terminals.
fn visible_text(cells: &[String]) -> Result<(), String> {
    for (i, cell) in cells.iter().enumerate() {
        if let Some(c) = crate::names::text::forbidden_char(cell) {
            return Err(format!(
                "field {} holds {}: a catalogue's names and fields have no control characters or invisible formatting characters",
                i + 1,
                crate::names::text::describe(c)
            ));
        }
    }
    Ok(())
}

fn names() -> String {
    "name, ra, la, ki, kb (or kn), jm, bm, i_cont, i_peak (and k in place of ki and kb)".into()
}

impl Catalog {
    /// The results column stem of extra column `header`: `motor_` and the
    /// header in snake case (`part number` → `motor_part_number`), to which
    /// `_jN` is added per joint.
    pub fn extra_column_stem(header: &str) -> String {
        let mut stem = String::from("motor_");
        for c in header.chars() {
            match c {
                c if c.is_ascii_alphanumeric() => stem.push(c.to_ascii_lowercase()),
                _ if stem.ends_with('_') => {}
                _ => stem.push('_'),
            }
        }
        while stem.len() > "motor_".len() && stem.ends_with('_') {
            stem.pop();
        }
        stem
    }

    /// The index in `motors` of the motor called `name`.
    pub fn position(&self, name: &str) -> Option<usize> {
        self.by_name.get(name).copied()
    }

    /// The motor called `name`, or an error with the nearest names.
    pub fn motor(&self, name: &str) -> Result<&CatalogMotor, CatalogError> {
        self.position(name).map(|i| &self.motors[i]).ok_or_else(|| {
            let hint = crate::names::hint_among(name, self.motors.iter().map(|m| m.name.as_str()));
            CatalogError {
                file: self.file.clone(),
                line: None,
                message: format!("no motor named `{name}` in the catalogue{hint}"),
            }
        })
    }
}

/// The catalogues read, by file.
static CATALOGUES: super::FileCache<std::path::PathBuf, Arc<Catalog>, CatalogError> =
    super::FileCache::new();

/// Forgets every catalogue read ([`super::forget_input_files`]).
pub(super) fn forget() {
    CATALOGUES.clear();
}

/// The catalogue at `path`, read once per process (every case of a sweep
/// sees the same file, even if it changes on disk during the run), shared:
/// a case takes its motors without copying the catalogue.
pub fn cached(path: &Path) -> Result<Arc<Catalog>, CatalogError> {
    CATALOGUES.get_or_load(super::canonical(path), || load(path).map(Arc::new))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "# illustrative\nname,ra [ohm],la,ki,kb,jm,bm,i_cont,i_peak,price\nA,1.0,1e-3,0.1,0.1,1e-5,,2.0,20,100\n\"B big\",0.5,,0.2,0.2,3e-5,1e-6,,,\"1,200\"\n";

    #[test]
    fn a_catalogue_reads_by_header_with_units_quotes_and_empty_fields() {
        let c = parse(GOOD, "m.csv").unwrap();
        assert_eq!(c.extra_columns, ["price"]);
        assert_eq!(c.motors.len(), 2);
        let b = c.motor("B big").unwrap();
        assert_eq!((b.ra, b.la, b.ki, b.bm, b.line), (0.5, 0.0, 0.2, 1e-6, 4));
        assert_eq!((b.i_cont, b.i_peak), (None, None));
        assert_eq!(b.extra, ["1,200"]);
        assert_eq!(c.motor("A").unwrap().i_cont, Some(2.0));
    }

    #[test]
    fn what_cannot_be_used_is_refused_at_its_line() {
        let refusal = |text: &str| parse(text, "m.csv").unwrap_err().to_string();
        assert!(refusal("").contains("empty"), "{}", refusal(""));
        assert!(refusal("# only a comment\n").contains("empty"));
        let e = refusal("name,ra,ki,kb\nA,1,1,1\n");
        assert!(
            e.starts_with("m.csv:1:") && e.contains("no `jm` column"),
            "{e}"
        );
        let e = refusal("name,ra,ki,kb,jm\n");
        assert!(e.contains("no motor"), "{e}");
        let e = refusal("name,ra,ki,kb,jm\nA,1,1,1,1\nA,2,1,1,1\n");
        assert!(
            e.starts_with("m.csv:3:") && e.contains("also at line 2"),
            "{e}"
        );
        let e = refusal("name,ra,ki,kb,jm\nA,one,1,1,1\n");
        assert!(
            e.starts_with("m.csv:2:") && e.contains("not a number"),
            "{e}"
        );
        let e = refusal("name,ra,ki,kb,jm\nA,0,1,1,1\n");
        assert!(e.contains("`ra` = 0 must be a finite positive"), "{e}");
        let e = refusal("name,ra,ki,kb,jm,bm\nA,1,1,1,1,-1\n");
        assert!(e.contains("non-negative"), "{e}");
        let e = refusal("name,ra,ki,kb,jm\nA,1,1,1\n");
        assert!(e.contains("4 fields where the header has 5"), "{e}");
        let e = refusal("name,ra,ki,kb,jm\nA,,1,1,1\n");
        assert!(e.contains("no `ra`"), "{e}");
        let e = refusal("name,ra,ki,kb,jm,ra\nA,1,1,1,1,1\n");
        assert!(e.contains("twice"), "{e}");
        let e = refusal("name,ra,ki,kb,jm\n\"A,1,1,1,1\n");
        assert!(e.contains("not closed"), "{e}");
        let c = parse(GOOD, "m.csv").unwrap();
        let e = c.motor("Bb big").unwrap_err().to_string();
        assert!(e.contains("did you mean `B big`"), "{e}");
        let e = refusal("name,ra,ki,kb,jm\n\"A,B\",1,1,1,1\n");
        assert!(e.contains("holds a comma"), "{e}");
    }

    #[test]
    fn header_units_are_converted_to_si() {
        let c = parse(
            "name,ra [mOhm],la [uH],ki [mNm/A],kb [mV/rpm],jm [g cm^2],bm [N m s/rad],i_cont [mA],i_peak [A],price [EUR]\n\
             A,299,82,30.2,3.16,142,1e-6,5770,80.2,420\n",
            "m.csv",
        )
        .unwrap();
        let a = c.motor("A").unwrap();
        assert_eq!(
            (a.ra, a.la, a.ki, a.jm, a.bm),
            (0.299, 8.2e-5, 0.0302, 1.42e-5, 1e-6)
        );
        assert_eq!((a.i_cont, a.i_peak), (Some(5.77), Some(80.2)));
        let kb = 3.16e-3 * 60.0 / (2.0 * std::f64::consts::PI);
        assert!((a.kb - kb).abs() <= 1e-15 * kb, "{}", a.kb);
        // Extra columns keep their units as text; the known ones say theirs.
        assert_eq!(c.extra_units, ["EUR"]);
        let given: Vec<(&str, &str)> = c
            .column_units
            .iter()
            .map(|u| (u.column, u.text.as_str()))
            .collect();
        assert_eq!(given[0], ("ra", "mOhm"));
        assert_eq!(given[3], ("kb", "mV/rpm"));
        assert_eq!(given.len(), 8);
        // Without brackets, SI.
        let c = parse("name,ra,ki,kb,jm\nA,2,0.1,0.1,1e-5\n", "m.csv").unwrap();
        assert_eq!(c.motor("A").unwrap().ki, 0.1);
        assert!(c.column_units.is_empty());
    }

    #[test]
    fn a_speed_constant_or_one_shared_constant_stands_for_kb() {
        let c = parse("name,ra,ki,kn [rad/s/V],jm\nA,1,0.1,8,1e-5\n", "m.csv").unwrap();
        assert_eq!(c.motor("A").unwrap().kb, 1.0 / 8.0);
        let c = parse("name,ra,ki,kn [rpm/V],jm\nA,1,0.1,60,1e-5\n", "m.csv").unwrap();
        let kb = 1.0 / (2.0 * std::f64::consts::PI);
        assert!((c.motor("A").unwrap().kb - kb).abs() <= 1e-15 * kb);
        for header in ["k", "k [N m/A]", "k [V s/rad]", "k [Nm/A]"] {
            let c = parse(&format!("name,ra,{header},jm\nA,1,0.25,1e-5\n"), "m.csv").unwrap();
            let a = c.motor("A").unwrap();
            assert_eq!((a.ki, a.kb), (0.25, 0.25), "{header}");
        }
        let c = parse("name,ra,k [mNm/A],jm\nA,1,250,1e-5\n", "m.csv").unwrap();
        assert_eq!(c.motor("A").unwrap().kb, 0.25);
    }

    #[test]
    fn a_unit_that_does_not_fit_is_refused_at_the_header() {
        let refusal = |text: &str| parse(text, "m.csv").unwrap_err().to_string();
        for (header, needle) in [
            ("ra,ki [mH],kb,jm", "column 3: header `ki [mH]`: `mH` is an inductance (H), but `ki` takes a torque constant (N m/A), e.g. `ki [mNm/A]`"),
            ("ra,ki [furlong],kb,jm", "`furlong` is not a unit"),
            ("ra [ohm,ki,kb,jm", "`]` is missing"),
            ("ra [ohm] x,ki,kb,jm", "`x` after the unit"),
            ("ra [],ki,kb,jm", "the unit is empty"),
            ("ra,ki,kb [V s],jm", "differ by the radian"),
            ("ra,ki,kb,jm [kgm^2]", "ambiguous"),
            ("ra,ki,kn [V/rpm],jm", "`kn` takes a speed constant"),
            ("ra,ki,kb,kn,jm", "both `kb` and `kn`"),
            ("ra,ki,jm", "no `kb` column"),
            ("ra,kb,jm", "no `ki` column"),
            ("ra,k,ki,jm", "`k` alone"),
            ("ra,k,kn,jm", "has `k` (one constant for ki and kb) and `kn`"),
            ("ra,k [mH],jm", "`k` takes a torque constant (N m/A) or back-EMF constant"),
        ] {
            let cells = header.split(',').count();
            let text = format!("# c\nname,{header}\nA{}\n", ",1".repeat(cells));
            let e = refusal(&text);
            assert!(e.starts_with("m.csv:2: ") && e.contains(needle), "{header}: {e}");
        }
        // A value out of range once in SI is refused at its row.
        let e = refusal("name,ra [GOhm],ki,kb,jm\nA,1e300,1,1,1\n");
        assert!(
            e.starts_with("m.csv:2: ") && e.contains("out of range"),
            "{e}"
        );
        let e = refusal("name,ra,ki,kn [rad/s/V],jm\nA,1,1,1e-320,1\n");
        assert!(e.contains("kb = 1/kn = inf"), "{e}");
    }

    #[test]
    fn a_byte_order_mark_is_no_part_of_the_header() {
        let c = parse(&format!("\u{feff}{GOOD}"), "m.csv").unwrap();
        assert_eq!(c.motors.len(), 2);
        let c = parse("\u{feff}name,ra,ki,kb,jm\nA,1,1,1,1\n", "m.csv").unwrap();
        assert_eq!(c.motor("A").unwrap().line, 2);
    }

    #[test]
    fn rows_columns_and_fields_are_bounded() {
        let refusal = |text: &str| parse(text, "m.csv").unwrap_err().to_string();
        let mut big = String::from("name,ra,ki,kb,jm\n");
        for i in 0..MAX_MOTORS {
            big.push_str(&format!("M{i},1,1,1,1\n"));
        }
        let c = parse(&big, "m.csv").unwrap();
        assert_eq!(
            c.position(&format!("M{}", MAX_MOTORS - 1)),
            Some(MAX_MOTORS - 1)
        );
        // A repeat is found by the index, at its line.
        let last = big.rfind("M99999,").unwrap();
        let e = refusal(&format!("{}M7,1,1,1,1\n", &big[..last]));
        assert!(
            e.starts_with(&format!(
                "m.csv:{}: motor `M7` is listed twice (also at line 9)",
                MAX_MOTORS + 1
            )),
            "{e}"
        );
        big.push_str("extra,1,1,1,1\n");
        let e = refusal(&big);
        assert!(
            e.starts_with(&format!(
                "m.csv:{}: more than 100000 motors",
                MAX_MOTORS + 2
            )),
            "{e}"
        );
        let wide: Vec<String> = (0..MAX_COLUMNS - 4).map(|i| format!("c{i}")).collect();
        let e = refusal(&format!("name,ra,ki,kb,jm,{}\n", wide.join(",")));
        assert!(
            e.starts_with("m.csv:1: the header has 101 columns, more than the 100"),
            "{e}"
        );
        let long = "x".repeat(MAX_FIELD_BYTES + 1);
        let e = refusal(&format!("name,ra,ki,kb,jm,note\nA,1,1,1,1,{long}\n"));
        assert!(
            e.starts_with("m.csv:2: field 6 is 1001 bytes long, more than the 1000"),
            "{e}"
        );
        let fits = "x".repeat(MAX_FIELD_BYTES);
        assert!(parse(
            &format!("name,ra,ki,kb,jm,note\nA,1,1,1,1,{fits}\n"),
            "m.csv"
        )
        .is_ok());
    }
}
