//! `tactus bench sim`'s logging half: what the full log costs the whiteboard closed loop,
//! with a free second core and with everything on one core (issue 20 item 4, goal ≤ 10 %).
//!
//! On one core the honest figure is the whole run's CPU time, logged over plain, with the
//! run (control thread, and the writer thread when there is one) pinned to a single CPU:
//! summing the threads' CPU measured while each had a core of its own counts cache
//! misses and wake-ups that one core does not have, and misses the ones it has.

use super::bench::anchor;
use crate::log::{thread_cpu_time, LogReport, WriterMode};
use crate::plan::Plan;
use std::time::Instant;

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One run of `plan` logged to a temporary file (`None`: plain): simulated seconds, wall
/// seconds, the CPU seconds of the control thread and of the writer thread (0 without
/// one), and the report.
type Measured = (f64, f64, (f64, f64), Option<LogReport>);

fn measured_run(plan: &Plan, log: Option<WriterMode>, tag: &str) -> Result<Measured, String> {
    let path = std::env::temp_dir().join(format!("tactus-bench-{}-{tag}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let (t, c) = (Instant::now(), thread_cpu_time());
    let mut session =
        crate::runtime::Session::simulated(plan, crate::runtime::RunOptions::default()).map_err(|e| e.to_string())?;
    let mut recorder = match log {
        Some(writer) => {
            let options = crate::log::LogOptions {
                file: Some(path.clone()),
                writer,
                ..Default::default()
            };
            Some(crate::log::RunLog::start(plan, &options).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    if let Some(r) = recorder.as_mut() {
        session.record_to(r);
    }
    let duration = session.run().duration;
    let report = match recorder {
        Some(r) => Some(r.finish().map_err(|e| e.to_string())?),
        None => None,
    };
    let wall = t.elapsed().as_secs_f64();
    let control = thread_cpu_time().zip(c).map_or(f64::NAN, |(b, a)| b - a);
    let writer = report.as_ref().and_then(|r| r.stats.cpu).unwrap_or(0.0);
    let _ = std::fs::remove_file(&path);
    Ok((duration, wall, (control, writer), report))
}

/// The closed loop plain and with the full log (every topic, MCAP with the default
/// compression) written to a temporary file, interleaved so both see the same load: first
/// with the second core free for the writer thread, then on one core.
pub fn log_bench(plan: &Plan, runs: usize) {
    if let Err(e) = free_core(plan, runs) {
        tell!("error: {e}");
        return;
    }
    match pin::only_first_cpu() {
        Some(restore) => {
            let result = one_core(plan, runs);
            restore.apply();
            if let Err(e) = result {
                tell!("error: {e}");
            }
        }
        None => say!("logging on one core: not measured (this system cannot pin a thread to one CPU)"),
    }
}

/// With a free second core: the writer thread runs beside the loop, so the wall time shows
/// only the control thread's share; the writer's CPU a tick is printed beside it.
fn free_core(plan: &Plan, runs: usize) -> Result<(), String> {
    let (mut wall, mut control, mut writer_us, mut rate, mut size) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0.0);
    for i in 0..runs {
        let (_, pw, (pc, _), _) = measured_run(plan, None, "plain")?;
        let (duration, lw, (lc, _), report) = measured_run(plan, Some(WriterMode::Thread), &format!("free{i}"))?;
        let report = report.ok_or("no log report")?;
        wall.push(lw / pw);
        control.push(lc / pc);
        writer_us.extend(report.stats.cpu.map(|c| 1e6 * c / (duration * 1e3)));
        rate.push(report.stats.messages() as f64 / lw);
        size = report.bytes as f64 / 1e6 / duration;
    }
    let w = median(&mut wall);
    say!(
        "closed loop with full logging, second core free (MCAP, --log-compression {}, {} topics, writer thread): \
         run time +{:.1} % (median of {runs} pairs); control thread CPU +{:.1} %, writer thread {:.1} µs CPU per tick \
         (on its own core: not what one core costs, see below); {:.0} messages/s, {size:.2} MB per simulated second",
        crate::log::mcap::Compression::default().name(),
        crate::log::TOPICS.len(),
        100.0 * (w - 1.0),
        100.0 * (median(&mut control) - 1.0),
        median(&mut writer_us),
        median(&mut rate)
    );
    say!(
        "  against the goal of ≤ {} %: {:.2}× the goal with a free second core",
        anchor::LOG_GOAL_PERCENT,
        100.0 * (w - 1.0) / anchor::LOG_GOAL_PERCENT
    );
    Ok(())
}

/// Everything pinned to one CPU: plain, logged inline (the default there) and logged
/// through a writer thread on the same CPU, in rotating order; then plain and inline again
/// with a busy loop competing for that CPU. Ratios are taken pair by pair, then the median.
fn one_core(plan: &Plan, runs: usize) -> Result<(), String> {
    let cpu = pin::current_single_cpu().map_or("?".to_string(), |c| c.to_string());
    let auto = WriterMode::Auto.resolve();
    let mut ratios = [Vec::new(), Vec::new(), Vec::new(), Vec::new()];
    let mut handovers = [0u64; 2];
    for i in 0..runs {
        let mut cells = [(0.0, 0.0); 3];
        for k in 0..3 {
            let which = (i + k) % 3;
            let mode = [None, Some(WriterMode::Inline), Some(WriterMode::Thread)][which];
            let (_, wall, (control, writer), report) = measured_run(plan, mode, &format!("one{i}-{which}"))?;
            cells[which] = (control + writer, wall);
            if let (Some(r), Some(h)) = (report, which.checked_sub(1)) {
                handovers[h] = r.stats.handovers;
            }
        }
        for (j, cell) in cells[1..].iter().enumerate() {
            ratios[2 * j].push(cell.0 / cells[0].0);
            ratios[2 * j + 1].push(cell.1 / cells[0].1);
        }
    }
    let [mut inline_cpu, mut inline_wall, mut thread_cpu, mut thread_wall] = ratios;
    let pct = |r: f64| 100.0 * (r - 1.0);
    let (ic, tc) = (median(&mut inline_cpu), median(&mut thread_cpu));
    say!(
        "logging on one core (the run pinned to CPU {cpu}, {runs} rotations, medians of the ratios to the plain run): \
         inline (what a one-core run gets: {auto:?}) CPU +{:.1} %, wall +{:.1} %; writer thread on the same CPU \
         ({} hand-overs) CPU +{:.1} %, wall +{:.1} %",
        pct(ic),
        pct(median(&mut inline_wall)),
        handovers[1],
        pct(tc),
        pct(median(&mut thread_wall)),
    );
    let (mut busy_cpu, mut busy_wall) = (Vec::new(), Vec::new());
    let spinner = pin::Spinner::start();
    for i in 0..runs {
        let (_, pw, (pc, _), _) = measured_run(plan, None, "busy-plain")?;
        let (_, lw, (lc, lwc), _) = measured_run(plan, Some(WriterMode::Auto), &format!("busy{i}"))?;
        busy_cpu.push((lc + lwc) / pc);
        busy_wall.push(lw / pw);
    }
    spinner.stop();
    let bc = median(&mut busy_cpu);
    say!(
        "  with a busy loop competing for CPU {cpu}: CPU +{:.1} %, wall +{:.1} %",
        pct(bc),
        pct(median(&mut busy_wall))
    );
    say!(
        "  against the goal of ≤ {} % on one core: CPU {:.2}× the goal (inline), {:.2}× with the busy loop",
        anchor::LOG_GOAL_PERCENT,
        pct(ic) / anchor::LOG_GOAL_PERCENT,
        pct(bc) / anchor::LOG_GOAL_PERCENT
    );
    Ok(())
}

/// Pinning the calling thread (and the threads it starts, which inherit its affinity) to
/// one CPU, and a busy loop on it.
mod pin {
    /// The calling thread's affinity before it was pinned.
    pub struct Restore {
        #[cfg(target_os = "linux")]
        set: libc::cpu_set_t,
    }

    #[cfg(target_os = "linux")]
    fn get() -> Option<libc::cpu_set_t> {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; sched_getaffinity writes at most
        // its size into it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            (libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0).then_some(set)
        }
    }

    #[cfg(target_os = "linux")]
    fn set(set: &libc::cpu_set_t) -> bool {
        // SAFETY: the set lives here and is read for its size only.
        unsafe { libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set) == 0 }
    }

    /// Pin the calling thread to the first CPU it may run on; how to undo it.
    #[cfg(target_os = "linux")]
    pub fn only_first_cpu() -> Option<Restore> {
        let old = get()?;
        // SAFETY: CPU_ISSET / CPU_SET read and write the set on the stack, in range.
        let first = (0..libc::CPU_SETSIZE as usize).find(|&c| unsafe { libc::CPU_ISSET(c, &old) })?;
        // SAFETY: as above.
        let one = unsafe {
            let mut one: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(first, &mut one);
            one
        };
        set(&one).then_some(Restore { set: old })
    }

    #[cfg(not(target_os = "linux"))]
    pub fn only_first_cpu() -> Option<Restore> {
        None
    }

    /// The CPU the calling thread is pinned to, if it is pinned to exactly one.
    #[cfg(target_os = "linux")]
    pub fn current_single_cpu() -> Option<usize> {
        let s = get()?;
        // SAFETY: CPU_ISSET reads the set on the stack, in range.
        let on: Vec<usize> = (0..libc::CPU_SETSIZE as usize)
            .filter(|&c| unsafe { libc::CPU_ISSET(c, &s) })
            .collect();
        (on.len() == 1).then(|| on[0])
    }

    #[cfg(not(target_os = "linux"))]
    pub fn current_single_cpu() -> Option<usize> {
        None
    }

    impl Restore {
        pub fn apply(self) {
            #[cfg(target_os = "linux")]
            {
                let _ = set(&self.set);
            }
        }
    }

    /// A thread spinning on the calling thread's CPU (it inherits the pinning) until stopped.
    pub struct Spinner {
        stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
        thread: Option<std::thread::JoinHandle<()>>,
    }

    impl Spinner {
        pub fn start() -> Spinner {
            use std::sync::atomic::Ordering;
            let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
            let flag = stop.clone();
            let thread = std::thread::Builder::new()
                .name("tactus-bench-busy".into())
                .spawn(move || {
                    let mut x = 0u64;
                    while !flag.load(Ordering::Relaxed) {
                        x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                    }
                })
                .ok();
            Spinner { stop, thread }
        }

        pub fn stop(mut self) {
            self.stop.store(true, std::sync::atomic::Ordering::Relaxed);
            if let Some(t) = self.thread.take() {
                let _ = t.join();
            }
        }
    }
}
