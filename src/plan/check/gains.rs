//! The `gains { … }` and `limit …` clauses of hybrid steps (and `set gains`): each entry at
//! most once, each value in its unit and range. Split from `hybrid`.

use super::{suggest, Checker};
use crate::diag::{Checked, Code, Diagnostic, Reported, Span};
use crate::plan::step::*;
use crate::syntax::ast::*;
use crate::syntax::units::Dimension;

/// Largest accepted force-loop integral gain, Hz (s⁻¹).
const MAX_FORCE_INTEGRAL: f64 = 1000.0;

/// A `gains { … }` list's entries, each at most once.
#[derive(Default)]
struct GainClauses<'a> {
    stiffness: Option<Spanned<&'a GainItem>>,
    damping: Option<Spanned<&'a GainItem>>,
    inertia: Option<Spanned<&'a GainItem>>,
    force_integral: Option<Spanned<&'a GainItem>>,
    force_damping: Option<Spanned<&'a GainItem>>,
    force_loop: Option<Spanned<&'a GainItem>>,
    /// Proof that an unknown gain was named.
    unknown: Option<Reported>,
}

const GAINS: [&str; 6] = [
    "stiffness",
    "damping",
    "inertia",
    "force_integral",
    "force_damping",
    "force_loop",
];
const LIMITS: [&str; 4] = ["force", "moment", "tilt", "deviation"];

impl Checker<'_> {
    fn gain_clauses<'c>(&mut self, items: &'c [GainItem]) -> GainClauses<'c> {
        let mut g = GainClauses::default();
        for item in items {
            let slot = match item.name.node.as_str() {
                "stiffness" => &mut g.stiffness,
                "damping" => &mut g.damping,
                "inertia" => &mut g.inertia,
                "force_integral" => &mut g.force_integral,
                "force_damping" => &mut g.force_damping,
                "force_loop" => &mut g.force_loop,
                other => {
                    let d = Diagnostic::error(Code::E042, item.name.span, format!("unknown gain `{other}`"))
                        .label("not a gain");
                    let d = suggest(d, other, GAINS, format!("gains: {}", GAINS.join(", ")));
                    g.unknown = Some(self.error(d));
                    continue;
                }
            };
            self.once(slot, &item.name.node, item, item.span);
        }
        g
    }

    /// `gains { stiffness …; force_loop … }`: only the named gains change.
    pub(super) fn gains_override(&mut self, items: &[GainItem]) -> Checked<GainsOverride> {
        use Dimension::*;
        let g = self.gain_clauses(items);
        let stiffness = g
            .stiffness
            .map(|i| self.gain6(i.node, LinearStiffness, AngularStiffness));
        let damping = g.damping.map(|i| self.gain6(i.node, LinearDamping, AngularDamping));
        let inertia = g.inertia.map(|i| self.inertia(i.node));
        let force_damping = g
            .force_damping
            .map(|i| self.gain6(i.node, LinearDamping, AngularDamping));
        let force_integral = g.force_integral.map(|i| self.force_integral(i.node));
        let force_loop = g.force_loop.map(|i| self.force_loop(i.node));
        g.unknown.map_or(Ok(()), Err)?;
        Ok(GainsOverride {
            stiffness: stiffness.transpose()?,
            damping: damping.transpose()?,
            inertia: inertia.transpose()?,
            force_integral: force_integral.transpose()?,
            force_damping: force_damping.transpose()?,
            force_loop: force_loop.transpose()?,
        })
    }

    /// `inertia …`: the impedance's `M`, which the motion loop divides by (eq. 10, line 5),
    /// so every component must be positive.
    fn inertia(&mut self, item: &GainItem) -> Checked<[f64; 6]> {
        let m = self.gain6(item, Dimension::Mass, Dimension::Inertia)?;
        if let Some(axis) = m.iter().position(|v| *v <= 0.0) {
            let names = ["x", "y", "z", "rx", "ry", "rz"];
            return Err(self.error(
                Diagnostic::error(
                    Code::E037,
                    item.span,
                    format!("the inertia of axis {} is zero", names[axis]),
                )
                .label("every component must be positive")
                .help("the motion loop divides by the inertia: give each axis a positive mass or inertia"),
            ));
        }
        Ok(m)
    }

    /// A 6-vector gain from `(x, y, z) unit, (rx, ry, rz) unit` or `a unit, b unit`.
    fn gain6(&mut self, item: &GainItem, lin: Dimension, ang: Dimension) -> Checked<[f64; 6]> {
        let [translation, rotation] = item.values.as_slice() else {
            let (n, l, a) = (&item.name.node, unit_of(lin), unit_of(ang));
            return Err(self.error(
                Diagnostic::error(
                    Code::E028,
                    item.span,
                    format!("`{n}` needs a translational and a rotational value"),
                )
                .label("expected two values")
                .help(format!(
                    "write `{n} (3000, 3000, 3000) {l}, (300, 300, 300) {a}` or `{n} 3000 {l}, 300 {a}`"
                )),
            ));
        };
        let t = self.gain3(translation, lin);
        let r = self.gain3(rotation, ang);
        let (t, r) = (t?, r?);
        Ok([t[0], t[1], t[2], r[0], r[1], r[2]])
    }

    /// Three gains of one kind: `(x, y, z) unit`, or one value for all three.
    fn gain3(&mut self, v: &GainValue, dim: Dimension) -> Checked<[f64; 3]> {
        let three = match v {
            GainValue::Vector(vec) => self.vec3(vec, dim, "a gain")?,
            GainValue::Quantity(q) => [self.non_negative(q, dim, "a gain")?; 3],
            GainValue::Word(w) => {
                return Err(self.error(
                    Diagnostic::error(Code::E001, w.span, format!("expected a value, found `{}`", w.node))
                        .label("not a number"),
                ))
            }
        };
        if three.iter().any(|x| *x < 0.0) {
            return Err(self
                .error(Diagnostic::error(Code::E037, v.span(), "gains must not be negative").label("negative gain")));
        }
        Ok(three)
    }

    /// `force_integral 2 Hz`: the force loop's integral gain `K_fm`, s⁻¹ (written `Hz`).
    /// A plain number is refused: it would be read per tick or per second, 1000× apart.
    fn force_integral(&mut self, item: &GainItem) -> Checked<f64> {
        match item.values.as_slice() {
            [GainValue::Quantity(q)] if q.unit.is_some() => {
                let v = self.non_negative(q, Dimension::Frequency, "the force integral gain")?;
                if v > MAX_FORCE_INTEGRAL {
                    return Err(self.error(
                        Diagnostic::error(
                            Code::E037,
                            q.span,
                            format!("the force integral gain {v} Hz is out of range"),
                        )
                        .label(format!("expected 0 to {MAX_FORCE_INTEGRAL} Hz"))
                        .help("a few Hz is typical: the integral then corrects a force error within a second"),
                    ));
                }
                Ok(v)
            }
            [GainValue::Quantity(q)] => Err(self.error(
                Diagnostic::error(
                    Code::E028,
                    q.span,
                    "`force_integral` is a rate per second and needs its unit",
                )
                .label("no unit")
                .help(format!(
                    "write `force_integral {} Hz` (s⁻¹); a per-tick gain k at 1 kHz is 1000·k Hz",
                    q.value * 1000.0
                )),
            )),
            _ => Err(self.error(
                Diagnostic::error(Code::E028, item.span, "`force_integral` takes one value in Hz")
                    .label("expected one value")
                    .help("write `force_integral 2 Hz`"),
            )),
        }
    }

    fn force_loop(&mut self, item: &GainItem) -> Checked<ForceLoop> {
        match item.values.as_slice() {
            [GainValue::Word(w)] if w.node == "damped" => Ok(ForceLoop::Damped),
            [GainValue::Word(w)] if w.node == "literal" => Ok(ForceLoop::Literal),
            _ => Err(self.error(
                Diagnostic::error(Code::E042, item.span, "`force_loop` is `damped` or `literal`")
                    .label("expected `damped` or `literal`")
                    .help(
                        "`literal` is the patent's integral-only loop; `damped` adds velocity damping on the force axes",
                    ),
            )),
        }
    }

    /// `limit force 40 N, tilt 5 deg`: supervision limits over the defaults.
    pub(super) fn limits(&mut self, items: &[LimitItem]) -> Checked<Limits> {
        let mut limits = Limits::default();
        let mut checked = Ok(());
        // Each quantity is limited once: two values for one limit contradict each other
        // (which would the run stop at?).
        let mut seen: Vec<(&str, Span)> = Vec::new();
        for l in items {
            if let Some((_, first)) = seen.iter().find(|(n, _)| *n == l.name.node.as_str()) {
                let name = &l.name.node;
                let d = Diagnostic::error(
                    Code::E051,
                    l.name.span.to(l.value.span),
                    format!("`{name}` is limited twice in one `limit` clause"),
                )
                .label(format!("`{}` here", self.source.slice(l.name.span.to(l.value.span))))
                .with_secondary(*first, format!("and `{}` here", self.source.slice(*first)))
                .help(format!("give one `{name}` limit: the run stops at one value"));
                checked = Err(self.error(d));
                continue;
            }
            seen.push((l.name.node.as_str(), l.name.span.to(l.value.span)));
            let (field, dim): (fn(&mut Limits) -> &mut f64, Dimension) = match l.name.node.as_str() {
                "force" => (|l| &mut l.force, Dimension::Force),
                "moment" => (|l| &mut l.moment, Dimension::Moment),
                "tilt" => (|l| &mut l.tilt, Dimension::Angle),
                "deviation" => (|l| &mut l.deviation, Dimension::Length),
                other => {
                    let d = Diagnostic::error(Code::E042, l.name.span, format!("unknown limit `{other}`"))
                        .label("not a supervised quantity");
                    let d = suggest(d, other, LIMITS, format!("limits: {}", LIMITS.join(", ")));
                    checked = Err(self.error(d));
                    continue;
                }
            };
            match self.positive(&l.value, dim, "a limit") {
                Ok(v) => {
                    if l.name.node == "force" {
                        self.limit_force_above_always_on(v, l.name.span.to(l.value.span));
                    }
                    *field(&mut limits) = v
                }
                Err(proof) => checked = Err(proof),
            }
        }
        checked.map(|()| limits)
    }
}

fn unit_of(d: Dimension) -> &'static str {
    match d {
        Dimension::LinearStiffness => "N/m",
        Dimension::AngularStiffness => "Nm/rad",
        Dimension::LinearDamping => "Ns/m",
        Dimension::AngularDamping => "Nms/rad",
        Dimension::Mass => "kg",
        Dimension::Inertia => "kg*m^2",
        _ => "",
    }
}
