//! `tactus bench policies`: the structure of its outputs, determinism across runs and
//! thread counts, and the batch split (`--list-cells`, `--cell`, `--collect`). These tests
//! assert structure only, never which law wins: that is docs/results.md's reading.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tactus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .output()
        .expect("tactus runs")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tactus-bench-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn results(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("results.json")).expect("results.json")).expect("json")
}

/// The cells without the run's wall time and thread count.
fn cells(v: &Value) -> Vec<Value> {
    v["cells"].as_array().expect("cells").clone()
}

#[test]
fn quick_sweep_prints_every_law_writes_csv_json_and_figures_and_repeats_exactly() {
    let a = scratch("quick-a");
    let out = tactus(&[
        "bench",
        "policies",
        "--quick",
        "--threads",
        "2",
        "--out",
        a.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let table = String::from_utf8_lossy(&out.stdout);
    for label in [
        "case 1 (Khatib operational-space hybrid)",
        "case 2",
        "case 3",
        "case 4",
        "joint-hybrid",
        "raibert-craig",
        "no-separation",
    ] {
        assert!(table.contains(label), "the table names {label}:\n{table}");
    }
    let r = results(&a);
    let cs = cells(&r);
    assert_eq!(cs.len(), 14, "7 laws × 2 speeds");
    for c in &cs {
        assert!(["stable", "oscillating", "diverged", "stopped"].contains(&c["verdict"].as_str().unwrap()));
        let samples = c["samples"].as_u64().unwrap();
        for key in [
            "force_error_rms",
            "force_error_max",
            "peak_tilt_deg",
            "contact_loss_fraction",
        ] {
            if samples > 0 {
                assert!(
                    c[key].as_f64().is_some_and(f64::is_finite),
                    "{} {key}: {}",
                    c["id"],
                    c[key]
                );
            }
        }
        for key in [
            "torque_oscillation",
            "force_oscillation",
            "moment_oscillation",
            "peak_speed",
        ] {
            assert!(
                c["probe"][key].as_f64().is_some_and(f64::is_finite),
                "{} {key}",
                c["id"]
            );
        }
        // Every cell's script is written and checks.
        let script = a.join("scripts").join(format!("{}.tact", c["id"].as_str().unwrap()));
        assert!(script.is_file(), "{}", script.display());
    }
    let check = tactus(&[
        "check",
        a.join("scripts")
            .join(format!("{}.tact", cs[0]["id"].as_str().unwrap()))
            .to_str()
            .unwrap(),
    ]);
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    let csv = std::fs::read_to_string(a.join("results.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 15, "a header and one row per cell");
    assert!(csv.lines().next().unwrap().contains("force_error_rms_n"));
    let figures: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    for stem in ["force_error_vs_speed-", "tilt_vs_speed-", "fig8_9-0.20", "fig8_9-1.00"] {
        for ext in [".svg", ".png"] {
            let f = figures
                .iter()
                .find(|f| f.starts_with(stem) && f.ends_with(ext))
                .unwrap_or_else(|| panic!("no {stem}*{ext} in {figures:?}"));
            let bytes = std::fs::read(a.join(f)).unwrap();
            if ext == ".png" {
                assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
            } else {
                assert!(String::from_utf8_lossy(&bytes).contains("<svg"), "{f}");
            }
        }
    }
    // One worker thread, another run: the very same cells.
    let b = scratch("quick-b");
    let out = tactus(&[
        "bench",
        "policies",
        "--quick",
        "--threads",
        "1",
        "--out",
        b.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(
        cells(&r),
        cells(&results(&b)),
        "1 and 2 threads, two runs: identical cells"
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn cells_listed_run_one_by_one_and_collected_equal_the_sweep() {
    let grid = [
        "--policies",
        "case1,raibert_craig",
        "--speeds",
        "0.5",
        "--mismatch",
        "tilt2",
        "--loops",
        "damped",
    ];
    let whole = scratch("whole");
    let mut args = vec!["bench", "policies"];
    args.extend(grid);
    args.extend(["--out", whole.to_str().unwrap()]);
    let out = tactus(&args);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));

    let split = scratch("split");
    let mut list = vec!["bench", "policies"];
    list.extend(grid);
    list.extend(["--list-cells", "--out", split.to_str().unwrap()]);
    let out = tactus(&list);
    assert!(out.status.success());
    let commands: Vec<String> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect();
    assert_eq!(commands.len(), 2, "{commands:?}");
    for c in &commands {
        let words: Vec<&str> = c.split_whitespace().collect();
        assert_eq!(words[0], "tactus");
        let run = tactus(&words[1..]);
        assert!(run.status.success(), "{c}: {}", String::from_utf8_lossy(&run.stderr));
    }
    let collected = tactus(&["bench", "policies", "--collect", split.to_str().unwrap()]);
    assert!(
        collected.status.success(),
        "{}",
        String::from_utf8_lossy(&collected.stderr)
    );
    let mut a = cells(&results(&whole));
    let mut b = cells(&results(&split));
    let id = |v: &Value| v["id"].as_str().unwrap().to_string();
    a.sort_by_key(id);
    b.sort_by_key(id);
    assert_eq!(a, b, "collected cells equal the sweep's");
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&split);
}

#[test]
fn bad_bench_arguments_are_usage_errors() {
    for args in [
        vec!["bench", "policies", "--speeds", "-1"],
        vec!["bench", "policies", "--mismatch", "wobbly"],
        vec!["bench", "policies", "--cell", "nope"],
        vec!["bench", "policies", "--collect", "/nonexistent/tactus"],
    ] {
        let out = tactus(&args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// A full standard output is an I/O error (exit 2), not a panic.
#[test]
fn a_full_stdout_is_exit_2() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("skipped: no /dev/full on this machine");
        return;
    };
    let out = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args([
            "bench",
            "policies",
            "--policies",
            "case1",
            "--speeds",
            "1.0",
            "--mismatch",
            "exact",
            "--loops",
            "damped",
        ])
        .stdout(full)
        .output()
        .expect("tactus runs");
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot write to standard output"));
}
