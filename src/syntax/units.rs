//! Units: every number in a script carries one, and the parser turns it into SI.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Physical dimension of a quantity, as the checker expects it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dimension {
    Length,
    Angle,
    Force,
    Moment,
    LinearSpeed,
    AngularSpeed,
    LinearAccel,
    AngularAccel,
    Time,
    Mass,
    LinearStiffness,
    AngularStiffness,
    LinearDamping,
    AngularDamping,
    Inertia,
    Frequency,
}

impl Dimension {
    /// How a user would call it, for messages ("expected a force unit").
    pub fn noun(self) -> &'static str {
        use Dimension::*;
        match self {
            Length => "length",
            Angle => "angle",
            Force => "force",
            Moment => "moment",
            LinearSpeed => "linear speed",
            AngularSpeed => "angular speed",
            LinearAccel => "linear acceleration",
            AngularAccel => "angular acceleration",
            Time => "time",
            Mass => "mass",
            LinearStiffness => "linear stiffness",
            AngularStiffness => "angular stiffness",
            LinearDamping => "linear damping",
            AngularDamping => "angular damping",
            Inertia => "rotational inertia",
            Frequency => "frequency",
        }
    }

    /// The noun with its indefinite article: "an angular speed", "a length".
    pub fn a_noun(self) -> String {
        let noun = self.noun();
        let article = if noun.starts_with(['a', 'e', 'i', 'o', 'u']) {
            "an"
        } else {
            "a"
        };
        format!("{article} {noun}")
    }

    /// Example units for `help:` lines.
    pub fn examples(self) -> &'static str {
        use Dimension::*;
        match self {
            Length => "`m` or `mm`",
            Angle => "`deg` or `rad`",
            Force => "`N`",
            Moment => "`Nm`",
            LinearSpeed => "`m/s` or `mm/s`",
            AngularSpeed => "`deg/s` or `rad/s`",
            LinearAccel => "`m/s^2`",
            AngularAccel => "`deg/s^2` or `rad/s^2`",
            Time => "`s` or `ms`",
            Mass => "`kg` or `g`",
            LinearStiffness => "`N/m` or `N/mm`",
            AngularStiffness => "`Nm/rad`",
            LinearDamping => "`Ns/m`",
            AngularDamping => "`Nms/rad`",
            Inertia => "`kg*m^2`",
            Frequency => "`Hz`",
        }
    }
}

/// A unit the language knows: its dimension and the factor to SI.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDef {
    pub dimension: Dimension,
    pub to_si: f64,
}

const DEG: f64 = PI / 180.0;

/// The unit table. Spellings with `*`, `·` or nothing between factors are all accepted.
pub fn lookup(text: &str) -> Option<UnitDef> {
    use Dimension::*;
    // Nearly every unit is written plainly: only a spelling with `*`, `·` or `µ` is
    // rewritten (two allocations per quantity were a tenth of building the AST).
    let canonical: std::borrow::Cow<str> = if text.contains(['*', '·', 'µ']) {
        let c: String = text.chars().filter(|c| *c != '*' && *c != '·').collect();
        c.replace('µ', "u").into()
    } else {
        text.into()
    };
    let (dimension, to_si) = match canonical.as_ref() {
        "m" => (Length, 1.0),
        "cm" => (Length, 1e-2),
        "mm" => (Length, 1e-3),
        "um" => (Length, 1e-6),
        "deg" => (Angle, DEG),
        "rad" => (Angle, 1.0),
        "N" => (Force, 1.0),
        "kN" => (Force, 1e3),
        "Nm" => (Moment, 1.0),
        "Nmm" => (Moment, 1e-3),
        "m/s" => (LinearSpeed, 1.0),
        "cm/s" => (LinearSpeed, 1e-2),
        "mm/s" => (LinearSpeed, 1e-3),
        "deg/s" => (AngularSpeed, DEG),
        "rad/s" => (AngularSpeed, 1.0),
        "m/s^2" | "m/s2" => (LinearAccel, 1.0),
        "mm/s^2" | "mm/s2" => (LinearAccel, 1e-3),
        "deg/s^2" | "deg/s2" => (AngularAccel, DEG),
        "rad/s^2" | "rad/s2" => (AngularAccel, 1.0),
        "s" => (Time, 1.0),
        "ms" => (Time, 1e-3),
        "min" => (Time, 60.0),
        "kg" => (Mass, 1.0),
        "g" => (Mass, 1e-3),
        "N/m" => (LinearStiffness, 1.0),
        "N/mm" => (LinearStiffness, 1e3),
        "kN/m" => (LinearStiffness, 1e3),
        "Nm/rad" => (AngularStiffness, 1.0),
        "Nm/deg" => (AngularStiffness, 1.0 / DEG),
        "Ns/m" => (LinearDamping, 1.0),
        "Ns/mm" => (LinearDamping, 1e3),
        "Nms/rad" => (AngularDamping, 1.0),
        "kgm^2" | "kgm2" => (Inertia, 1.0),
        "Hz" => (Frequency, 1.0),
        _ => return None,
    };
    Some(UnitDef { dimension, to_si })
}

/// The symbol for a unit written as a word or an abbreviation the language does not take
/// (`sec`, `degrees`, `mm/sec`, `newton`), factor by factor: edit distance alone would
/// offer `m` for `sec`. `None` when some factor has no such name or the result is no unit.
pub fn symbol_for(text: &str) -> Option<String> {
    let mut changed = false;
    let atoms: Option<Vec<&str>> = text
        .split('/')
        .map(|atom| {
            let symbol = match atom.to_ascii_lowercase().as_str() {
                "sec" | "secs" | "second" | "seconds" => "s",
                "msec" | "msecs" | "millisecond" | "milliseconds" => "ms",
                "mins" | "minute" | "minutes" => "min",
                "degree" | "degrees" | "degs" => "deg",
                "radian" | "radians" | "rads" => "rad",
                "meter" | "meters" | "metre" | "metres" => "m",
                "millimeter" | "millimeters" | "millimetre" | "millimetres" => "mm",
                "newton" | "newtons" => "N",
                "kilogram" | "kilograms" | "kgs" => "kg",
                "gram" | "grams" => "g",
                "hz" | "hertz" => "Hz",
                _ => return Some(atom),
            };
            changed = true;
            Some(symbol)
        })
        .collect();
    let symbol = atoms?.join("/");
    (changed && lookup(&symbol).is_some()).then_some(symbol)
}

/// Spellings a user may have meant, for "did you mean" on unknown units.
pub const KNOWN_UNITS: &[&str] = &[
    "m", "cm", "mm", "um", "deg", "rad", "N", "kN", "Nm", "Nmm", "m/s", "mm/s", "deg/s", "rad/s", "m/s^2", "mm/s^2",
    "deg/s^2", "rad/s^2", "s", "ms", "min", "kg", "g", "N/m", "N/mm", "Nm/rad", "Ns/m", "Nms/rad", "kg*m^2", "Hz",
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_for_units_are_given_their_symbol() {
        assert_eq!(symbol_for("sec").as_deref(), Some("s"));
        assert_eq!(symbol_for("mm/sec").as_deref(), Some("mm/s"));
        assert_eq!(symbol_for("Degrees").as_deref(), Some("deg"));
        assert_eq!(symbol_for("newtons").as_deref(), Some("N"));
        assert_eq!(symbol_for("foo"), None);
        assert_eq!(symbol_for("sec/foo"), None);
        assert_eq!(symbol_for("mm"), None, "already a unit: nothing to rewrite");
    }

    #[test]
    fn the_article_fits_the_noun() {
        assert_eq!(Dimension::AngularSpeed.a_noun(), "an angular speed");
        assert_eq!(Dimension::Angle.a_noun(), "an angle");
        assert_eq!(Dimension::LinearSpeed.a_noun(), "a linear speed");
        assert_eq!(Dimension::Inertia.a_noun(), "a rotational inertia");
    }

    #[test]
    fn si_factors() {
        assert_eq!(lookup("mm").map(|u| u.to_si), Some(1e-3));
        assert_eq!(lookup("N*m").map(|u| u.dimension), Some(Dimension::Moment));
        assert!((lookup("deg").map_or(0.0, |u| u.to_si) - 0.017453292519943295).abs() < 1e-18);
        assert!(lookup("furlong").is_none());
    }
}
