//! Spelling suggestions for unknown names (parameters, robots, links,
//! catalogue motors), and [`text`]: the characters text from an input may
//! not hold and how it is escaped where it lands, and how messages spell
//! numbers ([`shown`]). The bottom layer, used by every other.

mod number;
pub mod text;

pub use number::{grouped, shown};

/// `; did you mean `c`?` for the one of `candidates` closest to `word`
/// (empty if none is close): the hint every "unknown name" error ends with.
pub fn hint_among<'a>(word: &str, candidates: impl Iterator<Item = &'a str>) -> String {
    closest_among(word, candidates)
        .first()
        .map(|c| format!("; did you mean `{c}`?"))
        .unwrap_or_default()
}

/// Up to three of `candidates` closest to `word`, best first; only those
/// within a plausible typo distance (or sharing the last dotted segment).
pub fn closest_among<'a>(word: &str, candidates: impl Iterator<Item = &'a str>) -> Vec<&'a str> {
    let last = word.rsplit('.').next().unwrap_or(word);
    let mut scored: Vec<(usize, &str)> = candidates
        .map(|c| {
            let d = strsim::levenshtein(word, c);
            let tail = c.rsplit('.').next().unwrap_or(c);
            let d = if tail == last { d.min(2) } else { d };
            // A prefix of a name (`puma` for `puma560`) is as good as a typo.
            (
                if c.starts_with(word) && !word.is_empty() {
                    d.min(1)
                } else {
                    d
                },
                c,
            )
        })
        .filter(|(d, c)| *d <= (c.len().max(word.len()) / 3).max(2))
        .collect();
    scored.sort();
    scored.into_iter().take(3).map(|(_, c)| c).collect()
}
