//! How every printer and plotter shows a number, and the one axis range every plot uses:
//! robust to NaN, ±∞, subnormals and ±1e308, which a hostile log or a diverged run can hold.
//!
//! [`Num`] prints like `{:.N}` for ordinary magnitudes and switches to scientific notation
//! past them, so no message grows 300 digits long; [`axis_range`] gives a finite range
//! whose width is finite and resolvable, so a plot's tick layout always ends.

use std::fmt;

/// Largest magnitude printed in fixed notation; above it, scientific (`1.000e308`).
const FIXED_MAX: f64 = 1e9;
/// Largest magnitude an axis reaches: a quarter of `f64::MAX`, so `hi − lo` and the pads
/// stay finite. Values beyond are drawn at the edge.
pub const AXIS_MAX: f64 = f64::MAX / 4.0;

/// A number as a message shows it: `{:.2}` → `Num(x)` with `{:.2}`. Finite numbers up to
/// 1e9 in fixed notation (no `-0.0`); larger ones, and subnormal ones (with decimals
/// asked for), in scientific notation with as many digits; `NaN`, `inf`, `-inf`.
/// Without a precision: the shortest text that reads back as the same number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f64);

impl Num {
    /// `v` rounded to `digits` significant digits and shown as the shortest text that reads
    /// back as that: a figure computed from the script's numbers (`0.1 kN` in N, the norm of
    /// two moments, a length in mm) without the float noise of the arithmetic
    /// (`-5.000000000000001`, `0.4242640687119285`).
    pub fn significant(v: f64, digits: usize) -> Num {
        let decimals = digits.clamp(1, 17) - 1;
        Num(format!("{v:.decimals$e}").parse().unwrap_or(v))
    }
}

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let text = if v.is_nan() {
            "NaN".to_string()
        } else if v.is_infinite() {
            if v > 0.0 { "inf" } else { "-inf" }.to_string()
        } else {
            match f.precision() {
                Some(d) => fixed(v, d),
                None => shortest(v),
            }
        };
        // Width and alignment as for numbers (right by default); the precision was used.
        let pad = f.width().unwrap_or(0).saturating_sub(text.chars().count());
        let (left, right) = match f.align() {
            Some(fmt::Alignment::Left) => (0, pad),
            Some(fmt::Alignment::Center) => (pad / 2, pad - pad / 2),
            _ => (pad, 0),
        };
        let fill = f.fill().to_string();
        write!(f, "{}{text}{}", fill.repeat(left), fill.repeat(right))
    }
}

/// `v` with `decimals` decimals, or scientific past [`FIXED_MAX`] or when subnormal
/// (finite `v`).
fn fixed(v: f64, decimals: usize) -> String {
    let decimals = decimals.min(17);
    // A subnormal shows that it is not zero (an underflow the reader should see); an
    // ordinary small number rounds like `{:.N}` (0.004 N is `0.00 N`).
    let tiny = v != 0.0 && v.abs() < f64::MIN_POSITIVE;
    if v.abs() >= FIXED_MAX || (tiny && decimals > 0) {
        return format!("{v:.decimals$e}", decimals = decimals.max(1));
    }
    let text = format!("{v:.decimals$}");
    // `-0.0` for a tiny negative number reads as a sign error.
    if text.starts_with('-') && text[1..].chars().all(|c| c == '0' || c == '.') {
        text[1..].to_string()
    } else {
        text
    }
}

/// The shortest text that reads back as `v`, scientific for very large or small numbers.
fn shortest(v: f64) -> String {
    if v != 0.0 && (v.abs() >= 1e16 || v.abs() < 1e-6) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// The y (or x) range of a plot over `values`: the finite ones (clamped to ±[`AXIS_MAX`]),
/// padded by `pad` of the span on each side; a flat signal gets a band around it; with
/// `from_zero`, 0 stays inside. Always finite, `lo < hi`, and the width resolvable at the
/// values' magnitude (so tick positions differ). `None` values: `(-1, 1)`.
pub fn axis_range(values: impl IntoIterator<Item = f64>, from_zero: bool, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = values
        .into_iter()
        .filter(|v| v.is_finite())
        .map(|v| v.clamp(-AXIS_MAX, AXIS_MAX))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    if from_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    let magnitude = lo.abs().max(hi.abs());
    // Below this a range cannot be told apart from a point at this magnitude.
    let resolvable = (1e-9_f64).max(1e-6 * magnitude);
    let span = hi - lo;
    let pad = if span < resolvable {
        0.5 * magnitude.max(1e-3)
    } else {
        pad * span
    };
    let hi = (hi + pad).min(2.0 * AXIS_MAX);
    let lo = if from_zero && lo >= 0.0 {
        lo
    } else {
        (lo - pad).max(-2.0 * AXIS_MAX)
    };
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn huge_tiny_and_non_finite_numbers_print_short() {
        assert_eq!(format!("{:.1}", Num(41.25)), "41.2");
        assert_eq!(format!("{:.1}", Num(-0.01)), "0.0");
        assert_eq!(format!("{:.1}", Num(1e308)), "1.0e308");
        assert_eq!(format!("{:.2}", Num(-1e308)), "-1.00e308");
        assert_eq!(format!("{:.3}", Num(f64::NAN)), "NaN");
        assert_eq!(format!("{:.3}", Num(f64::NEG_INFINITY)), "-inf");
        assert_eq!(format!("{:.3}", Num(5e-324)), "4.941e-324");
        assert_eq!(format!("{:.0}", Num(5e-324)), "0");
        assert_eq!(format!("{}", Num(0.2)), "0.2");
        assert_eq!(format!("{}", Num(1e308)), "1e308");
        assert_eq!(format!("{:>8.1}", Num(2.0)), "     2.0");
        for v in [1e308, -1e308, f64::MIN_POSITIVE, 5e-324, f64::MAX, 123.456] {
            assert!(format!("{:.2}", Num(v)).len() < 16, "{v}");
            assert_eq!(format!("{}", Num(v)).parse::<f64>().ok(), Some(v));
        }
    }

    #[test]
    fn axis_ranges_are_finite_and_resolvable() {
        let cases: [&[f64]; 7] = [
            &[1e308, -1e308],
            &[f64::MAX, f64::MIN],
            &[f64::NAN, f64::INFINITY],
            &[5e-324, 5e-324],
            &[1e15, 1e15 + 0.125],
            &[3.0, 3.0],
            &[],
        ];
        for values in cases {
            for from_zero in [false, true] {
                let (lo, hi) = axis_range(values.iter().copied(), from_zero, 0.08);
                assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{values:?}: {lo} {hi}");
                assert!((hi - lo).is_finite());
                let mid = 0.5 * lo + 0.5 * hi;
                assert!(lo < mid && mid < hi, "{values:?}: unresolvable {lo} {hi}");
            }
        }
        assert_eq!(axis_range([0.0, 10.0], false, 0.1), (-1.0, 11.0));
    }
}
