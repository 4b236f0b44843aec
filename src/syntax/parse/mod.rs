//! Text → AST. pest `Pairs` never leave this module.
//!
//! Error recovery: the file is parsed one top-level statement at a time. Error rules in the
//! grammar (`err_*`) turn common mistakes into precise diagnostics without stopping; a
//! statement that fails outright is reported and skipped up to the next line that starts
//! a statement at the same or a shallower indentation, so one run reports every mistake.
//! A long script is parsed in two halves on two threads, joined only where the result is
//! the one-thread loop's ([`statements`]).
//!
//! This file holds the entry point, the size check and the recovery loop; `lexical` has the
//! checks on the raw text (nesting, invisible characters, long names and lines). The AST is
//! built by one function per grammar rule: `builder` has the machinery (spans, children, internal errors), `decl` the
//! declarations, `command` the commands, `expr` the values (quantities, vectors,
//! guards) and `recovery` turns pest errors and error rules into diagnostics.
//! (Invalid UTF-8 never reaches here: a `SourceFile` holds a `String`; the CLI reports E011.)

mod builder;
mod command;
mod decl;
mod expr;
mod lexical;
mod recovery;
#[cfg(test)]
mod tests;

use super::ast::Program;
use super::shift::Shift;
use crate::diag::{Code, Diagnostic, Diagnostics, SourceFile, Span};
use builder::Builder;
use pest::Parser;
use pest_derive::Parser;
use recovery::{found_token, parse_detailed, pest_error};
use std::cell::RefCell;
use std::collections::HashMap;
use std::num::NonZeroUsize;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Once;

#[derive(Parser)]
#[grammar = "grammar/tactus.pest"]
struct TactusParser;

/// Scripts larger than this are refused before parsing (a task script is a few kB).
pub const MAX_SOURCE_BYTES: usize = 1 << 20;
pub use lexical::{MAX_LINE_BYTES, MAX_NAME_LEN, MAX_NESTING};

/// Words that start a statement, for "did you mean" on misspelt commands.
const COMMANDS: &[&str] = &[
    "task",
    "robot",
    "tool",
    "frame",
    "workpiece",
    "friction",
    "start",
    "move",
    "contact",
    "wipe",
    "follow",
    "retreat",
    "wait",
    "hold",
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

/// Parse a whole script. Always returns a program (possibly partial) and every diagnostic.
pub fn parse(source: &SourceFile) -> (Program, Vec<Diagnostic>) {
    configure_pest();
    let text = source.text.as_str();
    let mut diags = Diagnostics::new();
    let refused: Vec<Diagnostic> = match too_large(text) {
        Some(d) => vec![d],
        None => lexical::scan(text),
    };
    if !refused.is_empty() {
        diags.extend(refused);
        return (
            Program {
                items: Vec::new(),
                failed: Vec::new(),
            },
            diags.into_vec(),
        );
    }
    let diags = RefCell::new(diags);
    let mut failed = Vec::new();
    let items = statements(text, &diags, &mut failed);
    (Program { items, failed }, diags.into_inner().into_vec())
}

/// Scripts at least this long are parsed in two halves at once (see [`statements`]); below
/// it a second thread costs more than it saves.
pub const PARALLEL_BYTES: usize = 32 * 1024;

/// The recovery loop over the whole text: parse and build one statement at a time, and
/// after a statement that does not parse, report it and start again at the next statement.
///
/// A long script is parsed in two halves at once, speculatively: the second from a guess at
/// a statement start near the middle (a line at the outermost indentation that starts with a
/// statement keyword, [`resync`]'s rule), the first up to that guess. The loop's state at a
/// statement start is its position alone (the memo and the bounds' cache only save work;
/// the diagnostics and failed names are appended in order), so when the first half arrives
/// exactly at the guess, the second half is what the loop would have found from there and
/// the two are joined. When it does not (a failed statement just before the guess
/// resynchronised past it), the second half is stopped and dropped and the first goes on
/// alone: the output is the one-thread loop's either way
/// (`tests::a_script_split_anywhere_parses_alike`).
fn statements(text: &str, diags: &RefCell<Diagnostics>, failed: &mut Vec<String>) -> Vec<super::ast::Item> {
    let split = (text.len() >= PARALLEL_BYTES).then(|| split_guess(text)).flatten();
    statements_split(text, split, diags, failed)
}

/// [`statements`] with the second half's start given (`None`: one thread).
fn statements_split(
    text: &str,
    split: Option<usize>,
    diags: &RefCell<Diagnostics>,
    failed: &mut Vec<String>,
) -> Vec<super::ast::Item> {
    let bom = if text.starts_with(crate::diag::BOM) {
        crate::diag::BOM.len_utf8()
    } else {
        0
    };
    let pos = skip_trivia(text, bom, diags);
    let mut first = RecoveryLoop::new(text, pos);
    if let Some(at) = split.filter(|at| *at > pos && *at < text.len()) {
        let mut second = RecoveryLoop::new(text, at);
        // Set once the first half has gone past the guess without arriving on it: the
        // second half then stops at its next statement, its work of no use.
        let missed = AtomicBool::new(false);
        rayon::join(
            || {
                first.run_until(at, None);
                if first.pos != at || first.stopped {
                    missed.store(true, Ordering::Relaxed);
                }
            },
            || second.run_until(text.len(), Some(&missed)),
        );
        if !missed.load(Ordering::Relaxed) {
            first.join(second);
            #[cfg(test)]
            JOINED.with(|n| n.set(n.get() + 1));
        }
    }
    first.run_until(text.len(), None);
    diags.borrow_mut().extend(first.diags.into_inner().into_vec());
    failed.append(&mut first.failed);
    first.items
}

/// Where the second half of a long script is guessed to start: the first statement
/// keyword at the outermost indentation after the middle, with the white space and
/// comments before it skipped as the loop skips them.
fn split_guess(text: &str) -> Option<usize> {
    let mut middle = text.len() / 2;
    while !text.is_char_boundary(middle) {
        middle += 1;
    }
    let line = resync(text, 0, middle);
    let at = skip_trivia(text, line, &RefCell::new(Diagnostics::new()));
    (at < text.len() && top_level_at(text, at)).then_some(at)
}

/// Whether `at` lies outside every string, comment and `{ }` block, by [`walk`]'s scan from
/// the start. A guess inside one cannot be where the first half arrives, and parsing from
/// it costs what the one-thread loop never pays: a line of `repeat 1 {` inside a block
/// comment, written 900 times, had the second half spend 1.3 s before it was dropped.
fn top_level_at(text: &str, at: usize) -> bool {
    let mut i = 0;
    loop {
        match walk(text, i, 0, 0, at) {
            // A statement boundary lies outside every block: go on from there.
            Walk::Boundary(line) => i = line,
            Walk::Reached { i, depth } => return i == at && depth == 0,
        }
    }
}

/// The recovery loop's state: where it is, what it has built and reported, and its caches.
struct RecoveryLoop<'a> {
    text: &'a str,
    pos: usize,
    items: Vec<super::ast::Item>,
    diags: RefCell<Diagnostics>,
    failed: Vec<String>,
    ends: Ends,
    parsed: Parsed<'a>,
    /// The loop gave up (an internal error): nothing after it is parsed.
    stopped: bool,
}

impl<'a> RecoveryLoop<'a> {
    fn new(text: &'a str, pos: usize) -> Self {
        RecoveryLoop {
            text,
            pos,
            items: Vec::new(),
            diags: RefCell::new(Diagnostics::new()),
            failed: Vec::new(),
            ends: Ends::default(),
            parsed: Parsed::default(),
            stopped: false,
        }
    }

    /// Take over `rest`, the loop run from where this one stands.
    fn join(&mut self, rest: RecoveryLoop<'a>) {
        self.items.extend(rest.items);
        self.diags.get_mut().extend(rest.diags.into_inner().into_vec());
        self.failed.extend(rest.failed);
        self.pos = rest.pos;
        self.stopped = rest.stopped;
    }

    /// Parse statements until the position reaches `limit` (or the loop stops, or `cancel`
    /// is set: then what was parsed is incomplete and must not be used).
    fn run_until(&mut self, limit: usize, cancel: Option<&AtomicBool>) {
        let text = self.text;
        let diags = &self.diags;
        let mut pos = self.pos;
        while pos < limit.min(text.len()) && !self.stopped {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                break;
            }
            if text.as_bytes()[pos] == b'}' {
                // A `}` with no block open (the grammar's `err_stray_brace`, its last
                // alternative but one): reported without trying every statement first.
                Builder::new(pos, text, diags).stray_brace(Span::new(pos, pos + 1));
                pos = skip_trivia(text, pos + 1, diags);
                continue;
            }
            let end = self.ends.get(text, pos);
            let slice = &text[pos..end];
            if let Some((item, len)) = self.parsed.get(slice, pos) {
                self.items.push(item);
                pos = skip_trivia(text, pos + len, diags);
                continue;
            }
            match TactusParser::parse(Rule::item, slice) {
                Ok(mut pairs) => {
                    let builder = Builder::new(pos, text, diags);
                    let Some(item) = pairs.next() else {
                        // pest returns the `item` it matched; anything else is a drift.
                        builder.internal(Span::new(pos, pos), "expected an `item`, found nothing".into());
                        self.stopped = true;
                        break;
                    };
                    let end = pos + item.as_span().end();
                    let reported = diags.borrow().len();
                    match builder.item(item) {
                        Ok(built) => {
                            if end > pos && diags.borrow().len() == reported {
                                self.parsed.keep(slice, pos, end - pos, &built);
                            }
                            self.items.push(built);
                        }
                        Err(_) => self.failed.extend(declared_name(&text[pos..])),
                    }
                    pos = if end <= pos {
                        // Cannot happen with this grammar (every statement consumes text),
                        // but never loop forever on it.
                        resync(text, pos, pos + 1)
                    } else {
                        skip_trivia(text, end, diags)
                    };
                }
                Err(e) => {
                    let e = parse_detailed(Rule::item, &text[pos..end]).err().unwrap_or(e);
                    let d = not_a_statement(pest_error(&e, text, pos), text, pos);
                    let at = d.span.start;
                    self.failed.extend(declared_name(&text[pos..]));
                    diags.borrow_mut().error(d);
                    pos = skip_trivia(text, resync(text, pos, at.max(pos + 1)), diags);
                }
            }
        }
        self.pos = pos;
    }
}

/// Longest statement slice the memo keys on, bytes. The slice runs to [`statement_end`],
/// which after text that starts no statement (`polish the board` on every line) can be the
/// rest of the file: hashing it for every statement made the parse quadratic
/// (hardening::cost_is_linear_in_input_size). Real statements are far shorter.
const MAX_MEMO_SLICE: usize = 4096;

/// The statements built so far, by their text up to [`statement_end`]: a statement written
/// again (`move to home`, `zero sensor`, the same `contact` block between passes) is not
/// parsed and built again but copied, its spans moved by the distance between the two
/// ([`Shift`]). pest's parse of a statement depends on nothing but that text (each parse
/// starts afresh on its own slice, its positions relative to the slice), so the builder
/// would read the same pairs and the same text. Only statements built without a diagnostic
/// are kept: those never read the text outside their pairs (the error rules' re-parses and
/// "missing `}`" look further), so building them again gives the same statement at its own
/// spans. `tests::a_statement_written_again_is_built_alike` compares it with building each.
#[cfg_attr(not(test), derive(Default))]
struct Parsed<'a> {
    /// The statement, where it started and how many bytes it took.
    clean: HashMap<&'a str, (super::ast::Item, usize, usize), foldhash::fast::RandomState>,
    /// Tests build every statement afresh ([`NO_MEMO`], read on the thread that makes the
    /// memo: a half parsed on another thread follows its caller).
    #[cfg(test)]
    off: bool,
}

#[cfg(test)]
impl Default for Parsed<'_> {
    fn default() -> Self {
        Parsed {
            clean: HashMap::default(),
            off: NO_MEMO.with(|off| off.get()),
        }
    }
}

impl<'a> Parsed<'a> {
    /// The statement `slice` (starting at `pos`) holds, when it was built before, and its
    /// length.
    fn get(&self, slice: &str, pos: usize) -> Option<(super::ast::Item, usize)> {
        if slice.len() > MAX_MEMO_SLICE {
            return None;
        }
        #[cfg(test)]
        if self.off {
            return None;
        }
        let (item, at, len) = self.clean.get(slice)?;
        #[cfg(test)]
        COPIED.with(|n| n.set(n.get() + 1));
        let mut item = item.clone();
        item.shift(pos - at);
        Some((item, *len))
    }

    /// `item`, `len` bytes from `pos`, was built from `slice` without a diagnostic.
    fn keep(&mut self, slice: &'a str, pos: usize, len: usize, item: &super::ast::Item) {
        if slice.len() > MAX_MEMO_SLICE {
            return;
        }
        self.clean.entry(slice).or_insert_with(|| (item.clone(), pos, len));
    }
}

#[cfg(test)]
thread_local! {
    /// Tests build every statement afresh with this set, to compare.
    pub(super) static NO_MEMO: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
    /// Statements copied instead of built (counted on the thread that builds them: a long
    /// script's halves run on rayon's threads, uncounted).
    pub(super) static COPIED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
    /// Scripts parsed in two halves whose halves were joined.
    pub(super) static JOINED: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

/// The name a statement starting `text` declares: `frame NAME`, `NAME =`, and `robot` or
/// `tool` for the arm and the tool.
fn declared_name(text: &str) -> Option<String> {
    let word = |s: &str| -> String {
        s.trim_start_matches([' ', '\t'])
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let first = word(text);
    match first.as_str() {
        "frame" => Some(word(&text[first.len()..])).filter(|n| !n.is_empty()),
        "robot" | "tool" => Some(first),
        "" => None,
        _ => text[first.len()..].trim_start().starts_with('=').then_some(first),
    }
}

/// A statement that fails at its first word gets a message about statements, not tokens.
fn not_a_statement(mut d: Diagnostic, text: &str, pos: usize) -> Diagnostic {
    if d.span.start == pos {
        d.message = format!("expected a statement, found `{}`", found_token(text, pos));
        d.label = "a statement starts with a command or a declaration".into();
        d.help = Some(format!(
            "statements start with one of: {}, or `NAME =`",
            COMMANDS.join(", ")
        ));
    }
    d
}

/// Refuse a script larger than [`MAX_SOURCE_BYTES`] before parsing it.
fn too_large(text: &str) -> Option<Diagnostic> {
    (text.len() > MAX_SOURCE_BYTES).then(|| {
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
        .help("split the task into several scripts")
    })
}

/// Skip white space and comments from `pos`.
fn skip_trivia(text: &str, mut pos: usize, diags: &RefCell<Diagnostics>) -> usize {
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
                    diags.borrow_mut().error(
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

/// Where the statement starting at `start` ends at the latest: the next line that starts
/// with a statement keyword, indented no deeper, outside every `{ }` opened since `start`
/// (strings and comments skipped as the grammar does); else the end of the text.
///
/// pest is handed only that much. Its errors find their line by scanning back from the end
/// of the input they were given, so handing it the rest of the file would make each failed
/// statement cost the rest of the file: quadratic in a file of many mistakes. A block left
/// open keeps the bound at the end of the file, but at most [`MAX_NESTING`] can be open.
pub(super) fn statement_end(text: &str, start: usize) -> usize {
    match walk(text, start, 0, indent_at(text, start), usize::MAX) {
        Walk::Boundary(end) | Walk::Reached { i: end, .. } => end,
    }
}

/// The indentation of the line that holds `pos`.
fn indent_at(text: &str, pos: usize) -> usize {
    let line = text[..pos].rfind('\n').map_or(0, |i| i + 1);
    text.as_bytes()[line..]
        .iter()
        .take_while(|c| **c == b' ' || **c == b'\t')
        .count()
}

/// Where [`walk`] stopped.
enum Walk {
    /// The end of the statement (a line start, or the end of the text).
    Boundary(usize),
    /// `until` reached (at `i`, or past it when a string or comment spans it) with `depth`
    /// blocks open.
    Reached { i: usize, depth: usize },
}

/// The scan of [`statement_end`] from `i` with `depth` blocks open: the boundary for a
/// statement indented `item_indent`, or where it is at `until` (before any boundary).
fn walk(text: &str, mut i: usize, mut depth: usize, item_indent: usize, until: usize) -> Walk {
    let b = text.as_bytes();
    let indent_of = |line: usize| b[line..].iter().take_while(|c| **c == b' ' || **c == b'\t').count();
    while i < b.len() {
        if i >= until {
            return Walk::Reached { i, depth };
        }
        match b[i] {
            b'"' => {
                // To the closing quote, or to just before the newline that ends the string.
                i = b[i + 1..]
                    .iter()
                    .position(|c| *c == b'"' || *c == b'\n')
                    .map_or(b.len(), |k| i + 1 + k);
                if b.get(i) == Some(&b'\n') {
                    i -= 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'/') => {
                i += b[i..].iter().position(|c| *c == b'\n').map_or(b.len() - i, |k| k) - 1;
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i = text[i + 2..].find("*/").map_or(b.len(), |k| i + 2 + k + 1);
            }
            b'{' => depth += 1,
            b'}' => depth = depth.saturating_sub(1),
            b'\n' if depth == 0 => {
                let line = i + 1;
                let indent = indent_of(line);
                let word: &[u8] = &b[line + indent..];
                let len = word
                    .iter()
                    .take_while(|c| c.is_ascii_alphanumeric() || **c == b'_')
                    .count();
                let is_keyword = std::str::from_utf8(&word[..len]).is_ok_and(|w| COMMANDS.contains(&w));
                if indent <= item_indent && is_keyword {
                    return Walk::Boundary(line);
                }
            }
            _ => {}
        }
        i += 1;
    }
    if until == usize::MAX {
        Walk::Boundary(b.len())
    } else {
        Walk::Reached { i: b.len(), depth }
    }
}

/// [`statement_end`] for the statements of one file, in order, in linear time overall.
///
/// Scanning afresh from every statement would cost the rest of the file per statement
/// when no keyword line follows (16 k lines of an unknown command, 1 MB of lone `}`):
/// quadratic. The last scan per indentation is kept instead: a later statement at that
/// indentation that starts before the scan's end, with no block open since the scan's
/// start, has the same end (its own scan would be that scan from there on). Checking it
/// walks on from where the last check stopped, so each indentation's scan walks the file
/// at most once: the work is at most the file's length times the number of distinct
/// indentations statements start at (a handful; never more than √(2 × length)).
#[derive(Default)]
struct Ends {
    last: HashMap<usize, LastScan, foldhash::fast::RandomState>,
}

struct LastScan {
    /// How far the scan has been followed, and the blocks open there.
    at: usize,
    depth: usize,
    end: usize,
}

impl Ends {
    fn get(&mut self, text: &str, start: usize) -> usize {
        let indent = indent_at(text, start);
        if let Some(last) = self.last.get_mut(&indent) {
            if last.at <= start && start < last.end {
                if let Walk::Reached { i, depth } = walk(text, last.at, last.depth, indent, start) {
                    (last.at, last.depth) = (i, depth);
                    if i == start && depth == 0 {
                        return last.end;
                    }
                }
            }
        }
        let end = statement_end(text, start);
        self.last.insert(
            indent,
            LastScan {
                at: start,
                depth: 0,
                end,
            },
        );
        end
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
