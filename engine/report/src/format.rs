//! Numbers as tables and labels write them.

/// Compact, readable number formatting for labels and tables.
pub fn format_number(x: f64) -> String {
    if x.is_nan() {
        return "NaN".into();
    }
    if x.is_infinite() {
        return if x > 0.0 { "inf" } else { "-inf" }.into();
    }
    if x == 0.0 || (1e-3..1e5).contains(&x.abs()) {
        let s = format!("{x:.4}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format_scientific(x)
    }
}

/// 3 significant digits in scientific notation, trailing zeros dropped:
/// `1e-4`, `3.16e-5`, `2.5e-1`.
pub fn format_scientific(x: f64) -> String {
    if !x.is_finite() {
        return format_number(x);
    }
    let s = format!("{x:.2e}");
    let (m, e) = s.split_once('e').unwrap_or((s.as_str(), "0"));
    let m = if m.contains('.') {
        m.trim_end_matches('0').trim_end_matches('.')
    } else {
        m
    };
    format!("{m}e{e}")
}

/// A column of numbers written one way: every value as [`format_number`]
/// writes it, unless one of them needs scientific notation, then all of
/// them in it (never `0.0013` above `3.5e-5`).
pub fn format_column(values: &[f64]) -> Vec<String> {
    let plain: Vec<String> = values.iter().map(|x| format_number(*x)).collect();
    if plain.iter().any(|s| s.contains('e') && !s.contains("inf")) {
        values.iter().map(|x| format_scientific(*x)).collect()
    } else {
        plain
    }
}

#[cfg(test)]
mod tests {
    use super::{format_column, format_number, format_scientific};

    #[test]
    fn a_column_is_written_in_one_notation() {
        assert_eq!(format_column(&[0.0013, 3.5e-5]), ["1.3e-3", "3.5e-5"]);
        assert_eq!(format_column(&[0.0013, 12.5]), ["0.0013", "12.5"]);
        assert_eq!(format_column(&[11.0427, 2.5e-6]), ["1.1e1", "2.5e-6"]);
        assert_eq!(format_scientific(1.17254), "1.17e0");
        assert_eq!(format_column(&[f64::NAN, 2e-9]), ["NaN", "2e-9"]);
    }

    #[test]
    fn every_float_formats_without_panicking() {
        assert_eq!(format_number(f64::INFINITY), "inf");
        assert_eq!(format_number(f64::NEG_INFINITY), "-inf");
        assert_eq!(format_number(f64::NAN), "NaN");
        assert_eq!(format_number(3.5e-5), "3.5e-5");
        assert_eq!(format_number(0.0013), "0.0013");
        for x in [f64::MIN_POSITIVE, f64::MAX, -f64::MAX, 5e-324, -0.0] {
            assert!(!format_number(x).is_empty());
        }
    }
}
