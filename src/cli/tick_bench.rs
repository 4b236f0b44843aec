//! `tactus bench tick`: the controller's tick timed so that its tail can be read.
//!
//! A p99.9 of a 4 µs call on a shared virtual machine is mostly the machine: a preemption,
//! an interrupt, a steal by the hypervisor. So the bench pins itself to one core
//! (`sched_setaffinity`), warms up, takes many samples, and times a *noise floor* the same
//! way, interleaved sample by sample with the tick: a fixed chain of integer operations
//! calibrated to the tick's median, which allocates nothing, touches no memory and cannot
//! vary by itself. What the tick's tail has above the floor's is the tick's own; the rest
//! is the machine's (docs/performance.md, "The controller tick").

use crate::control::{ArmState, Controller, Target};
use nalgebra::Vector6;
use std::time::Instant;

/// Untimed calls before the samples (caches, branch predictors, the clock's own warm-up).
pub const WARM_UP: usize = 5_000;

/// Order statistics of one set of samples, µs.
#[derive(Clone, Copy, Debug)]
pub struct Tail {
    pub samples: usize,
    pub p50: f64,
    pub p99: f64,
    pub p999: f64,
    pub max: f64,
}

impl Tail {
    /// From samples in nanoseconds (sorted here).
    pub fn of(ns: &mut [u64]) -> Tail {
        ns.sort_unstable();
        let at = |p: f64| {
            ns.get(((ns.len().max(1) - 1) as f64 * p).round() as usize)
                .map_or(f64::NAN, |v| *v as f64 / 1e3)
        };
        Tail {
            samples: ns.len(),
            p50: at(0.5),
            p99: at(0.99),
            p999: at(0.999),
            max: ns.last().map_or(f64::NAN, |v| *v as f64 / 1e3),
        }
    }
}

impl std::fmt::Display for Tail {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p50 {:>6.2}  p99 {:>6.2}  p99.9 {:>7.2}  max {:>8.2} µs  ({} samples)",
            self.p50, self.p99, self.p999, self.max, self.samples
        )
    }
}

/// The CPU set this thread may run on, and a way back to it.
pub struct Pinned {
    /// The core the thread is pinned to (`None`: pinning failed, the reason in `error`).
    pub core: Option<usize>,
    pub error: Option<String>,
    previous: Option<libc::cpu_set_t>,
}

impl Pinned {
    /// Pin the calling thread to `core`, or by default to the highest core it may run on
    /// (core 0 takes most of the interrupts on a Linux guest).
    pub fn to(core: Option<usize>) -> Pinned {
        // SAFETY: cpu_set_t is plain data; sched_{get,set}affinity read/write exactly its size.
        let mut previous: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        let size = std::mem::size_of::<libc::cpu_set_t>();
        if unsafe { libc::sched_getaffinity(0, size, &mut previous) } != 0 {
            return Pinned {
                core: None,
                error: Some(std::io::Error::last_os_error().to_string()),
                previous: None,
            };
        }
        let allowed: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|c| unsafe { libc::CPU_ISSET(*c, &previous) })
            .collect();
        let Some(core) = core.or_else(|| allowed.last().copied()) else {
            return Pinned {
                core: None,
                error: Some("no core in this thread's CPU set".into()),
                previous: None,
            };
        };
        if core >= libc::CPU_SETSIZE as usize {
            return Pinned {
                core: None,
                error: Some(format!("core {core} is past the CPU set's {} cores", libc::CPU_SETSIZE)),
                previous: None,
            };
        }
        let mut set: libc::cpu_set_t = unsafe { std::mem::zeroed() };
        unsafe { libc::CPU_SET(core, &mut set) };
        if unsafe { libc::sched_setaffinity(0, size, &set) } != 0 {
            return Pinned {
                core: None,
                error: Some(format!("core {core}: {}", std::io::Error::last_os_error())),
                previous: None,
            };
        }
        Pinned {
            core: Some(core),
            error: None,
            previous: Some(previous),
        }
    }
}

impl Drop for Pinned {
    /// Back to the CPU set the thread had (`cargo bench` times the closed loop after).
    fn drop(&mut self) {
        if let Some(previous) = &self.previous {
            // SAFETY: as in `Pinned::to`.
            unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), previous) };
        }
    }
}

/// The noise floor's workload: `steps` dependent floating-point multiply-adds on one
/// register, nothing else (no memory, no branch but the loop's). Floating point because the
/// compiler may not reassociate it: an integer chain of the same shape it rewrites into
/// something shorter. Its time cannot vary by itself; any spread in it is the machine's.
#[inline(never)]
pub fn floor_work(steps: u64) -> f64 {
    let mut x = std::hint::black_box(0.5f64);
    for _ in 0..std::hint::black_box(steps) {
        x = x * 0.999_999_9 + 1e-7;
    }
    x
}

/// Nanoseconds of one call of `f`.
#[inline(always)]
fn time_ns(f: &mut impl FnMut()) -> u64 {
    let t = Instant::now();
    f();
    t.elapsed().as_nanos() as u64
}

/// Steps of [`floor_work`] whose median time is about `target_ns`.
pub fn calibrate_floor(target_ns: f64) -> u64 {
    let mut steps = 1_000u64;
    for _ in 0..6 {
        let mut t: Vec<u64> = (0..501)
            .map(|_| {
                time_ns(&mut || {
                    std::hint::black_box(floor_work(steps));
                })
            })
            .collect();
        let median = Tail::of(&mut t).p50 * 1e3;
        if median > 0.0 {
            steps = ((steps as f64 * target_ns / median).round() as u64).clamp(1, 1 << 30);
        }
    }
    steps
}

/// `samples` timings of `tick` and of the floor's workload, interleaved one by one after
/// [`WARM_UP`] untimed rounds of both: the two see the same machine.
pub fn tick_and_floor(samples: usize, steps: u64, mut tick: impl FnMut()) -> (Tail, Tail) {
    let mut floor = || {
        std::hint::black_box(floor_work(steps));
    };
    for _ in 0..WARM_UP {
        tick();
        floor();
    }
    let (mut a, mut b) = (Vec::with_capacity(samples), Vec::with_capacity(samples));
    for _ in 0..samples {
        a.push(time_ns(&mut tick));
        b.push(time_ns(&mut floor));
    }
    (Tail::of(&mut a), Tail::of(&mut b))
}

/// Median, p99 and p99.9 of `n` timed calls after a warm-up of as many (at most
/// [`WARM_UP`]), µs.
pub fn time_us3(n: usize, f: impl FnMut()) -> (f64, f64, f64) {
    timed_us3(n, WARM_UP.min(n), f)
}

/// Median, p99 and p99.9 of `n` timed calls after `warm` untimed ones, µs.
pub fn timed_us3(n: usize, warm: usize, mut f: impl FnMut()) -> (f64, f64, f64) {
    for _ in 0..warm {
        f();
    }
    let mut t: Vec<u64> = (0..n).map(|_| time_ns(&mut f)).collect();
    let tail = Tail::of(&mut t);
    (tail.p50, tail.p99, tail.p999)
}

/// The controller of `programs/wipe_whiteboard.tact` holding the eraser on the board, in
/// the middle of a wipe (case 1, as an unrecorded run: the condition number bounded): the
/// state, the reading and the target of one hybrid tick. Shared by `bench tick` and the
/// allocation test (tests/it/alloc_free.rs).
pub fn whiteboard_hold() -> Option<(Controller, ArmState, Target, Vector6<f64>)> {
    use crate::plan::Switching;
    use crate::robot::dynamics::JointVector;
    use nalgebra::{Isometry3, UnitQuaternion};
    let model = crate::robot::RobotModel::from_urdf_str(crate::bundled::RPY6_URDF, None).ok()?;
    let arm: Vec<f64> = model.joints.iter().map(|j| j.armature).collect();
    let damp: Vec<f64> = model.joints.iter().map(|j| j.damping).collect();
    let mut c = Controller::new(model.clone(), Isometry3::translation(0.0, 0.0, 0.045), &arm, &damp);
    let q = JointVector::from_column_slice(&[0.2, 0.7, 1.48, 0.1, -0.61, 0.3, 0.0]);
    let st = ArmState {
        q,
        qd: JointVector::from_column_slice(&[0.1, -0.2, 0.1, 0.3, -0.1, 0.2, 0.0]),
    };
    let pose = model.tip_pose(q.as_slice()) * c.tool;
    let target = Target {
        task_frame: UnitQuaternion::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
        pose,
        velocity: Vector6::new(0.0, 0.5, 0.0, 0.0, 0.0, 0.0),
        acceleration: Vector6::zeros(),
        switching: Switching::from_selected([false, false, true], [true, true, false]),
        wrench: Vector6::new(0.0, 0.0, 10.0, 0.0, 0.0, 0.0),
        friction: Vector6::zeros(),
    };
    let measured = Vector6::new(0.1, -0.2, 9.8, 0.01, -0.02, 0.0);
    // As in an unrecorded run (tactus run without --log): the condition number is bounded,
    // not computed, where the bound proves the arm is not singular; a logged run adds the
    // SVD ("condition number" in the bench).
    c.exact_condition = false;
    Some((c, st, target, measured))
}
