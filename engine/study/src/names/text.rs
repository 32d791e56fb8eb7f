//! Text from an input, where it lands: the characters such text may not
//! hold, and one escaping function per format it is written into.
//!
//! - [`forbidden_char`]: control characters and invisible format
//!   characters (bidirectional overrides and isolates, zero-width
//!   characters, line separators): refused in every name, path, catalogue
//!   field, `--set` value and expression an input gives.
//! - [`visible`]: a label (a terminal table's cell, a figure's text) with
//!   any such character shown as a `\u{…}` escape; [`terminal`] keeps
//!   newlines and tabs (a multi-line message).
//! - [`markdown`]: inline Markdown that renders as the text itself (no
//!   table cell boundary, HTML, link or code span of its own).
//! - [`csv_field`]: one CSV field, quoted where needed, a text cell that a
//!   spreadsheet would run as a formula neutralised (docs/results.md).
//! - [`shell_word`] / [`shell_quoted`]: one word of a POSIX shell command.
//! - [`file_name_part`]: text as part of a file name, one-to-one.

use std::borrow::Cow;

/// Whether `c` is an invisible format character: bidirectional marks,
/// embeddings, overrides and isolates (U+061C, U+200E–U+200F,
/// U+202A–U+202E, U+2066–U+2069), zero-width and invisible characters
/// (U+00AD, U+180E, U+200B–U+200D, U+2060–U+2064, U+206A–U+206F, U+FEFF),
/// line and paragraph separators (U+2028, U+2029), interlinear annotation
/// (U+FFF9–U+FFFB) and tags (U+E0000–U+E007F). They change how the text
/// around them displays (or hide text) without showing themselves.
pub fn is_invisible_format(c: char) -> bool {
    matches!(
        c as u32,
        0x00AD
            | 0x061C
            | 0x180E
            | 0x200B..=0x200F
            | 0x2028..=0x202E
            | 0x2060..=0x2064
            | 0x2066..=0x206F
            | 0xFEFF
            | 0xFFF9..=0xFFFB
            | 0xE0000..=0xE007F
    )
}

/// Whether text from an input may not hold `c`: a control character
/// (U+0000–U+001F, U+007F–U+009F) or an invisible format character
/// ([`is_invisible_format`]).
pub fn is_forbidden(c: char) -> bool {
    c.is_control() || is_invisible_format(c)
}

/// The first character of `s` that text from an input may not hold.
pub fn forbidden_char(s: &str) -> Option<char> {
    s.chars().find(|c| is_forbidden(*c))
}

/// A character as an error message names it: `a newline`, `the control
/// character U+0007`, `the bidirectional formatting character U+202E`,
/// or itself in backticks.
pub fn describe(c: char) -> String {
    let code = c as u32;
    match c {
        '\n' => "a newline".into(),
        '\r' => "a carriage return".into(),
        '\t' => "a tab".into(),
        ' ' => "a space".into(),
        c if c.is_control() => format!("the control character U+{code:04X}"),
        '\u{061C}'
        | '\u{200E}'
        | '\u{200F}'
        | '\u{202A}'..='\u{202E}'
        | '\u{2066}'..='\u{2069}' => {
            format!("the bidirectional formatting character U+{code:04X}")
        }
        c if is_invisible_format(c) => format!("the invisible character U+{code:04X}"),
        c => format!("`{c}`"),
    }
}

/// `s` with every [forbidden](is_forbidden) character written as a Rust
/// style escape (`\u{1b}`, `\u{202e}`): what a terminal or a figure shows of
/// a label, on one line and in reading order.
pub fn visible(s: &str) -> Cow<'_, str> {
    escape_where(s, is_forbidden)
}

/// [`visible`], keeping newlines and tabs: a message of several lines.
pub fn terminal(s: &str) -> Cow<'_, str> {
    escape_where(s, |c| is_forbidden(c) && c != '\n' && c != '\t')
}

fn escape_where(s: &str, escape: impl Fn(char) -> bool) -> Cow<'_, str> {
    if !s.chars().any(&escape) {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 8);
    for c in s.chars() {
        if escape(c) {
            out.push_str(&format!("\\u{{{:x}}}", c as u32));
        } else {
            out.push(c);
        }
    }
    Cow::Owned(out)
}

/// `s` as inline Markdown (a table cell, a heading, an image's alt text)
/// that renders as `s` itself, also where Markdown allows HTML:
/// - `<`, `>` and `&` as HTML entities (no tag, no entity of its own);
/// - `\`, `|` (a table cell's end), `` ` ``, `*`, `~`, `[` and `]`
///   backslash-escaped (no code span, emphasis, strikethrough or link);
/// - [forbidden](is_forbidden) characters (a newline would end the table
///   row) as [`visible`] escapes.
///
/// Underscores are left as they are: column names are full of them, and
/// CommonMark does not emphasise inside a word.
pub fn markdown(s: &str) -> String {
    let s = visible(s);
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '\\' | '|' | '`' | '*' | '~' | '[' | ']' => {
                out.push('\\');
                out.push(c);
            }
            c => out.push(c),
        }
    }
    out
}

/// Whether `s` is a plain decimal number (`-0.5`, `1e-3`, `+2`): what a
/// spreadsheet reads as a number, never as a formula.
fn is_plain_number(s: &str) -> bool {
    let digits = s.trim_start_matches(['+', '-']);
    digits.starts_with(|c: char| c.is_ascii_digit() || c == '.')
        && digits
            .chars()
            .all(|c| c.is_ascii_digit() || ".eE+-".contains(c))
        && s.parse::<f64>().is_ok_and(f64::is_finite)
}

/// One CSV field as written to the file (RFC 4180): in double quotes
/// (a quote doubled) when it holds a comma, a quote or a line break.
///
/// A `text` cell (not a number column's) that begins with `=`, `+`, `-`,
/// `@`, a tab or a carriage return, which a spreadsheet would run as a
/// formula (`=cmd|' /C calc'!A0`), is neutralised as OWASP advises: a
/// single quote before it, and the whole in double quotes. A text cell
/// that is a plain number (`-0.5`) is left as it is; a number column's
/// cells are never touched.
pub fn csv_field(s: &str, text: bool) -> Cow<'_, str> {
    let formula = text && s.starts_with(['=', '+', '-', '@', '\t', '\r']) && !is_plain_number(s);
    let quote = formula || s.contains([',', '"', '\n', '\r']);
    if !quote {
        return Cow::Borrowed(s);
    }
    let mut out = String::with_capacity(s.len() + 4);
    out.push('"');
    if formula {
        out.push('\'');
    }
    out.push_str(&s.replace('"', "\"\""));
    out.push('"');
    Cow::Owned(out)
}

/// `w` as one POSIX shell word: bare when it holds only safe characters,
/// else [`shell_quoted`].
pub fn shell_word(w: &str) -> String {
    let plain = w
        .chars()
        .all(|c| c.is_ascii_alphanumeric() || "=._-,/:+@%".contains(c));
    if plain && !w.is_empty() {
        w.to_string()
    } else {
        shell_quoted(w)
    }
}

/// `w` quoted as one POSIX shell word: single-quoted; or, when it holds a
/// [forbidden](is_forbidden) character (a newline in a path, a
/// bidirectional override), an ANSI-C `$'…'` word with `\xNN` escapes for
/// those characters' bytes, so that the printed command stays on one line,
/// reads in order, and means exactly `w`.
pub fn shell_quoted(w: &str) -> String {
    if forbidden_char(w).is_none() {
        return format!("'{}'", w.replace('\'', "'\\''"));
    }
    let mut out = String::from("$'");
    for c in w.chars() {
        match c {
            '\\' | '\'' => {
                out.push('\\');
                out.push(c);
            }
            c if is_forbidden(c) => {
                let mut buf = [0u8; 4];
                for b in c.encode_utf8(&mut buf).bytes() {
                    out.push_str(&format!("\\x{b:02x}"));
                }
            }
            c => out.push(c),
        }
    }
    out.push('\'');
    out
}

/// `label` as part of a file name, whole and one-to-one: ASCII letters,
/// digits, `-` and `.` kept, `_` doubled, a space `_20`, every other byte
/// `_XX` (hex), so that two labels never share a file and none puts a
/// path separator, a space or a terminal escape into the name.
pub fn file_name_part(label: &str) -> String {
    let mut out = String::new();
    for c in label.chars() {
        match c {
            c if c.is_ascii_alphanumeric() || c == '-' || c == '.' => out.push(c),
            '_' => out.push_str("__"),
            c => {
                let mut buf = [0u8; 4];
                for b in c.encode_utf8(&mut buf).bytes() {
                    out.push_str(&format!("_{b:02X}"));
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn control_and_invisible_format_characters_are_forbidden() {
        for c in [
            '\n',
            '\r',
            '\t',
            '\0',
            '\u{1b}',
            '\u{7f}',
            '\u{85}',
            '\u{202a}',
            '\u{202e}',
            '\u{2066}',
            '\u{2069}',
            '\u{200b}',
            '\u{200f}',
            '\u{2028}',
            '\u{feff}',
            '\u{e0041}',
        ] {
            assert!(is_forbidden(c), "U+{:04X}", c as u32);
        }
        for c in ['a', ' ', 'é', 'Ω', '→', '·', '中', '|', '<', '\u{2070}'] {
            assert!(!is_forbidden(c), "{c}");
        }
        assert_eq!(forbidden_char("M-60\u{202e}06-M"), Some('\u{202e}'));
        assert_eq!(forbidden_char("RE40 148877"), None);
        assert_eq!(describe('\n'), "a newline");
        assert_eq!(
            describe('\u{202e}'),
            "the bidirectional formatting character U+202E"
        );
        assert_eq!(describe('\u{1b}'), "the control character U+001B");
        assert_eq!(describe('\u{200b}'), "the invisible character U+200B");
    }

    #[test]
    fn labels_show_what_they_hold_on_one_line() {
        assert_eq!(visible("M-60"), "M-60");
        assert!(matches!(visible("M-60"), Cow::Borrowed(_)));
        assert_eq!(visible("a\u{1b}[31mb\nc"), "a\\u{1b}[31mb\\u{a}c");
        assert_eq!(visible("abc\u{202e}fed"), "abc\\u{202e}fed");
        assert_eq!(terminal("one\ntwo\t\u{1b}[2J"), "one\ntwo\t\\u{1b}[2J");
    }

    #[test]
    fn markdown_renders_as_the_text_itself() {
        assert_eq!(
            markdown("M|<img src=x onerror=alert(1)>"),
            "M\\|&lt;img src=x onerror=alert(1)&gt;"
        );
        assert_eq!(markdown("[x](javascript:y)"), "\\[x\\](javascript:y)");
        assert_eq!(markdown("a\\|b"), "a\\\\\\|b");
        assert_eq!(markdown("`*~&"), "\\`\\*\\~&amp;");
        assert_eq!(markdown("row\n| x |"), "row\\\\u{a}\\| x \\|");
        // What labels usually hold stays as it is.
        for plain in [
            "motor_gear_ratio_j1",
            "dc_motor, 0.025",
            "M-60",
            "(rad/s)^2",
        ] {
            assert_eq!(markdown(plain), plain);
        }
    }

    #[test]
    fn csv_fields_are_quoted_and_formulas_neutralised() {
        assert_eq!(csv_field("M-60", true), "M-60");
        assert_eq!(csv_field("a,b", true), "\"a,b\"");
        assert_eq!(csv_field("say \"hi\"", true), "\"say \"\"hi\"\"\"");
        assert_eq!(
            csv_field("=cmd|' /C calc'!A0", true),
            "\"'=cmd|' /C calc'!A0\""
        );
        for f in [
            "+1+2", "-2+3", "@SUM(A1)", "\tx", "\rx", "-", "=1", "-inf", "+",
        ] {
            let got = csv_field(f, true);
            assert!(got.starts_with("\"'"), "{f:?}: {got}");
        }
        // Numbers stay numbers: in a number column always, in a text column
        // when the whole cell is a plain number.
        for n in ["-0.5", "1e-3", "-1E+3", "+2", "-.5", "0"] {
            assert_eq!(csv_field(n, true), n);
            assert_eq!(csv_field(n, false), n);
        }
        assert_eq!(csv_field("-inf", false), "-inf");
        assert_eq!(csv_field("=x", false), "=x");
    }

    #[test]
    fn shell_words_mean_exactly_the_text() {
        assert_eq!(shell_word("motor.model=M-60"), "motor.model=M-60");
        assert_eq!(shell_word("a b's"), "'a b'\\''s'");
        assert_eq!(shell_word(""), "''");
        assert_eq!(shell_word("a\nb's"), "$'a\\x0ab\\'s'");
        assert_eq!(shell_word("x\u{202e}y"), "$'x\\xe2\\x80\\xaey'");
        assert_eq!(shell_quoted("plain"), "'plain'");
    }

    #[test]
    fn file_name_parts_are_one_to_one() {
        assert_eq!(file_name_part("10, rk4"), "10_2C_20rk4");
        assert_eq!(file_name_part("a_b"), "a__b");
        assert_eq!(file_name_part("../x"), ".._2Fx");
        assert_ne!(file_name_part("a_2F"), file_name_part("a/"));
    }
}
