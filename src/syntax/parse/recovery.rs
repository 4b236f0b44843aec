//! From failure to diagnostic: pest errors worded for people ("expected `to`, found
//! `home`"), and the grammar's error rules (`err_*`) turned into precise messages.

use super::builder::Builder;
use super::{Rule, TactusParser, COMMANDS};
use crate::diag::{did_you_mean, Checked, Code, Diagnostic, Reported, Span};
use crate::syntax::ast::Spanned;
use pest::error::InputLocation;
use pest::iterators::{Pair, Pairs};
use pest::Parser;
use std::sync::Mutex;

/// Re-parse text that failed, with pest's tracking of expected literal tokens switched on
/// (so errors can say "expected `to`"). The tracking costs half the parse time, so the
/// first attempt runs without it. pest keeps the switch in a global; the lock makes every
/// detailed parse see it on, whatever other threads do.
pub(super) fn parse_detailed(rule: Rule, text: &str) -> Result<(), pest::error::Error<Rule>> {
    static DETAIL: Mutex<()> = Mutex::new(());
    let _guard = DETAIL.lock().unwrap_or_else(|e| e.into_inner());
    pest::set_error_detail(true);
    let result = TactusParser::parse(rule, text).map(|_| ());
    pest::set_error_detail(false);
    result
}

/// A pest error as a diagnostic: "expected `to` or `linear`, found `home`".
pub(super) fn pest_error(e: &pest::error::Error<Rule>, text: &str, offset: usize) -> Diagnostic {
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
    let d = unit_inside_vector(
        Diagnostic::error(Code::E001, span, message).label("unexpected here"),
        text,
        offset,
    );
    another_languages_habit(d, text, offset)
}

/// A statement written as another robot language would (`move joint to`, `robot "arm.urdf"`):
/// say how this one writes it.
fn another_languages_habit(mut d: Diagnostic, text: &str, pos: usize) -> Diagnostic {
    let first = found_token(text, pos);
    let found = found_token(text, d.span.start.min(text.len()));
    let help = match (first, found) {
        ("move", "joint" | "joints" | "ptp" | "j" | "J" | "PTP") => {
            "`move to POSE` moves in joint space; `move linear to POSE` moves the tool in a straight line"
        }
        ("robot", "\"") => "name the arm and say where its URDF is: `robot arm from \"robots/arm.urdf\"`",
        _ => return d,
    };
    if d.help.is_none() {
        d.help = Some(help.into());
    }
    d
}

/// A unit written inside a vector, after a component (`(0, 0, 12 mm) m`): say that a
/// vector has one unit, after its `)`.
fn unit_inside_vector(mut d: Diagnostic, text: &str, pos: usize) -> Diagnostic {
    let at = d.span.start;
    let before = text[pos..at].trim_end_matches([' ', '\t']);
    let open = before.rfind('(');
    let inside = open.is_some_and(|o| !before[o..].contains(')') && !before[o..].contains('\n'));
    let after_number = before.ends_with(|c: char| c.is_ascii_digit() || c == '.');
    let word = text[at..].starts_with(|c: char| c.is_alphabetic());
    if inside && after_number && word {
        d.help = Some(
            "a vector has one unit for all its components, after the `)`: write `(0, 0, 0.012) m`, \
             not `(0, 0, 12 mm) m`"
                .into(),
        );
    }
    d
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
pub(super) fn found_token(text: &str, pos: usize) -> &str {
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
        "hold" => Rule::hold_cmd,
        "set" => Rule::set_cmd,
        "zero" => Rule::zero_cmd,
        "repeat" => Rule::repeat_cmd,
        "expect" => Rule::expect_cmd,
        _ => return None,
    })
}

/// The clauses each block accepts, with the rule that parses each.
pub(super) const ROBOT_CLAUSES: &[(&str, Rule)] = &[
    ("tip", Rule::tip_clause),
    ("armature", Rule::armature_clause),
    ("damping", Rule::joint_damping_clause),
];
pub(super) const TOOL_CLAUSES: &[(&str, Rule)] = &[
    ("mass", Rule::mass_clause),
    ("tcp", Rule::tcp_clause),
    ("shape", Rule::shape_clause),
    ("compliance", Rule::compliance_clause),
];
pub(super) const WORKPIECE_CLAUSES: &[(&str, Rule)] = &[
    ("friction", Rule::workpiece_friction),
    ("deviation", Rule::deviation_clause),
    ("edges", Rule::workpiece_edges),
    ("collision", Rule::workpiece_collision),
];
pub(super) const CONTACT_CLAUSES: &[(&str, Rule)] = &[
    ("approach", Rule::approach_clause),
    ("until", Rule::until_clause),
    ("within", Rule::within_clause),
    ("limit", Rule::limit_clause),
];
pub(super) const HYBRID_CLAUSES: &[(&str, Rule)] = &[
    ("for", Rule::for_clause),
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
    ("lead", Rule::lead_clause),
    ("trim", Rule::trim_clause),
];

/// A block of clauses being built: its name for messages, its span (to find its `{`) and
/// the clauses it takes.
pub(super) struct Block {
    pub(super) name: &'static str,
    pub(super) span: Span,
    pub(super) clauses: &'static [(&'static str, Rule)],
}

impl<'a> Builder<'a> {
    /// A block's clauses, each built by `build` with its span; the grammar's error rules
    /// among them are reported and left out.
    pub(super) fn block_clauses<T>(
        &self,
        pairs: Pairs<'a, Rule>,
        block: &Block,
        build: impl Fn(&Self, Pair<'a, Rule>) -> Checked<T>,
    ) -> Checked<Vec<Spanned<T>>> {
        let mut clauses = Vec::new();
        for c in pairs {
            if self.block_error(&c, block).is_some() {
                continue;
            }
            let span = self.span(&c);
            clauses.push(Spanned::new(build(self, c)?, span));
        }
        Ok(clauses)
    }

    /// The proof, when the pair is one of the error rules a block may hold (now reported);
    /// `None` for a real clause.
    fn block_error(&self, p: &Pair<'a, Rule>, block: &Block) -> Option<Reported> {
        let span = self.span(p);
        match p.as_rule() {
            Rule::err_missing_brace => Some(self.missing_brace(block.span, span, block.name)),
            Rule::err_comma_between_clauses => Some(
                self.error(
                    Diagnostic::error(Code::E005, span, "clauses are separated by `;` or a new line, not `,`")
                        .label("`,` between two clauses")
                        .help("write `;` or start the next clause on a new line"),
                ),
            ),
            Rule::err_unknown_clause => Some(match self.only(p.clone(), Rule::word) {
                Ok(word) => self.unknown_clause(span, &word, block),
                Err(reported) => reported,
            }),
            _ => None,
        }
    }

    /// A clause the block could not read: a known clause word re-parsed with its own rule
    /// for the precise error, or an unknown one with a suggestion.
    fn unknown_clause(&self, span: Span, word_pair: &Pair<Rule>, block: &Block) -> Reported {
        let word = word_pair.as_str();
        if let Some((_, rule)) = block.clauses.iter().find(|(w, _)| *w == word) {
            let d = match parse_detailed(*rule, &self.text[span.start..]) {
                Err(e) => {
                    let mut d = pest_error(&e, self.text, span.start);
                    d.code = Code::E003;
                    d.message = format!("malformed `{word}` clause: {}", d.message);
                    d
                }
                Ok(_) => {
                    Diagnostic::error(Code::E003, span, format!("malformed `{word}` clause")).label("cannot be read")
                }
            };
            return self.error(d);
        }
        let names: Vec<&str> = block.clauses.iter().map(|(w, _)| *w).collect();
        let d = Diagnostic::error(
            Code::E003,
            self.span(word_pair),
            format!("unknown clause `{word}` in `{}`", block.name),
        )
        .label("not a clause of this block");
        self.error(match did_you_mean(word, names.iter().copied()) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None => d.help(format!("`{}` takes: {}", block.name, names.join(", "))),
        })
    }

    /// `err_missing_brace`: the `}` of the block at `block_span` belongs before `at`.
    pub(super) fn missing_brace(&self, block_span: Span, at: Span, block: &str) -> Reported {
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
        self.error(d)
    }

    /// `err_stray_brace`: a `}` with no block open.
    pub(super) fn stray_brace(&self, span: Span) -> Reported {
        self.error(
            Diagnostic::error(Code::E007, span, "unmatched `}`")
                .label("no block is open here")
                .help("remove it, or look for a `{` missing earlier"),
        )
    }

    /// `err_unknown_statement`: a misspelt command, or a statement keyword whose statement
    /// is malformed (re-parsed with its own rule for the precise error).
    pub(super) fn unknown_statement(&self, p: Pair<'a, Rule>) -> Reported {
        let span = self.span(&p);
        let word_pair = match self.only(p, Rule::word) {
            Ok(w) => w,
            Err(reported) => return reported,
        };
        let word = word_pair.as_str();
        let word_span = self.span(&word_pair);
        let rest = &self.text[word_span.end..];
        let rule = statement_rule(word).or_else(|| rest.trim_start().starts_with('=').then_some(Rule::pose_decl));
        if let Some(rule) = rule {
            let end = super::statement_end(self.text, span.start);
            return self.error(match parse_detailed(rule, &self.text[span.start..end]) {
                Err(e) => pest_error(&e, self.text, span.start),
                Ok(_) => {
                    Diagnostic::error(Code::E001, span, format!("malformed `{word}` statement")).label("cannot be read")
                }
            });
        }
        let d = Diagnostic::error(Code::E002, word_span, format!("unknown command `{word}`")).label("not a command");
        self.error(match did_you_mean(word, COMMANDS.iter().copied()) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None => d.help(format!("a statement starts with one of: {}", COMMANDS.join(", "))),
        })
    }
}
