//! The binary's contract: exit codes, help, JSON output.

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
    assert_eq!(stopped.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&stopped.stdout).contains("protective stop"));
    let bad = tactus(&["run", "programs/wipe_whiteboard.tact", "--policy", "case9"]);
    assert_eq!(bad.status.code(), Some(2));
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
