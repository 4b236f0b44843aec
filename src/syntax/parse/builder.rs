//! What every builder function stands on: the span of a pair, its children taken in grammar
//! order, and the internal error (E000) for a grammar the builder no longer matches.
//!
//! A builder function never skips what it does not understand: a child that is missing, of
//! another rule or left over means `grammar/tactus.pest` changed and the builder did not
//! follow. That is reported with the span of the pair being built, and the builder returns
//! the proof ([`Reported`]) instead of a statement, so nothing vanishes without a word.

use super::Rule;
use crate::diag::{Checked, Code, Diagnostic, Diagnostics, Reported, Span};
use pest::iterators::{Pair, Pairs};
use std::cell::RefCell;

/// Builds the AST of one statement. It only points at the text and the diagnostics; those
/// sit in a `RefCell` so builder functions take `&self` and nest
/// (`self.quantity(c.expect(Rule::quantity)?)`), as rustc's `DiagCtxt` does.
#[derive(Clone, Copy)]
pub(super) struct Builder<'a> {
    /// Byte offset of the parsed slice in the file.
    offset: usize,
    /// The whole file.
    pub(super) text: &'a str,
    diags: &'a RefCell<Diagnostics>,
}

impl<'a> Builder<'a> {
    pub(super) fn new(offset: usize, text: &'a str, diags: &'a RefCell<Diagnostics>) -> Self {
        Builder { offset, text, diags }
    }

    /// The pair's span in the file, without the trailing white space pest includes after
    /// repetitions.
    pub(super) fn span(&self, p: &Pair<Rule>) -> Span {
        let start = p.as_span().start() + self.offset;
        Span::new(start, start + p.as_str().trim_end().len())
    }

    /// Report an error; the borrow of the diagnostics ends here, so reporting never nests.
    pub(super) fn error(&self, d: Diagnostic) -> Reported {
        self.diags.borrow_mut().error(d)
    }

    /// The builder and the grammar disagree: E000 at `at`, the pair being built.
    pub(super) fn internal(&self, at: Span, what: String) -> Reported {
        self.error(
            Diagnostic::error(Code::E000, at, format!("internal error: {what}"))
                .label("the parser cannot build this")
                .help("this is a bug in Tactus, not in the script: please report it with the script"),
        )
    }

    /// A pair that a builder dispatching on the rule has no case for; `expected` names the
    /// grammar's choice ("a `statement`").
    pub(super) fn unexpected(&self, p: &Pair<Rule>, expected: &str) -> Reported {
        self.internal(self.span(p), format!("expected {expected}, found `{:?}`", p.as_rule()))
    }

    /// The children of `p`, to be taken in grammar order.
    pub(super) fn children(&self, p: Pair<'a, Rule>) -> Children<'a> {
        Children {
            builder: *self,
            span: self.span(&p),
            parent: p.as_rule(),
            pairs: p.into_inner(),
        }
    }

    /// The one child of `p`, which must be a `rule` (`speed_clause = { "speed" ~ quantity }`).
    pub(super) fn only(&self, p: Pair<'a, Rule>, rule: Rule) -> Checked<Pair<'a, Rule>> {
        let mut c = self.children(p);
        let child = c.expect(rule)?;
        c.finish()?;
        Ok(child)
    }

    /// The one child of `p`, of any rule, for a builder that dispatches on it; `expected`
    /// names the grammar's choice (`path_clause = { "path" ~ path_spec }`).
    pub(super) fn only_choice(&self, p: Pair<'a, Rule>, expected: &str) -> Checked<Pair<'a, Rule>> {
        let mut c = self.children(p);
        let child = c.choice(expected)?;
        c.finish()?;
        Ok(child)
    }

    /// Every child of `p`, each a `rule`, built by `build` (`limit_item ~ ("," ~ limit_item)*`).
    pub(super) fn list<T>(
        &self,
        p: Pair<'a, Rule>,
        rule: Rule,
        build: impl Fn(&Self, Pair<'a, Rule>) -> Checked<T>,
    ) -> Checked<Vec<T>> {
        let mut c = self.children(p);
        let mut list = Vec::new();
        while let Some(item) = c.optional(rule) {
            list.push(build(self, item)?);
        }
        c.finish()?;
        Ok(list)
    }
}

/// The children of one pair, taken in the order the grammar writes them.
pub(super) struct Children<'a> {
    builder: Builder<'a>,
    /// The pair being built: what an internal error points at.
    span: Span,
    parent: Rule,
    pairs: Pairs<'a, Rule>,
}

impl<'a> Children<'a> {
    /// The rule of the pair being built, for a builder that dispatches on it.
    pub(super) fn rule(&self) -> Rule {
        self.parent
    }

    /// The next child, which must be a `rule`.
    pub(super) fn expect(&mut self, rule: Rule) -> Checked<Pair<'a, Rule>> {
        match self.pairs.next() {
            Some(p) if p.as_rule() == rule => Ok(p),
            found => Err(self.mismatch(&rule_name(rule), found.as_ref())),
        }
    }

    /// The next child of any rule, for a builder that dispatches on it; `expected` names the
    /// grammar's choice ("a `target`").
    pub(super) fn choice(&mut self, expected: &str) -> Checked<Pair<'a, Rule>> {
        let next = self.pairs.next();
        next.ok_or_else(|| self.mismatch(expected, None))
    }

    /// The next child if it is a `rule`: an optional part of the grammar (`rpy?`).
    pub(super) fn optional(&mut self, rule: Rule) -> Option<Pair<'a, Rule>> {
        self.next_of(&[rule])
    }

    /// The next child if it is one of `rules`.
    pub(super) fn next_of(&mut self, rules: &[Rule]) -> Option<Pair<'a, Rule>> {
        let next = self.pairs.peek()?;
        if rules.contains(&next.as_rule()) {
            self.pairs.next()
        } else {
            None
        }
    }

    /// The children not taken yet, for a repetition that a dispatching builder reads
    /// (`(speed_clause | accel_clause)*`).
    pub(super) fn rest(self) -> Pairs<'a, Rule> {
        self.pairs
    }

    /// Every child has been taken: one left over is a part of the grammar the builder
    /// does not know.
    pub(super) fn finish(mut self) -> Checked<()> {
        match self.pairs.next() {
            None => Ok(()),
            Some(extra) => Err(self.builder.internal(
                self.span,
                format!("unexpected `{:?}` inside `{:?}`", extra.as_rule(), self.parent),
            )),
        }
    }

    /// The pair being built is not one the dispatching builder knows; `expected` names
    /// the grammar's choice ("a `shape`").
    pub(super) fn unexpected(&self, expected: &str) -> Reported {
        self.builder
            .internal(self.span, format!("expected {expected}, found `{:?}`", self.parent))
    }

    fn mismatch(&self, expected: &str, found: Option<&Pair<Rule>>) -> Reported {
        let found = found.map_or("nothing".to_string(), |p| format!("`{:?}`", p.as_rule()));
        self.builder.internal(
            self.span,
            format!("expected {expected} inside `{:?}`, found {found}", self.parent),
        )
    }
}

/// "a `quantity`", "an `axis`": a rule named in an internal error.
fn rule_name(rule: Rule) -> String {
    let name = format!("{rule:?}");
    let article = if name.starts_with(['a', 'e', 'i', 'o', 'u']) {
        "an"
    } else {
        "a"
    };
    format!("{article} `{name}`")
}
