//! Injected faults in the simulated arm (src/sim/fault.rs): each ends in a protective stop
//! with its typed reason, the arm at rest, exit status 3, and the stop in the MCAP log.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use std::path::{Path, PathBuf};
use std::process::Command;
use tactus::plant::Plant;
use tactus::runtime::{SensorFault, Session, StopReason};
use tactus::sim::fault::{Fault, FaultPlan};

const WIPE: &str = "programs/wipe_whiteboard.tact";
const HOLD: &str = "tests/fixtures/hold_still.tact";
const NEAR_LIMIT: &str = "tests/fixtures/near_limit.tact";

/// Each fault: the script, the `--inject` argument, the summary JSON's reason kind, and
/// whether a stop reason is the right one.
type Case = (&'static str, &'static str, &'static str, fn(&StopReason) -> bool);

const CASES: [Case; 9] = [
    (WIPE, "sensor-nan@5", "sensor_fault", |r| {
        matches!(
            r,
            StopReason::SensorFault {
                fault: SensorFault::NonFinite
            }
        )
    }),
    (WIPE, "sensor-frozen@5", "sensor_fault", |r| {
        matches!(
            r,
            StopReason::SensorFault {
                fault: SensorFault::Stale { .. }
            }
        )
    }),
    (
        WIPE,
        "spike@5",
        "force_limit",
        |r| matches!(r, StopReason::ForceLimit { measured, .. } if *measured > 400.0),
    ),
    (HOLD, "drift=5@0.5", "sensor_fault", |r| {
        matches!(
            r,
            StopReason::SensorFault {
                fault: SensorFault::Drift { .. }
            }
        )
    }),
    (
        HOLD,
        "joint-load=2:400:3@0.5",
        "effort_saturated",
        |r| matches!(r, StopReason::EffortSaturated { joint, .. } if joint == "joint2"),
    ),
    (WIPE, "vanish@5", "contact_lost", |r| {
        matches!(r, StopReason::ContactLost)
    }),
    (WIPE, "overrun@5", "deadline_missed", |r| {
        matches!(r, StopReason::DeadlineMissed { consecutive: 3, .. })
    }),
    (WIPE, "unreachable@5.9", "out_of_reach", |r| {
        matches!(r, StopReason::OutOfReach { .. })
    }),
    (
        NEAR_LIMIT,
        "joint-load=5:-20:2@0.5",
        "joint_limit",
        |r| matches!(r, StopReason::JointLimit { joint, .. } if joint == "joint5"),
    ),
];

fn plan_of(script: &str) -> tactus::plan::Plan {
    let path = common::root().join(script);
    let text = std::fs::read_to_string(&path).expect("script");
    let src = tactus::diag::SourceFile::new(script.to_string(), text);
    let dir = path.parent().unwrap().to_path_buf();
    tactus::plan::compile(&src, &tactus::plan::FsLoader::new(dir))
        .0
        .expect("plan")
}

#[test]
fn each_fault_stops_the_arm_with_its_reason_and_leaves_it_at_rest() {
    for (script, spec, _, right) in CASES {
        let plan = plan_of(script);
        let fault: Fault = spec.parse().unwrap();
        let mut options = tactus::runtime::RunOptions::default();
        let mut faults = FaultPlan::default();
        assert!(faults.push(fault));
        options.sim.faults = faults;
        let mut session = Session::simulated(&plan, options).unwrap();
        let stop = session.steps(&plan.steps).expect_err(spec);
        assert!(right(&stop.reason), "{spec}: stopped for {}", stop.reason);
        assert!(
            stop.time >= fault.at,
            "{spec}: stopped at {} before the fault",
            stop.time
        );
        let qd = session.plant().reading().qd;
        assert!(qd.amax() < 1e-9, "{spec}: the arm still moves ({qd})");
    }
}

#[test]
fn without_faults_the_same_scripts_complete() {
    for script in [HOLD, NEAR_LIMIT] {
        let summary = tactus::runtime::run(&plan_of(script), Default::default()).unwrap();
        assert!(summary.stop.is_none(), "{script}: {:?}", summary.stop);
    }
}

fn scratch(name: &str, ext: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("faults-{}-{name}.{ext}", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p
}

#[test]
fn each_injected_fault_exits_3_and_the_log_holds_the_stop() {
    for (i, (script, spec, kind, _)) in CASES.iter().enumerate() {
        let (log, json) = (scratch(&i.to_string(), "mcap"), scratch(&i.to_string(), "json"));
        let out = Command::new(env!("CARGO_BIN_EXE_tactus"))
            .args(["run", script, "-q", "--inject", spec, "--log"])
            .arg(&log)
            .arg("--summary")
            .arg(&json)
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(3), "{spec}: {stderr}");
        assert!(stderr.contains("error[E060]"), "{spec}: {stderr}");
        let summary: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
        assert_eq!(summary["stop"]["reason"]["kind"], *kind, "{spec}: {summary}");
        // The log is finished and indexed, and its last event is the protective stop.
        let bytes = std::fs::read(&log).unwrap();
        assert!(
            mcap::Summary::read(&bytes).unwrap().is_some(),
            "{spec}: no summary section"
        );
        let events: Vec<Vec<u8>> = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .filter(|m| m.channel.topic == "/events")
            .map(|m| m.data.into_owned())
            .collect();
        let text = String::from_utf8_lossy(events.last().expect("events"));
        assert!(text.contains("protective stop"), "{spec}: last event {text}");
        let _ = (std::fs::remove_file(&log), std::fs::remove_file(&json));
    }
}

#[test]
fn bad_inject_arguments_are_usage_errors() {
    for bad in [
        "nonsense@1",
        "spike",
        "spike@-1",
        "joint-load=0:1:1@1",
        "joint-load=9:1:1@1",
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_tactus"))
            .args(["run", HOLD, "-q", "--inject", bad])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert_eq!(
            out.status.code(),
            Some(2),
            "{bad}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
