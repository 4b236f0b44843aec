//! Hostile input, tried as an attacker would: the corpus `tests/bad/` (scripts and URDFs,
//! each with its expected diagnostic in its first line, written by `tools/bad_corpus.py`),
//! cost linear in input size, files that are not regular files, and output streams that are
//! closed or full. Nothing panics, hangs or grows faster than its input.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common::{files, root};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};
use tactus::diag::{render_all, Code, SourceFile};

/// The tests of this file run one at a time: the timing test must not share the two cores
/// with the others' child processes.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn tactus(args: &[&str], stdout: Stdio, stderr: Stdio) -> Output {
    let child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(root())
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .spawn()
        .expect("spawn tactus");
    wait_bounded(child, Duration::from_secs(60))
}

/// The child's output, or a failed test if it runs longer than `limit` (a hang).
fn wait_bounded(mut child: std::process::Child, limit: Duration) -> Output {
    let deadline = Instant::now() + limit;
    while child.try_wait().expect("wait").is_none() {
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("tactus ran longer than {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    child.wait_with_output().expect("output")
}

fn no_panic(out: &Output, what: &str) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(101), "{what} panicked: {err}");
    assert!(!err.contains("panicked"), "{what} panicked: {err}");
}

/// `// expect: E070 at 4:5: message` → (code, line, column, message).
fn expectation(text: &str) -> (String, usize, usize, String) {
    let first = text.trim_start_matches('\u{feff}').split(['\n', '\r']).next().unwrap();
    let rest = first.strip_prefix("// expect: ").expect("an expectation line");
    let (code, rest) = rest.split_once(" at ").unwrap();
    let (at, message) = rest.split_once(": ").unwrap();
    let (line, col) = at.split_once(':').unwrap();
    (code.into(), line.parse().unwrap(), col.parse().unwrap(), message.into())
}

#[test]
fn every_bad_script_gets_its_diagnostic_at_its_place() {
    let _serial = serial();
    let dir = root().join("tests/bad");
    let scripts = files(&dir, "tact");
    let urdfs = files(&dir, "urdf");
    assert!(
        scripts.len() + urdfs.len() >= 60,
        "the corpus has {} files",
        scripts.len() + urdfs.len()
    );
    let mut missed = Vec::new();
    for path in scripts {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let text = String::from_utf8(std::fs::read(&path).unwrap()).unwrap();
        let (code, line, col, message) = expectation(&text);
        let src = SourceFile::new(name.clone(), text);
        let (plan, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(&dir));
        assert!(plan.is_none(), "{name}: a plan despite the error");
        for d in &diags {
            let inside = |s: tactus::diag::Span| s.start <= s.end && s.end <= src.text.len();
            assert!(inside(d.span), "{name}: span {:?} outside the input", d.span);
            assert!(d.secondary.iter().all(|l| inside(l.span)), "{name}: a label outside");
            assert_ne!(d.code, Code::E000, "{name}: {}", d.render(&src));
        }
        let found = diags.iter().any(|d| {
            d.code.as_str() == code && src.line_col(d.span.start) == (line, col) && d.message.contains(&message)
        });
        if !found {
            missed.push(format!(
                "{name}: expected {code} at {line}:{col} `{message}`, got:\n{}",
                render_all(&diags, &src)
            ));
            continue;
        }
        let out = tactus(&["check", path.to_str().unwrap()], Stdio::null(), Stdio::piped());
        no_panic(&out, &name);
        assert_eq!(out.status.code(), Some(1), "{name}: exit status");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(&format!("[{code}]")), "{name}: {err}");
        assert!(err.contains(&format!("{name}:{line}:{col}")), "{name}: {err}");
    }
    assert!(
        missed.is_empty(),
        "{} of the corpus missed:\n{}",
        missed.len(),
        missed.join("\n")
    );
}

#[test]
fn every_bad_urdf_is_refused_with_its_reason() {
    let _serial = serial();
    let dir = root().join("tests/bad");
    let urdfs = files(&dir, "urdf");
    assert!(urdfs.len() >= 12);
    for path in urdfs {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&path).unwrap();
        let message = text
            .lines()
            .next()
            .and_then(|l| l.strip_prefix("<!-- expect: E040: "))
            .and_then(|l| l.strip_suffix(" -->"))
            .expect("an expectation comment");
        let e = tactus::robot::RobotModel::from_urdf_str(&text, None).expect_err(&name);
        assert!(e.to_string().contains(message), "{name}: `{e}` lacks `{message}`");
        let out = tactus(
            &["robot", "info", path.to_str().unwrap()],
            Stdio::null(),
            Stdio::piped(),
        );
        no_panic(&out, &name);
        assert_eq!(out.status.code(), Some(1), "{name}");
        assert!(String::from_utf8_lossy(&out.stderr).contains(message), "{name}");
    }
}

/// The best of several timings of `f`, in this thread's CPU time (the machine is shared:
/// other processes and test threads do not count; the minimum is the cost). Wall time
/// where the platform has no thread clock.
fn best_time(f: &dyn Fn()) -> Duration {
    f(); // warm up
    (0..9)
        .map(|_| {
            let (t, cpu) = (Instant::now(), tactus::log::thread_cpu_time());
            f();
            match (cpu, tactus::log::thread_cpu_time()) {
                (Some(a), Some(b)) => Duration::from_secs_f64((b - a).max(0.0)),
                _ => t.elapsed(),
            }
        })
        .min()
        .unwrap()
}

/// Ten times the input costs at most about ten times the time (≤ 15×), for each way of
/// making a script large: many diagnostics, many names and misspelt look-ups, long lines,
/// deep but legal nesting, long comments.
#[test]
fn cost_is_linear_in_input_size() {
    let _serial = serial();
    let header = std::fs::read_to_string(root().join("tests/bad/cr_only_line_endings.tact"))
        .unwrap()
        .replace('\r', "\n");
    let header: String = header.lines().skip(1).take(8).map(|l| format!("{l}\n")).collect();
    type Gen = fn(usize) -> String;
    let shapes: [(&str, Gen); 10] = [
        ("unknown poses", |n| "move linear to nowhere speed 0.1 m/s\n".repeat(n)),
        ("names and misspellings", |n| {
            (0..n)
                .map(|i| format!("pose_{i:06} = joints (0, 40, 85, 0, -35, 0) deg\nmove to pose_{i:06}x\n"))
                .collect()
        }),
        ("long lines", |n| {
            format!("wait 1 s // {}\n", "y".repeat(400)).repeat(n.div_ceil(5)) + &"wait 1 /* c */ s\n".repeat(n)
        }),
        ("nested repeats", |n| {
            "repeat 1 { repeat 1 { repeat 1 { wait 0 s } } }\n".repeat(n)
        }),
        ("syntax errors", |n| "wipe in board { force z 10 N; ) }\n".repeat(n)),
        // Issue 19: each of these statements used to scan the rest of the file for its end.
        ("unknown commands", |n| "polish the board\n".repeat(n)),
        ("lone braces", |n| "}\n".repeat(n)),
        ("unknown commands, two indents", |n| {
            "polish the board\n  scrub it\n".repeat(n.div_ceil(2))
        }),
        // Tester round 10: one line past the limit (E072) was scanned ahead from each of its
        // bytes, a 1 MB comment line for minutes.
        ("one comment line past the limit", |n| {
            format!("// {}\n", "x".repeat(20 * n))
        }),
        ("one line of spaces past the limit", |n| {
            format!("{}wait 1 s\n", " ".repeat(20 * n))
        }),
    ];
    for (what, gen) in shapes {
        // 200 kB and a tenth of that: large enough to time, small enough for the caches
        // to treat both alike.
        let n = 200_000 / gen(10).len() * 10;
        let small = format!("{header}{}", gen(n / 10));
        let large = format!("{header}{}", gen(n));
        assert!(
            large.len() < tactus::syntax::MAX_SOURCE_BYTES,
            "{what}: too large to be parsed"
        );
        let run = |text: &str| {
            let src = SourceFile::new("t.tact", text);
            let (_, diags) = tactus::plan::compile(&src, &tactus::plan::FsLoader::new(root().join("tests/bad")));
            std::hint::black_box(render_all(&diags, &src));
        };
        // The machine is shared: a ratio above the bound is measured again (up to five
        // times) and the best kept. A quadratic cost is ~100× every time; noise is not.
        let mut best = f64::INFINITY;
        let (mut t1, mut t10) = (Duration::ZERO, Duration::ZERO);
        for _ in 0..5 {
            (t1, t10) = (best_time(&|| run(&small)), best_time(&|| run(&large)));
            best = best.min(t10.as_secs_f64() / t1.as_secs_f64().max(1e-6));
            if best <= 15.0 {
                break;
            }
        }
        let ratio = best;
        eprintln!(
            "{what}: {} → {} bytes, {t1:?} → {t10:?}, ×{ratio:.1}",
            small.len(),
            large.len()
        );
        assert!(ratio <= 15.0, "{what}: 10× input took {ratio:.1}× the time");
    }
}

#[test]
fn devices_fifos_and_directories_are_refused_without_reading_them() {
    let _serial = serial();
    let dir = std::env::temp_dir().join(format!("tactus-hardening-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fifo = dir.join("script.tact");
    let c = std::ffi::CString::new(fifo.to_str().unwrap()).unwrap();
    // SAFETY: creating a FIFO at a path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
    for path in [Path::new("/dev/zero"), fifo.as_path(), dir.as_path()] {
        let p = path.to_str().unwrap();
        for args in [
            vec!["check", p],
            vec!["compile", p],
            vec!["run", p],
            vec!["robot", "info", p],
        ] {
            let out = tactus(&args, Stdio::null(), Stdio::piped());
            no_panic(&out, p);
            assert_eq!(out.status.code(), Some(2), "{args:?}");
        }
    }
    // A script whose URDF is a FIFO: E040, not a hang.
    let script = dir.join("arm.tact");
    std::fs::write(&script, "robot a from \"script.tact\"\n").unwrap();
    let out = tactus(&["check", script.to_str().unwrap()], Stdio::null(), Stdio::piped());
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("not a regular file"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The writing end of a pipe whose reading end is already closed: every write fails.
fn closed_pipe() -> Stdio {
    use std::os::fd::FromRawFd;
    let mut fds = [0; 2];
    // SAFETY: `pipe` fills two new descriptors; the reading one is closed at once and the
    // writing one is owned by the returned `Stdio`.
    unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        libc::close(fds[0]);
        Stdio::from(std::os::fd::OwnedFd::from_raw_fd(fds[1]))
    }
}

/// Every subcommand that prints: a full device (`/dev/full`) or a pipe nobody reads ends
/// it with exit status 2 and no panic, on standard output and on standard error.
#[test]
fn closed_or_full_output_is_exit_2_in_every_subcommand() {
    let _serial = serial();
    let bad = "tests/bad/cyrillic_o.tact";
    let commands: [&[&str]; 8] = [
        &["check", "programs/wipe_whiteboard.tact"],
        &["check", bad],
        &["compile", "programs/wipe_whiteboard.tact"],
        &["robot", "info", "programs/robots/rpy6.urdf"],
        &[
            "robot",
            "ik",
            "programs/robots/rpy6.urdf",
            "--pose",
            "0.3,0.1,0.6,0,0,0",
            "--json",
        ],
        &["run", "programs/deburr_edge.tact", "-q"],
        &["run", "programs/deburr_edge.tact"], // progress lines on standard error
        &["--help"],
    ];
    let full = || Stdio::from(std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap());
    for args in commands {
        // What the command writes to each stream when nothing fails.
        let ok = tactus(args, Stdio::piped(), Stdio::piped());
        if !ok.stdout.is_empty() {
            let out = tactus(args, full(), Stdio::piped());
            no_panic(&out, &format!("{args:?} > /dev/full"));
            assert_eq!(out.status.code(), Some(2), "{args:?} > /dev/full");
            let child = Command::new(env!("CARGO_BIN_EXE_tactus"))
                .args(args)
                .current_dir(root())
                .stdout(closed_pipe())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap();
            let out = wait_bounded(child, Duration::from_secs(60));
            no_panic(&out, &format!("{args:?} | (closed)"));
            assert_eq!(out.status.code(), Some(2), "{args:?} | (closed)");
        }
        if !ok.stderr.is_empty() {
            let out = tactus(args, Stdio::null(), full());
            assert_eq!(out.status.code(), Some(2), "{args:?} 2> /dev/full");
        }
    }
}

/// A script with 500 mistakes prints the first 100 diagnostics and says how many more there
/// are, like rustc; the summary line still counts them all.
#[test]
fn at_most_100_diagnostics_are_printed() {
    let _serial = serial();
    let dir = std::env::temp_dir().join(format!("tactus-many-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("many.tact");
    std::fs::write(&script, "wait 1 m\n".repeat(500)).unwrap();
    let out = tactus(&["check", script.to_str().unwrap()], Stdio::null(), Stdio::piped());
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1));
    // 500 wrong units and the missing robot.
    assert_eq!(err.matches("error[E0").count(), 100, "{err}");
    assert!(
        err.contains("note: 401 more diagnostics not shown (only the first 100 are)"),
        "{err}"
    );
    assert!(err.contains("has 501 errors"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
