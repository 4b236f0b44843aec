//! The controller's tick allocates nothing (issue 20.2): a tick that waits on the allocator
//! has a tail the allocator's locks, page faults and `mmap`s decide, not the control law.
//! A counting global allocator counts this thread's allocations around each call; a behaviour
//! test, not a timing one. The counter is per thread, so the other tests running beside
//! these in the one test binary are not counted.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use tactus::plan::Policy;

/// The system allocator, counting every allocation and reallocation of the calling thread.
struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

fn count() {
    // `try_with`: a thread being torn down has no counter left, and must still allocate.
    let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
}

// SAFETY: every call is handed to `System` unchanged; counting touches only a const-initialised
// thread-local `Cell`, which neither allocates nor registers a destructor.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        count();
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        count();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// `f`'s result and how many allocations this thread made during it.
fn allocations<R>(f: impl FnOnce() -> R) -> (R, u64) {
    let before = ALLOCATIONS.with(Cell::get);
    let r = f();
    (r, ALLOCATIONS.with(Cell::get) - before)
}

/// The counter sees an allocation (else every test below would pass vacuously).
#[test]
fn the_counter_counts() {
    let (v, n) = allocations(|| std::hint::black_box(vec![1u8; 64]));
    assert_eq!(v.len(), 64);
    assert_eq!(n, 1);
}

/// Every law's hybrid tick, on the bench's whiteboard hold, both as an unrecorded run (the
/// condition number bounded) and as a logged one (exact), the singular-stop check's SVD
/// included, and the joint move's tick: 1,000 ticks each, not one allocation.
#[test]
fn a_controller_tick_allocates_nothing() {
    let (mut c, st, target, measured) = tactus::cli::tick_bench::whiteboard_hold().expect("the bundled arm");
    let frames = c.model.frames(st.q.as_slice());
    for exact in [false, true] {
        c.exact_condition = exact;
        for policy in Policy::ALL {
            c.set_policy(policy);
            c.reset();
            // The first tick of a step sets the warm start and the frozen gains: counted too.
            let (ok, n) = allocations(|| {
                (0..1000).all(|_| {
                    c.tick(&st, &measured, &target, 1e-3).is_ok()
                        && c.tick_at(&frames, &st, &measured, &target, 1e-3).is_ok()
                })
            });
            assert!(ok, "{} ticks", policy.name());
            assert_eq!(
                n,
                0,
                "{} (exact condition {exact}) allocated {n} times in 2,000 ticks",
                policy.name()
            );
        }
    }
    let q_ref = st.q + tactus::robot::dynamics::JointVector::repeat(0.01);
    let zero = tactus::robot::dynamics::JointVector::zeros();
    let (ok, n) = allocations(|| (0..1000).all(|_| c.joint_tick(&st, &q_ref, &zero, &zero, 100.0, 20.0).is_ok()));
    assert!(ok);
    assert_eq!(n, 0, "the joint tick allocated {n} times in 1,000 ticks");
    // The SVD the stop decision falls back on near a singularity, on its own.
    let (jac, _) = c.model.jacobian(&frames, &c.tool);
    let (_, n) = allocations(|| std::hint::black_box(tactus::robot::condition::manipulability(&jac, 6)));
    assert_eq!(n, 0, "the condition number's SVD allocated {n} times");
    // What the tick did before the first pass (docs/performance.md), and a five-joint arm
    // still does: the SVD of a heap copy of J. Counted, so the zeros above are not vacuous.
    let (_, n) = allocations(|| std::hint::black_box(tactus::robot::condition::manipulability(&jac, 5)));
    assert!(n > 0, "the dynamic-size SVD allocated nothing?");
}

/// Allocations between one tick's record and the next: what one tick of the runtime and its
/// plant allocated, by step. The list is reserved up front, so keeping it allocates nothing.
struct PerTick {
    last: u64,
    step: usize,
    ticks: Vec<(usize, u64)>,
}

impl PerTick {
    fn new() -> Self {
        PerTick {
            last: ALLOCATIONS.with(Cell::get),
            step: 0,
            ticks: Vec::with_capacity(200_000),
        }
    }

    /// Ticks that allocated, leaving out each step's first two (its set-up and first tick).
    fn allocating(&self) -> Vec<(usize, usize, u64)> {
        let mut out = Vec::new();
        let mut seen = (usize::MAX, 0);
        for (i, &(step, n)) in self.ticks.iter().enumerate() {
            seen = if seen.0 == step { (step, seen.1 + 1) } else { (step, 0) };
            if seen.1 >= 2 && n > 0 {
                out.push((i, step, n));
            }
        }
        out
    }
}

impl tactus::runtime::Recorder for PerTick {
    fn needs_condition(&self) -> bool {
        false
    }
    fn tick(&mut self, _: &tactus::runtime::TickRecord) {
        let now = ALLOCATIONS.with(Cell::get);
        if self.ticks.len() < self.ticks.capacity() {
            self.ticks.push((self.step, now - self.last));
        }
        self.last = ALLOCATIONS.with(Cell::get);
    }
    fn event(&mut self, e: &tactus::runtime::RunEvent) {
        if let tactus::runtime::RunEvent::StepStarted { step, .. } = e {
            self.step = *step;
        }
        self.last = ALLOCATIONS.with(Cell::get);
    }
}

/// The runtime's tick (reference, supervision, statistics, the controller, the hand-over to
/// the plant) allocates nothing once a step runs: the press-and-slide script against the
/// hand-written gantry of `plant.rs`, which allocates nothing itself, so every allocation
/// counted is the runtime's.
#[test]
fn a_closed_loop_tick_of_the_runtime_allocates_nothing() {
    let p = crate::plant::plan();
    let start = nalgebra::Vector3::from_column_slice(&p.start);
    let mut counter = PerTick::new();
    {
        let mut session = tactus::runtime::Session::new(
            &p,
            crate::plant::Gantry::new(&p, start),
            tactus::runtime::RunOptions::default(),
        );
        session.record_to(&mut counter);
        let result = session.steps(&p.steps);
        assert!(result.is_ok(), "{result:?}");
    }
    assert!(counter.ticks.len() > 1000, "{} ticks", counter.ticks.len());
    let bad = counter.allocating();
    assert!(
        bad.is_empty(),
        "{} of {} ticks allocated (tick, step, allocations): {:?}",
        bad.len(),
        counter.ticks.len(),
        &bad[..bad.len().min(20)]
    );
}

/// The same count on the simulator (rapier) for the record: printed, not asserted, since
/// rapier's multibody allocates its mass matrices and their LU every step
/// (docs/performance.md, "The controller tick", third pass).
#[test]
fn a_simulated_tick_counts_its_allocations() {
    let plan = tactus::plan::compile(
        &tactus::diag::SourceFile::new(tactus::bundled::WIPE_WHITEBOARD_NAME, tactus::bundled::WIPE_WHITEBOARD),
        &tactus::bundled::loader(),
    )
    .0
    .expect("the bundled program");
    let mut counter = PerTick::new();
    {
        let mut session =
            tactus::runtime::Session::simulated(&plan, tactus::runtime::RunOptions::default()).expect("the scene");
        session.record_to(&mut counter);
        let _ = session.run();
    }
    let total: u64 = counter.ticks.iter().map(|t| t.1).sum();
    let allocating = counter.ticks.iter().filter(|t| t.1 > 0).count();
    println!(
        "whiteboard on rapier: {} ticks, {total} allocations ({:.2} a tick), {allocating} ticks allocated",
        counter.ticks.len(),
        total as f64 / counter.ticks.len() as f64
    );
    assert!(!counter.ticks.is_empty());
}
