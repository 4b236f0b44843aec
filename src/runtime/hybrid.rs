//! A hybrid force/position step (`wipe`, `follow edge`, `hold`): the control cycle of
//! Fig. 7 (docs/method.md §12) over a path — ramp the force, settle, follow the path,
//! supervise every tick, and measure the step.

use super::loss::LossWatch;
use super::{HybridMetrics, Session, StepOutcome, StepSample, StopReason, MOVE_SETTLE};
use crate::control::{Command, Target};
use crate::number::Num;
use crate::plan::profile::{Polyline, Profile};
use crate::plan::{from_pose, HybridKind, HybridStep, OnContactLost, PathPattern, Switching};
use crate::plant::Plant;
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3, Vector6};

/// Without a simulator's observer, the contact counts as lost when the normal force falls
/// below this fraction of its target.
const CONTACT_FRACTION: f64 = 0.1;

/// A hybrid step laid out before its first tick.
struct Layout {
    /// The step's work frame (nominal), world: the task frame's axes.
    frame: Isometry3<f64>,
    /// The same frame on the real part when a simulator can tell (tilt, friction), else
    /// the nominal one.
    surface: Isometry3<f64>,
    /// The tool's orientation in the task frame (the step's `orientation`).
    tool_in_frame: UnitQuaternion<f64>,
    /// On a mesh face: per path point, the task frame's turn from the step's frame that puts
    /// its z on the face's normal there (plan/surface.rs); empty for a flat path.
    turns: Vec<UnitQuaternion<f64>>,
    s: Vector6<f64>,
    wrench_ref: Vector6<f64>,
    /// The force the step before left the tool pressing with, N ([`ramp_start`]).
    left: f64,
    /// Force the approach left, task frame: the ramp starts here (no step input to the
    /// force loop; docs/method.md §10).
    f0: Vector6<f64>,
    path: Polyline,
    profile: Profile,
    /// Cruise speed in effect, m/s (0 for a hold).
    speed: f64,
}

impl Layout {
    /// The task frame's rotation at arc length `along`: the step's frame, on a face turned
    /// with the face's normal (blended between the path points on either side).
    fn task_rotation(&self, along: f64) -> UnitQuaternion<f64> {
        if self.turns.is_empty() {
            return self.frame.rotation;
        }
        let (i, t) = self.path.locate(along);
        let at = |k: usize| {
            self.turns
                .get(k)
                .or(self.turns.last())
                .copied()
                .unwrap_or_else(UnitQuaternion::identity)
        };
        let turn = if i == 0 { at(0) } else { at(i - 1).slerp(&at(i), t) };
        self.frame.rotation * turn
    }

    /// The step's frame as it is at arc length `along` (its origin stays).
    fn frame_at(&self, along: f64) -> Isometry3<f64> {
        Isometry3::from_parts(self.frame.translation, self.task_rotation(along))
    }
}

/// The step's timeline, from its start or from a re-approach: the force ramps from `f0`
/// over `ramp`, the tool settles for `settle`, then the path runs from `s0` (a hold: the
/// rest of its time), then a path step holds its end for [`MOVE_SETTLE`].
struct Phase {
    /// Time before the path moves: `ramp` + `settle`, s.
    settle: f64,
    f0: Vector6<f64>,
    /// Arc length the path starts from, m.
    s0: f64,
    profile: Profile,
    /// Time a hold held in earlier phases, s.
    held_before: f64,
    ticks: usize,
}

impl Phase {
    fn first(h: &HybridStep, l: &Layout, dt: f64) -> Phase {
        Phase::new(h, l.f0, 0.0, l.profile, 0.0, dt)
    }

    fn new(h: &HybridStep, f0: Vector6<f64>, s0: f64, profile: Profile, held_before: f64, dt: f64) -> Phase {
        let settle = h.ramp + h.settle;
        // A path step holds its end point briefly, as a move does; a hold ends on its time.
        let tail = if h.kind == HybridKind::Hold { 0.0 } else { MOVE_SETTLE };
        Phase {
            settle,
            f0,
            s0,
            profile,
            held_before,
            ticks: ((settle + profile.duration() + tail) / dt - 1e-9).ceil() as usize,
        }
    }

    /// After a re-approach at arc length `along`: the rest of the path (or of the hold's
    /// time, counted to where the contact was lost), the force ramped from `applied`.
    fn resume(h: &HybridStep, l: &Layout, loss: &Loss, along: f64, applied: &Vector6<f64>, dt: f64) -> Phase {
        let (profile, held) = match h.path.pattern {
            PathPattern::Hold { duration } => (Profile::dwell(duration - loss.lost_held), loss.lost_held),
            _ => (Profile::new((l.path.length() - along).max(0.0), l.speed, h.accel), 0.0),
        };
        Phase::new(h, ramp_start(applied, &l.wrench_ref, l.left), along, profile, held, dt)
    }
}

/// Contact loss within a step: whether it counts as lost ([`LossWatch`], every tick of
/// every phase), the surface's height, and where along the path (or how far into a hold)
/// the tool went off.
struct Loss {
    watch: LossWatch,
    /// Loss events in the step so far.
    losses: u64,
    /// The contact is missing on this tick (since `lost_along`).
    missing: bool,
    /// Where the surface is, as far as the step knows (world): of where the step started
    /// and where the tool last touched, the one least far along the normal `n` — a tool
    /// that tips into a gap's edge touches below the surface, and backing off from there
    /// would move it sideways into the far side.
    surface: Vector3<f64>,
    start: Vector3<f64>,
    n: Vector3<f64>,
    lost_along: f64,
    lost_held: f64,
    /// The TCP on the tick before, and the ticks it has been falling (a leaky count: a
    /// tick that is not falling takes one off, so a rim bump does not start it afresh).
    last_tcp: Vector3<f64>,
    falling_for: u32,
}

/// A tool moving into the part along its normal faster than this beyond the path's own
/// speed (a face within 45° carries a tool down at most at the path's speed), m/s, ...
const FALL_SPEED: f64 = 0.05;
/// ... while the sensor feels less than this share of the commanded force ...
const FALL_FEEL: f64 = 0.5;
/// ... for this many ticks (net of the ticks it did not), is falling off the part: the
/// contact is lost now, not after the debounce (tester round 6: a disc run off the
/// casting's end rubbed the end face with its rim, the sensor read 7.7 N of its 60 N and a
/// rim bump restarted the debounce, so it fell 17 mm and landed at 278 N).
const FALL_TICKS: u32 = 5;

impl Loss {
    fn new(pressed: bool, start: Vector3<f64>, n: Vector3<f64>) -> Loss {
        Loss {
            watch: LossWatch::new(pressed),
            losses: 0,
            missing: false,
            surface: start,
            start,
            n,
            lost_along: 0.0,
            lost_held: 0.0,
            last_tcp: start,
            falling_for: 0,
        }
    }

    /// One tick's fall test, with the TCP now, the path's reference speed `v`, the share of
    /// the commanded force the sensor feels (`None`: none commanded) and whether the debounce
    /// `counted` a loss on this tick already: true on the tick
    /// the tool counts as falling off the part (a new loss event). Only once the watch is
    /// armed: a step begun in the air searches for its surface within its own bound.
    fn falling(
        &mut self,
        tcp: Vector3<f64>,
        dt: f64,
        v: f64,
        feels: Option<f64>,
        (along, held): (f64, f64),
        counted: bool,
    ) -> bool {
        let sinking = self.n.dot(&(tcp - self.last_tcp)) / dt;
        self.last_tcp = tcp;
        if counted {
            // The debounce counted a loss on this tick.
            self.falling_for = 0;
            return false;
        }
        let falls = self.watch.armed() && sinking > FALL_SPEED + v && feels.is_some_and(|f| f < FALL_FEEL);
        self.falling_for = if falls {
            self.falling_for + 1
        } else {
            self.falling_for.saturating_sub(1)
        };
        if self.falling_for < FALL_TICKS {
            return false;
        }
        self.falling_for = 0;
        self.went_missing(along, held);
        self.losses += 1;
        self.watch.lost();
        true
    }

    /// The tool touches the part with its TCP at `tcp`.
    fn touched(&mut self, tcp: Vector3<f64>) {
        self.surface = if self.n.dot(&tcp) < self.n.dot(&self.start) {
            tcp
        } else {
            self.start
        };
        self.missing = false;
    }

    /// One tick, at arc length `along` and `held` s into the measured phase, the tool
    /// `pushed` m along the force axes since the step began: true on the tick the contact
    /// counts as lost (a new loss event).
    fn tick(&mut self, touching: bool, tcp: Vector3<f64>, dt: f64, pushed: f64, along: f64, held: f64) -> bool {
        if touching {
            self.touched(tcp);
        } else {
            self.went_missing(along, held);
        }
        if self.watch.tick(touching, dt, pushed).is_none() {
            return false;
        }
        self.losses += 1;
        true
    }

    /// The contact is missing from arc length `along` (`held` s into a hold) on, unless it
    /// already was: where a re-approach resumes.
    fn went_missing(&mut self, along: f64, held: f64) {
        if !self.missing {
            self.missing = true;
            self.lost_along = along;
            self.lost_held = held;
        }
    }

    /// After a re-approach that found the surface again: watching afresh from there.
    fn regained(&mut self, tcp: Vector3<f64>) {
        self.touched(tcp);
        self.watch = LossWatch::new(true);
    }
}

/// What a hybrid step's ticks are measured against: its frames, axes and targets, and the
/// path point of the last tick. Kept by the session so that the braking after a stop is
/// sampled like the step's own ticks.
#[derive(Clone, Copy)]
pub(super) struct Watch {
    frame: Isometry3<f64>,
    surface: Isometry3<f64>,
    switching: Switching,
    force_ref: [f64; 3],
    point: Vector3<f64>,
    speed: f64,
}

/// What one tick of the step measured, after the plant moved.
struct Measured {
    applied: Vector6<f64>,
    tilt: f64,
    /// The axis the face is tilted about, task frame (its length: sin of the tilt).
    tilt_about: Vector3<f64>,
    touching: bool,
    corners: Option<u32>,
    points: Option<usize>,
    /// The tool's force on the part split against the (real, if known) surface normal:
    /// tangential and normal magnitude.
    tangential: f64,
    normal: f64,
}

impl<P: Plant> Session<'_, P> {
    /// A hybrid force/position step: ramp the force, settle, then follow the path.
    /// Returns how it ended with the metrics gathered up to then.
    pub(super) fn hybrid(&mut self, h: &HybridStep) -> (StepOutcome, Option<HybridMetrics>) {
        let mut metrics = None;
        let outcome = self.run_hybrid(h, &mut metrics).unwrap_or_else(StepOutcome::Stopped);
        (outcome, metrics)
    }

    fn run_hybrid(&mut self, h: &HybridStep, out: &mut Option<HybridMetrics>) -> Result<StepOutcome, StopReason> {
        let policy = self.options.policy.unwrap_or(h.policy);
        self.ctrl.set_policy(policy);
        self.ctrl.gains = h.gains;
        // A hold does not move, whatever `--speed` says.
        let speed = if h.kind == HybridKind::Hold {
            0.0
        } else {
            self.options.speed.unwrap_or(h.speed)
        };
        let layout = self.layout(h, speed);
        let dt = self.plant.period();
        let metrics = out.insert(HybridMetrics::new(policy, speed, h.force_ref, h.switching));
        metrics.min_corners = self.plant.observer().map(|_| 4);
        metrics.path_length = layout.path.length();
        metrics.face_tool = matches!(self.plan.tool.shape, crate::plan::ShapeSpec::Box { .. });
        let mut phase = Phase::first(h, &layout, dt);
        self.watch = Some(Watch {
            frame: layout.frame,
            surface: layout.surface,
            switching: h.switching,
            force_ref: h.force_ref,
            point: self.current_pose().translation.vector,
            speed,
        });
        let began = self.current_pose().translation.vector;
        let force_axes = Vector3::from(h.switching.s_f.map(f64::from));
        let mut loss = Loss::new(self.pressed, began, layout.frame.rotation * contact_normal(h));
        let mut attempts = 0u64;
        let mut k = 0usize;
        while k < phase.ticks {
            k += 1;
            let t = k as f64 * dt;
            let moving = t > phase.settle;
            let (target, p, v, a, along) = self.reference(h, &layout, &phase, t);
            if !layout.turns.is_empty() {
                // On a face the task frame turns along the path: forces, tilt and deviation
                // are measured in the frame where the tool is.
                let here = layout.frame_at(along);
                let real = self.plant.observer().map_or(here, |o| o.actual_surface(&here));
                if let Some(w) = self.watch.as_mut() {
                    (w.frame, w.surface) = (here, real);
                }
            }
            let cmd = self.task_tick_unsupervised(&target)?;
            let m = self.measure(&self.watch_at(p));
            let deviation = path_deviation(&target.task_frame, &h.switching, &cmd, &p);
            // The always-on limits, then the step's own; the tick's sample is shown first,
            // so the tick that stops the run is in the log with its values.
            let verdict = self
                .supervise(&cmd)
                .and_then(|()| supervise(h, &m, moving.then_some(deviation)));
            // The tick that trips a limit is counted too: the step's peak is then at least
            // the value its stop names (a tester read `peak tilt 4.985°` beside "tilt limit
            // 5.0° exceeded (5.00°)").
            let counted = moving && t <= phase.settle + phase.profile.duration();
            self.sample(StepSample {
                time: self.plant.time(),
                step: self.step_index.saturating_sub(1),
                applied: m.applied,
                tilt: m.tilt,
                touching: m.touching,
                deviation,
                counted,
                speed,
            });
            if let Some(w) = self.watch.as_mut() {
                w.point = p;
            }
            if verdict.is_err() && counted {
                Self::count_tick(metrics, &m, deviation, a, v, dt);
            }
            verdict?;
            // Watched in every phase (ramp, settle, path, tail), not only while counted.
            let pushed = (layout.frame.rotation.inverse() * (cmd.pose.translation.vector - began))
                .component_mul(&force_axes)
                .norm();
            let held = phase.held_before + (t - phase.settle).max(0.0);
            let tcp = self.current_pose().translation.vector;
            let sensed = along_command(&m, &target.wrench);
            let feel = feels(sensed);
            let waited = loss.tick(pressing(m.touching, sensed), tcp, dt, pushed, along, held);
            // Every tick (it tracks the TCP), but one loss a tick.
            let fell = loss.falling(tcp, dt, v, feel, (along, held), waited);
            if counted {
                Self::count_tick(metrics, &m, deviation, a, v, dt);
            }
            if !(waited || fell) {
                continue;
            }
            if !matches!(h.on_contact_lost, OnContactLost::Retry { .. }) {
                self.notes.push(loss_note(fell, m.touching, feel));
            }
            match h.on_contact_lost {
                OnContactLost::Abort => return Err(StopReason::ContactLost),
                OnContactLost::Skip => {
                    self.hold = self.current_pose();
                    return Ok(StepOutcome::Skipped("contact lost".into()));
                }
                OnContactLost::Retry { times } => {
                    phase = self.recover(h, &layout, &mut loss, &mut attempts, times)?;
                    k = 0;
                }
            }
        }
        self.hold = self.current_pose();
        if self
            .measure(&self.watch_at(self.current_pose().translation.vector))
            .touching
        {
            self.press = Some(super::teach::Press {
                task_frame: layout.task_rotation(layout.path.length()),
                switching: h.switching,
                wrench: layout.s.component_mul(&layout.wrench_ref),
                policy,
                gains: h.gains,
            });
        }
        Ok(StepOutcome::Done)
    }

    /// `on contact_lost retry`: re-approach (runtime/recovery.rs) until the contact is back
    /// or the step's `times` attempts are used; the phase the step goes on with: from where
    /// the contact was lost, the force ramped from what the re-approach left.
    fn recover(
        &mut self,
        h: &HybridStep,
        l: &Layout,
        loss: &mut Loss,
        attempts: &mut u64,
        times: u64,
    ) -> Result<Phase, StopReason> {
        let n_task = contact_normal(h);
        let axis = (h.switching.s_f.iter().filter(|s| **s == 1).count() == 1)
            .then(|| n_task.iamax())
            .filter(|i| h.switching.s_f[*i] == 1);
        let target: f64 = (0..3)
            .map(|i| f64::from(h.switching.s_f[i]) * h.force_ref[i].abs())
            .sum();
        let step_ahead = super::recovery::footprint(&self.plan.tool.shape);
        let mut along = loss.lost_along;
        loop {
            if *attempts >= times {
                return Err(StopReason::ContactLostTooOften {
                    losses: loss.losses,
                    retries: times,
                });
            }
            *attempts += 1;
            let point = l.path.at(along).0;
            let r = self.reapproach(&super::recovery::Reapproach {
                frame: l.frame.rotation,
                normal: l.frame.rotation * n_task,
                point,
                touched: loss.surface,
                orientation: l.task_rotation(along) * l.tool_in_frame,
                axis,
                target,
                attempt: *attempts,
                of: times,
                path_at: along,
            })?;
            if r.regained.is_some() {
                break;
            }
            // No surface here: the next attempt one footprint further along the path.
            along = (along + step_ahead).min(l.path.length());
        }
        loss.regained(self.current_pose().translation.vector);
        // The force loop starts afresh: its integral wound up while nothing pushed back.
        self.ctrl.reset();
        self.ctrl.set_policy(self.options.policy.unwrap_or(h.policy));
        self.ctrl.gains = h.gains;
        let applied = self.applied_wrench(&l.frame.rotation);
        Ok(Phase::resume(h, l, loss, along, &applied, self.plant.period()))
    }

    /// The step's watch with the path point of this tick.
    fn watch_at(&self, p: Vector3<f64>) -> Watch {
        let mut w = self.watch.unwrap_or(Watch {
            frame: Isometry3::identity(),
            surface: Isometry3::identity(),
            switching: Switching::motion_only(),
            force_ref: [0.0; 3],
            point: p,
            speed: 0.0,
        });
        w.point = p;
        w
    }

    /// One braking tick after a stop in a hybrid step, sampled like the step's ticks (not
    /// counted): the log and the plots show the force while the arm comes to rest.
    pub(super) fn sample_braking(&mut self) {
        let Some(w) = self.watch else {
            return;
        };
        let m = self.measure(&w);
        let tcp = self.current_pose().translation.vector;
        let deviation = (w.frame.rotation.inverse() * (tcp - w.point))
            .component_mul(&Vector3::from(w.switching.s_p.map(f64::from)))
            .norm();
        self.sample(StepSample {
            time: self.plant.time(),
            step: self.step_index.saturating_sub(1),
            applied: m.applied,
            tilt: m.tilt,
            touching: m.touching,
            deviation,
            counted: false,
            speed: w.speed,
        });
    }

    /// Add one measured tick to the step's metrics.
    fn count_tick(metrics: &mut HybridMetrics, m: &Measured, deviation: f64, a: f64, v: f64, dt: f64) {
        metrics.record(&m.applied, m.tilt, m.touching, deviation, dt);
        metrics.peak_speed = metrics.peak_speed.max(v);
        if let (true, Some(c)) = (m.touching, m.corners) {
            metrics.record_corners(c);
        }
        if let (true, Some(n)) = (m.touching, m.points) {
            metrics.record_points(n);
        }
        // Sensed friction: tangential over normal contact force while cruising.
        if a == 0.0 && v > 0.0 && m.touching {
            metrics.record_friction(m.tangential, m.normal);
        }
    }

    /// The step's frames, targets and path, starting where the tool really is.
    fn layout(&self, h: &HybridStep, speed: f64) -> Layout {
        let frame = from_pose(&h.frame_pose);
        // The step's frame carried onto the real part (its deviation), for tilt and the
        // friction decomposition: the controller never sees this.
        let surface = self.plant.observer().map_or(frame, |o| o.actual_surface(&frame));
        let [x, y, z, w] = h.orientation;
        let tool_in_frame = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        let turns = crate::plan::surface::turns(&h.path);
        let s = crate::control::switching::s_vector(&h.switching);
        let [fx, fy, fz] = h.force_ref;
        let [mx, my, mz] = h.moment_ref;
        let wrench_ref = Vector6::new(fx, fy, fz, mx, my, mz);
        // The path in world, its first point replaced on the position axes by where the
        // tool is.
        let here = frame
            .inverse_transform_point(&Point3::from(self.current_pose().translation.vector))
            .coords;
        let mut points: Vec<Vector3<f64>> = h.path.waypoints.iter().map(|p| Vector3::from(*p)).collect();
        if let Some(first) = points.first_mut() {
            for i in 0..3 {
                if h.switching.s_p[i] == 1 {
                    first[i] = here[i];
                }
            }
        }
        let world_pts: Vec<Vector3<f64>> = points.iter().map(|p| (frame * Point3::from(*p)).coords).collect();
        let path = Polyline::new(&world_pts);
        let profile = match h.path.pattern {
            PathPattern::Hold { duration } => Profile::dwell(duration),
            _ => Profile::new(path.length(), speed, h.accel),
        };
        Layout {
            frame,
            surface,
            tool_in_frame,
            turns,
            s,
            wrench_ref,
            f0: ramp_start(&self.applied_wrench(&frame.rotation), &wrench_ref, self.left),
            left: self.left,
            path,
            profile,
            speed,
        }
    }

    /// S701–S703: the reference at time `t` into the phase, with the path point, the
    /// profile's speed and acceleration there, and the arc length.
    fn reference(&self, h: &HybridStep, l: &Layout, ph: &Phase, t: f64) -> (Target, Vector3<f64>, f64, f64, f64) {
        let moving = t > ph.settle;
        let (sp, v, a) = if moving {
            ph.profile.at(t - ph.settle)
        } else {
            (0.0, 0.0, 0.0)
        };
        let along = ph.s0 + sp;
        let (p, tangent) = l.path.at(along);
        let task = l.task_rotation(along);
        // Force ramps from what the approach left to the target (docs/method.md §10).
        let ramp = if h.ramp > 0.0 { (t / h.ramp).min(1.0) } else { 1.0 };
        let wrench = l.s.component_mul(&(ph.f0 + (l.wrench_ref - ph.f0) * ramp));
        let (vel, acc) = (tangent * v, tangent * a);
        let tangent_task = task.inverse() * tangent;
        // F̂_d from the load the sensor measures now (docs/method.md §11.10).
        let measured = self.applied_wrench(&task);
        let friction = crate::control::friction::compensation(h.friction, &h.switching, &measured, &tangent_task, v);
        let target = Target {
            task_frame: task,
            pose: Isometry3::from_parts(Translation3::from(p), task * l.tool_in_frame),
            velocity: Vector6::new(vel.x, vel.y, vel.z, 0.0, 0.0, 0.0),
            acceleration: Vector6::new(acc.x, acc.y, acc.z, 0.0, 0.0, 0.0),
            switching: h.switching,
            wrench,
            friction,
        };
        (target, p, v, a, along)
    }

    /// S706: what the tick did — from the simulator's ground truth when there is one,
    /// else from the sensor and the kinematics alone.
    fn measure(&self, l: &Watch) -> Measured {
        let applied = self.applied_wrench(&l.frame.rotation);
        let n = l.surface.rotation * Vector3::z();
        let split = |force_on_part: Vector3<f64>| {
            let normal = force_on_part.dot(&n);
            ((force_on_part - n * normal).norm(), normal.abs())
        };
        match self.plant.observer() {
            Some(o) => {
                let contact = o.contact();
                let face = o.tool_face_pose().rotation * Vector3::z();
                let (tangential, normal) = split(contact.force);
                Measured {
                    applied,
                    tilt: face.angle(&n),
                    tilt_about: l.frame.rotation.inverse() * face.cross(&n),
                    touching: contact.touching(),
                    corners: Some(contact.corner_count()),
                    points: Some(contact.points),
                    tangential,
                    normal,
                }
            }
            None => {
                let face = self.current_pose().rotation * Vector3::z();
                let force_world = l.frame.rotation * Vector3::new(applied[0], applied[1], applied[2]);
                let (tangential, normal) = split(force_world);
                let target: f64 = (0..3)
                    .map(|i| f64::from(l.switching.s_f[i]) * l.force_ref[i].abs())
                    .sum();
                Measured {
                    applied,
                    tilt: face.angle(&n),
                    tilt_about: l.frame.rotation.inverse() * face.cross(&n),
                    touching: normal > CONTACT_FRACTION * target,
                    corners: None,
                    points: None,
                    tangential,
                    normal,
                }
            }
        }
    }
}

/// Where the force ramp starts: the force the approach left, but on the force axes never
/// beyond the target or the force the step before left the tool pressing with (`left`, N),
/// whichever is larger, nor past zero: a heavy tool's touchdown reads as an impact spike of
/// about `m v / dt` on the sensor (40 N for 2 kg at 20 mm/s), which is no force to start
/// pressing from (docs/method.md §10), while a lighter target after a harder press ramps
/// down to it (a 1 N hold after an 8 N guard had jumped to 1 N, the felt sprang off and
/// the contact was lost: tester round 6). Moments start where they are.
fn ramp_start(applied: &Vector6<f64>, target: &Vector6<f64>, left: f64) -> Vector6<f64> {
    let mut f0 = *applied;
    for i in 0..3 {
        let reach = |t: f64| if t == 0.0 { 0.0 } else { t.signum() * t.abs().max(left) };
        let (lo, hi) = (reach(target[i]).min(0.0), reach(target[i]).max(0.0));
        f0[i] = f0[i].clamp(lo, hi);
    }
    f0
}

/// Which watch saw a contact loss that ends the step, for its summary: the summary's
/// "contact lost … s" counts the ticks with no touch at all, which a light touch or a fall
/// need not have.
fn loss_note(fell: bool, touching: bool, feel: Option<f64>) -> String {
    let felt = feel.map_or(String::new(), |f| {
        format!(", feeling {:.0} % of its force", Num(100.0 * f))
    });
    if fell {
        format!("the contact was lost as the tool fell off the part{felt}")
    } else if touching {
        format!("the contact was lost: the tool touched with under 10 % of its force for 50 ms{felt}")
    } else {
        "the contact was lost: nothing touched the tool for 50 ms".to_string()
    }
}

/// The share of the force commanded now (the ramped reference) that the sensor feels along
/// it; `None` when none is commanded.
fn feels(sensed: Option<(f64, f64)>) -> Option<f64> {
    sensed.map(|(felt, wanted)| felt / (wanted * wanted))
}

/// The sensed force dotted with the commanded one (N², unnormalised), and the commanded
/// force's magnitude (N); `None` when none is commanded.
fn along_command(m: &Measured, wrench: &Vector6<f64>) -> Option<(f64, f64)> {
    let commanded = wrench.fixed_rows::<3>(0).into_owned();
    let wanted = commanded.norm();
    (wanted > 0.0).then(|| (m.applied.fixed_rows::<3>(0).dot(&commanded), wanted))
}

/// Whether the tool still presses on the part, as a force controller can tell: it touches
/// something and the sensor feels at least [`CONTACT_FRACTION`] of the force commanded now
/// (the ramped reference), along that force. A tool sliding off a part's end rubs its rim
/// with its side as it falls (tester round 5, n3f: the contact came and went for 120 ms
/// while the tool fell 28 mm onto the flange below and stopped at 310 N); a touch that
/// carries no pressing force is not a contact the step can work with, so it does not reset
/// the loss debounce. A step commanding no force (`force z 0 N`) presses when it touches.
fn pressing(touching: bool, sensed: Option<(f64, f64)>) -> bool {
    touching && sensed.is_none_or(|(felt, wanted)| felt >= CONTACT_FRACTION * wanted * wanted)
}

/// The contact normal, task frame: the direction the tool presses in (the force targets on
/// the force-controlled axes), the frame's z without one.
fn contact_normal(h: &HybridStep) -> Vector3<f64> {
    let f = h.pressing_force();
    if f.norm() > 0.0 {
        f.normalize()
    } else {
        Vector3::z()
    }
}

/// How far the TCP is from the path point on the position-controlled axes, m.
fn path_deviation(task: &UnitQuaternion<f64>, s: &Switching, cmd: &Command, p: &Vector3<f64>) -> f64 {
    (task.inverse() * (cmd.pose.translation.vector - p))
        .component_mul(&Vector3::from(s.s_p.map(f64::from)))
        .norm()
}

/// The step's protective limits on the measured wrench, the tilt and (while the path
/// runs) the path deviation.
fn supervise(h: &HybridStep, m: &Measured, deviation: Option<f64>) -> Result<(), StopReason> {
    let force = m.applied.fixed_rows::<3>(0).norm();
    let moment = m.applied.fixed_rows::<3>(3).norm();
    if force > h.limits.force {
        return Err(StopReason::ForceLimit {
            limit: h.limits.force,
            measured: force,
            axis: super::stop::dominant_axis(&m.applied.fixed_rows::<3>(0).into()),
        });
    }
    if moment > h.limits.moment {
        return Err(StopReason::MomentLimit {
            limit: h.limits.moment,
            measured: moment,
            axis: super::stop::dominant_axis(&m.applied.fixed_rows::<3>(3).into()),
        });
    }
    if m.tilt > h.limits.tilt {
        return Err(StopReason::TiltLimit {
            limit: h.limits.tilt,
            measured: m.tilt,
            axis: super::stop::dominant_axis(&m.tilt_about),
        });
    }
    match deviation {
        Some(d) if d > h.limits.deviation => Err(StopReason::PathDeviation {
            limit: h.limits.deviation,
            measured: d,
        }),
        _ => Ok(()),
    }
}
