//! `on contact_lost retry N` (runtime/recovery.rs): a lost contact is found again by a
//! re-approach along the normal under the `contact` step's guard, and the path resumes —
//! across a gap between two boards, onto a board lower than declared — and after N failed
//! attempts the run stops with the typed reason. Each attempt is in the summary (text and
//! JSON) and in the log.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use tactus::diag::SourceFile;
use tactus::runtime::{RunSummary, StopReason};

/// A 30 mm disc rasters along x over two boards on a table; `boards` declares them.
fn script(boards: &str, on_lost: &str) -> String {
    format!(
        r#"task "recovery"
robot rpy6 from "robots/rpy6.urdf"
tool disc {{
    mass 0.5 kg
    tcp (0, 0, 0.06) m
    shape cylinder radius 0.015 m length 0.02 m
    compliance stiffness 50000 N/m damping 400 Ns/m
}}
frame table at (0.60, 0, 0.12) m
frame plate at (0, 0, 0.01) m rpy (180, 0, 0) deg in table
frame left at (-0.14, 0, 0) m in plate
frame right at (0.14, 0, 0) m in plate
{boards}
ready = joints (0, 35, 95, 0, 50, 0) deg
above = pose in plate (-0.10, 0, -0.02) m
move to ready speed 40 deg/s
move linear to above speed 0.1 m/s
zero sensor
contact in plate {{
    approach +z speed 0.01 m/s
    until force z >= 8 N or distance >= 40 mm within 5 s
}}
wipe in plate {{
    force z 10 N
    path line to (0.10, 0, 0) m
    speed 0.02 m/s
    {on_lost}
}}
retreat 30 mm speed 0.05 m/s
"#
    )
}

/// Left board x ∈ [−0.26, −0.02] m, right board x ∈ [0.02, 0.26] m: a 40 mm gap, wider
/// than the disc.
const GAP: &str = "workpiece a box (0.24, 0.20, 0.06) m at left\nworkpiece b box (0.24, 0.20, 0.06) m at right";
/// The boards touch (no gap: x ∈ [−0.28, 0] m and [0, 0.28] m) but the right one lies 6 mm
/// lower than declared.
const LOWER: &str = "workpiece a box (0.28, 0.20, 0.06) m at left\nworkpiece b box (0.28, 0.20, 0.06) m at right {\n    deviation offset 6 mm along z\n}";

fn run(boards: &str, on_lost: &str) -> RunSummary {
    let src = SourceFile::new("recovery.tact", script(boards, on_lost));
    let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    assert!(
        !diags.iter().any(|d| d.is_error()),
        "{}",
        tactus::diag::render_all(&diags, &src)
    );
    tactus::runtime::run(&plan.expect("plan"), Default::default()).expect("run")
}

fn wipe(s: &RunSummary) -> &tactus::runtime::StepReport {
    s.steps.iter().find(|r| r.command == "wipe").expect("the wipe ran")
}

#[test]
fn without_retry_the_gap_stops_the_run() {
    let s = run(GAP, "on contact_lost abort");
    let stop = s.stop.as_ref().expect("a stop");
    assert_eq!(stop.reason, StopReason::ContactLost, "{s}");
}

#[test]
fn retry_crosses_a_gap_wider_than_the_tool() {
    let s = run(GAP, "on contact_lost retry 3");
    assert!(s.stop.is_none(), "{s}");
    let w = wipe(&s);
    assert_eq!(w.outcome, tactus::runtime::StepOutcome::Done, "{s}");
    let r = &w.recoveries;
    assert!(
        r.len() >= 2,
        "a failed re-approach over the gap, then one on the far board: {s}"
    );
    assert!(r[0].regained.is_none(), "nothing under the disc where it went off: {s}");
    let last = r.last().unwrap();
    assert!(last.regained.is_some(), "{s}");
    // The far board begins 40 mm after the near one ends; the path resumed on it.
    assert!(
        last.path_at > 0.10 + 0.005,
        "resumed at {} m along the path",
        last.path_at
    );
    for x in r {
        assert!(x.approached <= 0.020 + 1e-9, "bounded re-approach: {}", x.approached);
    }
    // The summary text lists each attempt; the JSON too.
    let text = s.to_string();
    assert_eq!(text.matches("contact lost; re-approach").count(), r.len(), "{text}");
    let json = serde_json::to_value(&s).unwrap();
    let steps = json["steps"].as_array().unwrap();
    let wipe_json = steps.iter().find(|x| x["command"] == "wipe").unwrap();
    assert_eq!(wipe_json["recoveries"].as_array().unwrap().len(), r.len());
    assert!(wipe_json["recoveries"][0]["regained"].is_null());
    // Steps without re-approaches carry no `recoveries` field (stable JSON).
    assert!(steps
        .iter()
        .filter(|x| x["command"] != "wipe")
        .all(|x| x.get("recoveries").is_none()));
}

#[test]
fn retry_finds_a_board_lower_than_declared() {
    let abort = run(LOWER, "on contact_lost abort");
    assert!(abort.stop.is_some(), "the 6 mm step down loses the contact: {abort}");
    let s = run(LOWER, "on contact_lost retry 2");
    assert!(s.stop.is_none(), "{s}");
    let r = &wipe(&s).recoveries;
    assert_eq!(r.len(), 1, "{s}");
    assert!(r[0].regained.is_some(), "{s}");
    // The lower board is found about 6 mm + the 10 mm back-off below where the disc left.
    assert!(
        (r[0].approached - 0.016).abs() < 0.003,
        "approached {} m",
        r[0].approached
    );
}

#[test]
fn after_n_failed_attempts_the_run_stops_with_the_typed_reason() {
    let s = run(GAP, "on contact_lost retry 1");
    let stop = s.stop.as_ref().expect("a stop");
    assert!(
        matches!(stop.reason, StopReason::ContactLostTooOften { retries: 1, .. }),
        "{s}"
    );
    let r = &wipe(&s).recoveries;
    assert_eq!(r.len(), 1);
    assert!(r[0].regained.is_none());
    let json = serde_json::to_value(&s).unwrap();
    assert_eq!(json["stop"]["reason"]["kind"], "contact_lost_too_often");
}

/// Each attempt is on the log's `/events`: a warning when the contact came back, an error
/// when no surface was found; the `/tick` samples go on through the recovery.
#[test]
fn each_attempt_is_on_the_logs_events() {
    use foxglove::messages::{log::Level, Log};
    use foxglove::Decode;
    let src = SourceFile::new("recovery.tact", script(GAP, "on contact_lost retry 3"));
    let (plan, _) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
    let plan = plan.expect("plan");
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("recovery-{}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let mut log = tactus::log::RunLog::start(
        &plan,
        &tactus::log::LogOptions {
            file: Some(path.clone()),
            overwrite: tactus::io::Overwrite::Replace,
            live_port: None,
            ..Default::default()
        },
    )
    .expect("log");
    let mut session = tactus::runtime::Session::simulated(&plan, Default::default()).expect("scene");
    session.record_to(&mut log);
    let summary = session.run();
    log.finish().expect("log written");
    let bytes = std::fs::read(&path).expect("the log");
    let _ = std::fs::remove_file(&path);
    let recoveries = &wipe(&summary).recoveries;
    let lines: Vec<(i32, String)> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/events")
        .map(|m| Log::decode(&m.data[..]).unwrap())
        .filter(|l| l.message.contains("contact lost; re-approach"))
        .map(|l| (l.level, l.message))
        .collect();
    assert_eq!(lines.len(), recoveries.len(), "{lines:?}");
    for ((level, text), r) in lines.iter().zip(recoveries) {
        assert!(text.starts_with("step 5: contact lost; re-approach"), "{text}");
        assert_eq!(text.contains("no surface"), r.regained.is_none(), "{text}");
        let expected = if r.regained.is_some() {
            Level::Warning
        } else {
            Level::Error
        };
        assert_eq!(*level, expected as i32, "{text}");
    }
}

/// A disc wipes off the end of the casting's crown, 30 mm above its flange, its side
/// rubbing the crown's rim as it falls (tester round 5, n3h): the contact came and went
/// while the tool fell, so the debounce never ran out and the run stopped at 310 N on the
/// flange. A touch that carries no pressing force is no contact: it stops on the loss,
/// before the tool lands, with `abort` written or by default.
/// The other end, at 60 N (tester round 6): the disc's rim rubbed the end face, the sensor
/// read 7.7 N of the 60 N, and a rim bump restarted the debounce, so it fell 17 mm and landed
/// at 278 N. A tool sinking faster than its path could carry it while it feels under half
/// its force is falling off the part: the contact is lost then.
#[test]
fn running_off_a_parts_end_stops_on_contact_loss_not_on_the_landing() {
    let cases = [
        ("rpy (0, 0, 180) deg", "30 N", "80 N", "on contact_lost abort"),
        ("rpy (0, 0, 180) deg", "30 N", "80 N", ""),
        ("", "60 N", "100 N", "on contact_lost abort"),
        ("", "60 N", "100 N", "on contact_lost skip"),
    ];
    for (turn, force, limit, on_lost) in cases {
        let src = SourceFile::new(
            "off_the_end.tact",
            format!(
                r#"task "off the end"
robot rpy6 from "robots/rpy6.urdf"
tool grinder {{
    mass 0.8 kg
    tcp (0, 0, 0.08) m
    shape cylinder radius 0.01 m length 0.01 m
}}
frame fixture at (0.62, 0, 0.10) m
workpiece casting mesh "parts/casting.stl" units mm at fixture {{ friction 0.4 }}
friction 0.4
frame crown at casting.face(near (0, 0, 50) mm) {turn}
ready = joints (0, 30, 95, 0, -40, 0) deg
move to ready speed 30 deg/s
move to pose in crown (0, 0, -0.03) m speed 30 deg/s
zero sensor
contact in crown {{ approach +z speed 0.01 m/s; until force z >= 8 N within 6 s }}
wipe in crown {{
    force z {force}
    path line to (0.062, 0, 0) m
    speed 20 mm/s
    limit force {limit}
    {on_lost}
}}
retreat 30 mm speed 0.05 m/s
"#
            ),
        );
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(common::root().join("programs")));
        assert!(
            !diags.iter().any(|d| d.is_error()),
            "{}",
            tactus::diag::render_all(&diags, &src)
        );
        let s = tactus::runtime::run(&plan.expect("plan"), Default::default()).expect("run");
        // The TCP pressed the crown's top at z = 0.149 m and lands on the flange at 0.111 m
        // (it did, at 310 N and 278 N): stopped and braked, the tool is still well above it.
        if on_lost.ends_with("skip") {
            let w = s.steps.iter().find(|r| r.command == "wipe").expect("the wipe");
            assert!(matches!(w.outcome, tactus::runtime::StepOutcome::Skipped(_)), "{s}");
            assert!(s.stop.is_none(), "{s}");
            continue;
        }
        let stop = s.stop.as_ref().expect("a stop");
        assert_eq!(stop.reason, StopReason::ContactLost, "{turn} {force} {on_lost:?}: {s}");
        // The step says which watch saw it.
        let w = s.steps.iter().find(|r| r.command == "wipe").expect("the wipe");
        assert!(w.notes.iter().any(|n| n.starts_with("the contact was lost")), "{s}");
        assert!(stop.arm.tcp[2] > 0.12, "{turn} {force} {on_lost:?}: {s}");
    }
}
