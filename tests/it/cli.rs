//! The binary's contract: exit codes, help, JSON output.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use std::process::Command;

fn tactus(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run tactus")
}

#[test]
fn check_exit_codes() {
    let ok = tactus(&[
        "check",
        "programs/wipe_whiteboard.tact",
        "programs/grind_plate.tact",
        "programs/deburr_edge.tact",
    ]);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stderr));
    let bad = tactus(&["check", "tests/golden/diag/four_mistakes.tact"]);
    assert_eq!(bad.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&bad.stderr);
    assert!(
        stderr.contains("error[E022]") && stderr.contains("has 4 errors"),
        "{stderr}"
    );
    let missing = tactus(&["check", "no/such/file.tact"]);
    assert_eq!(missing.status.code(), Some(2));
    let usage = tactus(&["check"]);
    assert_eq!(usage.status.code(), Some(2));
}

#[test]
fn compile_prints_the_plan_as_json() {
    let out = tactus(&["compile", "programs/wipe_whiteboard.tact"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let wipe = v["steps"]
        .as_array()
        .and_then(|s| s.iter().find(|s| s["command"] == "hybrid"))
        .expect("a hybrid step");
    assert_eq!(wipe["switching"]["S_f"], serde_json::json!([0, 0, 1]));
    assert_eq!(wipe["switching"]["S_m"], serde_json::json!([1, 1, 0]));
    assert_eq!(wipe["policy"], "case1");
    assert_eq!(wipe["force_ref"], serde_json::json!([0.0, 0.0, 10.0]));
    assert!(wipe["span"]["line"].as_u64().is_some_and(|l| l > 1));
}

#[test]
fn help_explains_itself() {
    let out = tactus(&["--help"]);
    let text = String::from_utf8_lossy(&out.stdout);
    for word in ["check", "compile", "bench", "Exit status"] {
        assert!(text.contains(word), "--help lacks {word}:\n{text}");
    }
    let out = tactus(&["check", "--help"]);
    assert!(String::from_utf8_lossy(&out.stdout).contains("Exit status"));
}

#[test]
fn non_utf8_and_oversized_files_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("tactus-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bad = dir.join("latin1.tact");
    std::fs::write(&bad, b"task \"caf\xe9\"\n").expect("write");
    let out = tactus(&["check", bad.to_str().expect("path")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error[E011]"));
    let big = dir.join("big.tact");
    std::fs::write(&big, vec![b' '; tactus::syntax::MAX_SOURCE_BYTES + 1]).expect("write");
    let out = tactus(&["check", big.to_str().expect("path")]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error[E009]"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_exit_status_says_whether_the_task_completed() {
    let ok = tactus(&["run", "programs/wipe_whiteboard.tact"]);
    assert_eq!(ok.status.code(), Some(0), "{}", String::from_utf8_lossy(&ok.stdout));
    let text = String::from_utf8_lossy(&ok.stdout);
    assert!(text.contains("policy case1") && text.ends_with("completed\n"), "{text}");
    // Case 2 gives the motion term no force on the selected axes: the eraser tips over
    // under the path's acceleration and the supervision stops the arm.
    let stopped = tactus(&["run", "programs/wipe_whiteboard.tact", "--policy", "case2"]);
    assert_eq!(stopped.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&stopped.stdout).contains("protective stop"));
    let stderr = String::from_utf8_lossy(&stopped.stderr);
    assert!(
        stderr.contains("error[E060]: tilt limit 5.0° exceeded")
            && stderr.contains("--> programs/wipe_whiteboard.tact:56:1"),
        "{stderr}"
    );
    let bad = tactus(&["run", "programs/wipe_whiteboard.tact", "--policy", "case9"]);
    assert_eq!(bad.status.code(), Some(2));
    // `--help` names every policy and every exit code.
    let help = String::from_utf8_lossy(&tactus(&["run", "--help"]).stdout).into_owned();
    for word in [
        "case1",
        "case4",
        "conventional",
        "3  protective stop",
        "4  the run completed but a step was held back along its path (error E121) or an `expect` failed",
    ] {
        assert!(help.contains(word), "`{word}` missing from run --help:\n{help}");
    }
}

/// A copy of the bundled whiteboard program with some lines replaced, in a temporary
/// folder next to the robot it uses.
fn whiteboard_variant(name: &str, edit: impl Fn(&str) -> String) -> std::path::PathBuf {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("tactus-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(dir.join("robots")).expect("temp dir");
    std::fs::copy(root.join("programs/robots/rpy6.urdf"), dir.join("robots/rpy6.urdf")).expect("copy urdf");
    let text = std::fs::read_to_string(root.join("programs/wipe_whiteboard.tact")).expect("program");
    let path = dir.join("x.tact");
    std::fs::write(&path, edit(&text)).expect("write script");
    path
}

#[test]
fn a_tripped_force_limit_exits_3_with_an_e060_naming_the_line() {
    // A force spike of 60 N at t = 5 s, in the wipe, over its 40 N limit: the supervision
    // must stop the arm. (A limit under the target is refused at check time, E110.)
    let path = whiteboard_variant("force", |t| t.to_string());
    let out = tactus(&["run", path.to_str().expect("path"), "--inject", "spike=60@5.0"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(stderr.contains("error[E060]: force limit 40 N exceeded ("), "{stderr}");
    assert!(stderr.contains("x.tact:56:1"), "{stderr}");
    assert!(stderr.contains("protective stop during this `wipe`"), "{stderr}");
    // The script has no error: the closing line says the run stopped (issue 17.7).
    assert!(!stderr.contains("has 1 error"), "{stderr}");
    assert!(
        stderr.contains("x.tact` ended in a protective stop at t = "),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

#[test]
fn a_failed_expect_exits_4_with_an_e061_at_the_expect() {
    // The run completes, but a millinewton of force error is more than any real wipe achieves.
    let path = whiteboard_variant("expect", |t| {
        t.replace("rms force_error < 1 N", "rms force_error < 0.001 N")
    });
    let out = tactus(&["run", path.to_str().expect("path")]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(4), "{stderr}");
    assert!(
        stderr.contains("error[E061]: expectation not met: rms force_error < 0.001 N"),
        "{stderr}"
    );
    assert!(stderr.contains("x.tact:74:"), "{stderr}");
    assert!(!stderr.contains("has 1 error"), "{stderr}");
    assert!(stderr.contains("completed, but 1 expectation was not met"), "{stderr}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("FAILED"));
    let _ = std::fs::remove_dir_all(path.parent().expect("dir"));
}

/// A 40 mm disc follows an 8 mm stretch of the housing's pocket rim while its face rests on
/// the top beyond it (tester round 4, t21): nothing stops the arm, but the tool falls 7.8 mm
/// behind its 8 mm path. The run completes and says so, and exits 4 with an E121 at the
/// step, in the text and the JSON (it had read "done", exit 0).
#[test]
fn a_step_held_back_along_its_path_exits_4_with_an_e121_at_the_step() {
    let dir = std::env::temp_dir().join(format!("tactus-cli-{}-held", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let script = crate::common::held_back_script();
    let path = dir.join("held.tact");
    std::fs::write(&path, script).expect("write script");
    let json = dir.join("held.json");
    let out = tactus(&[
        "run",
        path.to_str().expect("path"),
        "--summary",
        json.to_str().expect("path"),
    ]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(4), "{stdout}{stderr}");
    assert!(
        stderr.contains("error[E121]: the tool was held back: it fell "),
        "{stderr}"
    );
    assert!(stderr.contains("held.tact:17:1"), "{stderr}");
    assert!(
        stderr.contains("completed, but 1 step was held back along its path"),
        "{stderr}"
    );
    assert!(
        stdout.contains("completed, but a step's tool was held back along its path"),
        "{stdout}"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    assert_eq!(summary["status"], "held_back");
    let step = &summary["steps"][4];
    assert_eq!(step["command"], "follow edge");
    assert_eq!(step["metrics"]["held_back"], true);
    assert!(
        step["metrics"]["path_error"]["max"].as_f64().expect("max")
            >= 0.5 * step["metrics"]["path_length"].as_f64().expect("length")
    );

    // With a failed `expect` too, the last line names both (tester round 6: it named one).
    let both = dir.join("both.tact");
    let text = std::fs::read_to_string(&path).expect("script");
    std::fs::write(&both, format!("{text}expect rms force_error < 0.0001 N\n")).expect("write");
    let out = tactus(&["run", both.to_str().expect("path")]);
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert_eq!(out.status.code(), Some(4), "{stdout}{stderr}");
    assert!(
        stdout.contains("completed, but a step's tool was held back along its path and an expectation failed"),
        "{stdout}"
    );
    assert!(
        stderr.contains("error[E121]") && stderr.contains("error[E061]"),
        "{stderr}"
    );

    // A stop later in the run: exit 3, and the held step's E121 is still reported.
    let out = tactus(&["run", path.to_str().expect("path"), "--inject", "spike=500@9.0"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("error[E121]") && stderr.contains("error[E060]"),
        "{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_closed_output_pipe_is_not_a_panic() {
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(["bench", "parse", "--lines", "200", "--runs", "1"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take()); // the reader goes away before anything is printed
    let out = child.wait_with_output().expect("wait");
    assert_ne!(
        out.status.code(),
        Some(101),
        "panicked: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("panicked"));
}

#[test]
fn robot_ik_solves_a_tcp_pose_in_a_script_frame() {
    let script = "programs/wipe_whiteboard.tact";
    let out = tactus(&[
        "robot",
        "ik",
        "--script",
        script,
        "--frame",
        "board",
        "--pose",
        "0,-0.2,-0.05,0,0,10",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("JSON on stdout");
    let q: Vec<f64> = serde_json::from_value(v["q"].clone()).expect("q");
    assert_eq!(q.len(), 6);
    // The solution puts the script's TCP at the pose in `board` (m, deg).
    let plan: serde_json::Value = serde_json::from_slice(&tactus(&["compile", script]).stdout).expect("plan JSON");
    let plan: tactus::plan::Plan = serde_json::from_value(plan).expect("plan");
    let board = plan.frames.iter().find(|f| f.name == "board").expect("board");
    let tcp = plan.robot.model.tip_pose(&q) * tactus::plan::step::from_pose(&plan.tool.tcp);
    let want = tactus::plan::step::from_pose(&board.pose)
        * nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(0.0, -0.2, -0.05),
            nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.0, 10f64.to_radians()),
        );
    assert!((tcp.translation.vector - want.translation.vector).norm() < 1e-4);
    assert!(tcp.rotation.angle_to(&want.rotation) < 1e-4);
    let far = tactus(&[
        "robot",
        "ik",
        "--script",
        script,
        "--frame",
        "board",
        "--pose",
        "0,0,-3,0,0,0",
    ]);
    assert_eq!(far.status.code(), Some(1));
    let unknown = tactus(&[
        "robot",
        "ik",
        "--script",
        script,
        "--frame",
        "nope",
        "--pose",
        "0,0,0,0,0,0",
    ]);
    assert_eq!(unknown.status.code(), Some(2));
    let help = String::from_utf8_lossy(&tactus(&["robot", "ik", "--help"]).stdout).to_string();
    assert!(help.contains("--script") && help.contains("in deg"), "{help}");
}

/// Issue 17: `robot ik --script` is what one reaches for when a script does not check
/// clean, so it works then too (with a note), as long as the robot, tool and frames do.
#[test]
fn robot_ik_uses_a_script_that_does_not_check_clean() {
    let script = "tests/golden/diag/out_of_reach.tact";
    assert_eq!(tactus(&["check", script]).status.code(), Some(1));
    let out = tactus(&[
        "robot",
        "ik",
        "--script",
        script,
        "--frame",
        "board",
        "--pose",
        "0,-0.2,-0.05,0,0,10",
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("does not check clean"), "{err}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("q (deg)"));
    // Without a usable robot there is nothing to solve with.
    let out = tactus(&[
        "robot",
        "ik",
        "--script",
        "tests/bad/robot_from_bad_urdf.tact",
        "--frame",
        "world",
        "--pose",
        "0,0,0,0,0,0",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", String::from_utf8_lossy(&out.stderr));
}

/// `tactus run --speed V` drives every path at V, so it is checked at V: the bundled wipe at
/// 2 m/s would turn `joint4` too fast (on the arm: a protective stop at t = 5.1 s), and is
/// refused before the run like a script saying `speed 2 m/s`, with a note saying why the
/// check differs from `tactus check`; at 0.3 m/s it runs.
#[test]
fn a_speed_override_is_checked_before_the_run() {
    let out = tactus(&["run", "programs/wipe_whiteboard.tact", "--speed", "2", "-q"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("error[E049]"), "{stderr}");
    assert!(stderr.contains("joint4"), "{stderr}");
    assert!(
        stderr.contains("note: checked with every path at --speed 2 m/s"),
        "{stderr}"
    );
    assert!(!stderr.contains("protective stop"), "{stderr}");
    let out = tactus(&["run", "programs/wipe_whiteboard.tact", "--speed", "0.3", "-q"]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
}

/// README, exit status 2: "a standard output or error that is closed or full". A closed
/// descriptor is one the standard library quietly fills with `/dev/null` before `main`, so
/// `compile F >&-` had lost the plan with status 0; the REPL's transcript into a full or
/// closed stream was lost with status 0 too (tester round 10). A `> /dev/null` is not lost
/// output: status 0.
#[test]
fn a_closed_or_full_standard_output_is_exit_2_for_every_command() {
    let bin = env!("CARGO_BIN_EXE_tactus");
    let script = crate::common::root().join("programs/wipe_whiteboard.tact");
    let script = script.to_str().unwrap();
    let shell = |line: &str| {
        Command::new("sh")
            .arg("-c")
            .arg(line)
            .env("T", bin)
            .env("W", script)
            .output()
            .unwrap()
            .status
            .code()
    };
    for line in [
        "exec \"$T\" compile \"$W\" >&-",
        "exec \"$T\" compile \"$W\" >/dev/full",
        "exec \"$T\" check \"$W\" 2>&-",
        "printf 'where\\nquit\\n' | \"$T\" repl >&-",
        "printf 'where\\nquit\\n' | \"$T\" repl >/dev/full",
    ] {
        assert_eq!(shell(line), Some(2), "{line}");
    }
    assert_eq!(shell("exec \"$T\" compile \"$W\" >/dev/null"), Some(0));
    assert_eq!(shell("printf 'where\\nquit\\n' | \"$T\" repl >/dev/null"), Some(0));
}

/// Bad usage of the benchmarks is exit 2, found before any work: an unknown `bench sim`
/// scene (it was exit 1), an `--out` folder that cannot be made (every cell of `bench
/// policies` ran first), a grid value given twice (one cell run and counted twice).
#[test]
fn bench_usage_errors_are_exit_2_before_the_work() {
    let out = tactus(&["bench", "sim", "--parts", "nope"]);
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let out = tactus(&["bench", "policies", "--quick", "--out", "/proc/tactus-nope"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--out `/proc/tactus-nope`"), "{stderr}");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(!stdout.contains("cells in"), "no cell ran: {stdout}");
    // A value given twice would run one cell twice and count it as two seeds.
    let out = tactus(&["bench", "policies", "--quick", "--speeds", "0.2,0.2", "--seeds", "1"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("twice"), "{stderr}");
}
