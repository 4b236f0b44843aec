//! One diagnostic type shared by every stage (syntax, plan, runtime).
//!
//! Diagnostics are data: a stable code, a message, the span of the offending text, optional
//! secondary labels and a `help:` line. They are rendered like rustc's (`error[E020]: …`,
//! `--> file:line:col`, the source line with a caret) by `annotate-snippets`, the renderer
//! rustc itself uses.

use annotate_snippets::{AnnotationKind, Group, Level, Padding, Renderer, Snippet};
use serde::{Deserialize, Serialize};

/// A byte range in one source file.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Span {
    pub start: usize,
    pub end: usize,
}

impl Span {
    pub fn new(start: usize, end: usize) -> Self {
        Span { start, end }
    }
    /// The smallest span covering both.
    pub fn to(self, other: Span) -> Span {
        Span::new(self.start.min(other.start), self.end.max(other.end))
    }
    pub fn shifted(self, offset: usize) -> Span {
        Span::new(self.start + offset, self.end + offset)
    }
}

/// A script's text and the name it is reported under.
#[derive(Clone, Debug)]
pub struct SourceFile {
    pub name: String,
    pub text: String,
    /// Byte offset of the start of each line, for O(log n) line/column look-ups.
    line_starts: Vec<usize>,
}

impl SourceFile {
    /// A lone carriage return (old Mac line endings) becomes a line feed: one byte for one,
    /// so every span stays valid, and lines and columns are counted as an editor shows them.
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> Self {
        let mut text = text.into();
        if text.contains('\r') {
            text = lone_cr_to_lf(&text);
        }
        let line_starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        SourceFile {
            name: name.into(),
            text,
            line_starts,
        }
    }

    /// 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = floor_char_boundary(&self.text, offset.min(self.text.len()));
        let line = self.line_starts.partition_point(|&s| s <= offset);
        let line_start = self.line_starts[line.saturating_sub(1)];
        // A leading byte-order mark is invisible in an editor: it takes no column.
        let from = if line_start == 0 && self.text.starts_with(BOM) {
            BOM.len_utf8().min(offset)
        } else {
            line_start
        };
        let col = self.text[from..offset].chars().count() + 1;
        (line, col)
    }

    /// The whole lines holding bytes `start..end`: the 1-based number of the first and
    /// their byte range, without the last line's newline.
    pub fn line_window(&self, start: usize, end: usize) -> (usize, std::ops::Range<usize>) {
        let (first, _) = self.line_col(start);
        let (last, _) = self.line_col(end.max(start));
        let from = self.line_starts[first - 1];
        let to = self
            .line_starts
            .get(last)
            .map_or(self.text.len(), |next| next.saturating_sub(1).max(from));
        (first, from..to.max(end.min(self.text.len())))
    }

    /// The text of a span, clamped to the file.
    pub fn slice(&self, span: Span) -> &str {
        let s = floor_char_boundary(&self.text, span.start.min(self.text.len()));
        let e = floor_char_boundary(&self.text, span.end.clamp(s, self.text.len()));
        &self.text[s..e]
    }
}

/// The byte-order mark an editor may put at the start of a UTF-8 file.
pub const BOM: char = '\u{feff}';

/// `\r` not followed by `\n` → `\n`; `\r\n` stays.
fn lone_cr_to_lf(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut last = 0;
    for (i, _) in text.match_indices('\r') {
        if bytes.get(i + 1) != Some(&b'\n') {
            out.push_str(&text[last..i]);
            out.push('\n');
            last = i + 1;
        }
    }
    out.push_str(&text[last..]);
    out
}

pub(crate) fn floor_char_boundary(text: &str, mut i: usize) -> usize {
    while i > 0 && !text.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

macro_rules! codes {
    ($($code:ident => $summary:literal,)*) => {
        /// Stable diagnostic codes. `docs/errors.md` explains each; a test keeps the two in sync.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        pub enum Code { $($code,)* }
        impl Code {
            pub const ALL: &'static [Code] = &[$(Code::$code,)*];
            pub fn as_str(self) -> &'static str {
                match self { $(Code::$code => stringify!($code),)* }
            }
            /// One line saying what the code is about.
            pub fn summary(self) -> &'static str {
                match self { $(Code::$code => $summary,)* }
            }
        }
    };
}

codes! {
    // internal
    E000 => "internal error: the parser and the grammar disagree (a bug in Tactus)",
    // syntax
    E001 => "syntax error: the text does not fit the grammar here",
    E002 => "unknown command",
    E003 => "unknown or malformed clause",
    E004 => "missing unit",
    E005 => "wrong separator (`,` vs `;`)",
    E006 => "unclosed block: missing `}`",
    E007 => "unmatched `}`",
    E008 => "invalid number (NaN, infinite or out of range)",
    E009 => "input too large",
    E010 => "nesting too deep",
    E011 => "input is not valid UTF-8",
    E012 => "unterminated string",
    // units and names
    E020 => "wrong unit for this quantity",
    E021 => "unknown unit",
    E022 => "unknown name",
    E023 => "duplicate definition",
    E024 => "missing declaration (robot, tool)",
    E025 => "cyclic frame definition",
    E026 => "wrong kind of name (a frame where a pose is expected, …)",
    E027 => "declaration not allowed here",
    E028 => "wrong number of components",
    // commands and clauses
    E030 => "axis both position- and force-controlled",
    E031 => "moment on an axis that has an orientation target",
    E032 => "speed, time or distance must be positive",
    E033 => "degenerate path (zero length or non-positive parameter)",
    E034 => "`within` without `until`",
    E035 => "clause given twice",
    E036 => "required clause missing",
    E037 => "value out of range",
    E038 => "joint target outside the joint limits",
    E039 => "pose out of reach of the robot",
    E040 => "robot description (URDF) cannot be used",
    E041 => "unknown policy",
    E042 => "unknown gain, limit or metric",
    E043 => "clause not allowed in this command",
    E044 => "the first motion is linear but where the arm starts is not declared",
    E045 => "retired: motion near a singularity of the arm (E053 refuses it; never emitted)",
    E046 => "expectation on a metric no step of the script measures",
    E047 => "the arm would have to turn over to another branch on the way (a joint range or a jump)",
    E048 => "a motion takes a joint too close to its range",
    E049 => "a motion turns a joint faster than its velocity limit allows",
    E050 => "the plan needs more reach samples than the checker computes",
    E051 => "contradictory limits or an expectation that can never hold",
    E052 => "a tool centre point or shape far from any real tool (a warning: a unit slip?)",
    E053 => "a motion passes through a singularity of the arm",
    E054 => "a motion needs more torque than a joint's effort limit leaves",
    // hardening: what the text itself cannot hold
    E070 => "invisible, confusable or control character outside a string or comment",
    E071 => "name too long",
    E072 => "line too long",
    // supervision that the text can foresee
    E074 => "`zero sensor` while the tool is in contact",
    E075 => "a hybrid step would turn the tool in contact: it arrives turned from the step's orientation",
    E076 => "a free motion would sweep the tool through a workpiece",
    // hardening: work bounded by design
    E090 => "a step would take longer than a step may",
    E091 => "the task would take longer than a run may",
    // mesh workpieces (docs/meshes.md)
    E080 => "mesh file cannot be read (missing, not a regular file, too many bytes)",
    E081 => "mesh file is malformed (empty, truncated, lying header, not STL or OBJ syntax)",
    E082 => "mesh coordinates not finite or absurd, or the part too large in its units",
    E083 => "zero-area faces removed from a mesh (a warning)",
    E084 => "mesh has too many triangles",
    E085 => "mesh is open (not watertight) or not a manifold (a warning)",
    E086 => "mesh winding repaired: faces turned outward (a warning)",
    E087 => "mesh units missing or wrong, or a bad sharp-edge threshold",
    E088 => "no such edge or face on the mesh workpiece",
    E089 => "the picked edge cannot carry a frame (curved, closed or a knife edge)",
    E092 => "`wipe on` names no mesh face (an edge, or a frame not on a face)",
    E093 => "a path on a face needs the force on z alone and a path pattern",
    E094 => "a path on a face runs off the part or across a sharp edge onto another face",
    E095 => "the face turns too steeply under a path laid onto it",
    E096 => "laying a path onto a face would cost too much work",
    // direct paths on a mesh's feature edge (docs/meshes.md §3)
    E097 => "`lead` or `trim` outside a direct edge path (`follow edge PART.edge(…)`)",
    E098 => "`follow edge` names a face, not an edge",
    E099 => "the trim at the edge's ends leaves too little of it to follow",
    E100 => "a lead-in or lead-out distance out of range",
    E101 => "a direct edge path on a curved or closed edge",
    E102 => "`trim` and `edge` both given in a direct edge path",
    E103 => "a direct edge path without a positive `force z` (along the bisector)",
    // the collision mesh of a mesh workpiece (docs/meshes.md §6)
    E104 => "a collision tolerance out of range",
    // targets against the limits that supervise them
    E110 => "a force target or force guard the step's force limit would stop",
    E111 => "a moment target the step's moment limit would stop",
    E115 => "a force or moment target within the controller's overshoot of its limit",
    E116 => "an approach whose `within` ends before it can reach the surface",
    E112 => "a `limit force` above the always-on protective limit, which it cannot raise",
    E113 => "a moment target the tool's face cannot carry under its normal force",
    E114 => "an `edge from … to …` point off the edge it follows",
    E117 => "a moment about the edge a `follow edge` presses on, which a face on an edge cannot hold",
    E118 => "a moment loop across the edge a `follow edge` presses on, which lets the tool tilt",
    E119 => "a `wipe in` whose path takes the tool's face off the part, off its face or into a wall",
    E120 => "a part declared tilted, or a surface under the tool turned from its frame, by a hybrid step's tilt limit or more",
    E122 => "a direct edge path's `rpy` that turns its feed off the edge",
    E123 => "a guarded approach that meets no part before its distance bound",
    E124 => "a `follow edge` whose tool's body runs into a part along its pass, or whose edge a declared deviation moves off it",
    E125 => "a contact guard whose force terms no touch along its approach can make hold",
    // run time
    E060 => "run-time stop: a supervision limit was violated or the arm could not go on",
    E061 => "expectation not met",
    E121 => "a step's tool held back along its path: it fell a quarter of the path's length behind, and 1 mm",
    // contact-loss recovery
    E062 => "`on contact_lost retry N`: N out of range",
    // the REPL's input
    E066 => "REPL input line too long",
    E067 => "REPL input line is not valid UTF-8",
}

/// Proof that an error was reported: only [`Diagnostics::error`] makes one, so a
/// `Result<T, Reported>` cannot fail without a diagnostic having been emitted (rustc's
/// `ErrorGuaranteed`, typst's `SourceResult`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Reported(());

/// The result of a stage that reports its errors as it goes.
pub type Checked<T> = Result<T, Reported>;

/// Where a stage emits its diagnostics.
#[derive(Clone, Debug, Default)]
pub struct Diagnostics {
    list: Vec<Diagnostic>,
}

impl Diagnostics {
    pub fn new() -> Self {
        Self::default()
    }
    /// Emit an error and get the proof that it was reported.
    pub fn error(&mut self, d: Diagnostic) -> Reported {
        debug_assert!(d.is_error(), "Diagnostics::error given a warning");
        self.list.push(Diagnostic {
            severity: Severity::Error,
            ..d
        });
        Reported(())
    }
    /// Emit a warning (no proof: a warning does not stop anything).
    pub fn warn(&mut self, d: Diagnostic) {
        self.list.push(Diagnostic {
            severity: Severity::Warning,
            ..d
        });
    }
    /// Take over diagnostics reported elsewhere; the proof if any of them is an error.
    pub fn extend(&mut self, diags: impl IntoIterator<Item = Diagnostic>) -> Option<Reported> {
        let before = self.has_errors();
        self.list.extend(diags);
        (!before && self.has_errors()).then_some(Reported(()))
    }
    pub fn has_errors(&self) -> bool {
        self.list.iter().any(Diagnostic::is_error)
    }
    /// The proof, when at least one error has been reported.
    pub fn reported(&self) -> Option<Reported> {
        self.has_errors().then_some(Reported(()))
    }
    pub fn as_slice(&self) -> &[Diagnostic] {
        &self.list
    }
    /// How many have been emitted: a mark for [`Diagnostics::split_off`].
    pub fn len(&self) -> usize {
        self.list.len()
    }
    pub fn is_empty(&self) -> bool {
        self.list.is_empty()
    }
    /// The diagnostics emitted since `mark` (a [`Self::len`]), to add to what they say.
    pub fn since_mut(&mut self, mark: usize) -> &mut [Diagnostic] {
        let from = mark.min(self.list.len());
        &mut self.list[from..]
    }
    /// Take back those emitted since `mark`, to be filtered and emitted again (a checker
    /// that checks the same text twice reports each problem once).
    pub fn split_off(&mut self, mark: usize) -> Vec<Diagnostic> {
        self.list.split_off(mark.min(self.list.len()))
    }
    pub fn into_vec(self) -> Vec<Diagnostic> {
        self.list
    }
}

/// A secondary label pointing at related text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Label {
    pub span: Span,
    pub text: String,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Diagnostic {
    pub severity: Severity,
    pub code: Code,
    pub message: String,
    pub span: Span,
    /// Text under the caret.
    pub label: String,
    pub secondary: Vec<Label>,
    pub help: Option<String>,
}

impl Diagnostic {
    pub fn error(code: Code, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            span,
            label: String::new(),
            secondary: Vec::new(),
            help: None,
        }
    }
    pub fn warning(code: Code, span: Span, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, span, message)
        }
    }
    pub fn label(mut self, text: impl Into<String>) -> Self {
        self.label = text.into();
        self
    }
    pub fn with_secondary(mut self, span: Span, text: impl Into<String>) -> Self {
        self.secondary.push(Label {
            span,
            text: text.into(),
        });
        self
    }
    pub fn help(mut self, text: impl Into<String>) -> Self {
        self.help = Some(text.into());
        self
    }
    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error
    }

    /// Render like rustc, without colour.
    pub fn render(&self, source: &SourceFile) -> String {
        self.render_with(source, &Renderer::plain())
    }

    /// Render with the given renderer (the CLI picks a styled one for terminals only).
    ///
    /// The output is kept as annotate-snippets 0.11 drew it (the golden files pin it):
    /// secondary labels read `info: …`, short gaps between labelled lines are shown rather
    /// than folded, and the snippet always ends with a `|` line.
    pub fn render_with(&self, source: &SourceFile, renderer: &Renderer) -> String {
        let level = match self.severity {
            Severity::Error => Level::ERROR,
            Severity::Warning => Level::WARNING,
        };
        let primary = visible_range(&source.text, self.span);
        let secondary: Vec<_> = self
            .secondary
            .iter()
            .map(|l| (visible_range(&source.text, l.span), format!("info: {}", l.text)))
            .collect();
        let labelled: Vec<_> = std::iter::once(primary.clone())
            .chain(secondary.iter().map(|(range, _)| range.clone()))
            .collect();
        // Only the lines from the first label to the last are handed to the renderer, so a
        // diagnostic costs its own lines, not the whole file (many diagnostics stay linear).
        let unfolded = unfolded_lines(source, &labelled);
        let first = labelled.iter().map(|r| r.start).min().unwrap_or(0);
        let last = labelled.iter().map(|r| r.end).max().unwrap_or(0);
        let (first_line, window) = source.line_window(first, last);
        let local = |r: std::ops::Range<usize>| r.start - window.start..r.end - window.start;
        let mut snippet = Snippet::source(&source.text[window.clone()])
            .path(source.name.as_str())
            .line_start(first_line)
            .fold(true)
            .annotation(AnnotationKind::Primary.span(local(primary)).label(self.label.as_str()));
        for (range, text) in secondary {
            snippet = snippet.annotation(AnnotationKind::Context.span(local(range)).label(text));
        }
        for line in unfolded {
            snippet = snippet.annotation(AnnotationKind::Visible.span(local(line)));
        }
        let group = level
            .primary_title(self.message.as_str())
            .id(self.code.as_str())
            .element(snippet);
        let group: Group = match &self.help {
            Some(help) => group.element(Level::HELP.message(help.as_str())),
            None => group.element(Padding),
        };
        renderer.render(&[group])
    }
}

/// The unlabelled lines to show between labelled ones, as annotate-snippets 0.11 did: a
/// gap of up to three lines in full, a longer one by its first and last line around `...`.
/// (0.12 folds every unlabelled line.) Each is returned as its text without the newline.
fn unfolded_lines(source: &SourceFile, labelled: &[std::ops::Range<usize>]) -> Vec<std::ops::Range<usize>> {
    let line_of = |offset: usize| source.line_col(offset).0 - 1;
    let mut lines: Vec<usize> = labelled
        .iter()
        .flat_map(|r| line_of(r.start)..=line_of(r.end.saturating_sub(1).max(r.start)))
        .collect();
    lines.sort_unstable();
    lines.dedup();
    let text_of = |line: usize| {
        let start = source.line_starts[line];
        let end = source
            .line_starts
            .get(line + 1)
            .map_or(source.text.len(), |next| next - 1);
        start..end
    };
    let mut shown = Vec::new();
    for pair in lines.windows(2) {
        let (above, below) = (pair[0], pair[1]);
        match below - above - 1 {
            0 => {}
            1..=3 => shown.extend((above + 1..below).map(text_of)),
            _ => shown.extend([text_of(above + 1), text_of(below - 1)]),
        }
    }
    shown
}

/// A span made safe to draw: inside the text, on character boundaries, not ending in the
/// line's newline (annotate-snippets 0.12 would draw that as a span over two lines), and one
/// character wide when it is empty (so the caret shows where something is missing).
fn visible_range(text: &str, span: Span) -> std::ops::Range<usize> {
    let len = text.len();
    let start = floor_char_boundary(text, span.start.min(len));
    let mut end = floor_char_boundary(text, span.end.clamp(start, len));
    if end > start && text[..end].ends_with('\n') {
        end -= 1;
    }
    if end == start {
        if let Some(c) = text[start..].chars().next() {
            if c != '\n' {
                end = start + c.len_utf8();
            }
        }
    }
    start..end
}

/// At most this many diagnostics are rendered for one file; the rest are counted in one
/// closing note (a script with thousands of mistakes needs its first ones fixed first).
pub const MAX_SHOWN: usize = 100;

/// The diagnostics to render, and the note saying how many were left out.
pub fn shown(diags: &[Diagnostic]) -> (&[Diagnostic], Option<String>) {
    if diags.len() <= MAX_SHOWN {
        return (diags, None);
    }
    let left = diags.len() - MAX_SHOWN;
    let plural = if left == 1 { "" } else { "s" };
    (
        &diags[..MAX_SHOWN],
        Some(format!(
            "note: {left} more diagnostic{plural} not shown (only the first {MAX_SHOWN} are)"
        )),
    )
}

/// Render a list of diagnostics (at most [`MAX_SHOWN`]) followed by rustc's summary line.
pub fn render_all(diags: &[Diagnostic], source: &SourceFile) -> String {
    let mut out = String::new();
    let (first, note) = shown(diags);
    for d in first {
        out.push_str(&d.render(source));
        out.push_str("\n\n");
    }
    if let Some(note) = note {
        out.push_str(&note);
        out.push('\n');
    }
    if let Some(line) = summary_line(diags, source) {
        out.push_str(&line);
        out.push('\n');
    }
    out
}

/// rustc's closing line: "error: `file` has 3 errors".
pub fn summary_line(diags: &[Diagnostic], source: &SourceFile) -> Option<String> {
    let errors = diags.iter().filter(|d| d.is_error()).count();
    let warnings = diags.len() - errors;
    let plural = |n: usize| if n == 1 { "" } else { "s" };
    if errors > 0 {
        let w = if warnings > 0 {
            format!(" and {warnings} warning{}", plural(warnings))
        } else {
            String::new()
        };
        Some(format!(
            "error: `{}` has {errors} error{}{w}",
            source.name,
            plural(errors)
        ))
    } else if warnings > 0 {
        Some(format!(
            "warning: `{}` has {warnings} warning{}",
            source.name,
            plural(warnings)
        ))
    } else {
        None
    }
}

/// Words longer than this get no "did you mean" (no name is that long: E071).
pub const MAX_SUGGEST_LEN: usize = 64;
/// Candidates compared for one suggestion.
pub const MAX_SUGGEST_CANDIDATES: usize = 1000;

/// "did you mean `board`?" — the closest candidate within a small edit distance: the
/// optimal-string-alignment distance over characters (Levenshtein with a swap of two
/// neighbours counting as one edit, so `panle` finds `panel`), ignoring case, at most a
/// third of the longer word (at least 1). Of equally close candidates the first is taken.
///
/// The cost stays linear: words longer than [`MAX_SUGGEST_LEN`] get no suggestion, only
/// the first [`MAX_SUGGEST_CANDIDATES`] candidates are compared, and a candidate whose
/// length alone puts it out of reach is skipped before any distance is computed.
pub fn did_you_mean<'a>(word: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    let len = word.chars().take(MAX_SUGGEST_LEN + 1).count();
    if len > MAX_SUGGEST_LEN {
        return None;
    }
    let lower = word.to_lowercase();
    let mut best: Option<(usize, &str)> = None;
    for c in candidates.into_iter().take(MAX_SUGGEST_CANDIDATES) {
        let clen = c.chars().take(MAX_SUGGEST_LEN + 1).count();
        let limit = (clen.max(len) / 3).max(1);
        if clen > MAX_SUGGEST_LEN || clen.abs_diff(len) > limit {
            continue;
        }
        let d = strsim::osa_distance(&lower, &c.to_lowercase());
        if d <= limit && best.is_none_or(|(bd, _)| d < bd) {
            best = Some((d, c));
        }
    }
    best.map(|(_, c)| c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters() {
        let s = SourceFile::new("t", "ab\ncdé f\n");
        assert_eq!(s.line_col(0), (1, 1));
        assert_eq!(s.line_col(3), (2, 1));
        assert_eq!(s.line_col(7), (2, 4)); // after the two-byte é
    }

    #[test]
    fn lone_carriage_returns_end_lines_and_a_bom_takes_no_column() {
        let s = SourceFile::new("t", "a\rbc\r\nd\re");
        assert_eq!(s.text, "a\nbc\r\nd\ne", "one byte for one: spans stay valid");
        assert_eq!(s.line_col(2), (2, 1));
        assert_eq!(s.line_col(6), (3, 1));
        assert_eq!(s.line_col(8), (4, 1));
        let s = SourceFile::new("t", "\u{feff}ab\ncd");
        assert_eq!(s.line_col(4), (1, 2));
        assert_eq!(s.line_col(7), (2, 2));
    }

    #[test]
    fn at_most_max_shown_are_rendered() {
        let src = SourceFile::new("t", "x\n");
        let d = Diagnostic::error(Code::E001, Span::new(0, 1), "bad");
        let out = render_all(&vec![d; MAX_SHOWN + 5], &src);
        assert_eq!(out.matches("error[E001]").count(), MAX_SHOWN);
        assert!(out.contains("note: 5 more diagnostics not shown"));
        assert!(out.contains(&format!("has {} errors", MAX_SHOWN + 5)));
    }

    #[test]
    fn suggestions_skip_words_too_long_or_too_different_in_length() {
        assert_eq!(did_you_mean(&"b".repeat(MAX_SUGGEST_LEN + 1), ["board"]), None);
        assert_eq!(did_you_mean("boardboardboard", ["board"]), None);
        assert_eq!(did_you_mean("boarx", ["board"]), Some("board"));
    }

    #[test]
    fn suggestions_are_close_words_only() {
        assert_eq!(did_you_mean("bord", ["board", "home"]), Some("board"));
        assert_eq!(did_you_mean("xyz", ["board", "home"]), None);
    }

    /// Two letters swapped is one slip, not two (issue 17: no suggestion for `panle`).
    #[test]
    fn a_swap_of_two_letters_is_one_edit() {
        assert_eq!(did_you_mean("panle", ["board", "panel"]), Some("panel"));
        assert_eq!(did_you_mean("wpie", ["wipe", "wait"]), Some("wipe"));
    }
}
