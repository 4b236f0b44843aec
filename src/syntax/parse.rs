//! Text → AST. pest `Pairs` never leave this module.
//!
//! Error recovery: the file is parsed one top-level statement at a time. Error rules in the
//! grammar (`err_*`) turn common mistakes into precise diagnostics without stopping; a
//! statement that fails outright is reported and skipped up to the next line that starts
//! a statement at the same or a shallower indentation, so one run reports every mistake.

use super::ast::*;
use super::units;
use crate::diag::{did_you_mean, Code, Diagnostic, SourceFile, Span};
use pest::error::InputLocation;
use pest::iterators::Pair;
use pest::Parser;
use pest_derive::Parser;
use std::num::NonZeroUsize;
use std::sync::{Mutex, Once};

#[derive(Parser)]
#[grammar = "grammar/tactus.pest"]
struct TactusParser;

/// Scripts larger than this are refused before parsing (a task script is a few kB).
pub const MAX_SOURCE_BYTES: usize = 1 << 20;
/// Deepest nesting of `{ }` and `( )` accepted; deeper input is refused before parsing.
pub const MAX_NESTING: usize = 32;

/// Words that start a statement, for "did you mean" on misspelt commands.
const COMMANDS: &[&str] = &[
    "task",
    "robot",
    "tool",
    "frame",
    "workpiece",
    "friction",
    "move",
    "contact",
    "wipe",
    "follow",
    "retreat",
    "wait",
    "set",
    "zero",
    "repeat",
    "expect",
];

fn configure_pest() {
    static ONCE: Once = Once::new();
    // Bound the work any hostile input can cause.
    ONCE.call_once(|| pest::set_call_limit(NonZeroUsize::new(50_000_000)));
}

/// Re-parse text that failed, with pest's tracking of expected literal tokens switched on
/// (so errors can say "expected `to`"). The tracking costs half the parse time, so the
/// first attempt runs without it. pest keeps the switch in a global; the lock makes every
/// detailed parse see it on, whatever other threads do.
fn parse_detailed(rule: Rule, text: &str) -> Result<(), pest::error::Error<Rule>> {
    static DETAIL: Mutex<()> = Mutex::new(());
    let _guard = DETAIL.lock().unwrap_or_else(|e| e.into_inner());
    pest::set_error_detail(true);
    let result = TactusParser::parse(rule, text).map(|_| ());
    pest::set_error_detail(false);
    result
}

/// Parse a whole script. Always returns a program (possibly partial) and every diagnostic.
pub fn parse(source: &SourceFile) -> (Program, Vec<Diagnostic>) {
    configure_pest();
    let text = source.text.as_str();
    let mut diags = Vec::new();
    if text.len() > MAX_SOURCE_BYTES {
        diags.push(
            Diagnostic::error(
                Code::E009,
                Span::new(0, 0),
                format!(
                    "script is {} bytes; the limit is {} bytes",
                    text.len(),
                    MAX_SOURCE_BYTES
                ),
            )
            .label("file starts here")
            .help("split the task into several scripts"),
        );
        return (Program { items: Vec::new() }, diags);
    }
    if let Some(d) = check_nesting(text) {
        diags.push(d);
        return (Program { items: Vec::new() }, diags);
    }

    let mut items = Vec::new();
    let mut pos = skip_trivia(text, 0, &mut diags);
    while pos < text.len() {
        match TactusParser::parse(Rule::item, &text[pos..]) {
            Ok(mut pairs) => {
                let Some(item_pair) = pairs.next() else { break };
                let end = pos + item_pair.as_span().end();
                let mut b = Builder {
                    offset: pos,
                    text,
                    diags: &mut diags,
                };
                if let Some(stmt) = item_pair.into_inner().next() {
                    if let Some(item) = b.statement(stmt) {
                        items.push(item);
                    }
                }
                if end <= pos {
                    // Cannot happen with this grammar (every statement consumes text), but
                    // never loop forever on it.
                    pos = resync(text, pos, pos + 1);
                } else {
                    pos = skip_trivia(text, end, &mut diags);
                }
            }
            Err(e) => {
                let e = parse_detailed(Rule::item, &text[pos..]).err().unwrap_or(e);
                let mut d = pest_error(&e, text, pos);
                if d.span.start == pos {
                    d.message = format!("expected a statement, found `{}`", found_token(text, pos));
                    d.label = "a statement starts with a command or a declaration".into();
                    d.help = Some(format!(
                        "statements start with one of: {}, or `NAME =`",
                        COMMANDS.join(", ")
                    ));
                }
                let at = d.span.start;
                diags.push(d);
                pos = skip_trivia(text, resync(text, pos, at.max(pos + 1)), &mut diags);
            }
        }
    }
    (Program { items }, diags)
}

/// Skip white space and comments from `pos`.
fn skip_trivia(text: &str, mut pos: usize, diags: &mut Vec<Diagnostic>) -> usize {
    let bytes = text.as_bytes();
    loop {
        while pos < bytes.len() && bytes[pos].is_ascii_whitespace() {
            pos += 1;
        }
        if text[pos..].starts_with("//") {
            pos = text[pos..].find('\n').map_or(text.len(), |i| pos + i + 1);
        } else if text[pos..].starts_with("/*") {
            match text[pos + 2..].find("*/") {
                Some(i) => pos = pos + 2 + i + 2,
                None => {
                    diags.push(
                        Diagnostic::error(Code::E012, Span::new(pos, pos + 2), "unterminated comment")
                            .label("this comment is never closed")
                            .help("close it with `*/`"),
                    );
                    return text.len();
                }
            }
        } else {
            return pos;
        }
    }
}

/// After a failed statement that started at `item_start`, find where to start again: the
/// next line (at or after `from`) that begins with a statement keyword and is indented no
/// deeper than the failed statement.
fn resync(text: &str, item_start: usize, from: usize) -> usize {
    let indent_of = |line_start: usize| {
        text[line_start..]
            .chars()
            .take_while(|c| *c == ' ' || *c == '\t')
            .count()
    };
    let item_line = text[..item_start].rfind('\n').map_or(0, |i| i + 1);
    let item_indent = indent_of(item_line);
    let mut from = from.min(text.len());
    while !text.is_char_boundary(from) {
        from += 1;
    }
    let mut line_start = match text[from..].find('\n') {
        Some(i) => from + i + 1,
        None => return text.len(),
    };
    while line_start < text.len() {
        let indent = indent_of(line_start);
        let rest = &text[line_start + indent..];
        let word: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        let is_pose_decl = !word.is_empty() && rest[word.len()..].trim_start().starts_with('=');
        if indent <= item_indent && (COMMANDS.contains(&word.as_str()) || is_pose_decl) {
            return line_start;
        }
        line_start = match text[line_start..].find('\n') {
            Some(i) => line_start + i + 1,
            None => return text.len(),
        };
    }
    text.len()
}

/// Refuse input nested deeper than [`MAX_NESTING`] before the recursive parser sees it.
fn check_nesting(text: &str) -> Option<Diagnostic> {
    let mut depth = 0usize;
    let mut in_string = false;
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if in_string {
            if c == '"' || c == '\n' {
                in_string = false;
            }
            continue;
        }
        match c {
            '"' => in_string = true,
            '/' if chars.peek().map(|p| p.1) == Some('/') => {
                for (_, c) in chars.by_ref() {
                    if c == '\n' {
                        break;
                    }
                }
            }
            '{' | '(' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Some(
                        Diagnostic::error(
                            Code::E010,
                            Span::new(i, i + 1),
                            format!("nesting deeper than {MAX_NESTING} levels"),
                        )
                        .label("too deep here")
                        .help("flatten the blocks; no task needs this much nesting"),
                    );
                }
            }
            '}' | ')' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    None
}

/// A pest error as a diagnostic: "expected `to` or `linear`, found `home`".
fn pest_error(e: &pest::error::Error<Rule>, text: &str, offset: usize) -> Diagnostic {
    let mut at = match e.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let mut expected: Vec<String> = Vec::new();
    if let Some(attempts) = e.parse_attempts() {
        at = at.max(attempts.max_position);
        for stack in attempts.call_stacks() {
            let rule = stack.deepest.get_rule().copied().or(stack.parent);
            if let Some(d) = rule.and_then(describe_rule) {
                expected.push(d.to_string());
            }
        }
        for t in attempts.expected_tokens() {
            // Literal tokens only: ranges print as `a..z`, built-ins as `BUILTIN_RULE`.
            let token = t.to_string();
            let is_range = token.chars().count() == 4 && token.get(1..3) == Some("..");
            if !token.trim().is_empty() && !is_range && token != "BUILTIN_RULE" && token != "//" && token != "/*" {
                expected.push(format!("`{token}`"));
            }
        }
    }
    if expected.is_empty() {
        if let pest::error::ErrorVariant::ParsingError { positives, .. } = &e.variant {
            expected.extend(positives.iter().filter_map(|r| describe_rule(*r)).map(String::from));
        }
    }
    // The characters a number may start with are noise next to "a number".
    if expected
        .iter()
        .any(|e| e.starts_with("a number") || e.starts_with("a vector"))
    {
        expected.retain(|e| !matches!(e.as_str(), "`+`" | "`-`" | "`.`" | "`NAN`" | "`INF`" | "`INFINITY`"));
    }
    expected.sort();
    expected.dedup();
    let start = (offset + at).min(text.len());
    // A keyword where a name belongs: the parser stops right after the keyword.
    let before = &text[..start];
    let word_start = before
        .trim_end_matches(|c: char| c.is_ascii_alphanumeric() || c == '_')
        .len();
    let word = &text[word_start..start];
    if !word.is_empty()
        && expected.iter().any(|e| e == "a name")
        && TactusParser::parse(Rule::name_reserved, word).is_ok()
    {
        return Diagnostic::error(
            Code::E001,
            Span::new(word_start, start),
            format!("`{word}` is a keyword and cannot be used as a name"),
        )
        .label("keyword")
        .help(format!("choose another name, such as `{word}1` or `my_{word}`"));
    }
    let found = found_token(text, start);
    let span = Span::new(start, start + found.len());
    let found_text = if found.is_empty() {
        "end of file".to_string()
    } else {
        format!("`{found}`")
    };
    let message = if expected.is_empty() {
        format!("unexpected {found_text}")
    } else {
        format!("expected {}, found {found_text}", join_or(&expected))
    };
    Diagnostic::error(Code::E001, span, message).label("unexpected here")
}

fn join_or(items: &[String]) -> String {
    match items {
        [] => String::new(),
        [one] => one.clone(),
        [init @ .., last] if init.len() <= 6 => format!("{} or {last}", init.join(", ")),
        _ => format!("one of {}", items.join(", ")),
    }
}

/// The word or character at `pos`, for "found `…`".
fn found_token(text: &str, pos: usize) -> &str {
    let rest = &text[pos..];
    let n: usize = rest
        .char_indices()
        .take_while(|(_, c)| c.is_alphanumeric() || *c == '_' || *c == '.')
        .map(|(_, c)| c.len_utf8())
        .sum();
    if n > 0 {
        &rest[..n]
    } else {
        rest.chars().next().map_or("", |c| &rest[..c.len_utf8()])
    }
}

fn describe_rule(r: Rule) -> Option<&'static str> {
    Some(match r {
        Rule::number | Rule::decimal => "a number",
        Rule::quantity => "a number with a unit",
        Rule::vector => "a vector such as `(0, 0, 0.1) m`",
        Rule::unit => "a unit",
        Rule::name => "a name",
        Rule::word => "a word",
        Rule::string => "a string in double quotes",
        Rule::axis => "an axis (`x`, `y` or `z`)",
        Rule::direction => "a direction such as `+z`",
        Rule::cmp => "a comparison (`>=`, `<=`, `>`, `<`)",
        Rule::count => "a whole number",
        Rule::rpy => "`rpy`",
        Rule::linear => "`linear`",
        Rule::joints_expr => "`joints (…)`",
        Rule::pose_in => "`pose in FRAME (…)`",
        Rule::guard | Rule::guard_and => "a condition such as `force z >= 8 N`",
        Rule::force_cond => "`force`",
        Rule::moment_cond => "`moment`",
        Rule::distance_cond => "`distance`",
        Rule::time_cond => "`time`",
        Rule::speed_clause => "`speed`",
        Rule::accel_clause => "`accel`",
        Rule::within_clause => "`within`",
        Rule::path_line => "`line`",
        Rule::path_zigzag => "`zigzag`",
        Rule::path_spiral => "`spiral`",
        Rule::path_raster => "`raster`",
        Rule::shape_box => "`box`",
        Rule::shape_cylinder => "`cylinder`",
        Rule::shape_sphere => "`sphere`",
        Rule::shape_plate => "`plate`",
        Rule::gains_block => "`{`",
        Rule::friction_sensor => "`sensor`",
        Rule::lost_retry => "`retry`",
        Rule::lost_abort => "`abort`",
        Rule::lost_skip => "`skip`",
        Rule::set_policy => "`policy`",
        Rule::set_gains => "`gains`",
        Rule::set_friction => "`friction`",
        Rule::edge_segment => "`from`",
        Rule::edge_polyline => "`through`",
        Rule::retreat_along => "`along`",
        Rule::deviation_tilt => "`tilt`",
        Rule::deviation_offset => "`offset`",
        _ => return None,
    })
}

/// Which rule parses a statement that starts with a keyword, to re-parse a statement that
/// fell through to `err_unknown_statement` and report its real error.
fn statement_rule(word: &str) -> Option<Rule> {
    Some(match word {
        "task" => Rule::task_decl,
        "robot" => Rule::robot_decl,
        "tool" => Rule::tool_decl,
        "frame" => Rule::frame_decl,
        "workpiece" => Rule::workpiece_decl,
        "friction" => Rule::friction_decl,
        "move" => Rule::move_cmd,
        "contact" => Rule::contact_cmd,
        "wipe" => Rule::wipe_cmd,
        "follow" => Rule::follow_cmd,
        "retreat" => Rule::retreat_cmd,
        "wait" => Rule::wait_cmd,
        "set" => Rule::set_cmd,
        "zero" => Rule::zero_cmd,
        "repeat" => Rule::repeat_cmd,
        "expect" => Rule::expect_cmd,
        _ => return None,
    })
}

/// The clauses each block accepts, with the rule that parses each.
const ROBOT_CLAUSES: &[(&str, Rule)] = &[
    ("tip", Rule::tip_clause),
    ("armature", Rule::armature_clause),
    ("damping", Rule::joint_damping_clause),
];
const TOOL_CLAUSES: &[(&str, Rule)] = &[
    ("mass", Rule::mass_clause),
    ("tcp", Rule::tcp_clause),
    ("shape", Rule::shape_clause),
    ("compliance", Rule::compliance_clause),
];
const WORKPIECE_CLAUSES: &[(&str, Rule)] = &[
    ("friction", Rule::workpiece_friction),
    ("deviation", Rule::deviation_clause),
];
const CONTACT_CLAUSES: &[(&str, Rule)] = &[
    ("approach", Rule::approach_clause),
    ("until", Rule::until_clause),
    ("within", Rule::within_clause),
    ("limit", Rule::limit_clause),
];
const HYBRID_CLAUSES: &[(&str, Rule)] = &[
    ("force", Rule::force_clause),
    ("moment", Rule::moment_clause),
    ("path", Rule::path_clause),
    ("edge", Rule::edge_clause),
    ("orientation", Rule::orientation_clause),
    ("speed", Rule::speed_clause),
    ("accel", Rule::accel_clause),
    ("policy", Rule::policy_clause),
    ("gains", Rule::gains_clause),
    ("limit", Rule::limit_clause),
    ("ramp", Rule::ramp_clause),
    ("settle", Rule::settle_clause),
    ("on", Rule::contact_lost_clause),
];

struct Builder<'a> {
    /// Byte offset of the parsed slice in the file.
    offset: usize,
    text: &'a str,
    diags: &'a mut Vec<Diagnostic>,
}

impl Builder<'_> {
    /// The pair's span without the trailing white space pest includes after repetitions.
    fn span(&self, p: &Pair<Rule>) -> Span {
        let s = p.as_span();
        let trimmed = p.as_str().trim_end().len();
        Span::new(s.start() + self.offset, s.start() + trimmed + self.offset)
    }

    fn error(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    fn statement(&mut self, p: Pair<Rule>) -> Option<Item> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let kind = match rule {
            Rule::task_decl => {
                let s = self.string(first(p)?);
                ItemKind::Task(s)
            }
            Rule::robot_decl => ItemKind::Robot(self.robot(p)?),
            Rule::tool_decl => ItemKind::Tool(self.tool(p)?),
            Rule::frame_decl => ItemKind::Frame(self.frame(p)?),
            Rule::workpiece_decl => ItemKind::Workpiece(self.workpiece(p)?),
            Rule::friction_decl => ItemKind::Friction(self.friction_value(first(p)?)),
            Rule::pose_decl => {
                let mut it = p.into_inner();
                let name = self.name(it.next()?);
                let target = self.target(it.next()?)?;
                ItemKind::Pose(PoseDecl {
                    name,
                    target: target.node,
                })
            }
            Rule::move_cmd => ItemKind::Move(self.move_cmd(p)?),
            Rule::contact_cmd => ItemKind::Contact(self.contact(p)?),
            Rule::wipe_cmd => ItemKind::Wipe(self.hybrid(p, false)?),
            Rule::follow_cmd => ItemKind::FollowEdge(self.hybrid(p, true)?),
            Rule::retreat_cmd => ItemKind::Retreat(self.retreat(p)?),
            Rule::wait_cmd => ItemKind::Wait(self.quantity(first(p)?)),
            Rule::set_cmd => ItemKind::Set(self.set_cmd(first(p)?)?),
            Rule::zero_cmd => ItemKind::ZeroSensor,
            Rule::repeat_cmd => {
                let mut it = p.into_inner();
                let count = self.count(it.next()?);
                let mut body = Vec::new();
                for s in it {
                    if s.as_rule() == Rule::err_missing_brace_eoi {
                        self.missing_brace(span, self.span(&s), "repeat");
                    } else if let Some(item) = self.statement(s) {
                        body.push(item);
                    }
                }
                ItemKind::Repeat { count, body }
            }
            Rule::expect_cmd => {
                let mut list = Vec::new();
                for e in p.into_inner() {
                    let espan = self.span(&e);
                    let mut it = e.into_inner();
                    let statistic = self.name(it.next()?);
                    let metric = self.name(it.next()?);
                    let cmp = self.cmp(it.next()?);
                    let value = self.quantity(it.next()?);
                    list.push(Expectation {
                        statistic,
                        metric,
                        cmp,
                        value,
                        span: espan,
                    });
                }
                ItemKind::Expect(list)
            }
            Rule::err_stray_brace => {
                self.error(
                    Diagnostic::error(Code::E007, span, "unmatched `}`")
                        .label("no block is open here")
                        .help("remove it, or look for a `{` missing earlier"),
                );
                return None;
            }
            Rule::err_unknown_statement => {
                self.unknown_statement(p);
                return None;
            }
            _ => return None,
        };
        Some(Item { kind, span })
    }

    fn unknown_statement(&mut self, p: Pair<Rule>) {
        let span = self.span(&p);
        let Some(word_pair) = p.clone().into_inner().next() else {
            return;
        };
        let word = word_pair.as_str().to_string();
        let word_span = self.span(&word_pair);
        let rest = &self.text[word_span.end..];
        // A statement keyword whose statement is malformed: re-parse it with its own rule
        // to get the precise error.
        let rule = statement_rule(&word).or_else(|| rest.trim_start().starts_with('=').then_some(Rule::pose_decl));
        if let Some(rule) = rule {
            let slice = &self.text[span.start..];
            match parse_detailed(rule, slice) {
                Err(e) => self.error(pest_error(&e, self.text, span.start)),
                Ok(_) => self.error(
                    Diagnostic::error(Code::E001, span, format!("malformed `{word}` statement"))
                        .label("cannot be read"),
                ),
            }
            return;
        }
        let mut d =
            Diagnostic::error(Code::E002, word_span, format!("unknown command `{word}`")).label("not a command");
        d = match did_you_mean(&word, COMMANDS.iter().copied()) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None => d.help(format!("a statement starts with one of: {}", COMMANDS.join(", "))),
        };
        self.error(d);
    }

    /// An error rule inside a block, or `None` if the pair is a real clause.
    fn block_error(&mut self, p: &Pair<Rule>, block: &str, block_span: Span, clauses: &[(&str, Rule)]) -> bool {
        let span = self.span(p);
        match p.as_rule() {
            Rule::err_missing_brace => {
                self.missing_brace(block_span, span, block);
                true
            }
            Rule::err_comma_between_clauses => {
                self.error(
                    Diagnostic::error(Code::E005, span, "clauses are separated by `;` or a new line, not `,`")
                        .label("`,` between two clauses")
                        .help("write `;` or start the next clause on a new line"),
                );
                true
            }
            Rule::err_unknown_clause => {
                let Some(word_pair) = p.clone().into_inner().next() else {
                    return true;
                };
                let word = word_pair.as_str();
                let word_span = self.span(&word_pair);
                if let Some((_, rule)) = clauses.iter().find(|(w, _)| *w == word) {
                    let slice = &self.text[span.start..];
                    let d = match parse_detailed(*rule, slice) {
                        Err(e) => {
                            let mut d = pest_error(&e, self.text, span.start);
                            d.code = Code::E003;
                            d.message = format!("malformed `{word}` clause: {}", d.message);
                            d
                        }
                        Ok(_) => Diagnostic::error(Code::E003, span, format!("malformed `{word}` clause"))
                            .label("cannot be read"),
                    };
                    self.error(d);
                } else {
                    let names: Vec<&str> = clauses.iter().map(|(w, _)| *w).collect();
                    let mut d =
                        Diagnostic::error(Code::E003, word_span, format!("unknown clause `{word}` in `{block}`"))
                            .label("not a clause of this block");
                    d = match did_you_mean(word, names.iter().copied()) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!("`{block}` takes: {}", names.join(", "))),
                    };
                    self.error(d);
                }
                true
            }
            _ => false,
        }
    }

    fn missing_brace(&mut self, block_span: Span, at: Span, block: &str) {
        let open = self.text[block_span.start..block_span.end.max(block_span.start)]
            .find('{')
            .map(|i| Span::new(block_span.start + i, block_span.start + i + 1));
        // Point just after the last text of the block, where the `}` belongs.
        let before = self.text[..at.start].trim_end().len();
        let mut d = Diagnostic::error(
            Code::E006,
            Span::new(before, before),
            format!("missing `}}` to close `{block}`"),
        )
        .label("expected `}` here")
        .help("add the `}` that closes the block");
        if let Some(open) = open {
            d = d.with_secondary(open, "block opened here");
        }
        self.error(d);
    }

    // ------------------------------------------------------------ lexical
    fn name(&mut self, p: Pair<Rule>) -> Name {
        Spanned::new(p.as_str().to_string(), self.span(&p))
    }

    fn string(&mut self, p: Pair<Rule>) -> Spanned<String> {
        let span = self.span(&p);
        let mut value = String::new();
        for inner in p.into_inner() {
            match inner.as_rule() {
                Rule::string_inner => value = inner.as_str().to_string(),
                Rule::err_unterminated_string => self.error(
                    Diagnostic::error(Code::E012, span, "unterminated string")
                        .label("this string has no closing `\"`")
                        .help("strings end on the same line with `\"`"),
                ),
                _ => {}
            }
        }
        Spanned::new(value, span)
    }

    fn number(&mut self, p: &Pair<Rule>) -> f64 {
        let span = self.span(p);
        let text = p.as_str();
        let lower = text.to_ascii_lowercase();
        if lower.contains("nan") || lower.contains("inf") {
            self.error(
                Diagnostic::error(Code::E008, span, format!("`{text}` is not a usable number"))
                    .label("not a finite number")
                    .help("every value a robot is commanded with must be a finite number"),
            );
            return f64::NAN;
        }
        // A mantissa with a non-zero digit that parses to 0 has underflowed.
        let mantissa = lower.split('e').next().unwrap_or("");
        let underflow = |v: f64| v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c));
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() && !underflow(v) && v.abs() <= 1e12 => v,
            _ => {
                self.error(
                    Diagnostic::error(Code::E008, span, format!("number `{text}` is out of range"))
                        .label("out of range")
                        .help("values must lie between -1e12 and 1e12"),
                );
                f64::NAN
            }
        }
    }

    fn count(&mut self, p: Pair<Rule>) -> Spanned<u64> {
        let span = self.span(&p);
        let v = match p.as_str().parse::<u64>() {
            Ok(v) if v <= 1_000_000 => v,
            _ => {
                self.error(
                    Diagnostic::error(Code::E008, span, format!("count `{}` is out of range", p.as_str()))
                        .label("too large")
                        .help("counts go up to 1000000"),
                );
                0
            }
        };
        Spanned::new(v, span)
    }

    fn unit(&mut self, p: Pair<Rule>) -> Unit {
        let span = self.span(&p);
        let text = p.as_str().to_string();
        let def = units::lookup(&text);
        if def.is_none() {
            let mut d = Diagnostic::error(Code::E021, span, format!("unknown unit `{text}`")).label("not a unit");
            if let Some(s) = did_you_mean(&text, units::KNOWN_UNITS.iter().copied()) {
                d = d.help(format!("did you mean `{s}`?"));
            } else {
                d = d.help("units are written like `m`, `mm`, `deg`, `N`, `Nm`, `m/s`, `s`, `kg`");
            }
            self.error(d);
        }
        Unit { text, def, span }
    }

    fn quantity(&mut self, p: Pair<Rule>) -> Quantity {
        let span = self.span(&p);
        let mut value = f64::NAN;
        let mut unit = None;
        for inner in p.into_inner() {
            match inner.as_rule() {
                Rule::number => value = self.number(&inner),
                Rule::unit => unit = Some(self.unit(inner)),
                _ => {}
            }
        }
        if let Some(def) = unit.as_ref().and_then(|u| u.def) {
            value *= def.to_si;
        }
        Quantity { value, unit, span }
    }

    fn vector(&mut self, p: Pair<Rule>) -> Vector {
        let span = self.span(&p);
        let mut values = Vec::new();
        let mut unit = None;
        for inner in p.into_inner() {
            match inner.as_rule() {
                Rule::number => values.push(self.number(&inner)),
                Rule::unit => unit = Some(self.unit(inner)),
                Rule::err_semicolon_in_vector => {
                    let s = self.span(&inner);
                    self.error(
                        Diagnostic::error(Code::E005, s, "vector components are separated by `,`, not `;`")
                            .label("`;` inside `( … )`")
                            .help("write `(0.55, 0, 0.40) m`"),
                    );
                }
                _ => {}
            }
        }
        if let Some(def) = unit.as_ref().and_then(|u| u.def) {
            for v in &mut values {
                *v *= def.to_si;
            }
        }
        Vector { values, unit, span }
    }

    fn axis(&mut self, p: Pair<Rule>) -> Spanned<Axis> {
        let a = match p.as_str() {
            "x" => Axis::X,
            "y" => Axis::Y,
            _ => Axis::Z,
        };
        Spanned::new(a, self.span(&p))
    }

    fn direction(&mut self, p: Pair<Rule>) -> Spanned<Direction> {
        let s = p.as_str();
        let sign = if s.starts_with('-') { -1.0 } else { 1.0 };
        let axis = match &s[1..] {
            "x" => Axis::X,
            "y" => Axis::Y,
            _ => Axis::Z,
        };
        Spanned::new(Direction { axis, sign }, self.span(&p))
    }

    fn cmp(&mut self, p: Pair<Rule>) -> Cmp {
        match p.as_str() {
            ">=" => Cmp::Ge,
            ">" => Cmp::Gt,
            "<=" => Cmp::Le,
            _ => Cmp::Lt,
        }
    }

    fn rpy(&mut self, p: Pair<Rule>) -> Option<Vector> {
        Some(self.vector(first(p)?))
    }

    // ------------------------------------------------------------ declarations
    fn robot(&mut self, p: Pair<Rule>) -> Option<RobotDecl> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let name = self.name(it.next()?);
        let urdf = self.string(it.next()?);
        let mut clauses = Vec::new();
        if let Some(block) = it.next() {
            for c in block.into_inner() {
                if self.block_error(&c, "robot", span, ROBOT_CLAUSES) {
                    continue;
                }
                let cspan = self.span(&c);
                let clause = match c.as_rule() {
                    Rule::tip_clause => RobotClause::Tip(self.string(first(c)?)),
                    Rule::armature_clause => RobotClause::Armature(self.vector(first(c)?)),
                    Rule::joint_damping_clause => RobotClause::Damping(self.vector(first(c)?)),
                    _ => continue,
                };
                clauses.push(Spanned::new(clause, cspan));
            }
        }
        Some(RobotDecl { name, urdf, clauses })
    }

    fn tool(&mut self, p: Pair<Rule>) -> Option<ToolDecl> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let name = self.name(it.next()?);
        let mut clauses = Vec::new();
        for c in it {
            if self.block_error(&c, "tool", span, TOOL_CLAUSES) {
                continue;
            }
            let cspan = self.span(&c);
            let clause = match c.as_rule() {
                Rule::mass_clause => ToolClause::Mass(self.quantity(first(c)?)),
                Rule::tcp_clause => {
                    let mut ci = c.into_inner();
                    let position = self.vector(ci.next()?);
                    let rpy = match ci.next() {
                        Some(r) => self.rpy(r),
                        None => None,
                    };
                    ToolClause::Tcp { position, rpy }
                }
                Rule::shape_clause => ToolClause::Shape(self.shape(first(c)?)?.node),
                Rule::compliance_clause => {
                    let mut ci = c.into_inner();
                    let stiffness = self.quantity(ci.next()?);
                    let damping = ci.next().map(|d| self.quantity(d));
                    ToolClause::Compliance { stiffness, damping }
                }
                _ => continue,
            };
            clauses.push(Spanned::new(clause, cspan));
        }
        Some(ToolDecl { name, clauses })
    }

    fn shape(&mut self, p: Pair<Rule>) -> Option<Spanned<Shape>> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let mut it = p.into_inner();
        let shape = match rule {
            Rule::shape_box => Shape::Box(self.vector(it.next()?)),
            Rule::shape_cylinder => {
                let radius = self.quantity(it.next()?);
                let length = self.quantity(it.next()?);
                Shape::Cylinder { radius, length }
            }
            Rule::shape_sphere => Shape::Sphere {
                radius: self.quantity(it.next()?),
            },
            Rule::shape_plate => {
                let size = self.vector(it.next()?);
                let thickness = self.quantity(it.next()?);
                Shape::Plate { size, thickness }
            }
            _ => return None,
        };
        Some(Spanned::new(shape, span))
    }

    fn frame(&mut self, p: Pair<Rule>) -> Option<FrameDecl> {
        let mut it = p.into_inner();
        let name = self.name(it.next()?);
        let at = self.vector(it.next()?);
        let mut rpy = None;
        let mut parent = None;
        for rest in it {
            match rest.as_rule() {
                Rule::rpy => rpy = self.rpy(rest),
                Rule::name => parent = Some(self.name(rest)),
                _ => {}
            }
        }
        Some(FrameDecl { name, at, rpy, parent })
    }

    fn workpiece(&mut self, p: Pair<Rule>) -> Option<WorkpieceDecl> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let name = self.name(it.next()?);
        let shape = self.shape(it.next()?)?;
        let frame = self.name(it.next()?);
        let mut clauses = Vec::new();
        for rest in it {
            match rest.as_rule() {
                Rule::deviation_clause => {
                    let cspan = self.span(&rest);
                    clauses.push(Spanned::new(WorkpieceClause::Deviation(self.deviation(rest)?), cspan));
                }
                Rule::workpiece_block => {
                    for c in rest.into_inner() {
                        if self.block_error(&c, "workpiece", span, WORKPIECE_CLAUSES) {
                            continue;
                        }
                        let cspan = self.span(&c);
                        let clause = match c.as_rule() {
                            Rule::workpiece_friction => {
                                let n = first(c)?;
                                let nspan = self.span(&n);
                                WorkpieceClause::Friction(Quantity {
                                    value: self.number(&n),
                                    unit: None,
                                    span: nspan,
                                })
                            }
                            Rule::deviation_clause => WorkpieceClause::Deviation(self.deviation(c)?),
                            _ => continue,
                        };
                        clauses.push(Spanned::new(clause, cspan));
                    }
                }
                _ => {}
            }
        }
        Some(WorkpieceDecl {
            name,
            shape,
            frame,
            clauses,
        })
    }

    fn deviation(&mut self, p: Pair<Rule>) -> Option<Vec<Spanned<Deviation>>> {
        let mut list = Vec::new();
        for d in p.into_inner() {
            let span = self.span(&d);
            let rule = d.as_rule();
            let mut it = d.into_inner();
            let dev = match rule {
                Rule::deviation_tilt => {
                    let angle = self.quantity(it.next()?);
                    let about = self.axis(it.next()?).node;
                    Deviation::Tilt { angle, about }
                }
                Rule::deviation_offset => {
                    let distance = self.quantity(it.next()?);
                    let along = it.next().map_or(Axis::Z, |a| self.axis(a).node);
                    Deviation::Offset { distance, along }
                }
                _ => continue,
            };
            list.push(Spanned::new(dev, span));
        }
        Some(list)
    }

    fn friction_value(&mut self, p: Pair<Rule>) -> FrictionSpec {
        match p.as_rule() {
            Rule::friction_sensor => FrictionSpec::Sensor,
            _ => {
                let span = self.span(&p);
                FrictionSpec::Fixed(Quantity {
                    value: self.number(&p),
                    unit: None,
                    span,
                })
            }
        }
    }

    fn target(&mut self, p: Pair<Rule>) -> Option<Spanned<Target>> {
        let span = self.span(&p);
        let target = match p.as_rule() {
            Rule::joints_expr => Target::Joints(self.vector(first(p)?)),
            Rule::pose_in => {
                let mut it = p.into_inner();
                let frame = self.name(it.next()?);
                let position = self.vector(it.next()?);
                let rpy = match it.next() {
                    Some(r) => self.rpy(r),
                    None => None,
                };
                Target::Pose { frame, position, rpy }
            }
            Rule::name => Target::Named(self.name(p)),
            _ => return None,
        };
        Some(Spanned::new(target, span))
    }

    // ------------------------------------------------------------ commands
    fn move_cmd(&mut self, p: Pair<Rule>) -> Option<MoveCmd> {
        let mut linear = false;
        let mut target = None;
        let mut speed = None;
        let mut accel = None;
        for c in p.into_inner() {
            match c.as_rule() {
                Rule::linear => linear = true,
                Rule::speed_clause => speed = Some(self.quantity(first(c)?)),
                Rule::accel_clause => accel = Some(self.quantity(first(c)?)),
                _ => target = self.target(c),
            }
        }
        Some(MoveCmd {
            linear,
            target: target?,
            speed,
            accel,
        })
    }

    fn contact(&mut self, p: Pair<Rule>) -> Option<ContactCmd> {
        let span = self.span(&p);
        let mut it = p.into_inner();
        let frame = self.name(it.next()?);
        let mut clauses = Vec::new();
        for c in it {
            if self.block_error(&c, "contact", span, CONTACT_CLAUSES) {
                continue;
            }
            let cspan = self.span(&c);
            let clause = match c.as_rule() {
                Rule::approach_clause => {
                    let mut ci = c.into_inner();
                    let direction = self.direction(ci.next()?);
                    let speed = match ci.next() {
                        Some(s) => Some(self.quantity(first(s)?)),
                        None => None,
                    };
                    ContactClause::Approach { direction, speed }
                }
                Rule::until_clause => {
                    let mut ci = c.into_inner();
                    let guard = self.guard(ci.next()?)?;
                    let within = match ci.next() {
                        Some(w) => Some(self.quantity(first(w)?)),
                        None => None,
                    };
                    ContactClause::Until { guard, within }
                }
                Rule::within_clause => ContactClause::Within(self.quantity(first(c)?)),
                Rule::limit_clause => ContactClause::Limit(self.limits(c)?),
                _ => continue,
            };
            clauses.push(Spanned::new(clause, cspan));
        }
        Some(ContactCmd { frame, clauses })
    }

    fn guard(&mut self, p: Pair<Rule>) -> Option<Spanned<Guard>> {
        let span = self.span(&p);
        let rule = p.as_rule();
        let g = match rule {
            Rule::guard | Rule::guard_and => {
                let mut parts = Vec::new();
                for inner in p.into_inner() {
                    parts.push(self.guard(inner)?);
                }
                if parts.len() == 1 {
                    return parts.pop();
                }
                if rule == Rule::guard {
                    Guard::Or(parts)
                } else {
                    Guard::And(parts)
                }
            }
            Rule::force_cond | Rule::moment_cond => {
                let mut axis = None;
                let mut cmp = Cmp::Ge;
                let mut value = None;
                for inner in p.into_inner() {
                    match inner.as_rule() {
                        Rule::axis => axis = Some(self.axis(inner).node),
                        Rule::cmp => cmp = self.cmp(inner),
                        Rule::quantity => value = Some(self.quantity(inner)),
                        _ => {}
                    }
                }
                let value = value?;
                if rule == Rule::force_cond {
                    Guard::Force { axis, cmp, value }
                } else {
                    Guard::Moment { axis, cmp, value }
                }
            }
            Rule::distance_cond | Rule::time_cond => {
                let mut it = p.into_inner();
                let cmp = self.cmp(it.next()?);
                let value = self.quantity(it.next()?);
                if rule == Rule::distance_cond {
                    Guard::Distance { cmp, value }
                } else {
                    Guard::Time { cmp, value }
                }
            }
            _ => return None,
        };
        Some(Spanned::new(g, span))
    }

    fn limits(&mut self, p: Pair<Rule>) -> Option<Vec<LimitItem>> {
        let mut list = Vec::new();
        for item in p.into_inner() {
            let mut it = item.into_inner();
            let name = self.name(it.next()?);
            let value = self.quantity(it.next()?);
            list.push(LimitItem { name, value });
        }
        Some(list)
    }

    fn gains(&mut self, block: Pair<Rule>) -> Option<Vec<GainItem>> {
        let mut list = Vec::new();
        for item in block.into_inner() {
            let span = self.span(&item);
            let mut it = item.into_inner();
            let name = self.name(it.next()?);
            let mut values = Vec::new();
            for v in it {
                values.push(match v.as_rule() {
                    Rule::vector => GainValue::Vector(self.vector(v)),
                    Rule::quantity => GainValue::Quantity(self.quantity(v)),
                    _ => GainValue::Word(self.name(v)),
                });
            }
            list.push(GainItem { name, values, span });
        }
        Some(list)
    }

    fn axis_values(&mut self, p: Pair<Rule>) -> Option<Vec<AxisValue>> {
        let mut list = Vec::new();
        for av in p.into_inner() {
            let mut it = av.into_inner();
            let axis = self.axis(it.next()?);
            let value = self.quantity(it.next()?);
            list.push(AxisValue { axis, value });
        }
        Some(list)
    }

    fn hybrid(&mut self, p: Pair<Rule>, follow: bool) -> Option<HybridCmd> {
        let span = self.span(&p);
        let block = if follow { "follow edge" } else { "wipe" };
        let mut it = p.into_inner();
        let frame = self.name(it.next()?);
        let mut clauses = Vec::new();
        for c in it {
            if self.block_error(&c, block, span, HYBRID_CLAUSES) {
                continue;
            }
            let cspan = self.span(&c);
            let clause = match c.as_rule() {
                Rule::force_clause => HybridClause::Force(self.axis_values(c)?),
                Rule::moment_clause => HybridClause::Moment(self.axis_values(c)?),
                Rule::path_clause => HybridClause::Path(self.path(first(c)?)?),
                Rule::edge_clause => {
                    let e = first(c)?;
                    let points = e.into_inner().map(|v| self.vector(v)).collect();
                    HybridClause::Edge(points)
                }
                Rule::orientation_clause => HybridClause::Orientation(self.rpy(first(c)?)?),
                Rule::speed_clause => HybridClause::Speed(self.quantity(first(c)?)),
                Rule::accel_clause => HybridClause::Accel(self.quantity(first(c)?)),
                Rule::policy_clause => HybridClause::Policy(self.name(first(c)?)),
                Rule::gains_clause => HybridClause::Gains(self.gains(first(c)?)?),
                Rule::limit_clause => HybridClause::Limit(self.limits(c)?),
                Rule::ramp_clause => HybridClause::Ramp(self.quantity(first(c)?)),
                Rule::settle_clause => HybridClause::Settle(self.quantity(first(c)?)),
                Rule::contact_lost_clause => {
                    let a = first(c)?;
                    HybridClause::OnContactLost(match a.as_rule() {
                        Rule::lost_retry => ContactLost::Retry(self.count(first(a)?).node),
                        Rule::lost_skip => ContactLost::Skip,
                        _ => ContactLost::Abort,
                    })
                }
                _ => continue,
            };
            clauses.push(Spanned::new(clause, cspan));
        }
        Some(HybridCmd { frame, clauses })
    }

    fn path(&mut self, p: Pair<Rule>) -> Option<PathSpec> {
        let rule = p.as_rule();
        let mut it = p.into_inner();
        Some(match rule {
            Rule::path_line => PathSpec::Line {
                to: self.vector(it.next()?),
            },
            Rule::path_zigzag => {
                let to = self.vector(it.next()?);
                let width = self.quantity(it.next()?);
                let pitch = self.quantity(it.next()?);
                PathSpec::Zigzag { to, width, pitch }
            }
            Rule::path_spiral => {
                let radius = self.quantity(it.next()?);
                let pitch = self.quantity(it.next()?);
                PathSpec::Spiral { radius, pitch }
            }
            Rule::path_raster => {
                let size = self.vector(it.next()?);
                let pitch = self.quantity(it.next()?);
                let angle = it.next().map(|a| self.quantity(a));
                PathSpec::Raster { size, pitch, angle }
            }
            _ => return None,
        })
    }

    fn retreat(&mut self, p: Pair<Rule>) -> Option<RetreatCmd> {
        let mut it = p.into_inner();
        let distance = self.quantity(it.next()?);
        let mut speed = None;
        let mut along = None;
        for c in it {
            match c.as_rule() {
                Rule::speed_clause => speed = Some(self.quantity(first(c)?)),
                Rule::retreat_along => {
                    let mut ci = c.into_inner();
                    let d = self.direction(ci.next()?);
                    let f = self.name(ci.next()?);
                    along = Some((d, f));
                }
                _ => {}
            }
        }
        Some(RetreatCmd { distance, speed, along })
    }

    fn set_cmd(&mut self, p: Pair<Rule>) -> Option<SetCmd> {
        Some(match p.as_rule() {
            Rule::set_policy => SetCmd::Policy(self.name(first(p)?)),
            Rule::set_gains => SetCmd::Gains(self.gains(first(p)?)?),
            _ => SetCmd::Friction(self.friction_value(first(p)?)),
        })
    }
}

fn first(p: Pair<Rule>) -> Option<Pair<Rule>> {
    p.into_inner().next()
}
