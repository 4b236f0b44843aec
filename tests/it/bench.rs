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
        "--seeds",
        "2",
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
        "computed-torque joint-hybrid",
        "joint-pd (industrial diagonal joint PD)",
    ] {
        assert!(table.contains(label), "the table names {label}:\n{table}");
    }
    let r = results(&a);
    let cs = cells(&r);
    assert_eq!(cs.len(), 36, "9 laws × 2 speeds × 2 seeds");
    // Every entry counts the seeds completed out of the two run.
    let rows: Vec<&str> = table.lines().filter(|l| l.contains("case 1 (Khatib")).collect();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0].matches("/2 ").count(), 2, "{}", rows[0]);
    let aggregates = r["aggregates"].as_array().expect("aggregates");
    assert_eq!(aggregates.len(), 18, "one per law and speed");
    for g in aggregates {
        assert_eq!(g["seeds"].as_array().unwrap().len(), 2);
        let v: u64 = g["verdicts"]
            .as_array()
            .unwrap()
            .iter()
            .map(|n| n.as_u64().unwrap())
            .sum();
        assert_eq!(v, 2, "every seed has a verdict");
        if let Some(f) = g["force_error_rms"].as_object() {
            let (lo, mean, hi) = (
                f["min"].as_f64().unwrap(),
                f["mean"].as_f64().unwrap(),
                f["max"].as_f64().unwrap(),
            );
            assert!(lo <= mean && mean <= hi, "{g}");
        }
    }
    // The two seeds are two different noise draws: some figure differs between them.
    let by_seed = |seed: u64| {
        cs.iter()
            .filter(|c| c["cell"]["seed"].as_u64() == Some(seed))
            .map(|c| c["force_error_rms"].clone())
            .collect::<Vec<_>>()
    };
    assert_ne!(by_seed(0), by_seed(1));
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
    assert_eq!(csv.lines().count(), 37, "a header and one row per cell and seed");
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
        "--seeds",
        "2",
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
        "--seeds",
        "1",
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
    // A cell edited to what no run gives is refused, naming the file (a tester's force
    // error of 1e308 had gone into the table).
    let cell_file = std::fs::read_dir(split.join("cells"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "json"))
        .unwrap();
    let mut v: Value = serde_json::from_str(&std::fs::read_to_string(&cell_file).unwrap()).unwrap();
    v["force_error_rms"] = serde_json::json!(1e308);
    std::fs::write(&cell_file, serde_json::to_string(&v).unwrap()).unwrap();
    let edited = tactus(&["bench", "policies", "--collect", split.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&edited.stderr);
    assert!(!edited.status.success(), "{stderr}");
    assert!(stderr.contains("is not a cell result: its RMS force error"), "{stderr}");
    let _ = std::fs::remove_dir_all(&whole);
    let _ = std::fs::remove_dir_all(&split);
}

/// `--suite ablation`: the factorial design — every combination of the six switches once
/// (64 laws) plus the diagonal joint PD, today's laws among them under their own names —
/// and the two tables: every law with its switches, every ingredient's effect.
#[test]
fn the_ablation_suite_is_the_full_factorial_with_the_named_laws_among_its_points() {
    let dir = scratch("ablation");
    let out = tactus(&[
        "bench",
        "policies",
        "--suite",
        "ablation",
        "--speeds",
        "1.0",
        "--seeds",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let cs = cells(&results(&dir));
    assert_eq!(cs.len(), 65, "2⁶ laws + joint-pd");
    let policies: Vec<String> = cs.iter().map(|c| c["cell"]["policy"].to_string()).collect();
    let mut unique = policies.clone();
    unique.sort();
    unique.dedup();
    assert_eq!(unique.len(), 65, "no law twice");
    for named in [
        "case1",
        "no_separation",
        "raibert_craig",
        "joint_hybrid",
        "computed_torque",
        "joint_pd",
    ] {
        assert!(
            policies.iter().any(|p| p == &format!("\"{named}\"")),
            "{named} is a named point"
        );
    }
    let table = String::from_utf8_lossy(&out.stdout);
    let laws = table
        .split("ablation: every law")
        .nth(1)
        .expect("the laws table")
        .split("ablation: the effect")
        .next()
        .unwrap();
    let rows: Vec<&str> = laws
        .lines()
        .filter(|l| l.starts_with("  task ") || l.starts_with("  joint ") || l.starts_with("  jdiag "))
        .collect();
    assert_eq!(rows.len(), 65, "{laws}");
    let case1: Vec<&&str> = rows.iter().filter(|r| r.contains(" case1 ")).collect();
    assert_eq!(case1.len(), 1);
    for switch in ["task", "tracked", "on", "off", "I"] {
        assert!(case1[0].split_whitespace().any(|w| w == switch), "{}", case1[0]);
    }
    let effects = table.split("ablation: the effect").nth(1).expect("the effects table");
    for ingredient in [
        "model feed-forward",
        "gains tracked",
        "(I−S) filter after Λ",
        "virtual targets",
        "PI force loop",
        "joint space",
        "diagonal joint gains",
    ] {
        let row = effects
            .lines()
            .find(|l| l.contains(ingredient) && l.contains("all laws"))
            .unwrap_or_else(|| panic!("{ingredient}:\n{effects}"));
        let pairs: usize = row.split_whitespace().find_map(|w| w.parse().ok()).expect("pairs");
        let want = if ingredient == "diagonal joint gains" { 1 } else { 32 };
        assert_eq!(pairs, want, "{row}");
    }
    // The scripts name their law, so any cell re-runs with `tactus run`.
    let id = cs
        .iter()
        .map(|c| c["id"].as_str().unwrap())
        .find(|id| id.contains("law_joint_tracked_noff_filter_vt_pi"))
        .expect("a law_… cell");
    let script = std::fs::read_to_string(dir.join("scripts").join(format!("{id}.tact"))).unwrap();
    assert!(
        script.contains("policy law_joint_tracked_noff_filter_vt_pi"),
        "{script}"
    );
    let check = tactus(&[
        "check",
        dir.join("scripts").join(format!("{id}.tact")).to_str().unwrap(),
    ]);
    assert!(check.status.success(), "{}", String::from_utf8_lossy(&check.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--cell ID --window A,B`: the cell's every tick and its mechanism figure.
#[test]
fn one_cell_with_a_window_draws_its_mechanism() {
    let dir = scratch("window");
    let id = "whiteboard-raibert_craig-1.00-tilt1off2-damped-fixed-default";
    let out = tactus(&[
        "bench",
        "policies",
        "--quick",
        "--cell",
        id,
        "--window",
        "0.4,0.8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let png = std::fs::read(dir.join(format!("mechanism-{id}.png"))).expect("png");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let trace: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cells").join(format!("{id}.trace"))).unwrap()).unwrap();
    let t: Vec<f64> = trace
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["t"].as_f64().unwrap())
        .collect();
    assert!(t.len() > 100);
    assert!(
        t.windows(2).all(|w| (w[1] - w[0] - 1e-3).abs() < 1e-9),
        "every tick is kept"
    );
    // Raibert–Craig's (I−S) filter strips the motion term's rows on the moment axes, and it
    // has no model: it commands nothing of its own about x and y (docs/results.md §6).
    let law_moment = |trace: &Value, axis: usize| -> f64 {
        trace
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["law_moment"][axis].as_f64().unwrap().abs())
            .fold(0.0, f64::max)
    };
    for axis in 0..2 {
        assert!(law_moment(&trace, axis) < 1e-12, "{}", law_moment(&trace, axis));
    }
    // The same law without the filter keeps Λ₀'s coupling rows there.
    let coupled = "whiteboard-law_task_frozen_noff_coupled_vt_int-1.00-tilt1off2-damped-fixed-default";
    let out = tactus(&[
        "bench",
        "policies",
        "--policies",
        "law_task_frozen_noff_coupled_vt_int",
        "--speeds",
        "1.0",
        "--mismatch",
        "tilt1off2",
        "--loops",
        "damped",
        "--seeds",
        "1",
        "--cell",
        coupled,
        "--window",
        "0.4,0.8",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let trace: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("cells").join(format!("{coupled}.trace"))).unwrap())
            .unwrap();
    // About x, the eraser's narrow axis: Λ₀'s row coupling it to the wipe's acceleration
    // (docs/results.md §6 measures up to 8 N·m at 0.2 m/s).
    assert!(law_moment(&trace, 0) > 1.0, "{}", law_moment(&trace, 0));
    let bad = tactus(&[
        "bench",
        "policies",
        "--quick",
        "--cell",
        id,
        "--window",
        "0.8,0.4",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(bad.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_bench_arguments_are_usage_errors() {
    for args in [
        vec!["bench", "policies", "--speeds", "-1"],
        vec!["bench", "policies", "--mismatch", "wobbly"],
        vec!["bench", "policies", "--policies", "law_task_tracked"],
        vec!["bench", "policies", "--seeds", "0"],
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

/// Tester round 10: `--seed u64::MAX --seeds 2` wrapped round to seed 0 (a debug build
/// would panic); refused with exit 2. The last seed itself is fine.
#[test]
fn seeds_past_the_last_one_are_refused() {
    let max = u64::MAX.to_string();
    let past = tactus(&["bench", "policies", "--seed", &max, "--seeds", "2", "--list-cells"]);
    assert_eq!(past.status.code(), Some(2), "{}", String::from_utf8_lossy(&past.stderr));
    assert!(String::from_utf8_lossy(&past.stderr).contains("past the last seed"));
    let last = tactus(&["bench", "policies", "--seed", &max, "--seeds", "1", "--list-cells"]);
    assert_eq!(last.status.code(), Some(0), "{}", String::from_utf8_lossy(&last.stderr));
}
