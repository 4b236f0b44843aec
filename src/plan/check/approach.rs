//! How a `contact`'s approach ends (E116): its `within` before the tool can reach the
//! surface, or a `distance` or `time` term that holds before it, in the air.

use super::supervision::sig;
use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::number::Num;
use crate::plan::step::GuardSpec;

/// The least way (m) after which `g` holds with no touch, and the term that holds: a
/// `distance`, or a `time` at the approach's `speed` (an upper bound on the way: the
/// approach ramps up to it), alone or as one of an `or`'s terms; `None` for a guard that
/// only a touch can end (an `and` needs all its terms, a force among them).
fn ends_without_touch(g: &GuardSpec, speed: f64) -> Option<(f64, String)> {
    use crate::plan::step::Comparison;
    let symbol = |c: &Comparison| if *c == Comparison::Ge { ">=" } else { ">" };
    match g {
        GuardSpec::Distance {
            cmp: cmp @ (Comparison::Ge | Comparison::Gt),
            value,
        } => Some((*value, format!("distance {} {} mm", symbol(cmp), sig(value * 1e3)))),
        GuardSpec::Time {
            cmp: cmp @ (Comparison::Ge | Comparison::Gt),
            value,
        } => Some((value * speed, format!("time {} {} s", symbol(cmp), sig(*value)))),
        GuardSpec::Any { of } => of
            .iter()
            .filter_map(|g| ends_without_touch(g, speed))
            .min_by(|a, b| a.0.total_cmp(&b.0)),
        _ => None,
    }
}

impl Checker<'_> {
    /// E116 for an approach whose `within` ends before it can reach the surface the frame
    /// declares: `along` m to go at `speed` m/s needs `along / speed` s; the run would stop
    /// with "no contact within …". The way is exact: the simulated part stands where the
    /// script declares it, its declared deviation included (a 5 mm allowance for a part
    /// nearer than declared had let `within` too short by up to 5 mm pass, then stop:
    /// tester round 12).
    pub(super) fn approach_in_time(
        &mut self,
        (along, speed, declared): (f64, f64, Option<&str>),
        (within, span): (f64, Span),
        guard_force: Option<f64>,
    ) -> Checked<()> {
        // The approach ramps up to its speed in APPROACH_RAMP (half of it lost), then the
        // felt is compressed at that speed until spring and damper carry the guard's force,
        // k x + c v = F (a 50 mm approach at 20 mm/s to 8 N on 20 kN/m and 200 Ns/m took
        // 2.583 s, not 2.5: `within 2.55 s` had checked clean).
        let ramp = 0.5 * crate::plan::profile::APPROACH_RAMP;
        let press = match (guard_force, self.tool.as_ref().map(|t| &t.compliance)) {
            (Some(f), Some(c)) if c.stiffness > 0.0 => (f - c.damping * speed).max(0.0) / c.stiffness / speed,
            _ => 0.0,
        };
        let needs = along / speed + ramp + press;
        if needs <= within {
            return Ok(());
        }
        Err(self.error(
            Diagnostic::error(
                Code::E116,
                span,
                format!(
                    "the approach cannot reach the surface within {} s: it is {:.1} mm away{} at {} m/s, at least {:.1} s",
                    sig(within),
                    Num(along * 1e3),
                    declared.map_or(String::new(), |part| format!(" where `{part}`'s declared deviation puts it")),
                    sig(speed),
                    Num(needs)
                ),
            )
            .label("the run would stop with \"no contact within …\"")
            .help(format!(
                "give it `within {:.0} s` or more, approach faster, or start the approach nearer the surface",
                Num(along / speed + 1.0)
            )),
        ))
    }

    /// E116 for an approach whose guard holds without a touch (its `distance`, or its
    /// `time` at the approach's speed) before the tool can reach the surface `along` m away
    /// (the declared deviation's surface when there is one, else the frame's plane): the
    /// contact ends in the air, and what presses next drives
    /// the tool onto the part with its force loop (tester round 12: `or distance >= 10 mm`
    /// 30 mm above the plate; the wipe after it struck at 236 N against a 60 N limit).
    pub(super) fn approach_reaches_before_its_distance(
        &mut self,
        guard: &GuardSpec,
        (along, speed, declared): (f64, f64, Option<&str>),
        span: Span,
    ) -> Checked<()> {
        let Some((ends, term)) = ends_without_touch(guard, speed) else {
            return Ok(());
        };
        if ends >= along {
            return Ok(());
        }
        Err(self.error(
            Diagnostic::error(
                Code::E116,
                span,
                format!(
                    "the approach ends before it can reach the surface: its `{term}` holds after {:.1} mm, and the surface is {:.1} mm away{}",
                    ends * 1e3,
                    along * 1e3,
                    declared.map_or(String::new(), |p| format!(" (where `{p}`'s declared deviation puts it)"))
                ),
            )
            .label("the contact ends in the air, and the next pressing command strikes the part with its force loop")
            .help(format!(
                "let it go past the surface (`distance >= {:.0} mm` or more), or start the approach nearer the surface",
                (along * 1e3 + 10.0).round()
            )),
        ))
    }
}
