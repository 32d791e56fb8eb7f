//! Numbers as messages show them: short, exact, never 309 digits. Every
//! crate's messages use [`shown`] for a number a user gave.

/// `x` as a message shows it: the shortest text that reads back as exactly
/// `x` (what the user wrote, for a number they wrote: `0.05`, `20000`,
/// `1e308`), in scientific notation when positional digits would be long
/// (|x| ≥ 10⁶ or below 10⁻⁴): `1e308`, not the 309 digits of `{}`; `2.5e-7`,
/// not `0.00000025`. Non-finite values are `NaN`, `inf` and `-inf`.
pub fn shown(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    let a = x.abs();
    if a == 0.0 || (1e-4..1e6).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A computed `x` (a distance, a time) as a message shows it: to 4
/// decimals (`0.8123`), or to 4 significant digits in scientific notation
/// when that would be long or read as 0 (`1.235e308`, `2.500e-7`).
pub fn rounded(x: f64) -> String {
    if !x.is_finite() {
        return shown(x);
    }
    let a = x.abs();
    if a == 0.0 || (1e-3..1e6).contains(&a) {
        format!("{x:.4}")
    } else {
        format!("{x:.3e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn computed_numbers_are_rounded_and_short() {
        assert_eq!(rounded(0.812345), "0.8123");
        assert_eq!(rounded(1.2345e308), "1.234e308");
        assert_eq!(rounded(2.5e-7), "2.500e-7");
        assert_eq!(rounded(0.0), "0.0000");
        assert_eq!(rounded(f64::INFINITY), "inf");
    }

    #[test]
    fn numbers_are_short_and_read_back_exactly() {
        for (x, text) in [
            (1e308, "1e308"),
            (-1e308, "-1e308"),
            (f64::MAX, "1.7976931348623157e308"),
            (5e-324, "5e-324"),
            (0.05, "0.05"),
            (20000.0, "20000"),
            (999999.0, "999999"),
            (1e6, "1e6"),
            (2.5e-7, "2.5e-7"),
            (1e-4, "0.0001"),
            (0.0, "0"),
            (-0.0, "-0"),
            (std::f64::consts::PI, "3.141592653589793"),
        ] {
            assert_eq!(shown(x), text);
            assert_eq!(shown(x).parse::<f64>().unwrap().to_bits(), x.to_bits());
            assert!(shown(x).len() <= 24, "{x}");
        }
        assert_eq!(shown(f64::NAN), "NaN");
        assert_eq!(shown(f64::NEG_INFINITY), "-inf");
    }
}
