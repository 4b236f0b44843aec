//! Issue 19, round 3 of the hardening: every path the tool opens goes through one guarded
//! open (a FIFO never blocks, `/dev/zero` is never read into memory, an output never
//! replaces an input, an existing file only with `--force` / `save!`, a failed write leaves
//! nothing half-written), the work a script or a log causes is bounded (figures, rows kept
//! for plots, durations, bench counts), and extreme numbers print short everywhere. One
//! test per entry point; each fails on the code before the fix (it hung, ran out of
//! memory, overwrote its input, or printed 300 digits).
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common::root;
use std::io::Write;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Limits on a child process: address space (a read of `/dev/zero` into memory fails
/// within it), and the largest file it may write (a write past it fails with EFBIG).
#[derive(Clone, Copy, Default)]
struct Limits {
    memory: Option<u64>,
    file_size: Option<u64>,
}

const GIB: u64 = 1 << 30;

fn tactus_in(dir: &Path, args: &[&str], stdin: &str, limits: Limits) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tactus"));
    cmd.args(args)
        .current_dir(dir)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    // SAFETY: only async-signal-safe calls (setrlimit, signal) between fork and exec.
    unsafe {
        cmd.pre_exec(move || {
            if let Some(m) = limits.memory {
                let l = libc::rlimit {
                    rlim_cur: m,
                    rlim_max: m,
                };
                libc::setrlimit(libc::RLIMIT_AS, &l);
            }
            if let Some(f) = limits.file_size {
                let l = libc::rlimit {
                    rlim_cur: f,
                    rlim_max: f,
                };
                libc::setrlimit(libc::RLIMIT_FSIZE, &l);
                // A write past the limit fails (EFBIG) instead of killing the process.
                libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            }
            Ok(())
        });
    }
    let mut child = cmd.spawn().expect("spawn tactus");
    let mut input = child.stdin.take().unwrap();
    let text = stdin.to_string();
    let feeder = std::thread::spawn(move || {
        let _ = input.write_all(text.as_bytes());
    });
    // Read both pipes meanwhile, so that a chatty child never blocks on a full pipe.
    fn drain(mut r: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<Vec<u8>> {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = r.read_to_end(&mut v);
            v
        })
    }
    let out_t = drain(child.stdout.take().unwrap());
    let err_t = drain(child.stderr.take().unwrap());
    let deadline = Instant::now() + Duration::from_secs(120);
    let status = loop {
        if let Some(s) = child.try_wait().expect("wait") {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            let _ = child.wait();
            panic!("tactus {args:?} ran longer than 120 s (blocked?)");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    let _ = feeder.join();
    Output {
        status,
        stdout: out_t.join().unwrap(),
        stderr: err_t.join().unwrap(),
    }
}

fn tactus(dir: &Path, args: &[&str]) -> Output {
    tactus_in(dir, args, "", Limits::default())
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn no_panic(out: &Output, what: &str) {
    let err = text(&out.stderr);
    assert_ne!(out.status.code(), Some(101), "{what} panicked: {err}");
    assert!(!err.contains("panicked"), "{what} panicked: {err}");
    assert!(out.status.code().is_some(), "{what} was killed: {:?} {err}", out.status);
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tactus-issue19-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(path.to_str().unwrap()).unwrap();
    // SAFETY: creating a FIFO at a path this test owns.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

/// The declarations of a script in `dir` whose URDF is a copy beside it (so that a test
/// that tries to overwrite it can only touch its own copy).
fn header(dir: &Path) -> String {
    std::fs::copy(root().join("programs/robots/rpy6.urdf"), dir.join("rpy6.urdf")).unwrap();
    "task \"t19\"\n\
     robot rpy6 from \"rpy6.urdf\"\n\
     tool eraser { mass 0.15 kg; tcp (0, 0, 0.045) m; shape box (0.12, 0.05, 0.03) m }\n\
     start joints (0, 40, 85, 0, -35, 0) deg\n\
     frame board at (0.80, 0, 0.45) m rpy (0, 90, 0) deg\n\
     workpiece whiteboard box (0.9, 1.2, 0.02) m at board\n\
     s0 = pose in board (0, -0.3, -0.05) m\n"
        .to_string()
}

/// A script that runs in a few simulated milliseconds.
fn quick(dir: &Path) -> PathBuf {
    let path = dir.join("quick.tact");
    std::fs::write(&path, header(dir) + "wait 0.01 s\n").unwrap();
    path
}

/// A script with hybrid steps (a touchdown, then `body`).
fn pressing(dir: &Path, name: &str, body: &str) -> PathBuf {
    let path = dir.join(name);
    let text = header(dir)
        + "move linear to s0 speed 0.25 m/s\n\
           contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n"
        + body;
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// 19.2: a FIFO or `/dev/zero` given to any path-taking entry point is refused at once:
/// `plot LOG`, `run --summary/--log/--plot`, `compile -o`, `bench policies --collect`
/// cells, and the REPL's `load` and `save` (the session goes on). Under a 2 GiB address
/// space, so reading `/dev/zero` into memory would fail the test rather than the machine.
#[test]
fn fifos_and_devices_are_refused_by_every_entry_point() {
    let dir = scratch("fifos");
    let fifo = dir.join("f.fifo");
    mkfifo(&fifo);
    let script = quick(&dir);
    let cells = dir.join("collect");
    std::fs::create_dir_all(cells.join("cells")).unwrap();
    mkfifo(&cells.join("cells/a.json"));
    let zero = Path::new("/dev/zero");
    let limits = Limits {
        memory: Some(2 * GIB),
        file_size: None,
    };
    let out_dir = dir.join("plots");
    let cases: Vec<Vec<&str>> = vec![
        vec!["plot", s(&fifo), "--out", s(&out_dir)],
        vec!["plot", s(zero), "--out", s(&out_dir)],
        vec!["run", s(&script), "--summary", s(&fifo)],
        vec!["run", s(&script), "--summary", s(zero)],
        vec!["run", s(&script), "--log", s(&fifo)],
        vec!["run", s(&script), "--plot", s(&fifo)],
        vec!["compile", s(&script), "-o", s(&fifo)],
        vec!["compile", s(&script), "-o", s(zero), "--force"],
        vec!["bench", "policies", "--collect", s(&cells)],
    ];
    for args in &cases {
        let out = tactus_in(&dir, args, "", limits);
        no_panic(&out, &format!("{args:?}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains("not a regular file") || text(&out.stderr).contains("not a folder"),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    // `tactus repl FILE` and `bench ik --urdf FILE`: the reason, and exit status 2, as for
    // `check` (tester round 10: the REPL gave no reason, bench ik status 1).
    for args in [
        vec!["repl", s(&fifo)],
        vec!["repl", "/dev/zero"],
        vec!["repl", s(&dir)],
        vec!["bench", "ik", "--urdf", s(&fifo)],
    ] {
        let out = tactus_in(&dir, &args, "", limits);
        no_panic(&out, &format!("{args:?}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        let said = format!("{}{}", text(&out.stdout), text(&out.stderr));
        assert!(
            said.contains("not a regular file") || said.contains("a directory"),
            "{args:?}: {said}"
        );
    }
    // The REPL: each refused with a message, the session goes on to the end.
    let session = format!(
        "load {f}\nload /dev/zero\nsave {f}\nsave! {f}\nsave! /dev/null\nwhere\nquit\n",
        f = s(&fifo)
    );
    let out = tactus_in(&dir, &["repl"], &session, limits);
    no_panic(&out, "repl");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let t = text(&out.stdout);
    assert_eq!(t.matches("not a regular file").count(), 5, "{t}");
    assert!(t.contains("tcp "), "the session did not go on: {t}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// 19.2: an output never replaces an input of the same command, `--force` or not (the
/// old `run X.tact --summary X.tact` wrote JSON over the script and exited 0); an
/// existing output only with `--force`; the REPL's `save` never over the loaded script.
#[test]
fn outputs_never_overwrite_inputs() {
    let dir = scratch("inputs");
    let script = quick(&dir);
    let urdf = dir.join("rpy6.urdf");
    let before = (std::fs::read(&script).unwrap(), std::fs::read(&urdf).unwrap());
    let json = dir.join("out.json");
    for args in [
        vec!["run", s(&script), "--summary", s(&script)],
        vec!["run", s(&script), "--summary", s(&script), "--force"],
        vec!["run", s(&script), "--summary", "rpy6.urdf", "--force"],
        vec!["run", s(&script), "--log", s(&script), "--force"],
        vec!["compile", s(&script), "-o", s(&script), "--force"],
        vec!["compile", s(&script), "-o", "rpy6.urdf", "--force"],
    ] {
        let out = tactus(&dir, &args);
        no_panic(&out, &format!("{args:?}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains("an input of this command"),
            "{args:?}: {}",
            text(&out.stderr)
        );
    }
    assert_eq!(
        (std::fs::read(&script).unwrap(), std::fs::read(&urdf).unwrap()),
        before,
        "an input was changed"
    );
    // An existing output: refused without --force (and left as it was), replaced with it.
    std::fs::write(&json, "keep").unwrap();
    let out = tactus(&dir, &["run", s(&script), "--summary", s(&json)]);
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(text(&out.stderr).contains("--force"), "{}", text(&out.stderr));
    assert_eq!(std::fs::read_to_string(&json).unwrap(), "keep");
    let out = tactus(&dir, &["run", s(&script), "--summary", s(&json), "--force"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(std::fs::read_to_string(&json).unwrap().starts_with('{'));
    // The REPL: the loaded script is an input; `save!` replaces another file only.
    std::fs::write(dir.join("other.tact"), "old").unwrap();
    let out = tactus_in(
        &dir,
        &["repl", s(&script)],
        "save quick.tact\nsave! quick.tact\nsave other.tact\nsave! other.tact\nquit\n",
        Limits::default(),
    );
    assert_eq!(out.status.code(), Some(0));
    let t = text(&out.stdout);
    assert_eq!(t.matches("an input of this command").count(), 2, "{t}");
    assert!(t.contains("`save! FILE` replaces it"), "{t}");
    assert_eq!(
        std::fs::read(&script).unwrap(),
        before.0,
        "save replaced the loaded script"
    );
    assert!(
        std::fs::read_to_string(dir.join("other.tact"))
            .unwrap()
            .starts_with("task"),
        "{t}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Tester round 10: every picture and every pair of outputs under the same rules.
/// `tactus mesh F --out D` had drawn its SVG over a part named `*.svg` and replaced
/// existing pictures without `--force`; `run --log X --summary X --force` left the summary
/// where the log was (and without `--force` failed only after the whole run).
#[test]
fn pictures_and_outputs_of_one_command_never_replace_each_other() {
    let dir = scratch("pictures");
    let part = dir.join("housing.svg");
    std::fs::copy(root().join("programs/parts/housing.stl"), &part).unwrap();
    let stl = std::fs::read(&part).unwrap();
    let out = tactus(&dir, &["mesh", "housing.svg", "--out", ".", "--force"]);
    no_panic(&out, "mesh over its input");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("an input of this command"),
        "{}",
        text(&out.stderr)
    );
    assert_eq!(std::fs::read(&part).unwrap(), stl, "the part was replaced");
    std::fs::rename(&part, dir.join("housing.stl")).unwrap();
    let draw = |force: bool| {
        let mut args = vec!["mesh", "housing.stl", "--out", "pics"];
        if force {
            args.push("--force");
        }
        tactus(&dir, &args)
    };
    assert_eq!(draw(false).status.code(), Some(0));
    std::fs::write(dir.join("pics/housing.svg"), "keep").unwrap();
    let again = draw(false);
    assert_eq!(again.status.code(), Some(2), "{}", text(&again.stderr));
    assert!(text(&again.stderr).contains("--force"), "{}", text(&again.stderr));
    assert_eq!(std::fs::read_to_string(dir.join("pics/housing.svg")).unwrap(), "keep");
    assert_eq!(draw(true).status.code(), Some(0));
    assert!(std::fs::read_to_string(dir.join("pics/housing.svg"))
        .unwrap()
        .starts_with("<svg"));
    // Two outputs of a run on one path: refused before the run makes either.
    let script = quick(&dir);
    let absolute = dir.join("x");
    for args in [
        vec!["run", s(&script), "--log", "x", "--summary", "x", "--force"],
        vec!["run", s(&script), "--summary", "x", "--plot", "./x"],
        vec!["run", s(&script), "--log", "x", "--plot", s(&absolute)],
    ] {
        let out = tactus(&dir, &args);
        no_panic(&out, &format!("{args:?}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", text(&out.stderr));
        assert!(
            text(&out.stderr).contains("name the same file"),
            "{args:?}: {}",
            text(&out.stderr)
        );
        assert!(!dir.join("x").exists(), "{args:?} made an output");
    }
    // A `--summary` that names one of the figures `--plot` will draw: refused, `--force` or
    // not (a tester's summary was replaced by the figure).
    let wiping = pressing(&dir, "press.tact", "hold in board { force z 10 N; for 0.1 s }\n");
    std::fs::create_dir_all(dir.join("figs")).unwrap();
    let figure = "figs/press-step3-hold-line10.png";
    let out = tactus(
        &dir,
        &["run", s(&wiping), "--summary", figure, "--plot", "figs", "--force"],
    );
    no_panic(&out, "summary on a figure");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("--summary and a figure of --plot name the same file"),
        "{}",
        text(&out.stderr)
    );
    assert!(!dir.join(figure).exists());
    let out = tactus(&dir, &["run", s(&wiping), "--plot", "figs"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(
        dir.join(figure).exists(),
        "the figure's name: {:?}",
        std::fs::read_dir(dir.join("figs")).unwrap().collect::<Vec<_>>()
    );
    // The REPL's log being written is not replaced by a `save!` until `log stop`.
    let out = tactus_in(
        &dir,
        &["repl"],
        "log start l.mcap\nsave! l.mcap\nwait 0.1 s\nlog stop\nquit\n",
        Limits::default(),
    );
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stdout));
    assert!(text(&out.stdout).contains("still writing"), "{}", text(&out.stdout));
    let log = std::fs::read(dir.join("l.mcap")).unwrap();
    assert!(log.starts_with(b"\x89MCAP"), "the log was replaced");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Temporary files an interrupted write would leave behind.
fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with(".tactus-"))
        .collect()
}

/// 19.2: a write that fails half-way (here: the file-size limit, EFBIG) leaves the old
/// file as it was and no partial or temporary file: the REPL's `save` / `save!`,
/// `run --summary --force`, `compile -o --force`. The old code truncated the file first.
#[test]
fn a_failed_write_leaves_nothing_half_written() {
    let dir = scratch("half");
    let script = quick(&dir);
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(root().join("programs/robots/rpy6.urdf"), dir.join("robots/rpy6.urdf")).unwrap();
    std::fs::write(dir.join("old.tact"), "old\n").unwrap();
    std::fs::write(dir.join("old.json"), "old\n").unwrap();
    let small = Limits {
        memory: None,
        file_size: Some(200),
    };
    let out = tactus_in(&dir, &["repl"], "save! old.tact\nsave new.tact\nwhere\nquit\n", small);
    no_panic(&out, "repl");
    assert_eq!(out.status.code(), Some(0));
    let t = text(&out.stdout);
    assert_eq!(t.matches("error: cannot write").count(), 2, "{t}");
    assert!(t.contains("tcp "), "the session did not go on: {t}");
    assert_eq!(std::fs::read_to_string(dir.join("old.tact")).unwrap(), "old\n");
    assert!(!dir.join("new.tact").exists(), "a half-written new.tact");
    for args in [
        vec!["run", s(&script), "--summary", "old.json", "--force"],
        vec!["compile", s(&script), "-o", "old.json", "--force"],
    ] {
        let out = tactus_in(&dir, &args, "", small);
        no_panic(&out, &format!("{args:?}"));
        assert_ne!(out.status.code(), Some(0), "{args:?}");
        assert_eq!(
            std::fs::read_to_string(dir.join("old.json")).unwrap(),
            "old\n",
            "{args:?}"
        );
    }
    assert_eq!(leftovers(&dir), Vec::<String>::new());
    // A save onto a folder fails before anything is written.
    std::fs::create_dir_all(dir.join("folder.tact")).unwrap();
    let out = tactus_in(&dir, &["repl"], "save! folder.tact\nquit\n", Limits::default());
    assert!(text(&out.stdout).contains("it is a directory"), "{}", text(&out.stdout));
    assert_eq!(leftovers(&dir), Vec::<String>::new());
    let _ = std::fs::remove_dir_all(&dir);
}

/// One cell result of the sweep, run once for the tests below: (its JSON, its id).
fn one_cell() -> &'static (String, String) {
    static CELL: std::sync::OnceLock<(String, String)> = std::sync::OnceLock::new();
    CELL.get_or_init(|| {
        let dir = scratch("cell");
        let list = tactus(&dir, &["bench", "policies", "--scenes", "whiteboard", "--list-cells"]);
        assert!(list.status.success(), "{}", text(&list.stderr));
        let listing = text(&list.stdout);
        let line = listing.lines().find(|l| l.contains("--cell")).expect("a cell");
        let words: Vec<&str> = line.split_whitespace().collect();
        let at = words.iter().position(|w| *w == "--cell").unwrap();
        let id = words[at + 1].trim_matches('\'').to_string();
        let out = dir.join("out");
        let run = tactus(&dir, &["bench", "policies", "--cell", &id, "--out", s(&out)]);
        assert!(run.status.success(), "{}", text(&run.stderr));
        let json = std::fs::read_to_string(out.join(format!("cells/{id}.json"))).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        (json, id)
    })
}

/// 19.2: a cell's id from a `--collect` folder is never used as a path: a cell whose
/// `"id"` is `../../x` is refused, and nothing is written outside DIR.
#[test]
fn collected_cell_ids_are_never_paths() {
    let (json, id) = one_cell();
    let dir = scratch("collect-id");
    let collect = dir.join("a/b/collect");
    std::fs::create_dir_all(collect.join("cells")).unwrap();
    let evil = json.replacen(&format!("\"id\": \"{id}\""), "\"id\": \"../../x\"", 1);
    assert_ne!(&evil, json, "the id was not replaced");
    std::fs::write(collect.join("cells/evil.json"), evil).unwrap();
    let out = tactus(&dir, &["bench", "policies", "--collect", s(&collect)]);
    no_panic(&out, "collect");
    assert_eq!(out.status.code(), Some(2), "{}", text(&out.stderr));
    assert!(
        text(&out.stderr).contains("is not its cell's id"),
        "{}",
        text(&out.stderr)
    );
    let outside: Vec<_> = walk(&dir).into_iter().filter(|p| !p.starts_with(&collect)).collect();
    assert!(outside.iter().all(|p| p.is_dir()), "written outside DIR: {outside:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Tester round 10: one cell's JSON under two names was collected as 2/2 seeds. A cell is
/// counted once: two files holding it are refused, naming both; one file is collected.
#[test]
fn a_cell_held_by_two_files_is_refused_not_counted_twice() {
    let (json, id) = one_cell();
    let dir = scratch("collect-twice");
    std::fs::create_dir_all(dir.join("cells")).unwrap();
    std::fs::write(dir.join(format!("cells/{id}.json")), json).unwrap();
    let once = tactus(&dir, &["bench", "policies", "--collect", "."]);
    assert_eq!(once.status.code(), Some(0), "{}", text(&once.stderr));
    std::fs::write(dir.join("cells/copy.json"), json).unwrap();
    let twice = tactus(&dir, &["bench", "policies", "--collect", "."]);
    no_panic(&twice, "collect");
    assert_eq!(twice.status.code(), Some(2), "{}", text(&twice.stderr));
    assert!(
        text(&twice.stderr).contains("hold the same cell"),
        "{}",
        text(&twice.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    for e in std::fs::read_dir(dir).unwrap().filter_map(|e| e.ok()) {
        let p = e.path();
        if p.is_dir() {
            out.extend(walk(&p));
        }
        out.push(p);
    }
    out
}

/// 19.4: cells with extreme figures go through `--collect` (the table, the CSV, the JSON
/// and the figures) in bounded time, and no printed number runs to hundreds of digits (the
/// old y range overflowed to (−inf, inf) and the tick layout never ended): the figures a
/// run can give at their extremes (a duration of 1e308 s, subnormal errors, tilts and
/// fractions) are collected and printed short; ±1e308 where no run can give it (a negative
/// error, a tilt past 180°) is refused with a short message, naming the file.
#[test]
fn collected_cells_with_extreme_numbers_print_short_and_plot() {
    let (json, _) = one_cell();
    for (what, picks, collected) in [
        ("possible extremes", &[1e308, 5e-324, 0.0][..], true),
        ("impossible figures", &[1e308, -1e308, 5e-324][..], false),
    ] {
        let dir = scratch("collect-extreme");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("cells")).unwrap();
        let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
        let mut k = 0;
        extreme(&mut v, &mut k, picks, collected);
        assert!(k > 5, "too few numbers replaced");
        std::fs::write(dir.join("cells/x.json"), serde_json::to_string_pretty(&v).unwrap()).unwrap();
        let started = Instant::now();
        let out = tactus(&dir, &["bench", "policies", "--collect", s(&dir)]);
        no_panic(&out, "collect");
        assert!(started.elapsed() < Duration::from_secs(60));
        if !collected {
            assert_ne!(out.status.code(), Some(0), "{what}: {}", text(&out.stderr));
            assert!(
                text(&out.stderr).contains("is not a cell result"),
                "{what}: {}",
                text(&out.stderr)
            );
            assert!(longest_digit_run(&text(&out.stderr)) <= 20, "{}", text(&out.stderr));
            let _ = std::fs::remove_dir_all(&dir);
            continue;
        }
        assert_eq!(out.status.code(), Some(0), "{what}: {}", text(&out.stderr));
        let mut printed = text(&out.stdout);
        for f in ["results.csv", "results.json"] {
            if let Ok(t) = std::fs::read_to_string(dir.join(f)) {
                printed.push_str(&t);
            }
        }
        for p in walk(&dir)
            .into_iter()
            .filter(|p| p.extension().is_some_and(|e| e == "svg"))
        {
            printed.push_str(&std::fs::read_to_string(p).unwrap());
        }
        let longest = longest_digit_run(&printed);
        assert!(longest <= 20, "{what}: a number of {longest} digits");
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Replace the result's figures (not the cell's settings, which make its id) with `picks`
/// in turn; with `possible`, only where a run could give the value (a duration may be
/// huge, an error, a tilt or a fraction only small).
fn extreme(v: &mut serde_json::Value, k: &mut usize, picks: &[f64], possible: bool) {
    match v {
        serde_json::Value::Object(m) => {
            for (key, x) in m.iter_mut() {
                if key == "cell" || key == "samples" {
                    continue;
                }
                if possible && key != "duration" && x.is_f64() {
                    *k += 1;
                    *x = serde_json::json!(5e-324);
                    continue;
                }
                extreme(x, k, picks, possible);
            }
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(|x| extreme(x, k, picks, possible)),
        serde_json::Value::Number(n) if n.is_f64() => {
            *k += 1;
            let pick = picks[*k % picks.len()];
            *v = serde_json::json!(pick);
        }
        _ => {}
    }
}

fn longest_digit_run(t: &str) -> usize {
    t.split(|c: char| !c.is_ascii_digit()).map(str::len).max().unwrap_or(0)
}

/// 19.3: `bench ik --poses` and `bench tick --ticks` at u64::MAX are usage errors (exit
/// 2), not a "capacity overflow" panic.
#[test]
fn bench_counts_at_u64_max_are_usage_errors() {
    let dir = scratch("counts");
    let max = u64::MAX.to_string();
    for args in [
        vec!["bench", "ik", "--poses", &max],
        vec!["bench", "tick", "--ticks", &max],
    ] {
        let out = tactus(&dir, &args);
        no_panic(&out, &format!("{args:?}"));
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            text(&out.stderr).contains("is not a count from 1 to"),
            "{}",
            text(&out.stderr)
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// 19.3: figures are bounded per line, not per step or event: `repeat 300` one-millisecond
/// holds draw one figure (the old code wrote one per hold, 167 MB), and 60 distinct lines
/// draw at most 50, the rest counted.
#[test]
fn figures_are_bounded_by_lines_not_steps() {
    let dir = scratch("figures");
    let script = pressing(
        &dir,
        "many.tact",
        "repeat 300 { hold in board { force z 10 N; ramp 0 s; settle 0 s; for 0.001 s } }\n",
    );
    let plots = dir.join("plots");
    let out = tactus(&dir, &["run", s(&script), "--plot", s(&plots), "--quiet"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    let files = walk(&plots);
    // The touchdown's contact is not a hybrid step: only the hold's line is drawn.
    assert_eq!(files.len(), 2, "{files:?}");
    let bytes: u64 = files.iter().map(|p| p.metadata().unwrap().len()).sum();
    assert!(bytes < 4_000_000, "{bytes} bytes of figures");
    let svg = files
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "svg"))
        .unwrap();
    assert!(std::fs::read_to_string(svg)
        .unwrap()
        .contains("this line ran 300 times"));

    let lines: String = (0..60)
        .map(|i| {
            format!(
                "hold in board {{ force z {} N; ramp 0 s; settle 0 s; for 0.001 s }}\n",
                8 + i % 5
            )
        })
        .collect();
    let script = pressing(&dir, "lines.tact", &lines);
    let plots = dir.join("plots60");
    let out = tactus(&dir, &["run", s(&script), "--plot", s(&plots)]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert_eq!(walk(&plots).len(), 100);
    assert!(
        text(&out.stderr).contains("10 "),
        "the lines not drawn are not counted: {}",
        text(&out.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// 19.3: durations that check clean but would run for centuries are refused at check
/// time (E090 per step, E091 for the task), with the time in words.
#[test]
fn centuries_long_steps_are_refused_at_check_time() {
    let dir = scratch("durations");
    let cases = [
        ("wait 1e11 s\n", "E090", "years"),
        ("hold in board { force z 10 N; for 1e11 s }\n", "E090", "years"),
        (
            "contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 1e12 s }\n",
            "E090",
            "years",
        ),
        ("move linear to s0 speed 1e-12 m/s\n", "E090", "years"),
        ("repeat 30 { wait 3000 s }\n", "E091", "days"),
    ];
    for (body, code, words) in cases {
        let path = dir.join("d.tact");
        std::fs::write(&path, header(&dir) + body).unwrap();
        let out = tactus(&dir, &["check", s(&path)]);
        let err = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{body}: {err}");
        assert!(
            err.contains(&format!("error[{code}]")) && err.contains(words),
            "{body}: {err}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// 19.6: after a command that stopped (its motion not saved, the arm left where it
/// stopped), `save` does not claim the file "checks clean" as if it ran as the session
/// did; a session without a stop still does.
#[test]
fn save_after_a_stopped_command_does_not_claim_a_clean_run() {
    let dir = scratch("save-stop");
    let session = "move linear to start speed 0.25 m/s\n\
         contact in board { approach +z speed 0.02 m/s; until force z >= 8 N within 5 s }\n\
         retreat 30 mm speed 0.05 m/s\n\
         hold in board { force z 10 N; for 1 s }\n\
         retreat 40 mm speed 0.05 m/s\n\
         save after.tact\n\
         quit\n";
    let out = tactus_in(&dir, &["repl"], session, Limits::default());
    assert_eq!(out.status.code(), Some(0));
    let t = text(&out.stdout);
    assert!(t.contains("error[E060]"), "no stop: {t}");
    let saved = t.lines().find(|l| l.starts_with("saved `after.tact`")).expect(&t);
    assert!(!saved.contains("checks clean"), "{saved}");
    assert!(saved.contains("may not run as the session did"), "{saved}");
    assert!(saved.contains("hold in board"), "{saved}");
    let out = tactus_in(&dir, &["repl"], "where\nsave clean.tact\nquit\n", Limits::default());
    assert!(text(&out.stdout).contains("it checks clean"), "{}", text(&out.stdout));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A logged run of a hold of `seconds` after the touchdown: the log's path.
fn logged_hold(dir: &Path, seconds: f64) -> PathBuf {
    let name = format!("hold{seconds}");
    let script = pressing(
        dir,
        &format!("{name}.tact"),
        &format!("hold in board {{ force z 10 N; for {seconds} s }}\n"),
    );
    let log = dir.join(format!("{name}.mcap"));
    let out = tactus(dir, &["run", s(&script), "--log", s(&log), "--quiet"]);
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    log
}

/// The best of several timings of `f` in this thread's CPU time (the machine is shared).
fn best_time(f: &dyn Fn()) -> Duration {
    f();
    (0..5)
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

/// 19.3: the log reader and the plot pipeline cost at most linear time in the log's
/// length (10× the run: ≤ 15× the time), and the rows the reader keeps stay within
/// `MAX_KEPT_ROWS` (a 30 s hold is 30,000 ticks; every one was kept before).
#[test]
fn log_reader_and_plots_are_linear_and_bounded() {
    let dir = scratch("linear-log");
    let (short, long) = (logged_hold(&dir, 3.0), logged_hold(&dir, 30.0));
    let bytes = |p: &Path| std::fs::read(p).unwrap();
    let (a, b) = (bytes(&short), bytes(&long));
    let read = |data: &[u8]| tactus::log::replay::from_bytes(Path::new("x.mcap"), data).unwrap();
    let kept = |r: &tactus::log::replay::Replay| r.steps.iter().map(|(s, _)| s.rows.len()).sum::<usize>();
    let ticks = |r: &tactus::log::replay::Replay| r.steps.iter().map(|(s, _)| s.stats.ticks).sum::<usize>();
    let long_replay = read(&b);
    assert!(ticks(&long_replay) >= 30_000, "{} ticks", ticks(&long_replay));
    assert!(kept(&long_replay) <= tactus::log::series::MAX_KEPT_ROWS);
    let plot = |r: &tactus::log::replay::Replay, name: &str| {
        let out = dir.join(name);
        let _ = std::fs::remove_dir_all(&out);
        std::fs::create_dir_all(&out).unwrap();
        tactus::log::plot::write_replay(&out, r, tactus::io::Overwrite::Replace).unwrap();
    };
    let mut best = f64::INFINITY;
    for _ in 0..3 {
        let (t1, t10) = (best_time(&|| drop(read(&a))), best_time(&|| drop(read(&b))));
        best = best.min(t10.as_secs_f64() / t1.as_secs_f64().max(1e-6));
        eprintln!("log reader: {} → {} bytes, {t1:?} → {t10:?}", a.len(), b.len());
        if best <= 15.0 {
            break;
        }
    }
    assert!(best <= 15.0, "log reader: 10× the log took {best:.1}× the time");
    let short_replay = read(&a);
    let (t1, t10) = (
        best_time(&|| plot(&short_replay, "p1")),
        best_time(&|| plot(&long_replay, "p10")),
    );
    let ratio = t10.as_secs_f64() / t1.as_secs_f64().max(1e-6);
    eprintln!("plots: {t1:?} → {t10:?}, ×{ratio:.1}");
    assert!(ratio <= 15.0, "plots: 10× the log took {ratio:.1}× the time");
    let _ = std::fs::remove_dir_all(&dir);
}

/// 19.3: a hand-made log of 1.5 MB that starts the same hybrid step 25,000 times plots
/// in bounded memory (under a 1 GiB address space; the old reader kept a series and drew
/// a figure for every start, > 1.5 GB) and draws one figure.
#[test]
fn a_log_that_restarts_a_step_thousands_of_times_plots_in_bounded_memory() {
    let dir = scratch("restarts");
    let log = logged_hold(&dir, 0.2);
    let bytes = std::fs::read(&log).unwrap();
    let crafted = dir.join("crafted.mcap");
    {
        let file = std::io::BufWriter::new(std::fs::File::create(&crafted).unwrap());
        let mut w = mcap::Writer::new(file).unwrap();
        let mut started = None;
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let is_start = m.channel.topic == "/events"
                && m.data.windows(14).any(|w| w == b"started (line ")
                && m.data.windows(6).any(|w| w == b"`hold`");
            if is_start && started.is_none() {
                started = Some(m.clone());
                for i in 0..25_000u32 {
                    let mut again = m.clone();
                    again.sequence = again.sequence.wrapping_add(i + 1);
                    w.write(&again).unwrap();
                }
            }
            w.write(&m).unwrap();
        }
        assert!(started.is_some(), "no start of the hold in the log");
        w.finish().unwrap();
    }
    // 25,000 more messages than the run's log (its bytes say little: the run's log is
    // uncompressed by default, the crafted one written with mcap's default options).
    let count = |b: &[u8]| mcap::MessageStream::new(b).unwrap().count();
    let crafted_bytes = std::fs::read(&crafted).unwrap();
    assert_eq!(count(&crafted_bytes), count(&bytes) + 25_000);
    let out_dir = dir.join("plots");
    let limits = Limits {
        memory: Some(GIB),
        file_size: None,
    };
    let started = Instant::now();
    let out = tactus_in(&dir, &["plot", s(&crafted), "--out", s(&out_dir)], "", limits);
    no_panic(&out, "plot");
    assert_eq!(out.status.code(), Some(0), "{}", text(&out.stderr));
    assert!(started.elapsed() < Duration::from_secs(60), "{:?}", started.elapsed());
    let files = walk(&out_dir);
    assert_eq!(files.len(), 2, "{files:?}");
    let svg = files
        .iter()
        .find(|p| p.extension().is_some_and(|e| e == "svg"))
        .unwrap();
    let svg = std::fs::read_to_string(svg).unwrap();
    assert!(
        svg.contains("this line ran 25001 times, the first"),
        "the header does not say what it drew"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
