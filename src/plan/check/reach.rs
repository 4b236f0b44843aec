//! Reach and joint limits, by the IK of eq. (6) (docs/method.md §4) along every motion.
//!
//! Every pose, waypoint and edge point is solved warm-started from the previous solution;
//! the cursor carries the joint solution from command to command, and a straight stretch
//! longer than [`REACH_STEP`] (or turning more than [`REACH_TURN`]) is sampled so that the
//! motion between two points is covered too. A point the IK cannot reach within the joint
//! limits is E039, naming the point and the IK's remaining error; a solution near a
//! singularity is a warning (E045), once per command.

use super::{Checker, Cursor};
use crate::diag::{Checked, Code, Diagnostic, Span};
use crate::plan::step::from_pose;
use crate::robot::dynamics::{manipulability, Jacobian, JointMatrix, JointVector, MAX_DOF};
use crate::robot::ik::{pose_error, IkError, IkOptions};
use crate::robot::RobotModel;
use nalgebra::{Isometry3, Matrix6};

/// Longest straight stretch between two IK samples, m.
pub(super) const REACH_STEP: f64 = 0.02;
/// Largest turn of the tool between two IK samples, rad (about 6°).
pub(super) const REACH_TURN: f64 = 0.1;
/// Jacobian condition number above which a solution counts as near a singularity.
pub(super) const SINGULAR_CONDITION: f64 = 1e4;

/// Where a point of a motion is written and how its coordinates are shown.
#[derive(Clone, Copy)]
pub(super) struct Place<'n> {
    /// The text the diagnostic points at.
    pub span: Span,
    /// The frame the coordinates are given in, and its pose in the world.
    pub frame: &'n str,
    pub frame_pose: Isometry3<f64>,
}

/// Per command: whether its singularity warning has been given.
#[derive(Default)]
pub(super) struct ReachState {
    pub warned: bool,
}

/// What the IK found at one sample.
enum Sample {
    Reached {
        q: JointVector,
        condition: f64,
    },
    /// The IK's best configuration stays this far away (m, rad).
    Short {
        position: f64,
        rotation: f64,
    },
}

impl Checker<'_> {
    /// The straight motion from the cursor to `to` (world): IK at `to` and at every sample
    /// before it, each warm-started from the last. Moves the cursor, with its joint
    /// solution, to `to`. `name` says what `to` is ("waypoint 3 of the raster").
    pub(super) fn reach_to(
        &mut self,
        to: &Isometry3<f64>,
        place: Place,
        name: &dyn Fn() -> String,
        state: &mut ReachState,
    ) -> Checked<()> {
        let (Some(robot), Some(tool)) = (&self.robot, &self.tool) else {
            return Err(self.arm_missing(Some(place.span)));
        };
        let (model, tcp) = (&robot.model, from_pose(&tool.tcp));
        let n = model.dof().min(MAX_DOF);
        let (from, mut q) = match self.cursor {
            Some(Cursor { pose, q: Some(q) }) => (pose, q),
            Some(Cursor { pose, q: None }) => (pose, neutral(model)),
            None => (*to, neutral(model)),
        };
        let moved = (to.translation.vector - from.translation.vector).norm();
        let turned = from.rotation.angle_to(&to.rotation);
        let samples = ((moved / REACH_STEP).max(turned / REACH_TURN).ceil() as usize).clamp(1, 100_000);
        let mut worst: Option<(f64, Isometry3<f64>, usize)> = None;
        for k in 1..=samples {
            let t = k as f64 / samples as f64;
            let at = interpolate(&from, to, t);
            match solve(model, &at, &tcp, &q.as_slice()[..n], !state.warned) {
                Sample::Reached { q: next, condition } => {
                    q = next;
                    if condition > SINGULAR_CONDITION && worst.is_none_or(|w| condition > w.0) {
                        worst = Some((condition, at, k));
                    }
                }
                Sample::Short { position, rotation } => {
                    let robot = robot.spec.name.clone();
                    let what = if k < samples {
                        format!("the way to {}", name())
                    } else {
                        name()
                    };
                    let way = if k < samples {
                        format!(", {:.0} % of the way there", 100.0 * t)
                    } else {
                        String::new()
                    };
                    let at = coordinates(&place, &at);
                    return Err(self.error(
                        Diagnostic::error(Code::E039, place.span, format!("{what} is out of reach of `{robot}`"))
                            .label(format!(
                                "at {at}{way}: the IK ends {:.1} mm and {:.1}° away",
                                position * 1e3,
                                rotation.to_degrees()
                            ))
                            .help(format!(
                                "within its joint limits `{robot}` cannot put the tool there; move {} closer to \
                                 the robot (`tactus robot ik --script FILE --frame {} --pose …` tries one pose)",
                                if place.frame == "world" {
                                    "the target".to_string()
                                } else {
                                    format!("the point or the frame `{}`", place.frame)
                                },
                                place.frame
                            )),
                    ));
                }
            }
        }
        self.cursor = Some(Cursor { pose: *to, q: Some(q) });
        if let Some((condition, at, k)) = worst {
            state.warned = true;
            self.singular(&place, &at, condition, k < samples, name);
        }
        Ok(())
    }

    /// The warning for a motion that passes near a singularity (E045).
    fn singular(
        &mut self,
        place: &Place,
        at: &Isometry3<f64>,
        condition: f64,
        on_the_way: bool,
        name: &dyn Fn() -> String,
    ) {
        let robot = self.robot.as_ref().map_or_else(String::new, |r| r.spec.name.clone());
        let what = if on_the_way {
            format!("the way to {}", name())
        } else {
            name()
        };
        self.diags.warn(
            Diagnostic::warning(
                Code::E045,
                place.span,
                format!("{what} passes near a singularity of `{robot}`"),
            )
            .label(format!(
                "at {}: Jacobian condition number {condition:.1e}",
                coordinates(place, at)
            ))
            .help(
                "near a singularity the arm loses stiffness and accuracy in some directions and its joints \
                 move fast; keep the work away from where the arm is stretched out or two joint axes line up",
            ),
        );
    }
}

/// IK at `at` from `warm`; the condition number of the Jacobian there when `condition`.
fn solve(model: &RobotModel, at: &Isometry3<f64>, tcp: &Isometry3<f64>, warm: &[f64], condition: bool) -> Sample {
    let n = warm.len();
    match model.inverse_kinematics(at, tcp, warm, &IkOptions::default()) {
        Ok(sol) => {
            let q = JointVector::from_fn(|i, _| sol.q.get(i).copied().unwrap_or(0.0));
            let condition = if condition {
                condition_number(&sol.jacobian, n)
            } else {
                0.0
            };
            Sample::Reached { q, condition }
        }
        Err(IkError::NoConvergence { best_q, .. }) => {
            let f = model.frames(&best_q);
            let e = pose_error(at, &model.jacobian(&f, tcp).1);
            Sample::Short {
                position: e.fixed_rows::<3>(0).norm(),
                rotation: e.fixed_rows::<3>(3).norm(),
            }
        }
        Err(IkError::TooManyJoints { .. }) => Sample::Short {
            position: f64::INFINITY,
            rotation: f64::INFINITY,
        },
    }
}

/// The Jacobian's condition number where it may exceed [`SINGULAR_CONDITION`], else a
/// bound below it. An SVD per sample would cost more than the IK; the bound
/// `κ ≤ √(tr A · tr A⁻¹)` of `A = JJᵀ` (or `JᵀJ` for fewer than six joints, the unused
/// diagonal set to 1, which only raises it) is a Cholesky, and the SVD
/// ([`manipulability`]) runs only when the bound exceeds the threshold.
fn condition_number(jac: &Jacobian, n: usize) -> f64 {
    let bound = if n >= 6 {
        let a: Matrix6<f64> = jac * jac.transpose();
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    } else {
        let mut a: JointMatrix = jac.transpose() * jac;
        for i in n..MAX_DOF {
            a[(i, i)] = 1.0;
        }
        a.cholesky().map(|c| (a.trace() * c.inverse().trace()).sqrt())
    };
    match bound {
        Some(b) if b.is_finite() && b <= SINGULAR_CONDITION => b,
        _ => manipulability(jac, n).1,
    }
}

fn neutral(model: &RobotModel) -> JointVector {
    let q = model.neutral_q();
    JointVector::from_fn(|i, _| q.get(i).copied().unwrap_or(0.0))
}

/// A joint configuration as the cursor carries it.
pub(super) fn joint_vector(q: &[f64]) -> JointVector {
    JointVector::from_fn(|i, _| q.get(i).copied().unwrap_or(0.0))
}

/// The pose a fraction `t` of the straight way from `a` to `b`.
fn interpolate(a: &Isometry3<f64>, b: &Isometry3<f64>, t: f64) -> Isometry3<f64> {
    if t >= 1.0 {
        return *b;
    }
    let p = a.translation.vector.lerp(&b.translation.vector, t);
    let r = a
        .rotation
        .try_slerp(&b.rotation, t, 1e-9)
        .unwrap_or(if t < 0.5 { a.rotation } else { b.rotation });
    Isometry3::from_parts(p.into(), r)
}

/// `(0.410, 0.120, 0.000) m in `board``: a world pose's position in the place's frame.
fn coordinates(place: &Place, at: &Isometry3<f64>) -> String {
    let p = place.frame_pose.inverse_transform_point(&at.translation.vector.into());
    let show = |x: f64| if x.abs() < 5e-7 { 0.0 } else { x };
    format!(
        "({:.3}, {:.3}, {:.3}) m in `{}`",
        show(p.x),
        show(p.y),
        show(p.z),
        place.frame
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn the_cheap_condition_number_never_hides_a_singularity() {
        let urdf = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("programs/robots/rpy6.urdf");
        let model = RobotModel::from_urdf_file(&urdf, None).unwrap();
        let tcp = Isometry3::translation(0.0, 0.0, 0.045);
        let mut rng = rand::rngs::ChaCha8Rng::seed_from_u64(7);
        let mut qs: Vec<Vec<f64>> = (0..200).map(|_| model.random_q(&mut rng)).collect();
        // The wrist lined up (q5 = 0): singular.
        qs.push(vec![0.0, 0.7, 1.4, 0.0, 0.0, 0.0]);
        for q in &qs {
            let jac = model.jacobian(&model.frames(q), &tcp).0;
            let exact = manipulability(&jac, 6).1;
            let cheap = condition_number(&jac, 6);
            assert!(cheap >= exact * (1.0 - 1e-9), "{q:?}: {cheap} < {exact}");
            if exact > SINGULAR_CONDITION {
                assert_eq!(cheap, exact);
            }
        }
        let last = model.jacobian(&model.frames(&qs[200]), &tcp).0;
        assert!(condition_number(&last, 6) > SINGULAR_CONDITION);
    }
}
