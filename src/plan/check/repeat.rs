//! `repeat` unrolled, and the plan's size: each pass checked as the block written out,
//! and the step and waypoint limits (E037) whether the steps come from a `repeat` or are
//! written out. Split from `command`.

use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::*;
use crate::syntax::ast::*;

impl Checker<'_> {
    /// `repeat N { … }`, unrolled: each pass is checked from where the previous one left
    /// the tool, with the settings the previous one left, exactly as the block written out
    /// N times would be, so relative paths continue and the plan shows every pass. A later
    /// pass reports only what the first did not (a pose out of reach on the third pass),
    /// with the pass named; after a pass with errors no more are checked.
    pub(super) fn repeat(&mut self, count: &Spanned<u64>, body: &[Item]) -> Vec<Step> {
        if count.node == 0 {
            // A count the parser could not read (too large) is 0 here: it has reported it.
            self.parser_reported(count.span, || {
                Diagnostic::error(Code::E037, count.span, "`repeat 0` does nothing")
                    .label("count of zero")
                    .help("repeat at least once, or remove the block")
            });
        }
        let (size, mark) = (self.size, self.diags.len());
        let mut steps = self.commands(body, false);
        let failed = self.diags.as_slice().iter().skip(mark).any(Diagnostic::is_error);
        if count.node == 0 {
            return Vec::new();
        }
        if count.node == 1 || steps.is_empty() || failed || self.fits(count, size).is_err() {
            return steps;
        }
        for pass in 2..=count.node {
            let mark = self.diags.len();
            steps.extend(self.commands(body, false));
            if self.report_pass(mark, pass, count) {
                break;
            }
        }
        steps
    }

    /// E037 at the command that takes the plan past [`MAX_PLAN_STEPS`] or
    /// [`MAX_PLAN_WAYPOINTS`] written out, without a `repeat` (a tester's 104,000 `wait 0 s`
    /// checked clean and ran, where `repeat 100001` is refused): reported once, where the
    /// limit is passed.
    pub(super) fn within_plan_size(&mut self, span: Span) {
        let (what, total, max) = if self.size.steps == MAX_PLAN_STEPS + 1 {
            ("steps", self.size.steps, MAX_PLAN_STEPS)
        } else if self.size.waypoints > MAX_PLAN_WAYPOINTS && !self.size_reported {
            ("path waypoints", self.size.waypoints, MAX_PLAN_WAYPOINTS)
        } else {
            return;
        };
        if std::mem::replace(&mut self.size_reported, true) {
            return;
        }
        self.error(
            Diagnostic::error(Code::E037, span, "this command makes the plan too long")
                .label(format!("the plan holds {total} {what} here; at most {max}"))
                .help("split the task into several scripts"),
        );
    }

    /// Whether `count` passes, each the size the first made since `before`, keep the plan
    /// within [`MAX_PLAN_STEPS`] and [`MAX_PLAN_WAYPOINTS`] (E037 if not).
    fn fits(&mut self, count: &Spanned<u64>, before: super::PlanSize) -> Checked<()> {
        let more = usize::try_from(count.node - 1).unwrap_or(usize::MAX);
        let grown = |now: usize, was: usize| {
            now.saturating_sub(was)
                .checked_mul(more)
                .and_then(|m| m.checked_add(now))
        };
        let over = |total: Option<usize>, max: usize| total.is_none_or(|t| t > max).then_some(total);
        let (steps, waypoints) = (
            grown(self.size.steps, before.steps),
            grown(self.size.waypoints, before.waypoints),
        );
        let (what, total, max) = match (over(steps, MAX_PLAN_STEPS), over(waypoints, MAX_PLAN_WAYPOINTS)) {
            (Some(t), _) => ("steps", t, MAX_PLAN_STEPS),
            (None, Some(t)) => ("path waypoints", t, MAX_PLAN_WAYPOINTS),
            (None, None) => return Ok(()),
        };
        let made = total.map_or_else(|| "more than can be counted".to_string(), |t| t.to_string());
        Err(self.error(
            Diagnostic::error(
                Code::E037,
                count.span,
                format!("`repeat {}` makes the plan too long", count.node),
            )
            .label(format!("the plan would hold {made} {what}; at most {max}"))
            .help("repeat fewer times, or split the task into several scripts"),
        ))
    }

    /// Emit again what a later pass (since `mark`) reported, leaving out what is already
    /// reported and naming the pass. Whether the pass had an error.
    fn report_pass(&mut self, mark: usize, pass: u64, count: &Spanned<u64>) -> bool {
        let fresh = self.diags.split_off(mark);
        let failed = fresh.iter().any(Diagnostic::is_error);
        let known = |d: &Diagnostic, list: &[Diagnostic]| {
            list.iter()
                .any(|o| o.code == d.code && o.span == d.span && o.message == d.message)
        };
        for d in fresh {
            if !known(&d, self.diags.as_slice()) {
                let d = d.with_secondary(count.span, format!("on pass {pass} of {}", count.node));
                self.diags.extend([d]);
            }
        }
        failed
    }
}
