//! The Jacobian's condition number, three ways for three readers: the SVD's exact value
//! (the singularity stop near its threshold), a Cholesky upper bound that proves most ticks
//! clear of it (an unlogged run), and the two extreme eigenvalues of `J Jᵀ` (what a logged
//! run records). docs/log.md, `/tick.condition`; docs/performance.md.

// Index loops over the 6×6 arrays mirror the textbook algorithms (Golub & Van Loan).
#![allow(clippy::needless_range_loop)]

use super::dynamics::{Jacobian, JointMatrix, MAX_DOF};
use nalgebra::{Matrix6, SVector, Vector6};

/// Manipulability `√det(J Jᵀ)` and the condition number of `J` (largest over smallest
/// singular value; infinite at a singularity).
///
/// Six and seven joints (every arm we ship) take a fixed-size copy of `J`: nalgebra runs the
/// same SVD on it, operation for operation (a test checks the bits), without the heap
/// matrix a dynamic column count needs — the controller calls this every tick.
pub fn manipulability(jac: &Jacobian, n: usize) -> (f64, f64) {
    match n {
        6 => summarise(jac.fixed_columns::<6>(0).into_owned().singular_values().as_slice()),
        7 => summarise(jac.fixed_columns::<7>(0).into_owned().singular_values().as_slice()),
        _ => summarise(jac.columns(0, n).into_owned().singular_values().as_slice()),
    }
}

/// An upper bound of the condition number of `J`'s first `n` columns for a Cholesky instead
/// of an SVD: `κ ≤ √(tr A · tr A⁻¹)` with `A = J Jᵀ` (or `JᵀJ` for fewer than six joints,
/// the unused diagonal set to 1, which only raises it), since `tr A ≥ σ_max²` and
/// `tr A⁻¹ ≥ 1/σ_min²`. `None` when `A` cannot be factorised (singular or non-finite).
///
/// Only the stop decision reads it (a recorder that keeps the number gets the exact one), so
/// it is computed for the fewest operations, not in any particular order: `A`'s lower
/// triangle from `J`'s first `n` columns, and `tr A⁻¹ = ‖L⁻¹‖²_F` from the Cholesky factor
/// `A = L Lᵀ` by one forward substitution, instead of the whole inverse (docs/performance.md,
/// "The controller tick": 2.1k → about 0.9k instructions a tick).
pub fn condition_bound(jac: &Jacobian, n: usize) -> Option<f64> {
    let bound = if n == 6 {
        trace_inverse_bound(&gram_lower::<6>(jac))
    } else if n >= 7 {
        trace_inverse_bound(&gram_lower::<MAX_DOF>(jac))
    } else {
        let mut a: JointMatrix = jac.transpose() * jac;
        for i in n..MAX_DOF {
            a[(i, i)] = 1.0;
        }
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    };
    bound.filter(|b| b.is_finite())
}

/// The lower triangle of `J Jᵀ` from `J`'s first `N` columns (the upper left at zero): fixed
/// loop bounds, so the compiler unrolls them.
fn gram_lower<const N: usize>(jac: &Jacobian) -> Matrix6<f64> {
    let mut a = Matrix6::<f64>::zeros();
    for r in 0..6 {
        for c in 0..6 {
            if c <= r {
                let mut sum = 0.0;
                for k in 0..N {
                    sum += jac[(r, k)] * jac[(c, k)];
                }
                a[(r, c)] = sum;
            }
        }
    }
    a
}

/// `√(tr A · tr A⁻¹)` of a symmetric 6×6 `A` given by its lower triangle, `None` unless `A`
/// is positive definite: an in-place Cholesky `A = L Lᵀ`, then `tr A⁻¹ = Σ (L⁻¹)ᵢⱼ²`
/// column by column of `L⁻¹` (forward substitution on the unit vectors, lower triangle only).
fn trace_inverse_bound(a: &Matrix6<f64>) -> Option<f64> {
    let mut l = *a;
    for j in 0..6 {
        let mut d = l[(j, j)];
        for k in 0..j {
            d -= l[(j, k)] * l[(j, k)];
        }
        if d.is_nan() || d <= 0.0 {
            return None;
        }
        let d = d.sqrt();
        l[(j, j)] = d;
        for i in j + 1..6 {
            let mut v = l[(i, j)];
            for k in 0..j {
                v -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = v / d;
        }
    }
    let mut inverse_trace = 0.0;
    for j in 0..6 {
        // x = L⁻¹ e_j: zero above j.
        let mut x = [0.0; 6];
        x[j] = 1.0 / l[(j, j)];
        inverse_trace += x[j] * x[j];
        for i in j + 1..6 {
            let mut v = 0.0;
            for k in j..i {
                v -= l[(i, k)] * x[k];
            }
            x[i] = v / l[(i, i)];
            inverse_trace += x[i] * x[i];
        }
    }
    let trace = (0..6).map(|i| a[(i, i)]).sum::<f64>();
    Some((trace * inverse_trace).sqrt())
}

/// The condition number of `J`'s first `n` columns from the eigenvalues of `A = J Jᵀ`,
/// `κ = √(λ_max / λ_min)`, for six or seven joints (`None` for fewer, or for a `J` that is
/// not finite or whose `A` overflows): what a logged run records each tick instead of the
/// SVD's `σ_max / σ_min`, for about a quarter of its instructions (docs/log.md,
/// `/tick.condition`). The two agree
/// to the rounding of forming `A`, a relative error of order `ε κ²`: 1e-8 at the stop
/// threshold of 1e4, 1e-14 at the arm's usual κ of 10 (tests below).
pub fn condition_from_eigenvalues(jac: &Jacobian, n: usize) -> Option<f64> {
    if !(6..=7).contains(&n) {
        return None;
    }
    if !jac.columns(0, n).iter().all(|x| x.is_finite()) {
        return None;
    }
    // The lower triangle as the bound forms it, mirrored: half the products of `J Jᵀ`.
    let mut a = if n == 6 {
        gram_lower::<6>(jac)
    } else {
        gram_lower::<7>(jac)
    };
    a.fill_upper_triangle_with_lower_triangle();
    if !a.iter().all(|x| x.is_finite()) {
        // A finite `J` whose Gram matrix overflows: the SVD's business.
        return None;
    }
    let (max, min) = match extreme_eigenvalues(a) {
        Some(extremes) => extremes,
        None => {
            // Laguerre did not settle (it always has on the arms and the tests): every
            // eigenvalue by nalgebra's implicit QR.
            let ev = a.symmetric_eigenvalues();
            if ev.iter().any(|x| x.is_nan()) {
                return None;
            }
            (ev.max(), ev.min())
        }
    };
    Some(if min > 0.0 { (max / min).sqrt() } else { f64::INFINITY })
}

/// The largest and the smallest eigenvalue of a symmetric 6×6 `A` (both triangles read),
/// without the other four: Householder's reduction to a tridiagonal `T` (as nalgebra's
/// full solver starts), then Laguerre's iteration on `det(T − x I)` from a bound above the
/// largest root (Gershgorin's) and one below the smallest. Every root of that polynomial is
/// real, so from outside them Laguerre's step moves monotonically onto the nearest,
/// cubically near a simple root (Wilkinson, *The Algebraic Eigenvalue Problem*, §7.8; Golub
/// & Van Loan §8.4 for the recurrence). The implicit QR of every eigenvalue was 5 % of a
/// logged run's CPU on one core (docs/performance.md, "Logging on one core"). `None` when
/// an iterate goes non-finite or does not settle in 64 steps (the caller then takes every
/// eigenvalue).
fn extreme_eigenvalues(a: Matrix6<f64>) -> Option<(f64, f64)> {
    let (diag, off) = tridiagonal(a);
    // Gershgorin's discs bound every eigenvalue: [lower, upper].
    let radius = |i: usize| {
        let left = if i > 0 { off[i - 1].abs() } else { 0.0 };
        let right = if i < 5 { off[i].abs() } else { 0.0 };
        left + right
    };
    let upper = (0..6).map(|i| diag[i] + radius(i)).fold(f64::NEG_INFINITY, f64::max);
    let lower = (0..6).map(|i| diag[i] - radius(i)).fold(f64::INFINITY, f64::min);
    if !(upper.is_finite() && lower.is_finite()) {
        return None;
    }
    if upper <= 0.0 {
        // A zero matrix (or no positive eigenvalue at all): nothing to divide by.
        return Some((upper, lower));
    }
    // Scaled to eigenvalues in [lower/upper, 1]: the polynomial's values stay near 1.
    let scale = 1.0 / upper;
    let d = diag.map(|x| x * scale);
    let b2 = off.map(|x| (x * scale) * (x * scale));
    let max = laguerre_root(&d, &b2, 1.0)?;
    // `A = J Jᵀ` has no negative eigenvalue, and the reduction moves them by rounding
    // only: just below zero is a far closer start than Gershgorin's disc (3–4 steps
    // instead of 7), once the leading minors of `T − x I` prove it below every root.
    let near_zero = -64.0 * f64::EPSILON;
    let start = if near_zero > lower * scale && below_every_root(&d, &b2, near_zero) {
        near_zero
    } else {
        lower * scale
    };
    let min = laguerre_root(&d, &b2, start)?;
    Some((max * upper, min * upper))
}

/// Householder's reduction of a symmetric 6×6 `A` (both triangles filled: the
/// update reads whole rows) to a tridiagonal `T = Qᵀ A Q` with the
/// same eigenvalues: its diagonal and off-diagonal (Golub & Van Loan, Algorithm 8.3.1; the
/// off-diagonal's signs are immaterial to the eigenvalues). What nalgebra's
/// `SymmetricTridiagonal` computes, in fixed-size arrays: its generic views made the
/// reduction two thirds of the condition number's cost.
fn tridiagonal(a: Matrix6<f64>) -> (Vector6<f64>, SVector<f64, 5>) {
    let mut m = [[0.0; 6]; 6];
    for (r, row) in m.iter_mut().enumerate() {
        for (c, v) in row.iter_mut().enumerate() {
            *v = a[(r, c)];
        }
    }
    let mut off = SVector::<f64, 5>::zeros();
    for k in 0..4 {
        // The reflection taking column k below the diagonal onto e₁: v = x − α e₁.
        let mut v = [0.0; 6];
        let mut norm2 = 0.0;
        for i in k + 1..6 {
            v[i] = m[i][k];
            norm2 += v[i] * v[i];
        }
        let alpha = if v[k + 1] > 0.0 { -norm2.sqrt() } else { norm2.sqrt() };
        off[k] = alpha;
        v[k + 1] -= alpha;
        let v_norm2 = norm2 - 2.0 * alpha * m[k + 1][k] + alpha * alpha;
        if v_norm2 <= 0.0 {
            // Already tridiagonal in this column.
            off[k] = m[k + 1][k];
            continue;
        }
        let beta = 2.0 / v_norm2;
        // S ← S − v wᵀ − w vᵀ on the trailing block, w = p − (β/2)(pᵀv) v, p = β S v.
        let mut p = [0.0; 6];
        for i in k + 1..6 {
            let mut sum = 0.0;
            for j in k + 1..6 {
                sum += m[i][j] * v[j];
            }
            p[i] = beta * sum;
        }
        let pv: f64 = (k + 1..6).map(|i| p[i] * v[i]).sum();
        let half = 0.5 * beta * pv;
        let mut w = [0.0; 6];
        for i in k + 1..6 {
            w[i] = p[i] - half * v[i];
        }
        for i in k + 1..6 {
            for j in k + 1..6 {
                m[i][j] -= v[i] * w[j] + w[i] * v[j];
            }
        }
    }
    off[4] = m[5][4];
    (Vector6::from_fn(|i, _| m[i][i]), off)
}

/// Whether `x` lies below every eigenvalue of `T`: `T − x I` positive definite, so each of
/// its leading minors (the recurrence's `p_k`) positive (Sylvester's criterion).
fn below_every_root(d: &Vector6<f64>, b2: &SVector<f64, 5>, x: f64) -> bool {
    let (mut p0, mut p1) = (1.0, d[0] - x);
    for k in 1..6 {
        if p1 <= 0.0 {
            return false;
        }
        (p0, p1) = (p1, (d[k] - x) * p1 - b2[k - 1] * p0);
    }
    p1 > 0.0
}

/// The root of `p(x) = det(T − x I)` (`T` tridiagonal: diagonal `d`, squared off-diagonal
/// `b2`) that Laguerre's iteration reaches from `start`, a bound outside every root: the
/// nearest one, approached monotonically. Stops when a step is within rounding, no longer
/// moves on, or lands on the root exactly.
fn laguerre_root(d: &Vector6<f64>, b2: &SVector<f64, 5>, start: f64) -> Option<f64> {
    const N: f64 = 6.0;
    let mut x = start;
    let mut direction = 0.0;
    for _ in 0..64 {
        // p, p′, p″ by the three-term recurrence p_k = (d_k − x) p_{k−1} − b²_{k−1} p_{k−2}.
        let (mut p0, mut p1) = (1.0, d[0] - x);
        let (mut q0, mut q1) = (0.0, -1.0);
        let (mut r0, mut r1) = (0.0, 0.0);
        for k in 1..6 {
            let (dk, bk) = (d[k] - x, b2[k - 1]);
            let p2 = dk * p1 - bk * p0;
            let q2 = dk * q1 - p1 - bk * q0;
            let r2 = dk * r1 - 2.0 * q1 - bk * r0;
            (p0, p1, q0, q1, r0, r1) = (p1, p2, q1, q2, r1, r2);
        }
        if p1 == 0.0 {
            return Some(x);
        }
        let g = q1 / p1;
        let h = g * g - r1 / p1;
        let root = ((N - 1.0) * (N * h - g * g)).max(0.0).sqrt();
        let step = N / if g >= 0.0 { g + root } else { g - root };
        if !step.is_finite() {
            return None;
        }
        let next = x - step;
        if step.abs() <= f64::EPSILON * next.abs().max(1e-2) {
            // Within rounding of `x`: relative ε, and near zero an absolute ε/100 (the
            // eigenvalues are scaled to at most 1, and the reduction gives them only to
            // about ε absolute: stopping there costs no accuracy, a step more costs time).
            return Some(next);
        }
        if direction == 0.0 {
            direction = -step.signum();
        } else if (next - x) * direction <= 0.0 {
            // No longer moving towards the root: rounding has reached it.
            return Some(x);
        }
        x = next;
    }
    None
}

/// `(∏σ, σ_max / σ_min)` of the singular values `sv`.
fn summarise(sv: &[f64]) -> (f64, f64) {
    let max = sv.iter().copied().fold(0.0, f64::max);
    let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
    let prod: f64 = sv.iter().product();
    (prod.abs(), if min > 0.0 { max / min } else { f64::INFINITY })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// The fixed-size SVD gives the very bits of the dynamic one it replaced (the logged
    /// condition number and the singularity stop must not move), at 6 and 7 columns.
    #[test]
    fn fixed_size_manipulability_is_bit_identical_to_the_dynamic_one() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        for k in 0..2000 {
            let mut jac = Jacobian::zeros();
            for v in jac.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            if k % 3 == 0 {
                // Near-singular: two equal columns plus a little noise.
                let c = jac.column(1).into_owned();
                jac.set_column(4, &(c * (1.0 + 1e-9)));
            }
            for n in [6, 7] {
                let dynamic = summarise(jac.columns(0, n).into_owned().singular_values().as_slice());
                let fixed = manipulability(&jac, n);
                assert_eq!(fixed.0.to_bits(), dynamic.0.to_bits(), "product, n = {n}");
                assert_eq!(fixed.1.to_bits(), dynamic.1.to_bits(), "condition, n = {n}");
            }
        }
    }

    /// The eigenvalues of `J Jᵀ` give the SVD's condition number to `ε κ²`, from a
    /// well-conditioned `J` to one near the stop threshold, for six and seven joints.
    #[test]
    fn the_eigenvalue_condition_number_matches_the_svd() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(13);
        let mut near = 0;
        for k in 0..3000 {
            let n = 6 + k % 2;
            let mut jac = Jacobian::zeros();
            for v in jac.iter_mut() {
                *v = rng.random_range(-1.0..1.0);
            }
            if k % 3 == 0 {
                // Near-singular: the last row close to the first (a column made of two
                // others would be exactly singular for six joints, and no singularity for
                // seven).
                let e = 10f64.powf(rng.random_range(-4.5..-1.0));
                for c in 0..n {
                    jac[(5, c)] = jac[(0, c)] + e * rng.random_range(-1.0..1.0);
                }
            }
            let svd = manipulability(&jac, n).1;
            let eig = condition_from_eigenvalues(&jac, n).expect("six or seven joints");
            if svd < 2e4 {
                near += usize::from(svd > 1e3);
                let tolerance = 1e-15 * svd * svd * 50.0 + 1e-13;
                assert!((eig / svd - 1.0).abs() <= tolerance, "n = {n}: {eig} against {svd}");
            }
        }
        assert!(near >= 100, "{near} Jacobians near the threshold");
        assert_eq!(condition_from_eigenvalues(&Jacobian::zeros(), 5), None);
        let mut nan = Jacobian::identity();
        nan[(0, 0)] = f64::NAN;
        assert_eq!(condition_from_eigenvalues(&nan, 6), None);
        // Finite, but `J Jᵀ` overflows: left to the SVD, never a condition number of 0.
        let huge = Jacobian::identity() * 1e200;
        assert_eq!(condition_from_eigenvalues(&huge, 6), None);
    }

    /// Laguerre's two extremes are the full solver's largest and smallest eigenvalue, to the
    /// rounding of the reduction (`ε ‖A‖`), and it settles by itself (no fallback) on Gram
    /// matrices of Jacobians from well-conditioned to singular, on diagonal matrices with
    /// repeated eigenvalues, and on zero and identity.
    #[test]
    fn the_two_extremes_are_the_full_solvers() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(17);
        let mut cases: Vec<Matrix6<f64>> = vec![Matrix6::zeros(), Matrix6::identity()];
        for k in 0..3000 {
            let a = match k % 4 {
                3 => {
                    // Diagonal, two or more eigenvalues equal: the reduction splits.
                    let pick = [0.5, 2.0, 2.0, rng.random_range(0.1..3.0), 0.5, 1e-6];
                    Matrix6::from_diagonal(&Vector6::from_fn(|i, _| pick[(i + k) % 6]))
                }
                _ => {
                    let mut jac = Jacobian::zeros();
                    for v in jac.iter_mut() {
                        *v = rng.random_range(-1.0..1.0) * 10f64.powi(k as i32 % 3 - 1);
                    }
                    if k % 4 == 1 {
                        // Near-singular: the last row close to the first, κ up to 1e9.
                        let e = 10f64.powf(rng.random_range(-9.0..-1.0));
                        for c in 0..MAX_DOF {
                            jac[(5, c)] = jac[(0, c)] + e * rng.random_range(-1.0..1.0);
                        }
                        if k % 8 == 5 {
                            // Singular: rank 5 (one eigenvalue at zero), or rank 4 (two).
                            for c in 0..MAX_DOF {
                                jac[(5, c)] = 2.0 * jac[(0, c)];
                                if k % 16 == 13 {
                                    jac[(4, c)] = -jac[(1, c)];
                                }
                            }
                        }
                    }
                    jac * jac.transpose()
                }
            };
            cases.push(a);
        }
        for a in cases {
            let (max, min) = extreme_eigenvalues(a).unwrap_or_else(|| panic!("Laguerre settles on {a}"));
            let ev = a.symmetric_eigenvalues();
            let full_max = ev.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let full_min = ev.iter().copied().fold(f64::INFINITY, f64::min);
            let tolerance = 64.0 * f64::EPSILON * full_max.abs().max(1e-300);
            assert!((max - full_max).abs() <= tolerance, "largest {max} against {full_max}");
            assert!((min - full_min).abs() <= tolerance, "smallest {min} against {full_min}");
        }
    }

    /// The Cholesky bound is never below the SVD's condition number (so a bound under the
    /// stop threshold proves the arm is not singular), for 3 to 7 joints, near-singular
    /// Jacobians included.
    #[test]
    fn the_condition_bound_never_undercuts_the_condition_number() {
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(11);
        for k in 0..3000 {
            let n = 3 + k % 5;
            let mut jac = Jacobian::zeros();
            for j in 0..n {
                for i in 0..6 {
                    jac[(i, j)] = rng.random_range(-1.0..1.0);
                }
            }
            if k % 4 == 0 {
                let c = jac.column(0).into_owned();
                jac.set_column(n - 1, &(c * (1.0 + 1e-7)));
            }
            let exact = manipulability(&jac, n).1;
            if let Some(bound) = condition_bound(&jac, n) {
                // What the controller relies on: a bound under its stop threshold proves
                // the SVD's value is under it too.
                let stop = crate::control::SINGULAR_CONDITION;
                assert!(
                    bound > stop || exact <= stop,
                    "n = {n}: bound {bound} ≤ {stop} < κ {exact}"
                );
                // And the inequality itself wherever the SVD still resolves the smallest
                // singular value (near rank loss it rounds it to 0: κ = ∞ against a finite,
                // huge bound, far above the threshold).
                if exact < 1e8 {
                    assert!(bound >= exact * (1.0 - 1e-9), "n = {n}: bound {bound} < κ {exact}");
                    // The same bound as nalgebra's whole inverse gives, to rounding.
                    if n >= 6 {
                        let a: Matrix6<f64> = jac * jac.transpose();
                        let full = a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt());
                        let full = full.expect("a factorisable A");
                        assert!((bound - full).abs() <= 1e-10 * full, "n = {n}: {bound} against {full}");
                    }
                }
            }
        }
    }
}
