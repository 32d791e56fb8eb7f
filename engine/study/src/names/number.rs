//! Numbers as messages show them: short, exact, never 309 digits
//! ([`shown`], from the core, which its own messages use too).

pub use armsweep_core::shown;

/// `n` with `_` between groups of three digits, as TOML and Rust write
/// long integers: `5_000_000_000`.
pub fn grouped(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::with_capacity(digits.len() * 4 / 3);
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push('_');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_integers_are_grouped_by_thousands() {
        assert_eq!(grouped(5_000_000_000), "5_000_000_000");
        assert_eq!(grouped(100), "100");
        assert_eq!(grouped(1000), "1_000");
        assert_eq!(grouped(0), "0");
    }
}
