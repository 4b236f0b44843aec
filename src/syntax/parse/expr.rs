//! Values: names, strings, numbers, units, quantities, vectors, axes and guards.

use super::builder::Builder;
use super::Rule;
use crate::diag::{did_you_mean, Checked, Code, Diagnostic, Reported};
use crate::syntax::ast::*;
use crate::syntax::units;
use pest::iterators::Pair;

impl<'a> Builder<'a> {
    /// `name` or `word`: an identifier as written.
    pub(super) fn name(&self, p: Pair<'a, Rule>) -> Name {
        Spanned::new(p.as_str().to_string(), self.span(&p))
    }

    /// `frame_ref = _{ world_frame | name }`: the next child names a frame.
    pub(super) fn frame_ref(&self, c: &mut super::builder::Children<'a>) -> Checked<Name> {
        let p = c.choice("a frame name")?;
        match p.as_rule() {
            Rule::name | Rule::world_frame => Ok(self.name(p)),
            _ => Err(self.unexpected(&p, "a frame name")),
        }
    }

    /// `string = ${ "\"" ~ string_inner ~ ("\"" | err_unterminated_string) }`
    pub(super) fn string(&self, p: Pair<'a, Rule>) -> Checked<Spanned<String>> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let value = c.expect(Rule::string_inner)?.as_str().to_string();
        if c.optional(Rule::err_unterminated_string).is_some() {
            self.error(
                Diagnostic::error(Code::E012, span, "unterminated string")
                    .label("this string has no closing `\"`")
                    .help("strings end on the same line with `\"`"),
            );
        }
        c.finish()?;
        Ok(Spanned::new(value, span))
    }

    /// `number`: a finite value in range, or NaN once the problem is reported (later stages
    /// skip NaN silently).
    pub(super) fn number(&self, p: &Pair<'a, Rule>) -> f64 {
        let span = self.span(p);
        let text = p.as_str();
        let digits = text.trim_start_matches(['-', '+']);
        if digits.len() > 2 && digits[..2].eq_ignore_ascii_case("0x") {
            let help = match u64::from_str_radix(&digits[2..], 16) {
                Ok(v) if v <= 1_000_000_000_000 => format!("write it in decimal: `{v}`"),
                _ => "write it in decimal".to_string(),
            };
            self.error(
                Diagnostic::error(Code::E008, span, format!("`{text}` is a hexadecimal number"))
                    .label("numbers are written in decimal")
                    .help(help),
            );
            return f64::NAN;
        }
        if text.ends_with(['e', 'E', '+', '-']) {
            self.error(
                Diagnostic::error(Code::E008, span, format!("`{text}` has an exponent without digits"))
                    .label("the exponent's digits are missing")
                    .help("write the exponent in full, as in `1e3`, or leave the `e` out"),
            );
            return f64::NAN;
        }
        // The grammar's `number` is a sign and either a decimal (digits, `.`, an exponent
        // `e`/`E`) or `nan`/`inf`/`infinity` in any case: a letter other than the
        // exponent's says the latter, without a lowercase copy of every number.
        if text
            .bytes()
            .any(|b| b.is_ascii_alphabetic() && !matches!(b, b'e' | b'E'))
        {
            self.error(
                Diagnostic::error(Code::E008, span, format!("`{text}` is not a usable number"))
                    .label("not a finite number")
                    .help("every value a robot is commanded with must be a finite number"),
            );
            return f64::NAN;
        }
        // A mantissa with a non-zero digit that parses to 0 has underflowed.
        let mantissa = text.split(['e', 'E']).next().unwrap_or("");
        let underflow = |v: f64| v == 0.0 && mantissa.chars().any(|c| ('1'..='9').contains(&c));
        match text.parse::<f64>() {
            Ok(v) if v.is_finite() && !underflow(v) && v.abs() <= 1e12 => v,
            // Too small to tell from 0 (`1e-400`): the range's other end, said as such (a
            // tester read "between -1e12 and 1e12" as nonsense for it).
            Ok(v) if underflow(v) => {
                self.error(
                    Diagnostic::error(Code::E008, span, format!("number `{text}` is too small to represent"))
                        .label("it would round to 0")
                        .help("write 0, or a value of larger magnitude (in a smaller unit if need be)"),
                );
                f64::NAN
            }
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

    /// `count`: a whole number, 0 once an out-of-range count is reported.
    pub(super) fn count(&self, p: Pair<'a, Rule>) -> Spanned<u64> {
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

    /// `unit`: looked up in the unit table; an unknown unit is reported and kept without
    /// a definition.
    pub(super) fn unit(&self, p: Pair<'a, Rule>) -> Unit {
        let span = self.span(&p);
        let text = p.as_str().to_string();
        let def = units::lookup(&text);
        if def.is_none() {
            let d = Diagnostic::error(Code::E021, span, format!("unknown unit `{text}`")).label("not a unit");
            let suggestion = units::symbol_for(&text)
                .or_else(|| did_you_mean(&text, units::KNOWN_UNITS.iter().copied()).map(str::to_string));
            self.error(match suggestion {
                Some(s) => d.help(format!("did you mean `{s}`?")),
                None => d.help("units are written like `m`, `mm`, `deg`, `N`, `Nm`, `m/s`, `s`, `kg`"),
            });
        }
        Unit { text, def, span }
    }

    /// `quantity = ${ number ~ (hspace* ~ unit)? }`, in SI when the unit is known.
    pub(super) fn quantity(&self, p: Pair<'a, Rule>) -> Checked<Quantity> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let mut value = self.number(&c.expect(Rule::number)?);
        let unit = c.optional(Rule::unit).map(|u| self.unit(u));
        c.finish()?;
        if let Some(def) = unit.as_ref().and_then(|u| u.def) {
            value *= def.to_si;
        }
        Ok(Quantity { value, unit, span })
    }

    /// The quantity a clause such as `speed 0.1 m/s` holds.
    pub(super) fn quantity_of(&self, clause: Pair<'a, Rule>) -> Checked<Quantity> {
        self.quantity(self.only(clause, Rule::quantity)?)
    }

    /// `vector = ${ "(" ~ number ~ ("," ~ number)* ~ ")" ~ unit? }`, in SI when the unit is
    /// known. A `;` between components is reported and read as `,`.
    pub(super) fn vector(&self, p: Pair<'a, Rule>) -> Checked<Vector> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let mut values = Vec::new();
        while let Some(part) = c.next_of(&[Rule::number, Rule::err_semicolon_in_vector]) {
            if part.as_rule() == Rule::number {
                values.push(self.number(&part));
            } else {
                self.error(
                    Diagnostic::error(
                        Code::E005,
                        self.span(&part),
                        "vector components are separated by `,`, not `;`",
                    )
                    .label("`;` inside `( … )`")
                    .help("write `(0.55, 0, 0.40) m`"),
                );
            }
        }
        let unit = c.optional(Rule::unit).map(|u| self.unit(u));
        c.finish()?;
        if let Some(def) = unit.as_ref().and_then(|u| u.def) {
            for v in &mut values {
                *v *= def.to_si;
            }
        }
        Ok(Vector { values, unit, span })
    }

    /// The vector a clause such as `armature (0.1, 0.1) kg*m^2` holds.
    pub(super) fn vector_of(&self, clause: Pair<'a, Rule>) -> Checked<Vector> {
        self.vector(self.only(clause, Rule::vector)?)
    }

    /// `rpy = { "rpy" ~ vector }`
    pub(super) fn rpy(&self, p: Pair<'a, Rule>) -> Checked<Vector> {
        self.vector_of(p)
    }

    /// `axis`: `x`, `y` or `z`.
    pub(super) fn axis(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Axis>> {
        let span = self.span(&p);
        match axis_named(p.as_str()) {
            Some(axis) => Ok(Spanned::new(axis, span)),
            None => Err(self.misread(&p, "`x`, `y` or `z`")),
        }
    }

    /// `direction`: a sign and an axis, `+z`.
    pub(super) fn direction(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Direction>> {
        let text = p.as_str();
        let sign = match text.chars().next() {
            Some('+') => 1.0,
            Some('-') => -1.0,
            _ => return Err(self.misread(&p, "a sign and an axis")),
        };
        // The sign is one byte, so the axis letter starts at 1.
        match axis_named(&text[1..]) {
            Some(axis) => Ok(Spanned::new(Direction { axis, sign }, self.span(&p))),
            None => Err(self.misread(&p, "a sign and an axis")),
        }
    }

    /// `cmp`: `>=`, `>`, `<=` or `<`.
    pub(super) fn cmp(&self, p: Pair<'a, Rule>) -> Checked<Cmp> {
        match p.as_str() {
            ">=" => Ok(Cmp::Ge),
            ">" => Ok(Cmp::Gt),
            "<=" => Ok(Cmp::Le),
            "<" => Ok(Cmp::Lt),
            _ => Err(self.misread(&p, "`>=`, `>`, `<=` or `<`")),
        }
    }

    /// A token whose text its builder does not know (the grammar's token changed).
    fn misread(&self, p: &Pair<'a, Rule>, expected: &str) -> Reported {
        self.internal(
            self.span(p),
            format!("expected {expected} in `{:?}`, found `{}`", p.as_rule(), p.as_str()),
        )
    }

    /// `guard` (alternatives joined by `or`), `guard_and` (by `and`) or one condition; an
    /// `or` or `and` of a single part is that part.
    pub(super) fn guard(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Guard>> {
        let span = self.span(&p);
        let rule = p.as_rule();
        if !matches!(rule, Rule::guard | Rule::guard_and) {
            return self.condition(p);
        }
        let mut parts = p.into_inner().map(|g| self.guard(g)).collect::<Checked<Vec<_>>>()?;
        if parts.len() > 1 {
            let g = if rule == Rule::guard {
                Guard::Or(parts)
            } else {
                Guard::And(parts)
            };
            return Ok(Spanned::new(g, span));
        }
        parts.pop().ok_or_else(|| {
            self.internal(
                span,
                format!("expected a `guard_atom` inside `{rule:?}`, found nothing"),
            )
        })
    }

    /// `force_cond`, `moment_cond`, `distance_cond`, `time_cond`: one stop condition.
    fn condition(&self, p: Pair<'a, Rule>) -> Checked<Spanned<Guard>> {
        let span = self.span(&p);
        let mut c = self.children(p);
        let g = match c.rule() {
            rule @ (Rule::force_cond | Rule::moment_cond) => {
                let axis = c
                    .optional(Rule::axis)
                    .map(|a| self.axis(a))
                    .transpose()?
                    .map(|a| a.node);
                let cmp = self.cmp(c.expect(Rule::cmp)?)?;
                let value = self.quantity(c.expect(Rule::quantity)?)?;
                if rule == Rule::force_cond {
                    Guard::Force { axis, cmp, value }
                } else {
                    Guard::Moment { axis, cmp, value }
                }
            }
            rule @ (Rule::distance_cond | Rule::time_cond) => {
                let cmp = self.cmp(c.expect(Rule::cmp)?)?;
                let value = self.quantity(c.expect(Rule::quantity)?)?;
                if rule == Rule::distance_cond {
                    Guard::Distance { cmp, value }
                } else {
                    Guard::Time { cmp, value }
                }
            }
            _ => return Err(c.unexpected("a `guard_atom`")),
        };
        c.finish()?;
        Ok(Spanned::new(g, span))
    }
}

fn axis_named(letter: &str) -> Option<Axis> {
    match letter {
        "x" => Some(Axis::X),
        "y" => Some(Axis::Y),
        "z" => Some(Axis::Z),
        _ => None,
    }
}
