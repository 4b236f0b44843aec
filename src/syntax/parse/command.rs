//! Statements and commands: move, contact, wipe, follow edge, retreat, set, repeat, expect.

use super::builder::Builder;
use super::recovery::{Block, CONTACT_CLAUSES, HYBRID_CLAUSES};
use super::Rule;
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::syntax::ast::*;
use pest::iterators::Pair;

impl<'a> Builder<'a> {
    /// `item = { SOI ~ statement }`: what the recovery loop parses.
    pub(super) fn item(&self, p: Pair<'a, Rule>) -> Checked<Item> {
        if p.as_rule() != Rule::item {
            return Err(self.unexpected(&p, "an `item`"));
        }
        self.statement(self.only_choice(p, "a `statement`")?)
    }

    /// `statement`: a declaration or a command. An error rule is reported and gives no item.
    pub(super) fn statement(&self, p: Pair<'a, Rule>) -> Checked<Item> {
        let span = self.span(&p);
        let kind = match p.as_rule() {
            Rule::task_decl => ItemKind::Task(self.string(self.only(p, Rule::string)?)?),
            Rule::robot_decl => ItemKind::Robot(self.robot(p)?),
            Rule::tool_decl => ItemKind::Tool(self.tool(p)?),
            Rule::frame_decl => ItemKind::Frame(self.frame(p)?),
            Rule::feature_frame_decl => ItemKind::FeatureFrame(self.feature_frame(p)?),
            Rule::workpiece_decl => ItemKind::Workpiece(self.workpiece(p)?),
            Rule::friction_decl => ItemKind::Friction(self.friction_value(self.only_choice(p, "a `friction_value`")?)?),
            Rule::pose_decl => ItemKind::Pose(self.pose_decl(p)?),
            Rule::start_decl => ItemKind::Start(self.start_decl(p)?),
            Rule::move_cmd => ItemKind::Move(self.move_cmd(p)?),
            Rule::contact_cmd => ItemKind::Contact(self.contact(p)?),
            Rule::wipe_cmd => ItemKind::Wipe(self.hybrid(p, "wipe")?),
            Rule::follow_cmd => ItemKind::FollowEdge(self.hybrid(p, "follow edge")?),
            Rule::hold_cmd => ItemKind::Hold(self.hybrid(p, "hold")?),
            Rule::retreat_cmd => ItemKind::Retreat(self.retreat(p)?),
            Rule::wait_cmd => ItemKind::Wait(self.quantity_of(p)?),
            Rule::set_cmd => {
                ItemKind::Set(self.set_cmd(self.only_choice(p, "a `set_policy`, `set_gains` or `set_friction`")?)?)
            }
            Rule::zero_cmd => {
                self.children(p).finish()?;
                ItemKind::ZeroSensor
            }
            Rule::repeat_cmd => self.repeat(p)?,
            Rule::expect_cmd => ItemKind::Expect(self.list(p, Rule::expectation, Self::expectation)?),
            Rule::err_stray_brace => return Err(self.stray_brace(span)),
            Rule::err_unknown_statement => return Err(self.unknown_statement(p)),
            _ => return Err(self.unexpected(&p, "a `statement`")),
        };
        Ok(Item { kind, span })
    }

    /// `move_cmd = { "move" ~ linear? ~ "to" ~ target ~ (speed_clause | accel_clause)* }`
    fn move_cmd(&self, p: Pair<'a, Rule>) -> Checked<MoveCmd> {
        let mut c = self.children(p);
        let linear = c.optional(Rule::linear).is_some();
        let target = self.target(c.choice("a `target`")?)?;
        let (mut speed, mut accel) = (None, None);
        let mut seen = Seen::default();
        for clause in c.rest() {
            match clause.as_rule() {
                Rule::speed_clause => {
                    seen.once(self, "speed", self.span(&clause))?;
                    speed = Some(self.quantity_of(clause)?);
                }
                Rule::accel_clause => {
                    seen.once(self, "accel", self.span(&clause))?;
                    accel = Some(self.quantity_of(clause)?);
                }
                _ => return Err(self.unexpected(&clause, "a `speed_clause` or `accel_clause`")),
            }
        }
        Ok(MoveCmd {
            linear,
            target,
            speed,
            accel,
        })
    }

    /// `contact_cmd = { "contact" ~ "in" ~ name ~ "{" ~ (contact_clause ~ clause_sep)* ~ block_close }`
    fn contact(&self, p: Pair<'a, Rule>) -> Checked<ContactCmd> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let frame = self.frame_ref(&mut c)?;
        let block = Block {
            name: "contact",
            span,
            clauses: CONTACT_CLAUSES,
        };
        let clauses = self.block_clauses(c.rest(), &block, Self::contact_clause)?;
        Ok(ContactCmd { frame, clauses })
    }

    /// `contact_clause`: `approach`, `until`, `within`, `limit`.
    fn contact_clause(&self, p: Pair<'a, Rule>) -> Checked<ContactClause> {
        Ok(match p.as_rule() {
            Rule::approach_clause => self.approach(p)?,
            Rule::until_clause => self.until(p)?,
            Rule::within_clause => ContactClause::Within(self.quantity_of(p)?),
            Rule::limit_clause => ContactClause::Limit(self.limits(p)?),
            _ => return Err(self.unexpected(&p, "a `contact_clause`")),
        })
    }

    /// `approach_clause = { "approach" ~ direction ~ speed_clause? }`
    fn approach(&self, p: Pair<'a, Rule>) -> Checked<ContactClause> {
        let mut c = self.children(p);
        let direction = self.direction(c.expect(Rule::direction)?)?;
        let speed = c
            .optional(Rule::speed_clause)
            .map(|s| self.quantity_of(s))
            .transpose()?;
        c.finish()?;
        Ok(ContactClause::Approach { direction, speed })
    }

    /// `until_clause = { "until" ~ guard ~ within_clause? }`
    fn until(&self, p: Pair<'a, Rule>) -> Checked<ContactClause> {
        let mut c = self.children(p);
        let guard = self.guard(c.expect(Rule::guard)?)?;
        let within = c
            .optional(Rule::within_clause)
            .map(|w| self.quantity_of(w))
            .transpose()?;
        c.finish()?;
        Ok(ContactClause::Until { guard, within })
    }

    /// `limit_clause = { "limit" ~ limit_item ~ ("," ~ limit_item)* }`
    fn limits(&self, p: Pair<'a, Rule>) -> Checked<Vec<LimitItem>> {
        self.list(p, Rule::limit_item, Self::limit_item)
    }

    /// `limit_item = { word ~ quantity }`
    fn limit_item(&self, p: Pair<'a, Rule>) -> Checked<LimitItem> {
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::word)?);
        let value = self.quantity(c.expect(Rule::quantity)?)?;
        c.finish()?;
        Ok(LimitItem { name, value })
    }

    /// `wipe_cmd` and `follow_cmd`: a frame and a block of hybrid clauses; `block` names it.
    fn hybrid(&self, p: Pair<'a, Rule>, block: &'static str) -> Checked<HybridCmd> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let mut turn = None;
        let (frame, on) = match c.optional(Rule::on_surface) {
            Some(o) => {
                let text = o.as_str().trim_start_matches("on").trim().to_string();
                let inner = self.only_choice(o, "a face or a frame on one")?;
                let at = self.span(&inner);
                let on = match inner.as_rule() {
                    Rule::feature_ref => OnSurface::Feature(self.feature_ref(inner)?),
                    _ => OnSurface::Frame(self.name(inner)),
                };
                (Spanned::new(text, at), Some(on))
            }
            None => match c.optional(Rule::edge_feature) {
                // `follow edge housing.edge(3) rpy (…) deg`: the step's frame is named by
                // the text, as a `wipe on` one is.
                Some(e) => {
                    let at = self.span(&e);
                    let text = e.as_str().trim().to_string();
                    let mut ec = self.children(e);
                    let feature = self.feature_ref(ec.expect(Rule::feature_ref)?)?;
                    turn = ec.optional(Rule::rpy).map(|r| self.rpy(r)).transpose()?;
                    ec.finish()?;
                    (Spanned::new(text, at), Some(OnSurface::Feature(feature)))
                }
                None => (self.frame_ref(&mut c)?, None),
            },
        };
        let block = Block {
            name: block,
            span,
            clauses: HYBRID_CLAUSES,
        };
        let clauses = self.block_clauses(c.rest(), &block, Self::hybrid_clause)?;
        Ok(HybridCmd {
            frame,
            on,
            turn,
            clauses,
        })
    }

    /// `hybrid_clause`: what a wipe or an edge following controls and how.
    fn hybrid_clause(&self, p: Pair<'a, Rule>) -> Checked<HybridClause> {
        Ok(match p.as_rule() {
            Rule::force_clause => HybridClause::Force(self.list(p, Rule::axis_value, Self::axis_value)?),
            Rule::moment_clause => HybridClause::Moment(self.list(p, Rule::axis_value, Self::axis_value)?),
            Rule::path_clause => HybridClause::Path(self.path(self.only_choice(p, "a `path_spec`")?)?),
            Rule::edge_clause => {
                HybridClause::Edge(self.edge(self.only_choice(p, "an `edge_segment` or `edge_polyline`")?)?)
            }
            Rule::orientation_clause => HybridClause::Orientation(self.rpy(self.only(p, Rule::rpy)?)?),
            Rule::speed_clause => HybridClause::Speed(self.quantity_of(p)?),
            Rule::accel_clause => HybridClause::Accel(self.quantity_of(p)?),
            Rule::policy_clause => HybridClause::Policy(self.name(self.only(p, Rule::word)?)),
            Rule::gains_clause => HybridClause::Gains(self.gains(self.only(p, Rule::gains_block)?)?),
            Rule::limit_clause => HybridClause::Limit(self.limits(p)?),
            Rule::ramp_clause => HybridClause::Ramp(self.quantity_of(p)?),
            Rule::settle_clause => HybridClause::Settle(self.quantity_of(p)?),
            Rule::for_clause => HybridClause::For(self.quantity_of(p)?),
            Rule::lead_clause => {
                let mut c = self.children(p);
                let end = match c.expect(Rule::lead_end)?.as_str() {
                    "out" => LeadEnd::Out,
                    _ => LeadEnd::In,
                };
                let distance = self.quantity(c.expect(Rule::quantity)?)?;
                c.finish()?;
                HybridClause::Lead { end, distance }
            }
            Rule::trim_clause => HybridClause::Trim(self.quantity_of(p)?),
            Rule::contact_lost_clause => {
                HybridClause::OnContactLost(self.contact_lost(self.only_choice(p, "a `contact_lost_action`")?)?)
            }
            _ => return Err(self.unexpected(&p, "a `hybrid_clause`")),
        })
    }

    /// `axis_value = { axis ~ quantity }`
    fn axis_value(&self, p: Pair<'a, Rule>) -> Checked<AxisValue> {
        let mut c = self.children(p);
        let axis = self.axis(c.expect(Rule::axis)?)?;
        let value = self.quantity(c.expect(Rule::quantity)?)?;
        c.finish()?;
        Ok(AxisValue { axis, value })
    }

    /// `path_spec`: line, zigzag, spiral, raster.
    fn path(&self, p: Pair<'a, Rule>) -> Checked<PathSpec> {
        let mut c = self.children(p);
        let path = match c.rule() {
            Rule::path_line => PathSpec::Line {
                to: self.vector(c.expect(Rule::vector)?)?,
            },
            Rule::path_zigzag => PathSpec::Zigzag {
                to: self.vector(c.expect(Rule::vector)?)?,
                width: self.quantity(c.expect(Rule::quantity)?)?,
                pitch: self.quantity(c.expect(Rule::quantity)?)?,
            },
            Rule::path_spiral => PathSpec::Spiral {
                radius: self.quantity(c.expect(Rule::quantity)?)?,
                pitch: self.quantity(c.expect(Rule::quantity)?)?,
            },
            Rule::path_raster => PathSpec::Raster {
                size: self.vector(c.expect(Rule::vector)?)?,
                pitch: self.quantity(c.expect(Rule::quantity)?)?,
                angle: c.optional(Rule::quantity).map(|a| self.quantity(a)).transpose()?,
            },
            _ => return Err(c.unexpected("a `path_spec`")),
        };
        c.finish()?;
        Ok(path)
    }

    /// `edge_segment` (`from A to B`) or `edge_polyline` (`through A, B, …`): the points.
    fn edge(&self, p: Pair<'a, Rule>) -> Checked<Vec<Vector>> {
        match p.as_rule() {
            Rule::edge_segment | Rule::edge_polyline => self.list(p, Rule::vector, Self::vector),
            _ => Err(self.unexpected(&p, "an `edge_segment` or `edge_polyline`")),
        }
    }

    /// `contact_lost_action`: `retry N`, `abort`, `skip`.
    fn contact_lost(&self, p: Pair<'a, Rule>) -> Checked<ContactLost> {
        match p.as_rule() {
            Rule::lost_retry => Ok(ContactLost::Retry(self.count(self.only(p, Rule::count)?).node)),
            Rule::lost_abort => Ok(ContactLost::Abort),
            Rule::lost_skip => Ok(ContactLost::Skip),
            _ => Err(self.unexpected(&p, "a `contact_lost_action`")),
        }
    }

    /// `gains_block = { "{" ~ (gain_item ~ clause_sep)* ~ "}" }`
    fn gains(&self, block: Pair<'a, Rule>) -> Checked<Vec<GainItem>> {
        self.list(block, Rule::gain_item, Self::gain_item)
    }

    /// `gain_item = { word ~ gain_value ~ ("," ~ gain_value)? }`
    fn gain_item(&self, p: Pair<'a, Rule>) -> Checked<GainItem> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let name = self.name(c.expect(Rule::word)?);
        let values = c.rest().map(|v| self.gain_value(v)).collect::<Checked<_>>()?;
        Ok(GainItem { name, values, span })
    }

    /// `gain_value`: a vector, a quantity or a word.
    fn gain_value(&self, p: Pair<'a, Rule>) -> Checked<GainValue> {
        Ok(match p.as_rule() {
            Rule::vector => GainValue::Vector(self.vector(p)?),
            Rule::quantity => GainValue::Quantity(self.quantity(p)?),
            Rule::word => GainValue::Word(self.name(p)),
            _ => return Err(self.unexpected(&p, "a `gain_value`")),
        })
    }

    /// `retreat_cmd = { "retreat" ~ quantity ~ (speed_clause | retreat_along)* }`
    fn retreat(&self, p: Pair<'a, Rule>) -> Checked<RetreatCmd> {
        let mut c = self.children(p);
        let distance = self.quantity(c.expect(Rule::quantity)?)?;
        let (mut speed, mut along) = (None, None);
        let mut seen = Seen::default();
        for clause in c.rest() {
            match clause.as_rule() {
                Rule::speed_clause => {
                    seen.once(self, "speed", self.span(&clause))?;
                    speed = Some(self.quantity_of(clause)?);
                }
                Rule::retreat_along => {
                    seen.once(self, "along", self.span(&clause))?;
                    along = Some(self.retreat_along(clause)?);
                }
                _ => return Err(self.unexpected(&clause, "a `speed_clause` or `retreat_along`")),
            }
        }
        Ok(RetreatCmd { distance, speed, along })
    }

    /// `retreat_along = { "along" ~ direction ~ "in" ~ name }`
    fn retreat_along(&self, p: Pair<'a, Rule>) -> Checked<(Spanned<Direction>, Name)> {
        let mut c = self.children(p);
        let direction = self.direction(c.expect(Rule::direction)?)?;
        let frame = self.frame_ref(&mut c)?;
        c.finish()?;
        Ok((direction, frame))
    }

    /// `set_cmd`: `set policy …`, `set gains { … }`, `set friction …`.
    fn set_cmd(&self, p: Pair<'a, Rule>) -> Checked<SetCmd> {
        Ok(match p.as_rule() {
            Rule::set_policy => SetCmd::Policy(self.name(self.only(p, Rule::word)?)),
            Rule::set_gains => SetCmd::Gains(self.gains(self.only(p, Rule::gains_block)?)?),
            Rule::set_friction => SetCmd::Friction(self.friction_value(self.only_choice(p, "a `friction_value`")?)?),
            _ => return Err(self.unexpected(&p, "a `set_policy`, `set_gains` or `set_friction`")),
        })
    }

    /// `repeat_cmd = { "repeat" ~ count ~ "{" ~ statement* ~ repeat_close }`. A statement of
    /// the body that fails is reported and left out; the others are still built, so their
    /// mistakes are reported too.
    fn repeat(&self, p: Pair<'a, Rule>) -> Checked<ItemKind> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let count = self.count(c.expect(Rule::count)?);
        let mut body = Vec::new();
        for s in c.rest() {
            if s.as_rule() == Rule::err_missing_brace_eoi {
                self.missing_brace(span, self.span(&s), "repeat");
            } else if let Ok(item) = self.statement(s) {
                body.push(item);
            }
        }
        Ok(ItemKind::Repeat { count, body })
    }

    /// `expectation = { word ~ word ~ cmp ~ quantity }`: `expect rms force_error < 1 N`.
    fn expectation(&self, p: Pair<'a, Rule>) -> Checked<Expectation> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let statistic = self.name(c.expect(Rule::word)?);
        let metric = self.name(c.expect(Rule::word)?);
        let cmp = self.cmp(c.expect(Rule::cmp)?)?;
        let value = self.quantity(c.expect(Rule::quantity)?)?;
        c.finish()?;
        Ok(Expectation {
            statistic,
            metric,
            cmp,
            value,
            span,
        })
    }
}

/// The clauses of a one-line command seen so far: one given twice is E035, never the later
/// value winning quietly (`move … speed 0.1 m/s speed 5 m/s`).
#[derive(Default)]
struct Seen(Vec<(&'static str, Span)>);

impl Seen {
    fn once(&mut self, b: &Builder<'_>, key: &'static str, span: Span) -> Checked<()> {
        if let Some((_, first)) = self.0.iter().find(|(k, _)| *k == key) {
            return Err(b.error(
                Diagnostic::error(Code::E035, span, format!("`{key}` is given twice"))
                    .label("second time")
                    .with_secondary(*first, "first given here")
                    .help("keep one of them"),
            ));
        }
        self.0.push((key, span));
        Ok(())
    }
}
