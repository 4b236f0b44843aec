//! Plots of hybrid steps (`tactus run --plot`): the plotted series are the samples the run
//! summary is computed from, and the figures are written as SVG and PNG.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use tactus::log::{plot, series::SeriesRecorder};
use tactus::plan::Policy;
use tactus::runtime::{Fanout, Recorder, RunEvent, RunOptions, RunSummary, Session, StepSample, TickRecord};

use crate::common::program_plan as plan;

/// Every tick's measured wrench and every step sample, in order.
#[derive(Default)]
struct Ticks {
    ticks: Vec<(f64, usize, [f64; 6])>,
    samples: Vec<StepSample>,
}

impl Recorder for Ticks {
    fn tick(&mut self, r: &TickRecord) {
        self.ticks.push((r.time, r.step, r.measured.into()));
    }
    fn event(&mut self, _: &RunEvent) {}
    fn sample(&mut self, s: &StepSample) {
        self.samples.push(*s);
    }
}

fn run(plan: &tactus::plan::Plan, options: RunOptions) -> (RunSummary, SeriesRecorder, Ticks) {
    let mut series = SeriesRecorder::new(plan);
    let mut ticks = Ticks::default();
    let mut fanout = Fanout(vec![&mut series, &mut ticks]);
    let mut session = Session::simulated(plan, options).expect("scene");
    session.record_to(&mut fanout);
    let summary = session.run();
    drop(fanout);
    (summary, series, ticks)
}

/// The figures a plot's header shows (and a reader would compute from its curves) are the
/// summary's: the same ticks (the moving phase), the same values.
fn assert_series_match_summary(summary: &RunSummary, series: &SeriesRecorder) {
    let hybrid: Vec<_> = summary
        .steps
        .iter()
        .enumerate()
        .filter(|(_, s)| s.metrics.is_some())
        .collect();
    assert_eq!(series.steps().len(), hybrid.len(), "one series per hybrid step");
    for (s, (index, report)) in series.steps().iter().zip(hybrid) {
        let m = report.metrics.as_ref().unwrap();
        assert_eq!(s.step, index);
        assert_eq!(s.counted().count(), m.samples, "step {}: moving-phase ticks", index + 1);
        let rms = s.rms_force_error().unwrap();
        // The plotted target is the ramped one, equal to the step's target after the ramp
        // up to rounding in the ramp's arithmetic.
        assert!(
            (rms - m.rms_error()).abs() < 1e-9,
            "step {}: RMS {rms} vs summary {}",
            index + 1,
            m.rms_error()
        );
        assert_eq!(s.peak_tilt().unwrap(), m.peak_tilt(), "step {}: peak tilt", index + 1);
        let max_error = s.counted().map(|r| s.force_error(r)).fold(0.0, f64::max);
        assert!((max_error - m.max_error()).abs() < 1e-9);
        // Outside the moving phase the series goes on (landing, settle, hold) uncounted.
        assert!(s.rows.len() > m.samples);
    }
}

#[test]
fn plotted_series_reproduce_the_summary_figures() {
    for name in ["wipe_whiteboard", "deburr_edge"] {
        let p = plan(name);
        let (summary, series, _) = run(&p, RunOptions::default());
        assert!(summary.ok(), "{summary}");
        assert_series_match_summary(&summary, &series);
    }
}

/// After a protective stop the tick that broke the limit is plotted and counted, as in the
/// summary (the step's peak is then at least the value the stop names: a tester read
/// `peak tilt 4.985°` beside "tilt limit 5.0° exceeded (5.00°)"); the braking after it is
/// plotted too, uncounted.
#[test]
fn a_stopped_step_is_plotted_up_to_the_stop() {
    let p = plan("wipe_whiteboard");
    let options = RunOptions {
        policy: Some(Policy::Case2),
        ..Default::default()
    };
    let (summary, series, _) = run(&p, options);
    let stop = summary.stop.as_ref().expect("case 2 tips over");
    assert_series_match_summary(&summary, &series);
    let s = &series.steps()[0];
    assert_eq!(
        s.stop.as_ref().map(|m| (m.time, m.text.clone())),
        Some((stop.time, stop.to_string()))
    );
    let at_stop = s.rows.iter().find(|r| r.time == stop.time).expect("the stop's tick");
    assert!(at_stop.counted && at_stop.tilt > s.limits.unwrap().tilt);
    assert_eq!(s.peak_tilt().unwrap(), at_stop.tilt);
    // And the summary: the stopped step's peak tilt is the tilt its stop measured.
    let json = serde_json::to_value(&summary).unwrap();
    let measured = json["stop"]["reason"]["measured"].as_f64().unwrap();
    let stopped = json["steps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|st| st["metrics"]["tilt"]["max"].is_f64() && st["outcome"].to_string().contains("stopped"));
    let peak = stopped.expect("the stopped hybrid step")["metrics"]["tilt"]["max"]
        .as_f64()
        .unwrap();
    assert_eq!(peak, measured, "{json}");
    assert!(s.rows.iter().filter(|r| r.time > stop.time).all(|r| !r.counted));
}

/// The bundled whiteboard wipe with its step's force limit lowered to 9 N (under its 10 N
/// target) in the plan: the step's limit lowers the always-on one, which judges the tick
/// before the step does. (Written in the script, the checker refuses it: E110.)
fn force_stopped() -> tactus::plan::Plan {
    let mut p = plan("wipe_whiteboard");
    for s in &mut p.steps {
        if let tactus::plan::StepKind::Hybrid(h) = &mut s.kind {
            h.limits.force = 9.0;
        }
    }
    p
}

/// Issue 17.5: the tick that triggers a stop is in the log and the plot with the value the
/// stop names, and the braking after it shows the force the tool still applies (it stays on
/// the board), not 0 N.
#[test]
fn the_tick_that_stops_the_run_and_the_braking_are_in_the_log_and_the_plot() {
    let p = force_stopped();
    let (summary, series, t) = run(&p, RunOptions::default());
    let stop = summary.stop.as_ref().expect("the 9 N limit stops the wipe");
    let tactus::runtime::StopReason::ForceLimit { measured, .. } = stop.reason else {
        panic!("{summary}");
    };
    // The tick record's measured wrench (the log's `/tick.measured`) at the stop's tick is the value the stop names.
    let (_, _, w) = t
        .ticks
        .iter()
        .find(|k| k.0 == stop.time)
        .expect("the stop's tick is logged");
    let logged = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
    assert!((logged - measured).abs() < 0.05, "logged {logged} N, stop {measured} N");
    // The plot: the stop's tick, then the braking, both uncounted.
    let s = &series.steps()[0];
    let row = s
        .rows
        .iter()
        .find(|r| r.time == stop.time)
        .expect("the stop's tick is plotted");
    let norm = (row.applied[0].powi(2) + row.applied[1].powi(2) + row.applied[2].powi(2)).sqrt();
    assert!(!row.counted && (norm - measured).abs() < 0.05, "{:?}", row.applied);
    let braking: Vec<_> = s.rows.iter().filter(|r| r.time > stop.time).collect();
    assert!(braking.len() >= 100, "{} braking rows", braking.len());
    assert!(braking.iter().all(|r| !r.counted));
    assert!(s.end >= braking.last().unwrap().time);
    // Braking ticks are logged in the step's task frame with the real force: the tool is
    // still pressed on the board, so the log does not drop to 0 N.
    let after: Vec<f64> = t
        .ticks
        .iter()
        .filter(|k| k.0 > stop.time && k.0 < stop.time + 0.1)
        .map(|k| k.2[2])
        .collect();
    assert!(!after.is_empty() && after.iter().all(|f| *f > 1.0), "{after:?}");
}

/// A tick's record carries the wrench the sensor reads after the tick, the same as the
/// step's sample of that tick (and the next tick's input).
#[test]
fn a_tick_record_and_its_sample_carry_the_same_wrench() {
    let p = plan("wipe_whiteboard");
    let (_, _, t) = run(&p, RunOptions::default());
    assert!(t.samples.len() > 1000);
    for s in &t.samples {
        let k = t.ticks.iter().find(|k| k.0 == s.time).unwrap();
        assert_eq!(k.1, s.step);
        assert_eq!(k.2, <[f64; 6]>::from(s.applied), "at t = {}", s.time);
    }
}

#[test]
fn plots_are_written_as_svg_and_png() {
    let p = plan("wipe_whiteboard");
    let (summary, series, _) = run(&p, RunOptions::default());
    let dir = std::env::temp_dir().join(format!("tactus-plot-{}", std::process::id()));
    plot::prepare_dir(&dir).unwrap();
    let files = plot::write(&dir, &p, series.steps(), &summary, tactus::io::Overwrite::Replace)
        .unwrap()
        .files;
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        [
            "wipe_whiteboard-step5-wipe-line56.svg",
            "wipe_whiteboard-step5-wipe-line56.png"
        ]
    );
    let svg = std::fs::read_to_string(&files[0]).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..100]);
    for text in [
        "wipe whiteboard — step 5: wipe (line 56)",
        "policy case1 · speed 1.00 m/s",
        "RMS force error 0.825 N (8.3 %), peak tilt 0.521°",
        "run time t (s)",
        "tilt (°)",
    ] {
        assert!(svg.contains(text), "the SVG lacks `{text}`");
    }
    let png = std::fs::read(&files[1]).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let size = |at: usize| u32::from_be_bytes(png[at..at + 4].try_into().unwrap());
    assert_eq!((size(16), size(20)), (1200, 1500), "IHDR width and height");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_that_cannot_be_made_is_a_clear_error() {
    let file = std::env::temp_dir().join(format!("tactus-plot-file-{}", std::process::id()));
    std::fs::write(&file, "not a folder").unwrap();
    let err = plot::prepare_dir(&file.join("plots")).unwrap_err().to_string();
    assert!(err.starts_with("cannot create the plot folder `"), "{err}");
    let _ = std::fs::remove_file(&file);
}

/// A REPL session's log announces a longer `/plan` as steps are added; `tactus plot` read
/// only the first and refused every REPL log ("a `/events` message names step 0, which the
/// plan does not have", tester round 10). Each `/plan` is now read in its turn.
#[test]
fn a_repl_sessions_log_is_plotted() {
    use std::io::Write;
    let dir = std::env::temp_dir().join(format!("tactus-repl-plot-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let bin = env!("CARGO_BIN_EXE_tactus");
    let mut repl = std::process::Command::new(bin)
        .arg("repl")
        .current_dir(&dir)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    repl.stdin
        .take()
        .unwrap()
        .write_all(
            b"log start s.mcap\nmove to home speed 30 deg/s\nmove linear to start speed 0.25 m/s\nzero sensor\n\
contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n\
wipe in board { force z 10 N; path line to (0, 0.1, 0) m; speed 0.2 m/s; policy case1 }\nlog stop\nquit\n",
        )
        .unwrap();
    assert!(repl.wait().unwrap().success());
    let out = std::process::Command::new(bin)
        .args(["plot", "s.mcap", "--out", "figures"])
        .current_dir(&dir)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let drawn: Vec<_> = std::fs::read_dir(dir.join("figures")).unwrap().collect();
    assert_eq!(drawn.len(), 2, "the wipe's SVG and PNG");
    let _ = std::fs::remove_dir_all(&dir);
}
