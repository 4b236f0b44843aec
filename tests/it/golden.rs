//! Golden files: every program → its plan JSON; every malformed script → its diagnostics.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common::{files, root, Golden};
use tactus::diag::{render_all, Code, SourceFile};

fn source(rel: &str) -> SourceFile {
    let text = std::fs::read_to_string(root().join(rel)).expect("read script");
    SourceFile::new(rel, text)
}

#[test]
fn programs_compile_to_their_golden_plans() {
    let programs = files(&root().join("programs"), "tact");
    assert!(programs.len() >= 3, "the bundled programs are missing");
    let mut golden = Golden::new();
    for p in programs {
        let name = p.file_stem().and_then(|s| s.to_str()).expect("file name").to_string();
        let src = source(&format!("programs/{name}.tact"));
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("programs")));
        assert!(
            diags.is_empty(),
            "{name} has diagnostics:\n{}",
            render_all(&diags, &src)
        );
        let plan = plan.expect("a clean script has a plan");
        let json = serde_json::to_string_pretty(&plan).expect("serialise") + "\n";
        golden.check(&root().join(format!("tests/golden/programs/{name}.steps.json")), &json);
        // The JSON is the plan: it reads back to the same value.
        let back: tactus::plan::Plan = serde_json::from_str(&json).expect("plan JSON reads back");
        assert_eq!(back, plan);
    }
    golden.finish();
}

/// Scripts that pin one construct each to its plan (`tests/golden/plans/*.tact`), such as
/// `move to pose`, whose joint targets the checker computes.
#[test]
fn construct_scripts_compile_to_their_golden_plans() {
    let cases = files(&root().join("tests/golden/plans"), "tact");
    assert!(!cases.is_empty(), "tests/golden/plans is empty");
    let mut golden = Golden::new();
    for c in cases {
        let name = c.file_stem().and_then(|s| s.to_str()).expect("file name").to_string();
        let src = source(&format!("tests/golden/plans/{name}.tact"));
        let (plan, diags) =
            tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("tests/golden/plans")));
        assert!(diags.is_empty(), "{name}:\n{}", render_all(&diags, &src));
        let json = serde_json::to_string_pretty(&plan.expect("a plan")).expect("serialise") + "\n";
        golden.check(&root().join(format!("tests/golden/plans/{name}.steps.json")), &json);
    }
    golden.finish();
}

#[test]
fn malformed_scripts_give_their_golden_diagnostics() {
    let cases = files(&root().join("tests/golden/diag"), "tact");
    assert!(
        cases.len() >= 40,
        "need at least 40 malformed scripts, have {}",
        cases.len()
    );
    let mut golden = Golden::new();
    for c in cases {
        let name = c.file_stem().and_then(|s| s.to_str()).expect("file name").to_string();
        let src = source(&format!("tests/golden/diag/{name}.tact"));
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("tests/golden/diag")));
        assert!(
            diags.iter().any(|d| d.is_error()),
            "{name} should be rejected but is clean"
        );
        assert!(plan.is_none(), "{name}: a plan despite errors");
        for d in &diags {
            assert!(
                d.span.end <= src.text.len() && d.span.start <= d.span.end,
                "{name}: span out of the file"
            );
            // The parser and the grammar agree on every malformed script too.
            assert_ne!(d.code, Code::E000, "{name}: {}", d.render(&src));
        }
        golden.check(
            &root().join(format!("tests/golden/diag/{name}.diag")),
            &render_all(&diags, &src),
        );
    }
    golden.finish();
}

/// The acceptance case: a wrong unit, an unknown frame, a missing brace and a
/// contradictory axis are all reported in one run, each at its text.
#[test]
fn four_mistakes_give_four_diagnostics_at_the_right_text() {
    let src = source("tests/golden/diag/four_mistakes.tact");
    let (_, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("tests/golden/diag")));
    let got: Vec<(Code, &str)> = diags.iter().map(|d| (d.code, src.slice(d.span))).collect();
    assert_eq!(
        got,
        vec![
            (Code::E022, "bord"),
            (Code::E020, "m"),
            (Code::E006, ""),
            (Code::E030, "(0, -0.3, 0.01) m")
        ],
        "{}",
        render_all(&diags, &src)
    );
    // The missing brace is reported where the `}` belongs: right after the last clause.
    let (line, _) = src.line_col(diags[2].span.start);
    assert_eq!(src.text.lines().nth(line - 1).map(str::trim), Some("speed 0.2 m/s"));
}

#[test]
fn every_error_code_is_documented() {
    let doc = std::fs::read_to_string(root().join("docs/errors.md")).expect("docs/errors.md");
    for c in Code::ALL {
        assert!(
            doc.contains(&format!("## {}", c.as_str())),
            "docs/errors.md lacks {}",
            c.as_str()
        );
    }
}

/// Every program runs on the simulated arm to its golden summary, printed and as the JSON
/// of `tactus run --summary` (the simulation is deterministic: the same binary gives
/// bit-identical runs).
#[test]
fn programs_run_to_their_golden_summaries() {
    let mut golden = Golden::new();
    for p in files(&root().join("programs"), "tact") {
        let name = p.file_stem().and_then(|s| s.to_str()).expect("file name").to_string();
        let src = source(&format!("programs/{name}.tact"));
        let plan = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("programs")))
            .0
            .expect("plan");
        let summary = tactus::runtime::run(&plan, Default::default()).expect("run");
        assert!(summary.ok(), "{name} did not complete:\n{summary}");
        golden.check(
            &root().join(format!("tests/golden/runs/{name}.summary")),
            &format!("{summary}\n"),
        );
        let json = serde_json::to_string_pretty(&summary).expect("summary JSON") + "\n";
        golden.check(&root().join(format!("tests/golden/runs/{name}.summary.json")), &json);
    }
    golden.finish();
}

/// The harness reports every file that differs, each with a diff, not just the first.
#[test]
fn golden_harness_reports_every_mismatching_file() {
    let dir = std::env::temp_dir().join(format!("tactus-golden-harness-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let [first, same, second] = ["first.diag", "same.diag", "second.diag"].map(|f| dir.join(f));
    for f in [&first, &same, &second] {
        std::fs::write(f, "error[E020]: wrong unit\n  |\n").expect("write golden file");
    }
    // Compare whatever UPDATE_GOLDEN says: this test is about reporting.
    let mut golden = Golden::with_update(false);
    golden.check(&first, "error[E021]: wrong unit\n  |\n");
    golden.check(&same, "error[E020]: wrong unit\n  |\n");
    golden.check(&second, "error[E020]: wrong unit\n");
    let report = golden.report().expect("two files differ");
    let finished = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| golden.finish()));
    std::fs::remove_dir_all(&dir).expect("remove temp dir");

    assert!(report.starts_with("2 golden files differ"), "{report}");
    for f in [&first, &second] {
        assert!(report.contains(&format!("{} differs", f.display())), "{report}");
    }
    assert!(!report.contains("same.diag"), "{report}");
    // Each as a unified diff: the changed line, and the missing line of the second file.
    assert!(
        report.contains("-error[E020]: wrong unit\n+error[E021]: wrong unit\n   |"),
        "{report}"
    );
    assert!(
        report.contains("@@ -1,2 +1 @@\n error[E020]: wrong unit\n-  |"),
        "{report}"
    );
    assert!(finished.is_err(), "finish() must fail the test");
}
