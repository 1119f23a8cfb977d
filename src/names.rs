//! Robot names and the escaping every writer applies to names and user text.
//!
//! A robot name must be a frame-name identifier (ROS naming rules, no
//! namespaces): non-empty, at most [`MAX_FRAME_NAME_LEN`] characters, ASCII
//! `[A-Za-z_][A-Za-z0-9_]*`. Names are checked when files are loaded, and the
//! writers still escape whatever they write (defence in depth): one helper
//! per output syntax.

use crate::problem::{Problem, problem};
use std::fmt::Write as _;

/// The longest robot name accepted, in characters.
pub const MAX_FRAME_NAME_LEN: usize = 64;

/// What a valid robot name looks like, as said in error messages.
const NAME_RULE: &str = "use letters, digits and '_' and start with a letter or '_'";

/// Checks that `name` is a valid robot (frame) name: non-empty, at most
/// [`MAX_FRAME_NAME_LEN`] characters, ASCII `[A-Za-z_][A-Za-z0-9_]*`.
/// The error says the problem in words, with the name escaped to one line.
pub fn check_frame_name(name: &str) -> Result<(), Problem> {
    if name.is_empty() {
        return Err(problem!("the robot name is empty: {NAME_RULE}"));
    }
    let count = name.chars().count();
    if count > MAX_FRAME_NAME_LEN {
        return Err(problem!(
            "'{}' is not a valid robot name: it has {count} characters, at most {MAX_FRAME_NAME_LEN}",
            shown(name)
        ));
    }
    let mut chars = name.chars();
    let first_ok = chars.next().is_some_and(|c| c.is_ascii_alphabetic() || c == '_');
    if !first_ok || !chars.all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return Err(problem!("'{}' is not a valid robot name: {NAME_RULE}", shown(name)));
    }
    Ok(())
}

/// A name for an error message: control characters escaped as in Rust
/// (`\n`, `\u{1b}`), cut after 80 characters with `…`.
fn shown(name: &str) -> String {
    const MAX_SHOWN: usize = 80;
    let mut out = text_escape(&name.chars().take(MAX_SHOWN).collect::<String>());
    if name.chars().count() > MAX_SHOWN {
        out.push('…');
    }
    out
}

/// `s` as one POSIX shell word that stands for exactly `s` (bash, dash, zsh).
/// Unchanged if non-empty and made only of ASCII letters, digits and
/// `_ - . / : , +`; otherwise in single quotes, each `'` written `'\''`.
/// A NUL character cannot be passed in a shell argument and is kept as is.
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.' | '/' | ':' | ',' | '+'));
    if plain {
        return s.to_string();
    }
    let mut out = String::with_capacity(s.len() + 2);
    out.push('\'');
    for c in s.chars() {
        if c == '\'' {
            out.push_str("'\\''");
        } else {
            out.push(c);
        }
    }
    out.push('\'');
    out
}

/// Whether XML 1.0 allows `c` in a document at all (even as a character reference).
fn xml_char_allowed(c: char) -> bool {
    matches!(c, '\t' | '\n' | '\r' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..)
}

/// `s` for an XML attribute value in `"` or `'` quotes: `& < > " '` as
/// entities, tab, newline and carriage return as character references (so
/// they survive attribute normalisation), characters XML 1.0 forbids as U+FFFD.
pub fn xml_attr_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' => out.push_str("&#9;"),
            '\n' => out.push_str("&#10;"),
            '\r' => out.push_str("&#13;"),
            c if xml_char_allowed(c) => out.push(c),
            _ => out.push('\u{FFFD}'),
        }
    }
    out
}

/// `s` for the text of an XML comment `<!-- … -->`: [`xml_attr_escape`]d
/// (so it holds no `<` or `>`), a space put between two `-` and after a final `-`
/// (a comment may not contain `--` nor end with `-`).
pub fn xml_comment_escape(s: &str) -> String {
    let escaped = xml_attr_escape(s);
    let mut out = String::with_capacity(escaped.len());
    let mut previous_dash = false;
    for c in escaped.chars() {
        if c == '-' && previous_dash {
            out.push(' ');
        }
        out.push(c);
        previous_dash = c == '-';
    }
    if previous_dash {
        out.push(' ');
    }
    out
}

/// `s` as a double-quoted YAML scalar (YAML 1.1 and 1.2), quotes included:
/// `\` and `"` escaped, line breaks and other non-printable characters as
/// escapes (`\n`, `\t`, `\r`, `\0`, `\xNN`, `\N`, `\L`, `\P`, `\uNNNN`).
pub fn yaml_string(s: &str) -> String {
    let mut out = String::with_capacity(s.len() + 2);
    out.push('"');
    for c in s.chars() {
        match c {
            '\\' => out.push_str("\\\\"),
            '"' => out.push_str("\\\""),
            '\0' => out.push_str("\\0"),
            '\t' => out.push_str("\\t"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\u{85}' => out.push_str("\\N"),
            '\u{2028}' => out.push_str("\\L"),
            '\u{2029}' => out.push_str("\\P"),
            '\u{0}'..='\u{1F}' | '\u{7F}'..='\u{9F}' => {
                let _ = write!(out, "\\x{:02X}", u32::from(c));
            }
            '\u{FEFF}' | '\u{FFFE}' | '\u{FFFF}' => {
                let _ = write!(out, "\\u{:04X}", u32::from(c));
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// `s` for one cell of a Markdown (GFM) table, shown literally: `\ | ` * _ ~ [ ]`
/// backslash-escaped, `& < >` as entities, each line break (`\r\n`, `\n`,
/// `\r`) as `<br>`, other control characters as U+FFFD.
pub fn markdown_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '\\' | '|' | '`' | '*' | '_' | '~' | '[' | ']' => {
                out.push('\\');
                out.push(c);
            }
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '\r' => {
                if chars.peek() == Some(&'\n') {
                    chars.next();
                }
                out.push_str("<br>");
            }
            '\n' => out.push_str("<br>"),
            '\t' => out.push(' '),
            c if c.is_control() => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// `s` for a line of plain text output (tables, notes, messages): control
/// characters (line breaks, tab, ESC, DEL, C1), U+2028/U+2029 and the bidi
/// controls escaped as in Rust (`\n`, `\u{1b}`), so a name can neither start
/// a new line, nor drive a terminal, nor reorder the text shown.
pub fn text_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        if c.is_control() {
            out.extend(c.escape_debug());
        } else if matches!(c, '\u{2028}' | '\u{2029}' | '\u{202A}'..='\u{202E}' | '\u{2066}'..='\u{2069}') {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

/// A path for a line of plain text output: [`text_escape`] of its display
/// form (a file name can hold line breaks, ESC and bidi controls).
pub fn path_text(path: &std::path::Path) -> String {
    text_escape(&path.display().to_string())
}

/// A path as one word of a shell command shown in plain text (`rerun FILE`):
/// [`shell_quote`], then [`text_escape`].
pub fn path_command_word(path: &std::path::Path) -> String {
    text_escape(&shell_quote(&path.display().to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_names_follow_the_rule() {
        for good in ["arm6", "scara", "_x", "A_1", "a", &"a".repeat(64)] {
            assert_eq!(check_frame_name(good), Ok(()), "{good}");
        }
        assert_eq!(
            check_frame_name("a b"),
            Err("'a b' is not a valid robot name: use letters, digits and '_' and start with a letter or '_'".into())
        );
        for bad in ["1arm", "arm-6", "arm.6", "ärm", "a/b", "a\nb", " a", "a "] {
            let error = check_frame_name(bad).expect_err(bad);
            assert!(error.message.contains("is not a valid robot name"), "{error}");
            assert!(!error.message.contains('\n'), "{error}");
        }
        assert!(check_frame_name("").expect_err("empty").message.contains("empty"));
        let long = check_frame_name(&"a".repeat(65)).expect_err("long");
        assert!(long.message.contains("65 characters, at most 64"), "{long}");
        let huge = check_frame_name(&"b".repeat(10_000)).expect_err("huge");
        assert!(huge.message.len() < 200, "{huge}");
    }

    #[test]
    fn shell_quote_leaves_plain_words_and_quotes_the_rest() {
        assert_eq!(shell_quote("arm6_base_link"), "arm6_base_link");
        assert_eq!(shell_quote("-1.5e-3"), "-1.5e-3");
        assert_eq!(shell_quote(""), "''");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote("'; rm -rf / #"), "''\\''; rm -rf / #'");
        assert_eq!(shell_quote("$(x) `y` \"z\" \\ *"), "'$(x) `y` \"z\" \\ *'");
        assert_eq!(shell_quote("a\nb"), "'a\nb'");
        assert_eq!(shell_quote("~x"), "'~x'");
        assert_eq!(shell_quote("=ls"), "'=ls'");
    }

    #[test]
    fn xml_attr_escape_escapes_markup_and_whitespace() {
        assert_eq!(xml_attr_escape("base_link"), "base_link");
        assert_eq!(
            xml_attr_escape("<a href=\"x\">&'</a>"),
            "&lt;a href=&quot;x&quot;&gt;&amp;&apos;&lt;/a&gt;"
        );
        assert_eq!(xml_attr_escape("a\nb\tc\rd"), "a&#10;b&#9;c&#13;d");
        assert_eq!(xml_attr_escape("a\u{0}b\u{1b}c\u{FFFE}"), "a\u{FFFD}b\u{FFFD}c\u{FFFD}");
        assert_eq!(xml_attr_escape("é😀"), "é😀");
    }

    #[test]
    fn xml_comment_escape_breaks_double_dashes() {
        assert_eq!(xml_comment_escape("arm6_from_scara"), "arm6_from_scara");
        assert_eq!(xml_comment_escape("a-->b"), "a- -&gt;b");
        assert_eq!(xml_comment_escape("a---"), "a- - - ");
        assert_eq!(xml_comment_escape("-x-"), "-x- ");
        assert!(!xml_comment_escape("<!-- x -->").contains("--"));
    }

    #[test]
    fn yaml_string_is_one_double_quoted_scalar() {
        assert_eq!(yaml_string("arm6"), "\"arm6\"");
        assert_eq!(yaml_string(""), "\"\"");
        assert_eq!(yaml_string("a\"b\\c"), "\"a\\\"b\\\\c\"");
        assert_eq!(yaml_string("a\nb\tc\r\0"), "\"a\\nb\\tc\\r\\0\"");
        assert_eq!(
            yaml_string("\u{1b}\u{7f}\u{85}\u{2028}\u{2029}\u{FEFF}"),
            "\"\\x1B\\x7F\\N\\L\\P\\uFEFF\""
        );
        assert_eq!(yaml_string("key: [x] # {y} 'z' é"), "\"key: [x] # {y} 'z' é\"");
    }

    #[test]
    fn markdown_escape_keeps_one_cell() {
        assert_eq!(markdown_escape("arm6"), "arm6");
        assert_eq!(markdown_escape("a|b"), "a\\|b");
        assert_eq!(markdown_escape("\\|"), "\\\\\\|");
        assert_eq!(
            markdown_escape("`x` *y* _z_ ~w~ [l]"),
            "\\`x\\` \\*y\\* \\_z\\_ \\~w\\~ \\[l\\]"
        );
        assert_eq!(markdown_escape("<b>&"), "&lt;b&gt;&amp;");
        assert_eq!(markdown_escape("a\nb\r\nc\rd"), "a<br>b<br>c<br>d");
        assert_eq!(markdown_escape("a\tb\u{1b}"), "a b\u{FFFD}");
    }

    #[test]
    fn text_escape_keeps_one_line() {
        assert_eq!(text_escape("arm6 é"), "arm6 é");
        assert_eq!(text_escape("a\nb"), "a\\nb");
        assert_eq!(text_escape("\u{1b}[31m"), "\\u{1b}[31m");
        assert_eq!(text_escape("a\tb\r"), "a\\tb\\r");
        assert_eq!(text_escape("'\"\\"), "'\"\\");
        assert_eq!(text_escape("a\u{202E}b\u{2028}"), "a\\u{202e}b\\u{2028}");
    }
}
