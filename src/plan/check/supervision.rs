//! A step's commanded targets against the limits that will supervise it: a check that
//! says clean must not let the run stop on something computable from the script alone.
//!
//! Two tiers, because one is certain and the other is a measurement:
//! - E110 (error): a hybrid step's force target, with the friction it drags along a path
//!   (`√(1 + µ²)`; a `hold` stands), at or above the step's effective force limit: the settled force itself
//!   is stopped. Likewise a `contact` whose guard needs the limit's force or more: the
//!   approach stops before the guard can hold. The effective limit is the runtime's own
//!   [`effective_force_limit`]: a step's `limit force` under the always-on 100 N.
//! - E111 (error): a hybrid step's moment target at or above its `limit moment`.
//! - E115 (warning): a target under its limit, but within the transient the controller is
//!   measured to overshoot by as the tool lands ([`OVERSHOOT`], [`GUARD_OVERSHOOT`]): the
//!   run may stop on it. `tests/it/targets.rs` runs the largest target without the warning.
//! - E112 (warning): a `limit force` above the always-on limit, which it cannot raise.
//! - E113 (error): a moment target the tool's face cannot carry: pressed on a part with the
//!   normal force F, a flat face transmits a tipping moment only while its centre of
//!   pressure stays on the face, |M| ≤ F · (its half-width about that axis); beyond it the
//!   face tips onto an edge and the run stops on its tilt limit.

use super::Checker;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::number::Num;
use crate::plan::from_pose;
use crate::plan::step::ShapeSpec;
use crate::plan::step::{GuardSpec, Limits};
use crate::runtime::{effective_force_limit, DEFAULT_FORCE_LIMIT};
use crate::syntax::ast::LimitItem;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

/// Share by which the sensed force of a hybrid step may overshoot its target (with the
/// friction's share) before it settles. Measured by `targets::overshoot_survey` (108 runs:
/// housing edges 1, 3, 5 at 10–40 mm/s and the whiteboard at 0.2–1 m/s, policies case1,
/// case2 and conventional, with and without a ramp): peak / (target · √(1 + µ²)) is 1.03–1.14
/// on edges 1 and 5, 1.24–1.32 on edge 3 and up to 1.38 on the whiteboard with case2 (which
/// tilts off there). 40 % covers every run surveyed.
pub const OVERSHOOT: f64 = 0.40;

/// Share by which a `contact`'s sensed force passes its guard's threshold before the guard
/// fires: 0.3–1.8 % in the same survey (approaches at 10–20 mm/s).
pub const GUARD_OVERSHOOT: f64 = 0.05;

/// Time in which the part stops the tool's momentum when it strikes, s: the impact adds
/// up to `m v / IMPACT_TIME` to the guard's force before the approach stops. From
/// `targets::approach_survey` (approaches at 5–100 mm/s, guards of 10 and 30 N): under
/// 0.65 N over the guard up to 30 mm/s; at 100 mm/s 12 N over with the 0.15 kg eraser
/// (m v / ΔF = 1.25 ms) and 8 N with the 0.4 kg file (5 ms); a tester's 1.5 kg disc at
/// 100 mm/s went 136 N over (1.1 ms). 1 ms bounds them all.
pub const IMPACT_TIME: f64 = 0.001;

/// Share of a face's half-width its centre of pressure keeps from the edge (E113): at the
/// edge itself the face is on the point of tipping.
pub const SUPPORT_MARGIN: f64 = 0.10;

/// What a step commands and where the script says it, for [`Checker::within_limits`].
pub(super) struct Targets {
    /// The force target's components (N) and the `force` clause.
    pub force: Option<([f64; 3], Span)>,
    /// The moment target's components (N·m) and the `moment` clause.
    pub moment: Option<([f64; 3], Span)>,
    /// The step's command, for the message.
    pub command: &'static str,
    /// Whether the tool slides while it presses (a path: the friction drags along with
    /// the normal force), or stands (`hold`).
    pub sliding: bool,
    /// Whether to give E115's warning too (a direct edge path's feed is checked before its
    /// steps are made only for the certain stop: its feed step warns at its own check).
    pub warn: bool,
}

/// A computed figure as a message shows it: five significant digits, then the shortest
/// text (`0.42426`, `68.4`), no float noise and no digits the script did not give rounded away.
pub(super) fn sig(v: f64) -> Num {
    Num::significant(v, 5)
}

/// `v` rounded down (up) to three significant digits: a suggested target that still fits
/// (a suggested limit that still covers), never rounded back to what the script has.
fn floor_sig(v: f64) -> f64 {
    round_sig(v, f64::floor)
}

fn ceil_sig(v: f64) -> f64 {
    round_sig(v, f64::ceil)
}

fn round_sig(v: f64, round: fn(f64) -> f64) -> f64 {
    if !(v.is_finite() && v > 0.0) {
        return v;
    }
    let scale = 10f64.powi(2 - v.log10().floor() as i32);
    let r = round(v * scale) / scale;
    // The division can land a hair off the decimal (0.357 as 0.35700000000000004).
    Num::significant(r, 11).0
}

/// The force limit a step is supervised at, N, and whether it is the always-on one: the
/// runtime's own rule ([`effective_force_limit`]) on the step's checked `limits`, in which a
/// step without `limit force` has the default, the always-on limit.
pub(super) fn force_limit(limits: &Limits) -> (f64, bool) {
    let limit = effective_force_limit(Some(limits.force));
    (limit, limit >= DEFAULT_FORCE_LIMIT)
}

/// A `limit force` item's value in N, read without reporting (the step's own check of the
/// clause reports a bad one).
fn limit_force_given(items: Option<&[LimitItem]>) -> Option<f64> {
    let l = items?.iter().find(|l| l.name.node == "force")?;
    (l.value.value.is_finite() && l.value.value > 0.0).then_some(l.value.value)
}

/// The span of the `limit` item named `name` (`force`, `moment`), when given.
fn limit_span(items: Option<&[LimitItem]>, name: &str) -> Option<Span> {
    items?
        .iter()
        .find(|l| l.name.node == name)
        .map(|l| l.name.span.to(l.value.span))
}

/// What a target asks against the limit that supervises it.
struct Asked<'a> {
    /// `force` or `moment`, and its unit.
    what: &'a str,
    unit: &'a str,
    /// The settled value the limit sees (a force with its friction), and the largest
    /// target that keeps it under the limit less the transient.
    settled: f64,
    largest_clear: f64,
    limit: f64,
    /// The step's own limit item, when given; whether the limit is the always-on one.
    step: Option<Span>,
    always_on: bool,
    /// What the transient is (for the label: written only when a diagnostic is; the
    /// checker asks this of every hybrid step and guard).
    transient: fn() -> String,
    /// The target has more than one axis: the limit supervises its norm, and the message says so.
    axes: usize,
}

impl Checker<'_> {
    /// The largest friction coefficient of the scene's parts: a tool sliding on a part drags
    /// µ·F_n along with the normal force, and the force limit supervises the norm.
    fn largest_friction(&self) -> f64 {
        self.workpieces.iter().map(|w| w.friction).fold(0.0, f64::max)
    }

    /// E110/E111, or the E115 warning, for a hybrid step's targets against its limits.
    pub(super) fn within_limits(&mut self, t: &Targets, items: Option<&[LimitItem]>, limits: &Limits) -> Checked<()> {
        let mut checked = Ok(());
        if let Some((f, span)) = t.force {
            let target = Vector3::from(f).norm();
            let drag = if t.sliding {
                (1.0 + self.largest_friction().powi(2)).sqrt()
            } else {
                1.0
            };
            let step = limit_span(items, "force");
            let (limit, always_on) = force_limit(limits);
            let asked = Asked {
                what: "force",
                unit: "N",
                settled: target * drag,
                largest_clear: limit / (drag * (1.0 + OVERSHOOT)),
                limit,
                step,
                always_on,
                transient: || {
                    format!(
                        "the force overshoots by up to {} % as the tool lands and the friction drags along",
                        Num(OVERSHOOT * 100.0)
                    )
                },
                axes: f.iter().filter(|v| **v != 0.0).count(),
            };
            if let Err(e) = self.against_limit(t.command, span, target, &asked, t.warn) {
                checked = Err(e);
            }
        }
        if let Some((m, span)) = t.moment {
            let target = Vector3::from(m).norm();
            let asked = Asked {
                what: "moment",
                unit: "Nm",
                settled: target,
                largest_clear: limits.moment / (1.0 + OVERSHOOT),
                limit: limits.moment,
                step: limit_span(items, "moment"),
                always_on: false,
                transient: || {
                    format!(
                        "the moment overshoots by up to {} % as the tool lands",
                        Num(OVERSHOOT * 100.0)
                    )
                },
                axes: m.iter().filter(|v| **v != 0.0).count(),
            };
            if let Err(e) = self.against_limit(t.command, span, target, &asked, t.warn) {
                checked = Err(e);
            }
        }
        checked
    }

    /// E110/E111 when the settled value reaches the limit; E115 when the transient may.
    fn against_limit(&mut self, command: &str, span: Span, target: f64, a: &Asked, warn: bool) -> Checked<()> {
        let is_guard = command == "contact";
        let subject = match (is_guard, a.what, a.axes > 1) {
            (true, _, _) => "the guard's force",
            (false, "force", false) => "the force target",
            (false, "force", true) => "the force target's norm",
            (false, _, false) => "the moment target",
            (false, _, true) => "the moment target's norm",
        };
        // What to lower: a target of several axes is supervised by its norm.
        let it = if a.axes > 1 { "its norm" } else { "it" };
        let whose = if a.always_on {
            "the always-on protective force limit"
        } else if a.what == "force" {
            "the step's force limit"
        } else {
            "the step's moment limit"
        };
        let friction = if a.settled > target * (1.0 + 1e-12) {
            format!(" ({} {} with the friction it drags along)", sig(a.settled), a.unit)
        } else {
            String::new()
        };
        let (code, certain) = if a.settled >= a.limit {
            (if a.what == "moment" { Code::E111 } else { Code::E110 }, true)
        } else if warn && target > a.largest_clear {
            (Code::E115, false)
        } else {
            return Ok(());
        };
        let message = if certain {
            format!(
                "{subject} of {} {}{friction} would stop the run: {whose} is {} {}",
                sig(target),
                a.unit,
                Num(a.limit),
                a.unit
            )
        } else {
            format!(
                "{subject} of {} {}{friction} is close enough to {whose} ({} {}) that the overshoot may reach it: the run may stop on it",
                sig(target),
                a.unit,
                Num(a.limit),
                a.unit
            )
        };
        let mut d = if certain {
            Diagnostic::error(code, span, message)
        } else {
            Diagnostic::warning(code, span, message)
        }
        .label(format!(
            "{} {} {} here to stay clear ({})",
            if a.axes > 1 { "a norm of at most" } else { "at most" },
            Num(floor_sig(a.largest_clear)),
            a.unit,
            (a.transient)()
        ));
        if let Some(s) = a.step {
            d = d.with_secondary(s, "the step stops above this");
        }
        let raise = target * a.limit / a.largest_clear;
        let help = if a.what == "force" && (raise > DEFAULT_FORCE_LIMIT || a.always_on) {
            format!(
                "lower {it} to {} {} or less: no `limit` can raise the always-on {} N",
                Num(floor_sig(a.largest_clear)),
                a.unit,
                Num(DEFAULT_FORCE_LIMIT)
            )
        } else {
            format!(
                "lower {it} to {} {} or less, or raise `limit {}` to {} {}",
                Num(floor_sig(a.largest_clear)),
                a.unit,
                a.what,
                Num(ceil_sig(raise)),
                a.unit
            )
        };
        self.stop_or_warn(d.help(help))
    }

    /// Report `d`: an error is the proof that the step is refused, a warning lets it pass.
    fn stop_or_warn(&mut self, d: Diagnostic) -> Checked<()> {
        if d.is_error() {
            Err(self.error(d))
        } else {
            self.diags.warn(d);
            Ok(())
        }
    }

    /// E113 for a hybrid step's moment target (the tool turned by `rot` in the task frame)
    /// against the most its face can carry under the normal force F.
    ///
    /// Tipping (x, y): the centre of pressure `(M_y, −M_x) / F` must lie on the face, kept
    /// [`SUPPORT_MARGIN`] from its edge. A box face is a rectangle of half-widths a (x) and
    /// b (y): |M_x| ≤ F b, |M_y| ≤ F a; a cylinder's a disc of radius r: |M_xy| ≤ F r; a
    /// ball touches at a point and carries none.
    /// Twisting (z): only friction holds it, at most µ F times the farthest point of the
    /// face from its centre (the half-diagonal, the radius), µ the scene's largest; beyond
    /// that the face spins on the part. A ball carries none.
    pub(super) fn moment_within_support(
        &mut self,
        force: [f64; 3],
        (moment, span): ([f64; 3], Span),
        rot: UnitQuaternion<f64>,
        command: &str,
    ) -> Checked<()> {
        let Some(tool) = &self.tool else { return Ok(()) };
        let f = rot.inverse() * Vector3::from(force);
        let m = rot.inverse() * Vector3::from(moment);
        let pressed = f.z.max(0.0);
        let mu = self.largest_friction();
        let keep = 1.0 + SUPPORT_MARGIN;
        // The most the face carries about x, y (tipping) and z (twisting), and the face.
        let most = match &tool.shape {
            ShapeSpec::Box { size } => {
                let (a, b) = (0.5 * size[0], 0.5 * size[1]);
                [pressed * b, pressed * a, mu * pressed * a.hypot(b)]
            }
            ShapeSpec::Cylinder { radius, .. } => [pressed * radius, pressed * radius, mu * pressed * radius],
            ShapeSpec::Sphere { .. } => [0.0; 3],
            ShapeSpec::Mesh(_) => return Ok(()),
        };
        let most = most.map(|v| v / keep);
        let tips = match &tool.shape {
            ShapeSpec::Box { .. } => m.x.abs() > most[0] || m.y.abs() > most[1],
            _ => m.x.hypot(m.y) > most[0],
        };
        let twists = m.z.abs() > most[2];
        if !tips && !twists {
            return Ok(());
        }
        let face = match &tool.shape {
            ShapeSpec::Box { size } => format!("its {} × {} mm face", sig(size[0] * 1e3), sig(size[1] * 1e3)),
            ShapeSpec::Cylinder { radius, .. } => format!("its face of radius {} mm", sig(radius * 1e3)),
            _ => "a ball, which touches at a point".to_string(),
        };
        let (about, why) = if tips {
            (
                format!("at most {:.3} Nm about x and {:.3} Nm about y here", Num(most[0]), Num(most[1])),
                format!(
                    "a face tips onto its edge once the centre of pressure leaves it (|M| ≤ F × half-width, {} % of it kept from the edge)",
                    Num(SUPPORT_MARGIN * 100.0)
                ),
            )
        } else {
            (
                format!("at most {:.3} Nm about z here", Num(most[2])),
                format!(
                    "only friction holds a twist: |M_z| ≤ µ F × the face's farthest point from its centre (µ {}), beyond it the face spins on the part",
                    Num(mu)
                ),
            )
        };
        let d = Diagnostic::error(
            Code::E113,
            span,
            format!(
                "the tool's face cannot carry this moment under {} N: the tool `{}` presses with {face}",
                sig(pressed),
                tool.name
            ),
        )
        .label(about)
        .help(format!(
            "{why}: lower the moment or raise the `force` of this `{command}`"
        ));
        Err(self.error(d))
    }

    /// E120 for a hybrid step pressing on a part whose declared `deviation` tilts its
    /// surface from the step's frame by the step's tilt limit or more: the controller presses
    /// the tool flat in the nominal frame, so the tool stands that far off the real surface
    /// and the tilt limit stops the run as it touches (tester round 4: 30° about x under the
    /// 10° limit stopped 0.2 s into the pass). The part is the one the simulator measures the
    /// tilt against: the nearest by its frame's origin (`sim::World::actual_surface`). A
    /// moment loop about both x and y lets the tool turn onto the real surface: not refused.
    pub(super) fn deviation_within_tilt(
        &mut self,
        frame: &Isometry3<f64>,
        limits: &Limits,
        (header, command): (Span, &str),
    ) -> Checked<()> {
        let Some((i, moved)) = self.part_moved(frame) else {
            return Ok(());
        };
        let w = &self.workpieces[i];
        let normal = frame.rotation * Vector3::z();
        let real = moved.rotation * normal;
        let tilt = normal.angle(&real);
        if tilt < limits.tilt {
            return Ok(());
        }
        let at = self.deviation_at.get(i).copied().flatten();
        let mut d = Diagnostic::error(
            Code::E120,
            header,
            format!(
                "`{}` is declared tilted {:.1}° from where the controller believes it, at or over this `{command}`'s tilt limit of {:.1}°",
                w.name,
                tilt.to_degrees(),
                limits.tilt.to_degrees()
            ),
        )
        .label("presses the tool flat in the nominal frame: it stands that far off the real surface, and the run stops as it touches")
        .help("a deviation tests how the law copes with a part that is not where it is believed: give it less tilt, or raise `limit tilt`");
        if let Some(at) = at {
            d = d.with_secondary(at, "the declared deviation");
        }
        Err(self.error(d))
    }

    /// The part a frame is on, as the simulator picks it (the one whose surface is nearest
    /// the frame's origin, `sim::clearance::part_under`), and how its declared `deviation`
    /// moves it: `actual · nominal⁻¹`, which carries the frame onto the real part
    /// (`sim::World::actual_surface`).
    pub(super) fn part_moved(&mut self, frame: &Isometry3<f64>) -> Option<(usize, Isometry3<f64>)> {
        let part = match (self.workpieces.len(), &self.tool) {
            (0, _) | (_, None) => None,
            (1, _) => Some(0),
            (_, Some(tool)) => self
                .clearance
                .get_or_insert_with(|| crate::sim::clearance::Clearance::new(tool, &self.workpieces))
                .part_under(&frame.translation.vector),
        }?;
        let w = self.workpieces.get(part)?;
        // Exactly the identity for a part with no deviation (the product rounds: it had
        // named an undeclared deviation in E116's message).
        if w.actual == w.nominal {
            return Some((part, Isometry3::identity()));
        }
        Some((part, from_pose(&w.actual) * from_pose(&w.nominal).inverse()))
    }

    /// E117 for a `follow edge` moment target about the edge (x of the edge's frame), E118
    /// for one across it (y). A face pressed on an edge touches it along a line, the edge:
    /// a rotation about that line meets nothing, so a moment loop about it turns the tool
    /// freely (measured: `moment x 0 Nm` on the housing's edge 1 at 50 N tipped to the 10°
    /// tilt limit in 1.1 s). Across it the line carries a moment only as the contact's
    /// softness lets the face roll onto the line's end, and a loop there lets it roll: the
    /// same pass tilted 0.3° with no `moment y`, 3.8° at 0 Nm (tester round 5), 2.0° at
    /// 0.1 Nm, 4.4° at −0.1 Nm, 7.8° at 0.3 Nm, and stopped on the tilt limit at 0.4 Nm.
    pub(super) fn moment_on_an_edge(&mut self, given: [Option<(f64, Span)>; 3]) -> Checked<()> {
        if let Some((_, span)) = given[0] {
            let ball = matches!(self.tool.as_ref().map(|t| &t.shape), Some(ShapeSpec::Sphere { .. }));
            let touches = if ball {
                "a ball pressed on an edge touches it at a point"
            } else {
                "a face pressed on an edge touches it along the edge"
            };
            let d = Diagnostic::error(Code::E117, span, format!("{touches}, and holds no moment about it"))
                .label(
                    "a moment loop about the edge turns the tool freely until it tips (the tilt limit stops the run)",
                )
                .help("leave the rotation about the edge to the position loop: drop `x` from this `moment`");
            return Err(self.error(d));
        }
        if let Some((m, span)) = given[1] {
            self.diags.warn(
                Diagnostic::warning(
                    Code::E118,
                    span,
                    format!(
                        "a moment loop across the edge ({} Nm) lets the tool roll on the line it touches: it tilts",
                        sig(m)
                    ),
                )
                .label("measured on the housing's edge 1 at 50 N: 3.8° at 0 Nm, 2.0° at 0.1 Nm, 4.4° at −0.1 Nm, 7.8° at 0.3 Nm, the 10° tilt stop at 0.4 Nm (0.3° with no `moment y`)")
                .help("leave the rotation across the edge to the position loop: drop `y` from this `moment`"),
            );
        }
        Ok(())
    }

    /// E110 for a direct edge path's feed force (`force z`, `N` in SI) before its four steps
    /// are made: refused here, the contact's implicit guard (⅔ of it) is not refused too.
    pub(super) fn edge_feed_within_limit(&mut self, force: (f64, Span), items: Option<&[LimitItem]>) -> Checked<()> {
        let limits = Limits {
            force: limit_force_given(items).unwrap_or(DEFAULT_FORCE_LIMIT),
            ..Limits::default()
        };
        let t = Targets {
            force: Some(([0.0, 0.0, force.0], force.1)),
            moment: None,
            command: "follow edge",
            sliding: true,
            warn: false,
        };
        self.within_limits(&t, items, &limits)
    }

    /// E110 for a `contact` whose force guard needs the force its limit stops at (the
    /// run stops on the limit, or times out, before the guard holds); E115 within
    /// [`GUARD_OVERSHOOT`] of it.
    pub(super) fn guard_within_limit(
        &mut self,
        guard: &GuardSpec,
        (span, approach_speed): (Span, f64),
        items: Option<&[LimitItem]>,
        limits: &Limits,
    ) -> Checked<()> {
        let Some(touch) = guard.force_on_touch() else {
            return Ok(());
        };
        let step = limit_span(items, "force");
        let (limit, always_on) = force_limit(limits);
        let asked = Asked {
            what: "force",
            unit: "N",
            settled: touch,
            largest_clear: limit / (1.0 + GUARD_OVERSHOOT),
            limit,
            step,
            always_on,
            transient: || format!("the force passes the guard by up to {} %", Num(GUARD_OVERSHOOT * 100.0)),
            axes: 1,
        };
        if guard.force_needed().is_some_and(|needs| needs > asked.largest_clear) {
            return self.against_limit("contact", span, touch, &asked, true);
        }
        let needs = touch;
        // The tool strikes the part with its momentum before the approach can stop.
        let mass = self.tool.as_ref().map_or(0.0, |t| t.mass);
        let strike = mass * approach_speed / IMPACT_TIME;
        if needs + strike <= limit {
            return Ok(());
        }
        let slowest = (limit - needs) * IMPACT_TIME / mass.max(1e-9);
        let mut d = Diagnostic::warning(
            Code::E115,
            span,
            format!(
                "the approach may strike past {}: the tool's {} kg at {} m/s strikes with up to {:.0} N more than the guard's {} N",
                if always_on { "the always-on protective force limit" } else { "the step's force limit" },
                sig(mass),
                sig(approach_speed),
                Num(strike),
                sig(needs)
            ),
        )
        .label(format!("{} N of room under the {} N limit", sig(limit - needs), sig(limit)));
        if let Some(s) = step {
            d = d.with_secondary(s, "the step stops above this");
        }
        self.diags.warn(d.help(format!(
            "approach at {} m/s or slower (the strike is about m v / {} ms), or lower the guard",
            Num(floor_sig(slowest)),
            Num(IMPACT_TIME * 1e3)
        )));
        Ok(())
    }

    /// E115 for a guard that holds on force and on time or distance together: after the
    /// touch the approach pushes on until the rest holds, and the force climbs towards the
    /// limit (a tester's `force z >= 20 N and time > 4.5 s` stopped on the 100 N).
    pub(super) fn pushing_guard(&mut self, guard: &GuardSpec, span: Span, limit: f64) {
        if ends_at_its_force(guard) || guard.force_needed().is_none() {
            return;
        }
        self.diags.warn(
            Diagnostic::warning(
                Code::E115,
                span,
                format!(
                    "after the touch this guard waits on time or distance too: the approach pushes on and the force may climb to the {} N limit",
                    Num(limit)
                ),
            )
            .label("force and time (or distance) together")
            .help("stop on force alone (`until force z >= 8 N within 5 s`), or `or` the other condition instead of `and`"),
        );
    }

    /// E110 for a hybrid step whose force limit is at or under the force an earlier command
    /// (the last that pressed: a `wait` or a tare between them leaves it pressing) left the tool pressing with (a `contact`'s guard, a hybrid step's target): the step's
    /// first tick already exceeds it. E115 within [`GUARD_OVERSHOOT`] of it (a guard fires
    /// a little past its threshold).
    pub(super) fn arriving_within_limit(
        &mut self,
        (arriving, peak, pressed_at): (f64, f64, Span),
        items: Option<&[LimitItem]>,
        limits: &Limits,
        (header, command): (Span, &str),
    ) -> Checked<()> {
        let step = limit_span(items, "force");
        let (limit, _) = force_limit(limits);
        let certain = arriving >= limit;
        let near = arriving * (1.0 + GUARD_OVERSHOOT) > limit;
        if !certain && !near && peak <= limit {
            return Ok(());
        }
        let how = if certain {
            "at or over".to_string()
        } else if near {
            "within 5 % of".to_string()
        } else {
            format!(
                "and it may arrive with up to {:.0} N (the approach's strike, m v / {} ms, or a guard that waits on time or distance and pushes on after the touch), over",
                Num(peak),
                Num(IMPACT_TIME * 1e3)
            )
        };
        let message = format!(
            "this `{command}` starts with the tool pressing {} N, left by an earlier command, {how} its force limit of {} N",
            sig(arriving),
            Num(limit)
        );
        let at = step.unwrap_or(header);
        let d = if certain {
            Diagnostic::error(Code::E110, at, message)
        } else {
            Diagnostic::warning(Code::E115, at, message)
        }
        .label(if step.is_some() {
            "the step stops above this".to_string()
        } else {
            format!("supervised by the always-on {} N", Num(DEFAULT_FORCE_LIMIT))
        })
        .with_secondary(pressed_at, "the tool is left pressing with this")
        .help(format!(
            "press less in the command that left it (at most {} N), or raise this step's `limit force`",
            Num(floor_sig(limit / (1.0 + GUARD_OVERSHOOT)))
        ));
        self.stop_or_warn(d)
    }

    /// E111 for a step whose moment limit is at or under the moment the hybrid step before
    /// left the tool pressing with (its `moment` target): the step's first tick exceeds it.
    pub(super) fn arriving_moment_within_limit(
        &mut self,
        (arriving, pressed_at): (f64, Span),
        items: Option<&[LimitItem]>,
        limits: &Limits,
        (header, command): (Span, &str),
    ) -> Checked<()> {
        if arriving < limits.moment {
            return Ok(());
        }
        let step = limit_span(items, "moment");
        let d = Diagnostic::error(
            Code::E111,
            step.unwrap_or(header),
            format!(
                "this `{command}` starts with the tool pressing {} Nm, left by an earlier step, at or over its moment limit of {} Nm",
                sig(arriving),
                sig(limits.moment)
            ),
        )
        .label(if step.is_some() { "the step stops above this" } else { "the default 10 Nm moment limit" })
        .with_secondary(pressed_at, "the tool is left pressing with this")
        .help("press a smaller moment in the step that left it (or move away between them), or raise this step's `limit moment`");
        Err(self.error(d))
    }

    /// E112: a `limit force` above the always-on limit, which the runtime keeps.
    pub(super) fn limit_force_above_always_on(&mut self, force: f64, span: Span) {
        if force > DEFAULT_FORCE_LIMIT {
            self.diags.warn(
                Diagnostic::warning(
                    Code::E112,
                    span,
                    format!(
                        "`limit force {} N` is above the always-on protective limit of {} N",
                        Num(force),
                        Num(DEFAULT_FORCE_LIMIT)
                    ),
                )
                .label(format!("the step stops above {} N", Num(DEFAULT_FORCE_LIMIT)))
                .help(format!(
                    "a step's limit can lower the always-on {} N, never raise it: write at most `limit force {} N`",
                    Num(DEFAULT_FORCE_LIMIT),
                    Num(DEFAULT_FORCE_LIMIT)
                )),
            );
        }
    }
}

/// Whether a guard holds on force alone once the tool touches: an `and` with a time or a
/// distance keeps the approach pushing after the touch until that holds too (`force z >=
/// 8 N and time > 3 s`), so the force it ends at is not the guard's but anything up to the
/// limit.
pub(super) fn ends_at_its_force(g: &GuardSpec) -> bool {
    match g {
        GuardSpec::Force { .. } => true,
        GuardSpec::Any { of } => of.iter().all(ends_at_its_force),
        GuardSpec::All { of } => of
            .iter()
            .all(|x| matches!(x, GuardSpec::Force { .. } | GuardSpec::Moment { .. })),
        _ => false,
    }
}
