//! Units as a datasheet writes them (`mNm/A`, `mV/rpm`, `g cm^2`): a
//! unit string parsed once by a small grammar into a [`Dimension`] and the
//! factor that takes a value in it to SI (docs/model.md, "A motor
//! catalogue", "Units").
//!
//! ```text
//! unit    := factor { ["*" | "·" | " "] factor | "/" factor }   left to right
//! factor  := primary [ "^" ["-"] digits | superscripts (² ³ ⁻¹ …) ]
//! primary := word | "1" | "(" unit ")"
//! ```
//!
//! A quotient takes only the factor after its `/`: `rad/s/V` is
//! rad s^-1 V^-1, `V s/rad` is V s rad^-1; `V/(rad/s)` groups. A power
//! takes its whole primary, prefix included (`cm^2` is 1e-4 m^2).
//!
//! A word is read, in this order, as (1) a symbol (`m`, `min`, `kg`,
//! `Ohm`), (2) an SI prefix and a symbol (`ms` is a millisecond, `mOhm`,
//! `krpm`), (3) a product of symbols written together, whose first may
//! carry a prefix (`Nm` is N m, `mNm` is mN m, `Nms` is N m s, `mVs` is
//! mV s). So a word that is a prefixed symbol is never a product: write
//! `m s` (or `m*s`) for metre seconds. A power on a word of (3) is refused
//! as ambiguous (`kgm^2`: write `kg m^2`). `min` (minute) and `rev` take no
//! prefix and stand only as a word of their own.
//!
//! The radian is a dimension of its own, so that a back-EMF constant
//! (V s/rad) and a torque constant (N m/A) are told apart and `rpm`
//! (2π rad / 60 s) converts consistently.

use std::f64::consts::PI;

/// The base quantities, in [`Dimension`]'s order.
pub const BASES: [&str; 5] = ["kg", "m", "s", "A", "rad"];

/// Exponents of kg, m, s, A and rad.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Dimension(pub [i32; 5]);

impl Dimension {
    pub const NONE: Dimension = Dimension([0; 5]);
    pub const KG: Dimension = Dimension([1, 0, 0, 0, 0]);
    pub const M: Dimension = Dimension([0, 1, 0, 0, 0]);
    pub const S: Dimension = Dimension([0, 0, 1, 0, 0]);
    pub const A: Dimension = Dimension([0, 0, 0, 1, 0]);
    pub const RAD: Dimension = Dimension([0, 0, 0, 0, 1]);
    /// kg m^2 s^-3 A^-1.
    pub const VOLT: Dimension = Dimension([1, 2, -3, -1, 0]);
    /// kg m s^-2.
    pub const NEWTON: Dimension = Dimension([1, 1, -2, 0, 0]);
    /// V/A.
    pub const OHM: Dimension = Dimension([1, 2, -3, -2, 0]);
    /// V s/A.
    pub const HENRY: Dimension = Dimension([1, 2, -2, -2, 0]);
    /// N m/A.
    pub const TORQUE_CONSTANT: Dimension = Dimension([1, 2, -2, -1, 0]);
    /// V s/rad.
    pub const BACK_EMF_CONSTANT: Dimension = Dimension([1, 2, -2, -1, -1]);
    /// rad/s/V.
    pub const SPEED_CONSTANT: Dimension = Dimension([-1, -2, 2, 1, 1]);
    /// kg m^2.
    pub const INERTIA: Dimension = Dimension([1, 2, 0, 0, 0]);
    /// N m s/rad.
    pub const VISCOUS_FRICTION: Dimension = Dimension([1, 2, -1, 0, -1]);

    fn times(self, other: Dimension, sign: i32) -> Option<Dimension> {
        let mut out = self.0;
        for (o, e) in out.iter_mut().zip(other.0) {
            *o = o.checked_add(sign.checked_mul(e)?)?;
        }
        Some(Dimension(out))
    }

    fn pow(self, n: i32) -> Option<Dimension> {
        let mut out = self.0;
        for o in out.iter_mut() {
            *o = o.checked_mul(n)?;
        }
        Some(Dimension(out))
    }

    /// In base units, `kg m^2 s^-2 A^-1`; `1` for none.
    pub fn in_base_units(self) -> String {
        let parts: Vec<String> = BASES
            .iter()
            .zip(self.0)
            .filter(|(_, e)| *e != 0)
            .map(|(b, e)| {
                if e == 1 {
                    b.to_string()
                } else {
                    format!("{b}^{e}")
                }
            })
            .collect();
        if parts.is_empty() {
            "1".into()
        } else {
            parts.join(" ")
        }
    }

    /// What a quantity of this dimension is, when it is one a motor
    /// catalogue knows (`a resistance (ohm)`).
    pub fn name(self) -> Option<&'static str> {
        [
            (Dimension::OHM, "a resistance (ohm)"),
            (Dimension::HENRY, "an inductance (H)"),
            (Dimension::TORQUE_CONSTANT, "a torque constant (N m/A)"),
            (
                Dimension::BACK_EMF_CONSTANT,
                "a back-EMF constant (V s/rad)",
            ),
            (Dimension::SPEED_CONSTANT, "a speed constant (rad/s/V)"),
            (Dimension::INERTIA, "an inertia (kg m^2)"),
            (
                Dimension::VISCOUS_FRICTION,
                "a viscous friction (N m s/rad)",
            ),
            (Dimension::A, "a current (A)"),
            (Dimension::VOLT, "a voltage (V)"),
            (Dimension::NEWTON, "a force (N)"),
            (Dimension::KG, "a mass (kg)"),
            (Dimension::M, "a length (m)"),
            (Dimension::S, "a time (s)"),
            (Dimension::RAD, "an angle (rad)"),
            (Dimension::NONE, "a pure number"),
        ]
        .into_iter()
        .find(|(d, _)| *d == self)
        .map(|(_, n)| n)
    }
}

/// A parsed unit: a value `v` in it is `v · scale · 10^exp10` in SI.
/// The power of ten is kept apart so that a decimal prefix converts by
/// one exact multiplication or division (`60.3 mNm/A` is `60.3 / 1000`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    pub dimension: Dimension,
    /// The factor beside the power of ten (2π/60 for `rpm`, else mostly 1).
    pub scale: f64,
    pub exp10: i32,
}

impl Unit {
    const ONE: Unit = Unit {
        dimension: Dimension::NONE,
        scale: 1.0,
        exp10: 0,
    };

    /// `v` in this unit, in SI.
    pub fn to_si(&self, v: f64) -> f64 {
        let x = v * self.scale;
        match self.exp10 {
            e @ 0.. => x * 10f64.powi(e),
            e => x / 10f64.powi(-e),
        }
    }

    /// The number written `text` (whose value is `v`) in this unit, in
    /// SI. A unit that is a power of ten moves the decimal exponent
    /// (`30.2` mNm/A reads as `30.2e-3`), so that a value in a prefixed
    /// unit is the very number its SI spelling is (0.0302, not
    /// 30.2 / 1000 one rounding away); other units multiply.
    pub fn to_si_written(&self, text: &str, v: f64) -> f64 {
        if self.scale != 1.0 || self.exp10 == 0 {
            return self.to_si(v);
        }
        let (mantissa, exp) = text.split_once(['e', 'E']).unwrap_or((text, "0"));
        let shifted = exp
            .parse::<i32>()
            .ok()
            .and_then(|e| e.checked_add(self.exp10))
            .and_then(|e| format!("{mantissa}e{e}").parse::<f64>().ok());
        match shifted {
            Some(x) if x.is_finite() => x,
            _ => self.to_si(v),
        }
    }

    /// `v` in SI, in this unit (the inverse of [`Unit::to_si`] up to rounding).
    pub fn from_si(&self, v: f64) -> f64 {
        let x = v / self.scale;
        match self.exp10 {
            e @ 0.. => x / 10f64.powi(e),
            e => x * 10f64.powi(-e),
        }
    }

    /// The factor to SI, as one number.
    pub fn factor(&self) -> f64 {
        self.to_si(1.0)
    }

    fn times(self, other: Unit, sign: i32) -> Option<Unit> {
        Some(Unit {
            dimension: self.dimension.times(other.dimension, sign)?,
            scale: if sign > 0 {
                self.scale * other.scale
            } else {
                self.scale / other.scale
            },
            exp10: self.exp10.checked_add(sign * other.exp10)?,
        })
    }

    fn pow(self, n: i32) -> Option<Unit> {
        Some(Unit {
            dimension: self.dimension.pow(n)?,
            scale: self.scale.powi(n),
            exp10: self.exp10.checked_mul(n)?,
        })
    }
}

/// A symbol: its spellings, its unit and whether it takes a prefix.
struct Symbol {
    spellings: &'static [&'static str],
    dimension: Dimension,
    scale: f64,
    exp10: i32,
    /// Takes an SI prefix and may stand in a product written together.
    composable: bool,
}

const fn sym(
    spellings: &'static [&'static str],
    dimension: Dimension,
    scale: f64,
    exp10: i32,
    composable: bool,
) -> Symbol {
    Symbol {
        spellings,
        dimension,
        scale,
        exp10,
        composable,
    }
}

/// 2π/60: one rpm in rad/s.
const RPM: f64 = 2.0 * PI / 60.0;

const SYMBOLS: &[Symbol] = &[
    // The kilogram is the SI unit; `kg` is its own symbol (factor exactly 1).
    sym(&["kg"], Dimension::KG, 1.0, 0, false),
    sym(&["g"], Dimension::KG, 1.0, -3, true),
    sym(&["m"], Dimension::M, 1.0, 0, true),
    sym(&["s"], Dimension::S, 1.0, 0, true),
    sym(&["A"], Dimension::A, 1.0, 0, true),
    sym(&["rad"], Dimension::RAD, 1.0, 0, true),
    sym(&["V"], Dimension::VOLT, 1.0, 0, true),
    sym(&["N"], Dimension::NEWTON, 1.0, 0, true),
    // Ω: the Greek capital omega and the ohm sign.
    sym(
        &["Ohm", "ohm", "\u{3a9}", "\u{2126}"],
        Dimension::OHM,
        1.0,
        0,
        true,
    ),
    sym(&["H"], Dimension::HENRY, 1.0, 0, true),
    sym(&["W"], Dimension([1, 2, -3, 0, 0]), 1.0, 0, true),
    sym(&["J"], Dimension([1, 2, -2, 0, 0]), 1.0, 0, true),
    // rpm = 2π rad / 60 s.
    sym(&["rpm"], Dimension([0, 0, -1, 0, 1]), RPM, 0, true),
    sym(&["rev"], Dimension::RAD, 2.0 * PI, 0, false),
    sym(&["min"], Dimension::S, 60.0, 0, false),
];

/// The SI prefixes a symbol may take: n, u/µ/μ, m, c, k, M, G.
const PREFIXES: &[(&str, i32)] = &[
    ("n", -9),
    ("u", -6),
    ("\u{b5}", -6),
    ("\u{3bc}", -6),
    ("m", -3),
    ("c", -2),
    ("k", 3),
    ("M", 6),
    ("G", 9),
];

/// The longest unit text read [chars].
pub const MAX_UNIT_CHARS: usize = 100;

fn symbol(word: &str) -> Option<&'static Symbol> {
    SYMBOLS.iter().find(|s| s.spellings.contains(&word))
}

fn unit_of(s: &Symbol, prefix: i32) -> Unit {
    Unit {
        dimension: s.dimension,
        scale: s.scale,
        exp10: s.exp10 + prefix,
    }
}

/// (2) a prefix and a composable symbol.
fn prefixed(word: &str) -> Option<Unit> {
    PREFIXES.iter().find_map(|(p, e)| {
        let rest = word.strip_prefix(p)?;
        symbol(rest)
            .filter(|s| s.composable)
            .map(|s| unit_of(s, *e))
    })
}

/// A run of composable symbols without prefixes, the longest spelling first.
fn product_of_symbols(word: &str) -> Option<Unit> {
    if word.is_empty() {
        return Some(Unit::ONE);
    }
    let mut candidates: Vec<(&str, &Symbol)> = SYMBOLS
        .iter()
        .filter(|s| s.composable)
        .flat_map(|s| s.spellings.iter().map(move |sp| (*sp, s)))
        .filter(|(sp, _)| word.starts_with(sp))
        .collect();
    candidates.sort_by_key(|(sp, _)| std::cmp::Reverse(sp.len()));
    candidates
        .into_iter()
        .find_map(|(sp, s)| product_of_symbols(&word[sp.len()..])?.times(unit_of(s, 0), 1))
}

/// (3) a product of symbols written together, the first maybe prefixed.
fn compound(word: &str) -> Option<Unit> {
    let with_prefix = PREFIXES.iter().find_map(|(p, e)| {
        let rest = word.strip_prefix(p)?;
        SYMBOLS
            .iter()
            .filter(|s| s.composable)
            .flat_map(|s| s.spellings.iter().map(move |sp| (*sp, s)))
            .filter(|(sp, _)| rest.starts_with(sp) && rest.len() > sp.len())
            .find_map(|(sp, s)| product_of_symbols(&rest[sp.len()..])?.times(unit_of(s, *e), 1))
    });
    with_prefix.or_else(|| product_of_symbols(word))
}

/// A word as a unit, and whether it was a product written together.
fn word(w: &str) -> Result<(Unit, bool), String> {
    if let Some(s) = symbol(w) {
        return Ok((unit_of(s, 0), false));
    }
    if let Some(u) = prefixed(w) {
        return Ok((u, false));
    }
    if let Some(u) = compound(w) {
        return Ok((u, true));
    }
    Err(format!(
        "`{w}` is not a unit armsweep knows: the symbols are kg, g, m, s, A, rad, V, N, Ohm (ohm, \u{3a9}), H, W, J, rpm, rev and min, with the prefixes n, u (\u{b5}), m, c, k, M and G"
    ))
}

/// Parses `text` (docs/model.md, "Units"): its dimension and factor to SI,
/// or what is wrong with it.
pub fn parse(text: &str) -> Result<Unit, String> {
    if text.chars().count() > MAX_UNIT_CHARS {
        return Err(format!(
            "the unit is longer than {MAX_UNIT_CHARS} characters"
        ));
    }
    if text.trim().is_empty() {
        return Err("the unit is empty".into());
    }
    let mut p = Parser {
        chars: text.chars().collect(),
        at: 0,
    };
    let u = p.unit()?;
    p.skip_space();
    match p.peek() {
        None => Ok(u),
        Some(')') => Err("a `)` closes no `(`".into()),
        Some(c) => Err(format!("unexpected `{c}` in the unit")),
    }
}

struct Parser {
    chars: Vec<char>,
    at: usize,
}

const TOO_LARGE: &str = "the unit's powers are too large";

fn superscript(c: char) -> Option<i32> {
    "⁰¹²³⁴⁵⁶⁷⁸⁹".chars().position(|s| s == c).map(|d| d as i32)
}

impl Parser {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.at).copied()
    }

    fn skip_space(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.at += 1;
        }
    }

    fn unit(&mut self) -> Result<Unit, String> {
        let mut u = self.factor()?;
        loop {
            self.skip_space();
            let sign = match self.peek() {
                Some('/') => {
                    self.at += 1;
                    -1
                }
                Some('*' | '\u{b7}' | '\u{22c5}') => {
                    self.at += 1;
                    1
                }
                Some(c) if c == '(' || c == '1' || is_letter(c) => 1,
                _ => return Ok(u),
            };
            let f = self.factor()?;
            u = u.times(f, sign).ok_or(TOO_LARGE)?;
        }
    }

    fn factor(&mut self) -> Result<Unit, String> {
        self.skip_space();
        let (base, together) = match self.peek() {
            Some('(') => {
                self.at += 1;
                let u = self.unit()?;
                self.skip_space();
                if self.peek() != Some(')') {
                    return Err("a `(` is not closed (a `)` is missing)".into());
                }
                self.at += 1;
                (u, None)
            }
            Some('1') => {
                self.at += 1;
                (Unit::ONE, None)
            }
            Some(c) if is_letter(c) => {
                let start = self.at;
                while self.peek().is_some_and(is_letter) {
                    self.at += 1;
                }
                let w: String = self.chars[start..self.at].iter().collect();
                let (u, together) = word(&w)?;
                (u, together.then_some(w))
            }
            Some(c) => return Err(format!("unexpected `{c}` where a unit's symbol belongs")),
            None => return Err("the unit ends where a symbol belongs".into()),
        };
        let Some(n) = self.power()? else {
            return Ok(base);
        };
        if let Some(w) = together {
            return Err(format!(
                "`{w}` with a power is ambiguous: write its symbols apart (`kg m^2`, not `kgm^2`)"
            ));
        }
        base.pow(n).ok_or_else(|| TOO_LARGE.to_string())
    }

    /// `^2`, `^-1`, `²`, `⁻¹`, or none.
    fn power(&mut self) -> Result<Option<i32>, String> {
        let mut negative = false;
        let mut digits = String::new();
        if self.peek() == Some('^') {
            self.at += 1;
            if let Some(c @ ('-' | '+' | '\u{2212}')) = self.peek() {
                negative = c != '+';
                self.at += 1;
            }
            while let Some(c) = self.peek().filter(char::is_ascii_digit) {
                digits.push(c);
                self.at += 1;
            }
            if digits.is_empty() {
                return Err("`^` takes a whole power (`m^2`, `s^-1`)".into());
            }
        } else {
            if self.peek() == Some('⁻') {
                negative = true;
                self.at += 1;
            }
            while let Some(d) = self.peek().and_then(superscript) {
                digits.push(char::from(b'0' + d as u8));
                self.at += 1;
            }
            if digits.is_empty() {
                if negative {
                    return Err("`⁻` takes a superscript power (`s⁻¹`)".into());
                }
                return Ok(None);
            }
        }
        let n: i32 = digits.parse().map_err(|_| TOO_LARGE.to_string())?;
        if n > 99 {
            return Err(TOO_LARGE.into());
        }
        Ok(Some(if negative { -n } else { n }))
    }
}

fn is_letter(c: char) -> bool {
    c.is_alphabetic() && superscript(c).is_none()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn si(text: &str, v: f64) -> (f64, Dimension) {
        let u = parse(text).unwrap_or_else(|e| panic!("{text}: {e}"));
        (u.to_si(v), u.dimension)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs()
    }

    #[test]
    fn words_are_symbols_then_prefixed_symbols_then_products() {
        // A prefixed symbol before a product: ms is a millisecond.
        assert_eq!(si("ms", 1.0), (1e-3, Dimension::S));
        assert_eq!(si("m s", 1.0), (1.0, Dimension([0, 1, 1, 0, 0])));
        assert_eq!(si("Nm", 2.0), (2.0, Dimension([1, 2, -2, 0, 0])));
        assert_eq!(si("mNm", 2.0), (2e-3, Dimension([1, 2, -2, 0, 0])));
        assert_eq!(si("Nms", 1.0), (1.0, Dimension([1, 2, -1, 0, 0])));
        assert_eq!(si("mNms", 1.0).0, 1e-3);
        assert_eq!(si("min", 2.0), (120.0, Dimension::S));
        assert_eq!(si("mm", 5.0), (5e-3, Dimension::M));
        assert_eq!(si("kg", 3.0), (3.0, Dimension::KG));
        assert_eq!(si("g", 3.0), (3e-3, Dimension::KG));
    }

    #[test]
    fn quotients_go_left_to_right_and_parentheses_group() {
        let a = parse("rad/s/V").unwrap();
        assert_eq!(a.dimension, Dimension::SPEED_CONSTANT);
        assert_eq!(
            parse("V/(rad/s)").unwrap().dimension,
            Dimension::BACK_EMF_CONSTANT
        );
        assert_eq!(parse("V s/rad").unwrap(), parse("V/(rad/s)").unwrap());
        assert_eq!(parse("V*s/rad").unwrap(), parse("V·s/rad").unwrap());
        assert_eq!(parse("kg m²").unwrap(), parse("kg m^2").unwrap());
        assert_eq!(parse("s⁻¹").unwrap(), parse("1/s").unwrap());
        assert_eq!(parse("s^-1").unwrap(), parse("1/s").unwrap());
        // A power takes its prefix: cm^2 is 1e-4 m^2.
        assert_eq!(si("cm^2", 3.0).0, 3e-4);
    }

    #[test]
    fn resistance() {
        for (t, v, want) in [
            ("Ohm", 2.0, 2.0),
            ("ohm", 2.0, 2.0),
            ("Ω", 2.0, 2.0),
            ("Ω", 2.0, 2.0),
            ("mOhm", 299.0, 0.299),
            ("mΩ", 299.0, 0.299),
            ("V/A", 2.0, 2.0),
        ] {
            assert_eq!(si(t, v), (want, Dimension::OHM), "{t}");
        }
    }

    #[test]
    fn inductance() {
        for (t, v, want) in [
            ("H", 2e-3, 2e-3),
            ("mH", 2.0, 2e-3),
            ("uH", 82.0, 8.2e-5),
            ("µH", 82.0, 8.2e-5),
            ("μH", 82.0, 8.2e-5),
            ("V s/A", 2.0, 2.0),
        ] {
            assert_eq!(si(t, v), (want, Dimension::HENRY), "{t}");
        }
    }

    #[test]
    fn torque_constant() {
        for (t, v, want) in [
            ("N m/A", 0.0603, 0.0603),
            ("Nm/A", 0.0603, 0.0603),
            ("mNm/A", 60.3, 0.0603),
            ("mN m/A", 60.3, 0.0603),
            ("N*m/A", 0.5, 0.5),
        ] {
            assert_eq!(si(t, v), (want, Dimension::TORQUE_CONSTANT), "{t}");
        }
    }

    #[test]
    fn back_emf_and_speed_constants() {
        for (t, v, want) in [
            ("V s/rad", 0.12, 0.12),
            ("V/(rad/s)", 0.12, 0.12),
            ("Vs/rad", 0.12, 0.12),
        ] {
            assert_eq!(si(t, v), (want, Dimension::BACK_EMF_CONSTANT), "{t}");
        }
        // 1 mV/rpm = 1e-3 V / (2π/60 rad/s); 1 V/krpm is the same.
        let want = 1e-3 * 60.0 / (2.0 * PI);
        for t in ["mV/rpm", "V/krpm"] {
            let (v, d) = si(t, 1.0);
            assert!(close(v, want), "{t}: {v}");
            assert_eq!(d, Dimension::BACK_EMF_CONSTANT);
        }
        // A speed constant of 60/(2π) rpm/V is 1 rad/s/V.
        let (v, d) = si("rpm/V", 60.0 / (2.0 * PI));
        assert!(close(v, 1.0), "{v}");
        assert_eq!(d, Dimension::SPEED_CONSTANT);
        assert_eq!(si("rad/s/V", 3.0), (3.0, Dimension::SPEED_CONSTANT));
        let (v, _) = si("rev/min/V", 1.0);
        assert!(close(v, RPM), "{v}");
        // V s alone lacks the radian.
        assert_ne!(
            parse("V s").unwrap().dimension,
            Dimension::BACK_EMF_CONSTANT
        );
    }

    #[test]
    fn inertia() {
        for (t, v, want) in [
            ("kg m^2", 1.42e-5, 1.42e-5),
            ("kg cm^2", 0.3, 3e-5),
            ("g cm^2", 142.0, 1.42e-5),
            ("kg m²", 2.0, 2.0),
            ("g*cm^2", 300.0, 3e-5),
        ] {
            let (got, d) = si(t, v);
            assert!(close(got, want), "{t}: {got}");
            assert_eq!(d, Dimension::INERTIA, "{t}");
        }
        // One exact decimal step: 300 g cm^2 is 300 / 1e7.
        assert_eq!(si("g cm^2", 300.0).0, 300.0 / 1e7);
    }

    #[test]
    fn viscous_friction() {
        for (t, v, want) in [
            ("N m s/rad", 1e-4, 1e-4),
            ("Nms/rad", 1e-4, 1e-4),
            ("mNm s/rad", 0.1, 1e-4),
            ("N m/(rad/s)", 1e-4, 1e-4),
        ] {
            assert_eq!(si(t, v), (want, Dimension::VISCOUS_FRICTION), "{t}");
        }
        let (v, d) = si("mNm/krpm", 1.0);
        assert!(close(v, 1e-6 * 60.0 / (2.0 * PI)), "{v}");
        assert_eq!(d, Dimension::VISCOUS_FRICTION);
    }

    #[test]
    fn current() {
        assert_eq!(si("A", 5.77), (5.77, Dimension::A));
        assert_eq!(si("mA", 577.0), (0.577, Dimension::A));
        assert_eq!(si("kA", 1.5), (1500.0, Dimension::A));
    }

    #[test]
    fn a_decimal_prefix_moves_the_exponent_of_the_number_written() {
        let u = parse("mNm/A").unwrap();
        assert_eq!(u.to_si_written("30.2", 30.2), 0.0302);
        assert_ne!(30.2 / 1000.0, 0.0302);
        assert_eq!(u.to_si_written("3.02E1", 30.2), 0.0302);
        assert_eq!(
            parse("g cm^2").unwrap().to_si_written("1.42e2", 142.0),
            1.42e-5
        );
        // Other factors multiply.
        let rpm = parse("rpm").unwrap();
        assert_eq!(rpm.to_si_written("60", 60.0), 60.0 * RPM);
    }

    #[test]
    fn round_trips() {
        for (t, v) in [
            ("mNm/A", 60.3),
            ("rpm/V", 79.5),
            ("g cm^2", 142.0),
            ("mOhm", 299.0),
            ("uH", 82.0),
            ("mV/rpm", 6.3),
        ] {
            let u = parse(t).unwrap();
            let back = u.from_si(u.to_si(v));
            assert!(close(back, v), "{t}: {v} -> {back}");
        }
    }

    #[test]
    fn what_is_not_a_unit_is_refused_saying_why() {
        for (t, needle) in [
            ("", "empty"),
            ("furlong", "`furlong` is not a unit"),
            ("kgm^2", "ambiguous"),
            ("m^", "whole power"),
            ("(V", "not closed"),
            ("V)", "closes no"),
            ("V/", "ends where"),
            ("m^999", "too large"),
            ("mmin", "not a unit"),
            ("krev", "not a unit"),
            ("V % A", "unexpected `%`"),
        ] {
            let e = parse(t).unwrap_err();
            assert!(e.contains(needle), "{t}: {e}");
        }
        assert!(parse(&"m ".repeat(60)).unwrap_err().contains("longer"));
    }

    #[test]
    fn dimensions_describe_themselves() {
        assert_eq!(
            Dimension::TORQUE_CONSTANT.in_base_units(),
            "kg m^2 s^-2 A^-1"
        );
        assert_eq!(Dimension::NONE.in_base_units(), "1");
        assert_eq!(
            parse("mH").unwrap().dimension.name(),
            Some("an inductance (H)")
        );
    }
}
