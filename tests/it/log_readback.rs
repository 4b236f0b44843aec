//! Reading a log back: `tactus plot LOG` draws the figures `tactus run --plot` draws, from
//! the logged channels alone; a file that is not a tactus log is refused with exit status
//! 2; and `docs/foxglove-layout.json` shows only panels and fields the log really has.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use crate::common;

use prost::Message;
use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use tactus::log::{plot, replay, series::SeriesRecorder, LogOptions, RunLog};
use tactus::runtime::{Fanout, RunOptions, Session};

const WIPE: &str = "programs/wipe_whiteboard.tact";

fn tactus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run tactus")
}

fn scratch(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("readback-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&p);
    let _ = std::fs::remove_file(&p);
    p
}

/// One logged and plotted run of the whiteboard program, shared by the tests: the log,
/// the folder `--plot` wrote into.
fn logged_run() -> &'static (PathBuf, PathBuf) {
    static RUN: OnceLock<(PathBuf, PathBuf)> = OnceLock::new();
    RUN.get_or_init(|| {
        let (log, dir) = (scratch("wipe.mcap"), scratch("run-plots"));
        let out = tactus(&[
            "run",
            WIPE,
            "-q",
            "--log",
            log.to_str().unwrap(),
            "--plot",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
        (log, dir)
    })
}

fn files(dir: &Path) -> BTreeSet<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect()
}

/// The header lines of an SVG figure (its first `<text>` elements).
fn header_lines(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .filter_map(|t| t.split_once('>').and_then(|(_, rest)| rest.split_once("</text>")))
        .map(|(text, _)| text.to_string())
        .take(3)
        .collect()
}

/// The log carries the very f64 values the run's figures are made of (protobuf doubles are
/// the IEEE bits) and pairs each step sample with its own tick, so the figures from the log
/// are the run's byte for byte: tolerance zero. Only the time axis passes through the log's
/// integer nanoseconds, which moves no pixel and no printed digit.
#[test]
fn plot_from_the_log_draws_the_figures_of_the_run() {
    let (log, run_dir) = logged_run();
    let dir = scratch("log-plots");
    let out = tactus(&["plot", log.to_str().unwrap(), "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    let names = files(run_dir);
    assert_eq!(files(&dir), names, "the same figures");
    assert!(names.iter().any(|n| n.ends_with("-wipe-line56.svg")), "{names:?}");
    for name in &names {
        let (a, b) = (
            std::fs::read(run_dir.join(name)).unwrap(),
            std::fs::read(dir.join(name)).unwrap(),
        );
        if name.ends_with(".svg") {
            let (ha, hb) = (
                header_lines(&String::from_utf8_lossy(&a)),
                header_lines(&String::from_utf8_lossy(&b)),
            );
            assert!(
                ha[2].contains("RMS force error") && ha[2].contains("peak tilt"),
                "{ha:?}"
            );
            assert_eq!(ha, hb, "{name}: the header's figures");
        }
        assert!(a == b, "{name} differs between `run --plot` and `plot LOG`");
    }
}

/// The same through the library: the series read back give the summary's figures exactly.
#[test]
fn the_series_read_back_are_the_series_recorded() {
    let plan = common::program_plan("wipe_whiteboard");
    let path = scratch("lib.mcap");
    let mut series = SeriesRecorder::new(&plan);
    let mut log = RunLog::start(
        &plan,
        &LogOptions {
            file: Some(path.clone()),
            overwrite: tactus::io::Overwrite::Replace,
            live_port: None,
            ..LogOptions::default()
        },
    )
    .unwrap();
    let summary = {
        let mut fanout = Fanout(vec![&mut series, &mut log]);
        let mut session = Session::simulated(&plan, RunOptions::default()).unwrap();
        session.record_to(&mut fanout);
        session.run()
    };
    log.finish().unwrap();
    assert!(summary.ok(), "{summary}");
    let back = replay::read(&path).unwrap();
    assert_eq!(back.plan, plan);
    assert_eq!(back.steps.len(), series.steps().len());
    for ((b, info), s) in back.steps.iter().zip(series.steps()) {
        let m = summary.steps[s.step].metrics.as_ref().unwrap();
        assert_eq!((b.step, b.command, b.source), (s.step, s.command, s.source));
        assert_eq!(b.rows.len(), s.rows.len(), "every tick of the step");
        assert_eq!(b.counted().count(), m.samples);
        assert_eq!(b.rms_force_error(), s.rms_force_error(), "RMS force error, exactly");
        assert_eq!(b.peak_tilt(), s.peak_tilt(), "peak tilt, exactly");
        assert!((b.rms_force_error().unwrap() - m.rms_error()).abs() < 1e-9);
        assert_eq!(b.peak_tilt().unwrap(), m.peak_tilt());
        assert_eq!((info.policy, info.speed, info.target), (m.policy, m.speed, m.target()));
        for (x, y) in b.rows.iter().zip(&s.rows) {
            assert_eq!(
                (x.applied, x.target, x.tilt, x.counted),
                (y.applied, y.target, y.tilt, y.counted)
            );
            assert_eq!((x.force_command, x.tau), (y.force_command, y.tau));
            assert!((x.time - y.time).abs() < 1e-9, "time through integer ns");
        }
        assert!((b.start - s.start).abs() < 1e-9 && (b.end - s.end).abs() < 1e-9);
    }
    let _ = std::fs::remove_file(&path);
}

/// A protective stop is marked in the figure from the log as in the run's.
#[test]
fn a_stop_read_back_is_marked() {
    let (log, dir) = (scratch("stop.mcap"), scratch("stop-plots"));
    let out = tactus(&["run", WIPE, "-q", "--policy", "case2", "--log", log.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(3), "case 2 tips over");
    let back = replay::read(&log).unwrap();
    let stop = back.steps[0].0.stop.as_ref().expect("the stop, on the wipe");
    assert!(
        stop.text.starts_with("tilt limit") && stop.text.ends_with(" s"),
        "{}",
        stop.text
    );
    // The stop's tick is read back (counted, as in the summary), then the braking after it
    // (uncounted).
    let rows = &back.steps[0].0.rows;
    assert!(rows.iter().any(|r| r.time == stop.time && r.counted), "the stop's tick");
    assert!(rows.last().unwrap().time > stop.time + 0.1, "the braking");
    assert!(rows.iter().filter(|r| r.time > stop.time).all(|r| !r.counted));
    let lines = plot::header(&back.plan, &back.steps[0].0, Some(back.steps[0].1));
    assert!(lines
        .iter()
        .any(|l| l.starts_with("PROTECTIVE STOP") && l.contains(&stop.text)));
    assert!(lines[1].contains("policy case2"), "{lines:?}");
    let out = tactus(&["plot", log.to_str().unwrap(), "--out", dir.to_str().unwrap(), "-q"]);
    assert_eq!(out.status.code(), Some(0));
}

fn refused(path: &Path, expect: &str) {
    let out = tactus(&[
        "plot",
        path.to_str().unwrap(),
        "--out",
        scratch("refused").to_str().unwrap(),
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{}: {stderr}", path.display());
    assert!(stderr.starts_with("error: ") && stderr.contains(expect), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn a_file_that_is_not_a_tactus_log_is_refused() {
    let text = scratch("script.mcap");
    std::fs::write(&text, std::fs::read(WIPE).unwrap()).unwrap();
    refused(&text, "is not an MCAP file");

    let (log, _) = logged_run();
    let bytes = std::fs::read(log).unwrap();
    // Cut before the first chunk is whole: nothing to draw.
    let truncated = scratch("truncated.mcap");
    std::fs::write(&truncated, &bytes[..12]).unwrap();
    refused(&truncated, "ends early, before its first complete chunk");
    // Damaged inside, its summary whole: an error, not a guess.
    let mut damaged = bytes.clone();
    let middle = bytes.len() / 2;
    damaged[middle..middle + 4096].fill(0xff);
    let damaged_path = scratch("damaged.mcap");
    std::fs::write(&damaged_path, &damaged).unwrap();
    refused(&damaged_path, "is truncated or damaged");

    // A well-formed MCAP file without tactus's channels.
    let other = scratch("other.mcap");
    {
        let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&other).unwrap())).unwrap();
        let channel = w.add_channel(0, "/chatter", "json", &BTreeMap::new()).unwrap();
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: 0,
            log_time: 5,
            publish_time: 5,
        };
        w.write_to_known_channel(&header, br#"{"data":"hi"}"#).unwrap();
        w.finish().unwrap();
    }
    refused(&other, "has no tactus channels");
    refused(&scratch("missing.mcap"), "cannot read");
}

/// A log cut short (a killed run, a copy cut off) is drawn from its complete chunks, with a
/// note that says so and how far it goes; cut after its last chunk, it draws what the whole
/// file draws.
#[test]
fn a_log_cut_short_is_drawn_up_to_its_last_complete_chunk() {
    let (log, _) = logged_run();
    let bytes = std::fs::read(log).unwrap();
    let draw = |name: &str, cut: usize| {
        let path = scratch(&format!("{name}.mcap"));
        std::fs::write(&path, &bytes[..cut]).unwrap();
        let out_dir = scratch(&format!("{name}-plots"));
        let _ = std::fs::remove_dir_all(&out_dir);
        let out = tactus(&["plot", path.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
        let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
        assert_eq!(out.status.code(), Some(0), "{name}: {stderr}");
        let mut pngs: Vec<Vec<u8>> = std::fs::read_dir(&out_dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "png"))
            .map(|p| std::fs::read(p).unwrap())
            .collect();
        pngs.sort();
        (stderr, pngs)
    };
    let (whole_err, whole) = draw("whole", bytes.len());
    assert!(!whole_err.contains("ends early"), "{whole_err}");
    let (tail_err, tail) = draw("tail-cut", bytes.len() - 20);
    assert!(
        tail_err.contains("ends early, without its summary section"),
        "{tail_err}"
    );
    assert_eq!(tail, whole, "every chunk is whole: the same figures");
    let (half_err, half) = draw("half", bytes.len() / 2);
    let t: f64 = half_err
        .split("up to t = ")
        .nth(1)
        .and_then(|r| r.split(" s").next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("the note says how far: {half_err}"));
    assert!(t > 0.5, "half the file is more than half a second of the run: {t}");
    assert!(!half.is_empty(), "the wipe's figure, as far as the file goes");
}

// ---- docs/foxglove-layout.json against the log ---------------------------------------

/// The panel types the layout may use: Foxglove's 3D, Plot and Log ("RosOut") panels.
const PANEL_TYPES: [&str; 3] = ["3D", "Plot", "RosOut"];

/// The message types of the logged protobuf schemas, by full name (`wrench.Vec3`).
fn descriptors(summary: &mcap::Summary) -> BTreeMap<String, prost_types::DescriptorProto> {
    let mut all = BTreeMap::new();
    for schema in summary.schemas.values().filter(|s| s.encoding == "protobuf") {
        let set = prost_types::FileDescriptorSet::decode(&schema.data[..]).unwrap();
        for file in set.file {
            let package = file.package.clone().unwrap_or_default();
            for m in file.message_type {
                insert(&mut all, &package, m);
            }
        }
    }
    all
}

/// A message type and its nested types, by full name.
fn insert(all: &mut BTreeMap<String, prost_types::DescriptorProto>, scope: &str, m: prost_types::DescriptorProto) {
    let full = if scope.is_empty() {
        m.name().to_string()
    } else {
        format!("{scope}.{}", m.name())
    };
    for nested in m.nested_type.clone() {
        insert(all, &full, nested);
    }
    all.insert(full, m);
}

/// Follow a plot path's fields (`force.z`, `torque[1]`) through the schema `root`; the
/// field it ends at must be a number Foxglove can plot.
fn resolve(types: &BTreeMap<String, prost_types::DescriptorProto>, root: &str, fields: &str) -> Result<(), String> {
    use prost_types::field_descriptor_proto::{Label, Type};
    let mut message = types.get(root).ok_or(format!("no schema `{root}`"))?;
    // Where the message in hand is declared: relative type names resolve from there outwards.
    let mut scope = root.to_string();
    let parts: Vec<&str> = fields.split('.').collect();
    for (i, part) in parts.iter().enumerate() {
        let (name, indexed) = match part.split_once('[') {
            Some((n, rest)) if rest.ends_with(']') && rest[..rest.len() - 1].parse::<usize>().is_ok() => (n, true),
            Some(_) => return Err(format!("bad index in `{part}`")),
            None => (*part, false),
        };
        let field = message
            .field
            .iter()
            .find(|f| f.name() == name)
            .ok_or(format!("`{}` has no field `{name}`", message.name()))?;
        let repeated = field.label() == Label::Repeated;
        if repeated != indexed {
            return Err(format!("`{name}` is {}repeated", if repeated { "" } else { "not " }));
        }
        let last = i + 1 == parts.len();
        match field.r#type() {
            Type::Message if !last => {
                let name = field.type_name();
                let full = match name.strip_prefix('.') {
                    Some(absolute) => Some(absolute.to_string()),
                    None => {
                        let mut s = scope.as_str();
                        loop {
                            let candidate = if s.is_empty() {
                                name.to_string()
                            } else {
                                format!("{s}.{name}")
                            };
                            if types.contains_key(&candidate) {
                                break Some(candidate);
                            }
                            if s.is_empty() {
                                break None;
                            }
                            s = s.rsplit_once('.').map_or("", |(p, _)| p);
                        }
                    }
                };
                let full = full.ok_or(format!("no schema `{name}` seen from `{scope}`"))?;
                message = &types[&full];
                scope = full;
            }
            Type::Double | Type::Float | Type::Uint32 | Type::Int32 | Type::Uint64 | Type::Int64 | Type::Bool
                if last => {}
            other => return Err(format!("`{name}` is a {other:?}, not a plottable number here")),
        }
    }
    Ok(())
}

/// The leaves of the layout's panel tree (panel ids).
fn placed(node: &serde_json::Value, out: &mut Vec<String>) {
    match node {
        serde_json::Value::String(id) => out.push(id.clone()),
        serde_json::Value::Object(o) => {
            assert!(matches!(o["direction"].as_str(), Some("row" | "column")), "{node}");
            let split = o["splitPercentage"].as_f64().unwrap_or(50.0);
            assert!((0.0..=100.0).contains(&split), "{node}");
            placed(&o["first"], out);
            placed(&o["second"], out);
        }
        other => panic!("not a panel or a split: {other}"),
    }
}

#[test]
fn the_foxglove_layout_shows_what_the_log_has() {
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("docs/foxglove-layout.json").unwrap()).unwrap();
    let (log, _) = logged_run();
    let bytes = std::fs::read(log).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let schema_of: BTreeMap<String, String> = summary
        .channels
        .values()
        .map(|c| {
            (
                c.topic.clone(),
                c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
            )
        })
        .collect();
    let types = descriptors(&summary);

    let configs = layout["configById"].as_object().unwrap();
    let mut leaves = Vec::new();
    placed(&layout["layout"], &mut leaves);
    let configured: BTreeSet<&String> = configs.keys().collect();
    let shown: BTreeSet<&String> = leaves.iter().collect();
    assert_eq!(leaves.len(), shown.len(), "a panel placed twice");
    assert_eq!(shown, configured, "every panel placed, every placed panel configured");

    let mut kinds = BTreeSet::new();
    for (id, config) in configs {
        let (kind, _) = id
            .split_once('!')
            .unwrap_or_else(|| panic!("`{id}`: a panel id is TYPE!name"));
        assert!(PANEL_TYPES.contains(&kind), "`{id}`: unknown panel type");
        kinds.insert(kind);
        match kind {
            "3D" => {
                assert_eq!(config["followTf"], "world", "the 3D view's frame is logged in /tf");
                for (topic, settings) in config["topics"].as_object().unwrap() {
                    let schema = schema_of
                        .get(topic)
                        .unwrap_or_else(|| panic!("{id}: `{topic}` is not logged"));
                    assert!(
                        [
                            "foxglove.SceneUpdate",
                            "foxglove.PoseInFrame",
                            "foxglove.FrameTransforms"
                        ]
                        .contains(&schema.as_str()),
                        "{id}: `{topic}` ({schema}) is not something the 3D panel draws"
                    );
                    assert!(settings["visible"].is_boolean());
                }
                assert_eq!(config["topics"]["/scene"]["visible"], true, "the scene is shown");
                assert_eq!(config["topics"]["/parts"]["visible"], true, "the mesh parts are shown");
            }
            "Plot" => {
                let paths = config["paths"].as_array().unwrap();
                assert!(!paths.is_empty(), "{id}: a plot of nothing");
                for p in paths {
                    let path = p["value"].as_str().unwrap();
                    let (topic, fields) = path.split_once('.').unwrap();
                    let schema = schema_of
                        .get(topic)
                        .unwrap_or_else(|| panic!("{id}: `{topic}` is not logged"));
                    resolve(&types, schema, fields).unwrap_or_else(|e| panic!("{id}: `{path}`: {e}"));
                }
            }
            _ => {
                let topic = config["topicToRender"].as_str().unwrap();
                assert_eq!(
                    schema_of.get(topic).map(String::as_str),
                    Some("foxglove.Log"),
                    "{id}: `{topic}`"
                );
            }
        }
    }
    assert_eq!(kinds.len(), PANEL_TYPES.len(), "a 3D view, plots and the events");
    // The check itself refuses what does not exist.
    assert!(resolve(&types, "tick.Tick", "measured.force.w").is_err());
    assert!(
        resolve(&types, "tick.Tick", "measured.force").is_err(),
        "a message is no number"
    );
    assert!(
        resolve(&types, "tick.Tick", "joints.torque").is_err(),
        "an array needs an index"
    );
    assert!(resolve(&types, "tick.Tick", "joints.torque[1]").is_ok());
    assert!(resolve(&types, "tick.Tick", "sample.tilt").is_ok());
}
