//! The checks made on the raw text before pest sees it, in one linear pass that skips
//! strings and comments exactly as the grammar does (`string`, `COMMENT` in
//! `grammar/tactus.pest`): nesting depth (E010), characters that are invisible or look like
//! others (E070), over-long names (E071) and lines (E072). Braces in a comment or a string
//! are not nesting, and a zero-width space in a comment harms no one.

use crate::diag::{Code, Diagnostic, Span, BOM};

/// Deepest nesting of `{ }` and `( )` accepted; deeper input is refused before parsing.
pub const MAX_NESTING: usize = 32;
/// Longest name (frame, pose, tool, clause word) accepted, in characters.
pub const MAX_NAME_LEN: usize = 64;
/// Longest line accepted, in bytes.
pub const MAX_LINE_BYTES: usize = 10_000;
/// At most this many E070–E072 are reported for one script (one per line at most).
const MAX_REPORTED: usize = 100;

#[derive(Clone, Copy, PartialEq)]
enum Context {
    Code,
    Str,
    LineComment,
    BlockComment,
}

/// Every lexical refusal of `text`, or none. Nesting stops the scan at its first excess.
pub fn scan(text: &str) -> Vec<Diagnostic> {
    let mut out = Vec::new();
    let bytes = text.as_bytes();
    let start = if text.starts_with(BOM) { BOM.len_utf8() } else { 0 };
    let mut ctx = Context::Code;
    let mut depth = 0usize;
    let mut line_start = 0usize;
    let mut line_reported = false;
    let mut name_start: Option<usize> = None;
    // Byte by byte (a script is ASCII but for its strings and comments): the character at
    // `i`, decoded only where it is not ASCII, and the byte after it, which is all the
    // two-character tokens `//`, `/*` and `*/` need. (A `char_indices().peekable()` walk cost
    // 5 % of the parse benchmark.)
    let mut i = start;
    while i < bytes.len() {
        if out.len() >= MAX_REPORTED {
            break;
        }
        // Runs the walk below would take byte by byte with no effect but where it goes
        // on, taken whole: a name's ASCII characters in code (only its start is noted),
        // spaces and plain punctuation in code after no name, and a line comment up to its
        // newline. Only where the run ends within the line limit, so E072 stays where the
        // walk reports it.
        // The look-ahead stops at the line limit (the walk goes on from there byte by byte
        // and reports E072 where it always has): looking past it from every byte of an
        // over-long line made it quadratic (a tester's 1 MB comment line ran for minutes).
        let budget = (line_start + MAX_LINE_BYTES + 1).saturating_sub(i);
        let window = &bytes[i..bytes.len().min(i + budget)];
        let run = match ctx {
            Context::Code if is_ident(bytes[i]) => window.iter().take_while(|b| is_ident(**b)).count(),
            // Spaces and punctuation that neither open nor close anything, after no name.
            Context::Code if name_start.is_none() && is_plain(bytes[i]) => {
                window.iter().take_while(|b| is_plain(**b)).count()
            }
            Context::LineComment => window.iter().position(|b| *b == b'\n').unwrap_or(window.len()),
            _ => 0,
        };
        if run > 0 {
            if ctx == Context::Code
                && is_ident(bytes[i])
                && name_start.is_none()
                && !bytes[i].is_ascii_digit()
                && !follows_ident(bytes, i)
            {
                name_start = Some(i);
            }
            i += run;
            continue;
        }
        let c = match bytes[i] {
            b if b.is_ascii() => char::from(b),
            _ => text[i..].chars().next().unwrap_or('\0'),
        };
        let width = c.len_utf8();
        let next = bytes.get(i + width).copied();
        // The second character of a `/*` or `*/`, taken with the first.
        let mut pair = 0;
        // Names: a run of ident characters starting with a letter or `_`, in code.
        let ident = c.is_ascii_alphanumeric() || c == '_';
        match (ident && ctx == Context::Code, name_start) {
            (true, None) if !c.is_ascii_digit() && !follows_ident(bytes, i) => name_start = Some(i),
            (false, Some(s)) => {
                name_start = None;
                if let Some(d) = long_name(text, s, i) {
                    out.push(d);
                }
            }
            _ => {}
        }
        if c == '\n' {
            if i - line_start > MAX_LINE_BYTES && !line_reported {
                out.push(long_line(text, line_start, i));
            }
            line_start = i + 1;
            line_reported = false;
        } else if !line_reported && i - line_start > MAX_LINE_BYTES {
            out.push(long_line(text, line_start, i));
            line_reported = true;
        }
        match ctx {
            Context::Str => {
                if c == '"' || c == '\n' {
                    ctx = Context::Code;
                }
            }
            Context::LineComment => {
                if c == '\n' {
                    ctx = Context::Code;
                }
            }
            Context::BlockComment => {
                if c == '*' && next == Some(b'/') {
                    pair = 1;
                    ctx = Context::Code;
                }
            }
            Context::Code => match c {
                '"' => ctx = Context::Str,
                '/' if next == Some(b'/') => ctx = Context::LineComment,
                '/' if next == Some(b'*') => {
                    pair = 1;
                    ctx = Context::BlockComment;
                }
                '{' | '(' => {
                    depth += 1;
                    if depth > MAX_NESTING {
                        out.push(too_deep(i));
                        return out;
                    }
                }
                '}' | ')' => depth = depth.saturating_sub(1),
                ' ' | '\t' | '\n' | '\r' => {}
                c if c.is_ascii_control() || !(c.is_ascii() || c == 'µ' || c == '·') => {
                    out.push(strange_char(i, c));
                }
                _ => {}
            },
        }
        i += width + pair;
    }
    if let Some(s) = name_start {
        out.extend(long_name(text, s, text.len()));
    }
    out
}

/// A byte of code the walk passes over without a word: a space, a tab, a carriage return
/// (as the walk's `' ' | '\t' | '\n' | '\r'`, less the newline) or punctuation other than
/// quotes, comments' `/` and brackets.
fn is_plain(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r')
        || (b.is_ascii_punctuation() && !matches!(b, b'"' | b'/' | b'{' | b'(' | b'}' | b')' | b'_'))
}

fn is_ident(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'_'
}

fn follows_ident(bytes: &[u8], i: usize) -> bool {
    i > 0 && (bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_')
}

fn too_deep(i: usize) -> Diagnostic {
    Diagnostic::error(
        Code::E010,
        Span::new(i, i + 1),
        format!("nesting deeper than {MAX_NESTING} levels"),
    )
    .label("too deep here")
    .help("flatten the blocks; no task needs this much nesting")
}

fn long_name(text: &str, start: usize, end: usize) -> Option<Diagnostic> {
    let len = end - start; // ASCII only
    (len > MAX_NAME_LEN).then(|| {
        Diagnostic::error(
            Code::E071,
            Span::new(start, end),
            format!("a name of {len} characters; the limit is {MAX_NAME_LEN}"),
        )
        .label(format!("`{}…` is too long", &text[start..start + 16]))
        .help("give it a shorter name")
    })
}

fn long_line(text: &str, line_start: usize, at: usize) -> Diagnostic {
    let end = text[line_start..].find('\n').map_or(text.len(), |e| line_start + e);
    Diagnostic::error(
        Code::E072,
        Span::new(at, at),
        format!("a line of {} bytes; the limit is {MAX_LINE_BYTES}", end - line_start),
    )
    .label(format!("byte {} of the line", MAX_LINE_BYTES + 1))
    .help("break it into several lines")
}

/// E070 for a character outside strings and comments that the grammar cannot mean and an
/// editor may not show: named, with what it looks like.
fn strange_char(i: usize, c: char) -> Diagnostic {
    let code = format!("U+{:04X}", u32::from(c));
    let span = Span::new(i, i + c.len_utf8());
    match describe(c) {
        Some((name, Looks::Nothing)) => {
            Diagnostic::error(Code::E070, span, format!("invisible character {code} {name}"))
                .label("an invisible character here")
                .help("delete it; a name, number or unit is plain ASCII, separated by spaces")
        }
        Some((name, Looks::Like(ascii))) => Diagnostic::error(
            Code::E070,
            span,
            format!("confusable character {code} {name}, which looks like `{ascii}`"),
        )
        .label(format!("not `{ascii}`"))
        .help(format!("type `{ascii}` instead")),
        None if c.is_ascii_control() => {
            Diagnostic::error(Code::E070, span, format!("control character {code} in the script"))
                .label("a control character here")
                .help("delete it")
        }
        None => Diagnostic::error(
            Code::E070,
            span,
            format!("non-ASCII character {code} `{c}` outside a string or comment"),
        )
        .label("not part of the language")
        .help("names, numbers and units are ASCII (units may use `µ` and `·`); text belongs in a comment or a string"),
    }
}

enum Looks {
    Nothing,
    Like(&'static str),
}

/// Names of the characters a script most often holds by accident: pasted from a web page or
/// a word processor, or typed in another keyboard layout.
fn describe(c: char) -> Option<(&'static str, Looks)> {
    use Looks::{Like, Nothing};
    Some(match c {
        '\u{0000}' => ("NULL", Nothing),
        '\u{000B}' => ("LINE TABULATION", Nothing),
        '\u{000C}' => ("FORM FEED", Nothing),
        '\u{001B}' => ("ESCAPE", Nothing),
        '\u{007F}' => ("DELETE", Nothing),
        '\u{00A0}' => ("NO-BREAK SPACE", Like(" ")),
        '\u{00AD}' => ("SOFT HYPHEN", Nothing),
        '\u{1680}' => ("OGHAM SPACE MARK", Like(" ")),
        '\u{180E}' => ("MONGOLIAN VOWEL SEPARATOR", Nothing),
        '\u{2000}' => ("EN QUAD", Like(" ")),
        '\u{2001}' => ("EM QUAD", Like(" ")),
        '\u{2002}' => ("EN SPACE", Like(" ")),
        '\u{2003}' => ("EM SPACE", Like(" ")),
        '\u{2004}' => ("THREE-PER-EM SPACE", Like(" ")),
        '\u{2005}' => ("FOUR-PER-EM SPACE", Like(" ")),
        '\u{2006}' => ("SIX-PER-EM SPACE", Like(" ")),
        '\u{2007}' => ("FIGURE SPACE", Like(" ")),
        '\u{2008}' => ("PUNCTUATION SPACE", Like(" ")),
        '\u{2009}' => ("THIN SPACE", Like(" ")),
        '\u{200A}' => ("HAIR SPACE", Like(" ")),
        '\u{200B}' => ("ZERO WIDTH SPACE", Nothing),
        '\u{200C}' => ("ZERO WIDTH NON-JOINER", Nothing),
        '\u{200D}' => ("ZERO WIDTH JOINER", Nothing),
        '\u{200E}' => ("LEFT-TO-RIGHT MARK", Nothing),
        '\u{200F}' => ("RIGHT-TO-LEFT MARK", Nothing),
        '\u{2028}' => ("LINE SEPARATOR", Nothing),
        '\u{2029}' => ("PARAGRAPH SEPARATOR", Nothing),
        '\u{202A}' => ("LEFT-TO-RIGHT EMBEDDING", Nothing),
        '\u{202B}' => ("RIGHT-TO-LEFT EMBEDDING", Nothing),
        '\u{202C}' => ("POP DIRECTIONAL FORMATTING", Nothing),
        '\u{202D}' => ("LEFT-TO-RIGHT OVERRIDE", Nothing),
        '\u{202E}' => ("RIGHT-TO-LEFT OVERRIDE", Nothing),
        '\u{202F}' => ("NARROW NO-BREAK SPACE", Like(" ")),
        '\u{205F}' => ("MEDIUM MATHEMATICAL SPACE", Like(" ")),
        '\u{2060}' => ("WORD JOINER", Nothing),
        '\u{2061}' => ("FUNCTION APPLICATION", Nothing),
        '\u{2062}' => ("INVISIBLE TIMES", Nothing),
        '\u{2063}' => ("INVISIBLE SEPARATOR", Nothing),
        '\u{2064}' => ("INVISIBLE PLUS", Nothing),
        '\u{2066}' => ("LEFT-TO-RIGHT ISOLATE", Nothing),
        '\u{2067}' => ("RIGHT-TO-LEFT ISOLATE", Nothing),
        '\u{2068}' => ("FIRST STRONG ISOLATE", Nothing),
        '\u{2069}' => ("POP DIRECTIONAL ISOLATE", Nothing),
        '\u{3000}' => ("IDEOGRAPHIC SPACE", Like(" ")),
        BOM => (
            "ZERO WIDTH NO-BREAK SPACE (a byte-order mark not at the start)",
            Nothing,
        ),
        '\u{0410}' => ("CYRILLIC CAPITAL LETTER A", Like("A")),
        '\u{0412}' => ("CYRILLIC CAPITAL LETTER VE", Like("B")),
        '\u{0415}' => ("CYRILLIC CAPITAL LETTER IE", Like("E")),
        '\u{041A}' => ("CYRILLIC CAPITAL LETTER KA", Like("K")),
        '\u{041C}' => ("CYRILLIC CAPITAL LETTER EM", Like("M")),
        '\u{041D}' => ("CYRILLIC CAPITAL LETTER EN", Like("H")),
        '\u{041E}' => ("CYRILLIC CAPITAL LETTER O", Like("O")),
        '\u{0420}' => ("CYRILLIC CAPITAL LETTER ER", Like("P")),
        '\u{0421}' => ("CYRILLIC CAPITAL LETTER ES", Like("C")),
        '\u{0422}' => ("CYRILLIC CAPITAL LETTER TE", Like("T")),
        '\u{0425}' => ("CYRILLIC CAPITAL LETTER HA", Like("X")),
        '\u{0430}' => ("CYRILLIC SMALL LETTER A", Like("a")),
        '\u{0435}' => ("CYRILLIC SMALL LETTER IE", Like("e")),
        '\u{043E}' => ("CYRILLIC SMALL LETTER O", Like("o")),
        '\u{0440}' => ("CYRILLIC SMALL LETTER ER", Like("p")),
        '\u{0441}' => ("CYRILLIC SMALL LETTER ES", Like("c")),
        '\u{0443}' => ("CYRILLIC SMALL LETTER U", Like("y")),
        '\u{0445}' => ("CYRILLIC SMALL LETTER HA", Like("x")),
        '\u{0455}' => ("CYRILLIC SMALL LETTER DZE", Like("s")),
        '\u{0456}' => ("CYRILLIC SMALL LETTER BYELORUSSIAN-UKRAINIAN I", Like("i")),
        '\u{0458}' => ("CYRILLIC SMALL LETTER JE", Like("j")),
        '\u{0501}' => ("CYRILLIC SMALL LETTER KOMI DE", Like("d")),
        '\u{0391}' => ("GREEK CAPITAL LETTER ALPHA", Like("A")),
        '\u{0392}' => ("GREEK CAPITAL LETTER BETA", Like("B")),
        '\u{0395}' => ("GREEK CAPITAL LETTER EPSILON", Like("E")),
        '\u{0396}' => ("GREEK CAPITAL LETTER ZETA", Like("Z")),
        '\u{0397}' => ("GREEK CAPITAL LETTER ETA", Like("H")),
        '\u{0399}' => ("GREEK CAPITAL LETTER IOTA", Like("I")),
        '\u{039A}' => ("GREEK CAPITAL LETTER KAPPA", Like("K")),
        '\u{039C}' => ("GREEK CAPITAL LETTER MU", Like("M")),
        '\u{039D}' => ("GREEK CAPITAL LETTER NU", Like("N")),
        '\u{039F}' => ("GREEK CAPITAL LETTER OMICRON", Like("O")),
        '\u{03A1}' => ("GREEK CAPITAL LETTER RHO", Like("P")),
        '\u{03A4}' => ("GREEK CAPITAL LETTER TAU", Like("T")),
        '\u{03A5}' => ("GREEK CAPITAL LETTER UPSILON", Like("Y")),
        '\u{03A7}' => ("GREEK CAPITAL LETTER CHI", Like("X")),
        '\u{03B1}' => ("GREEK SMALL LETTER ALPHA", Like("a")),
        '\u{03BC}' => ("GREEK SMALL LETTER MU", Like("µ")),
        '\u{03BD}' => ("GREEK SMALL LETTER NU", Like("v")),
        '\u{03BF}' => ("GREEK SMALL LETTER OMICRON", Like("o")),
        '\u{037E}' => ("GREEK QUESTION MARK", Like(";")),
        '\u{2010}' => ("HYPHEN", Like("-")),
        '\u{2011}' => ("NON-BREAKING HYPHEN", Like("-")),
        '\u{2012}' => ("FIGURE DASH", Like("-")),
        '\u{2013}' => ("EN DASH", Like("-")),
        '\u{2014}' => ("EM DASH", Like("-")),
        '\u{2212}' => ("MINUS SIGN", Like("-")),
        '\u{2018}' => ("LEFT SINGLE QUOTATION MARK", Like("'")),
        '\u{2019}' => ("RIGHT SINGLE QUOTATION MARK", Like("'")),
        '\u{201C}' => ("LEFT DOUBLE QUOTATION MARK", Like("\"")),
        '\u{201D}' => ("RIGHT DOUBLE QUOTATION MARK", Like("\"")),
        '\u{2044}' => ("FRACTION SLASH", Like("/")),
        '\u{2215}' => ("DIVISION SLASH", Like("/")),
        '\u{00D7}' => ("MULTIPLICATION SIGN", Like("*")),
        '\u{00B0}' => ("DEGREE SIGN", Like("deg")),
        '\u{FF08}' => ("FULLWIDTH LEFT PARENTHESIS", Like("(")),
        '\u{FF09}' => ("FULLWIDTH RIGHT PARENTHESIS", Like(")")),
        '\u{FF0C}' => ("FULLWIDTH COMMA", Like(",")),
        '\u{FF1B}' => ("FULLWIDTH SEMICOLON", Like(";")),
        '\u{FF1D}' => ("FULLWIDTH EQUALS SIGN", Like("=")),
        '\u{FF5B}' => ("FULLWIDTH LEFT CURLY BRACKET", Like("{")),
        '\u{FF5D}' => ("FULLWIDTH RIGHT CURLY BRACKET", Like("}")),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codes(text: &str) -> Vec<(Code, usize)> {
        scan(text).iter().map(|d| (d.code, d.span.start)).collect()
    }

    #[test]
    fn braces_in_comments_and_strings_are_not_nesting() {
        let deep = "{".repeat(MAX_NESTING + 1);
        assert!(codes(&format!("/* {deep} */ task \"{deep}\" // {deep}\n")).is_empty());
        assert_eq!(codes(&deep), [(Code::E010, MAX_NESTING)]);
    }

    #[test]
    fn invisible_and_confusable_characters_are_named() {
        let d = scan("tool\u{200b}x");
        assert_eq!(d.len(), 1);
        assert_eq!(d[0].message, "invisible character U+200B ZERO WIDTH SPACE");
        assert_eq!(d[0].span, Span::new(4, 7));
        let d = scan("t\u{043e}ol x");
        assert!(d[0]
            .message
            .contains("U+043E CYRILLIC SMALL LETTER O, which looks like `o`"));
        // In a string or a comment they are text.
        assert!(scan("task \"t\u{200b}\" // \u{00a0}\n/* \u{043e} */").is_empty());
        // A leading byte-order mark is accepted; one elsewhere is not.
        assert!(scan("\u{feff}task \"t\"").is_empty());
        assert_eq!(codes("task\u{feff}"), [(Code::E070, 4)]);
    }

    #[test]
    fn long_names_and_lines_are_refused() {
        let name = "a".repeat(MAX_NAME_LEN + 1);
        assert_eq!(codes(&format!("move to {name} x")), [(Code::E071, 8)]);
        assert!(codes(&format!("move to {} x", "a".repeat(MAX_NAME_LEN))).is_empty());
        let line = format!("// {}\nx", "b".repeat(MAX_LINE_BYTES));
        assert_eq!(codes(&line), [(Code::E072, MAX_LINE_BYTES + 1)]);
    }
}
