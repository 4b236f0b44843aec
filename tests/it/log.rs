//! MCAP logs and the live view (`tactus run --log`, `--live`): what a file holds, read back
//! with the `mcap` crate (and Python's `mcap` when installed), determinism, and a WebSocket
//! client against a live run.
#![allow(clippy::expect_used, clippy::unwrap_used)] // a test may panic on its own fixtures

use foxglove::Decode;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const WIPE: &str = "programs/wipe_whiteboard.tact";

fn tactus(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run tactus")
}

/// A fresh path for a log file (removed if a previous test run left it).
fn scratch(name: &str) -> PathBuf {
    let p = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("log-test-{}-{name}.mcap", std::process::id()));
    let _ = std::fs::remove_file(&p);
    p
}

/// Run `program` with `--log` into a fresh file; its stdout and the file's bytes.
fn logged_run(program: &str, name: &str) -> (String, Vec<u8>) {
    logged_run_with(program, name, &[])
}

/// [`logged_run`] with more arguments for `tactus run`.
fn logged_run_with(program: &str, name: &str, extra: &[&str]) -> (String, Vec<u8>) {
    let path = scratch(name);
    let mut args = vec!["run", program, "--log", path.to_str().unwrap()];
    args.extend_from_slice(extra);
    let out = tactus(&args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{program}: {stderr}");
    assert!(stderr.contains("messages"), "the log line on stderr: {stderr}");
    let bytes = std::fs::read(&path).expect("the log file");
    let _ = std::fs::remove_file(&path);
    (String::from_utf8(out.stdout).unwrap(), bytes)
}

/// Topic → schema name, from the summary section.
fn schemas(mcap: &[u8]) -> BTreeMap<String, String> {
    let summary = mcap::Summary::read(mcap).unwrap().expect("a summary section");
    assert!(!summary.chunk_indexes.is_empty(), "chunked, with chunk indexes");
    summary
        .channels
        .values()
        .map(|c| {
            (
                c.topic.clone(),
                c.schema.as_ref().map_or(String::new(), |s| s.name.clone()),
            )
        })
        .collect()
}

fn messages(mcap: &[u8]) -> Vec<mcap::Message<'static>> {
    mcap::MessageStream::new(mcap)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

/// The simulated duration the summary's first line states (`task "…": 8.716 s simulated`).
fn duration(summary: &str) -> f64 {
    let first = summary.lines().next().unwrap();
    let s = first.rsplit(": ").next().unwrap();
    s.split(' ').next().unwrap().parse().unwrap()
}

const EXPECTED_SCHEMAS: [(&str, &str); 9] = [
    ("/events", "foxglove.Log"),
    ("/parts", "foxglove.SceneUpdate"),
    ("/plan", "tactus.Plan"),
    ("/pose/reference", "foxglove.PoseInFrame"),
    ("/pose/tcp", "foxglove.PoseInFrame"),
    ("/pose/virtual_target", "foxglove.PoseInFrame"),
    ("/scene", "foxglove.SceneUpdate"),
    ("/tf", "foxglove.FrameTransforms"),
    ("/tick", "tick.Tick"),
];

#[test]
fn the_log_has_every_topic_at_its_rate_and_the_steps_in_order() {
    let (summary, bytes) = logged_run(WIPE, "wipe");
    let expected: BTreeMap<String, String> = EXPECTED_SCHEMAS
        .iter()
        .map(|(t, s)| (t.to_string(), s.to_string()))
        .collect();
    assert_eq!(schemas(&bytes), expected);

    let all = messages(&bytes);
    let mut count: HashMap<&str, usize> = HashMap::new();
    let mut last_time: HashMap<&str, u64> = HashMap::new();
    for m in &all {
        let topic = m.channel.topic.as_str();
        *count.entry(topic).or_default() += 1;
        let previous = last_time.insert(topic, m.log_time).unwrap_or(0);
        assert!(m.log_time >= previous, "{topic}: log time goes back");
    }
    let seconds = duration(&summary);
    let ticks = (seconds * 1000.0).round() as usize;
    assert_eq!(
        count["/tick"], ticks,
        "/tick: one message per 1 kHz tick over {seconds} s"
    );
    for topic in ["/tf", "/scene", "/pose/tcp", "/pose/reference", "/pose/virtual_target"] {
        let expected = seconds * 50.0;
        assert!(
            (count[topic] as f64 - expected).abs() <= 2.0,
            "{topic}: {} at 50 Hz",
            count[topic]
        );
    }
    // The 3D topics go out together, on the first tick of each 20 ms.
    let times = |topic: &str| -> Vec<u64> {
        all.iter()
            .filter(|m| m.channel.topic == topic)
            .map(|m| m.log_time)
            .collect()
    };
    for topic in ["/scene", "/pose/tcp", "/pose/reference", "/pose/virtual_target"] {
        assert_eq!(times(topic), times("/tf"), "{topic} with /tf");
    }
    assert_eq!(count["/plan"], 1);
    let last = all.iter().map(|m| m.log_time).max().unwrap();
    assert_eq!(last, (seconds * 1e9).round() as u64, "log time is simulated time in ns");

    let plan = all.iter().find(|m| m.channel.topic == "/plan").unwrap();
    assert_eq!(plan.log_time, 0);
    let plan: serde_json::Value = serde_json::from_slice(&plan.data).unwrap();
    assert_eq!(plan["task"], "wipe whiteboard");

    let started: Vec<String> = all
        .iter()
        .filter(|m| m.channel.topic == "/events")
        .map(|m| foxglove::messages::Log::decode(&m.data[..]).unwrap())
        .filter(|l| l.message.contains("started"))
        .map(|l| {
            assert_eq!(l.file, WIPE);
            format!("{} {}", l.message.split('`').nth(1).unwrap(), l.line)
        })
        .collect();
    assert_eq!(
        started,
        [
            "move 44",
            "move linear 45",
            "zero sensor 47",
            "contact 50",
            "wipe 56",
            "retreat 70",
            "move 71"
        ]
    );
}

#[test]
fn the_transforms_place_the_tcp_where_the_pose_topic_says() {
    let (_, bytes) = logged_run(WIPE, "tf");
    let all = messages(&bytes);
    let tf = all.iter().rfind(|m| m.channel.topic == "/tf").unwrap();
    let tf = foxglove::messages::FrameTransforms::decode(&tf.data[..]).unwrap();
    let frames: BTreeSet<&str> = tf.transforms.iter().map(|t| t.child_frame_id.as_str()).collect();
    for f in [
        "link1",
        "link6",
        "flange",
        "tcp",
        "tool_face",
        "frame/board",
        "workpiece/whiteboard",
    ] {
        assert!(frames.contains(f), "/tf has `{f}`: {frames:?}");
    }
    let at = |name: &str| {
        let t = tf.transforms.iter().find(|t| t.child_frame_id == name).unwrap();
        t.translation.unwrap()
    };
    // The real board stands 2 mm farther away than the declared frame: the deviation shows.
    assert!((at("workpiece/whiteboard").x - at("frame/board").x - 0.002).abs() < 1e-9);
    let time = all.iter().rfind(|m| m.channel.topic == "/tf").unwrap().log_time;
    let pose = all
        .iter()
        .find(|m| m.channel.topic == "/pose/tcp" && m.log_time == time)
        .unwrap();
    let pose = foxglove::messages::PoseInFrame::decode(&pose.data[..]).unwrap();
    let p = pose.pose.unwrap().position.unwrap();
    let tcp = at("tcp");
    assert!((p.x - tcp.x).abs() + (p.y - tcp.y).abs() + (p.z - tcp.z).abs() < 1e-12);
}

#[test]
fn two_runs_log_identical_messages() {
    let (_, a) = logged_run(WIPE, "det-a");
    let (_, b) = logged_run(WIPE, "det-b");
    let (a, b) = (messages(&a), messages(&b));
    assert_eq!(a.len(), b.len());
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(
            (&x.channel.topic, x.log_time, x.sequence),
            (&y.channel.topic, y.log_time, y.sequence),
            "message {i}"
        );
        assert!(x.data == y.data, "message {i} on {} differs", x.channel.topic);
    }
}

/// `--log-compression zstd`, `lz4` and `none` hold the very messages of the default
/// (uncompressed) file, each chunk marked with its compression, and the plot reader reads
/// them.
#[test]
fn every_compression_holds_the_same_messages() {
    let (_, default) = logged_run(WIPE, "default");
    let summary = mcap::Summary::read(&default).unwrap().expect("a summary section");
    assert!(
        summary.chunk_indexes.iter().all(|c| c.compression.is_empty()),
        "uncompressed chunks by default"
    );
    let expected = messages(&default);
    let mut compressions = vec![("lz4", "lz4"), ("none", "")];
    if cfg!(feature = "zstd") {
        compressions.push(("zstd", "zstd"));
    }
    for (how, name) in compressions {
        let (_, bytes) = logged_run_with(WIPE, &format!("compression-{how}"), &["--log-compression", how]);
        let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary section");
        assert!(
            summary.chunk_indexes.iter().all(|c| c.compression == name),
            "{how}: every chunk compressed as {name:?}"
        );
        let m = messages(&bytes);
        assert_eq!(m.len(), expected.len(), "{how}");
        for (i, (x, y)) in m.iter().zip(&expected).enumerate() {
            assert_eq!(
                (&x.channel.topic, x.log_time, x.sequence),
                (&y.channel.topic, y.log_time, y.sequence),
                "{how}: message {i}"
            );
            assert!(x.data == y.data, "{how}: message {i} on {} differs", x.channel.topic);
        }
        let replay = tactus::log::replay::from_bytes(Path::new(how), &bytes).expect("the plot reader reads it");
        assert!(!replay.steps.is_empty(), "{how}: the wipe's steps");
    }
}

/// Without the `zstd` feature (the default build) `--log-compression zstd` is refused as a
/// usage error before any file is made, and says how to get it; with the feature it is the
/// compression above.
#[cfg(not(feature = "zstd"))]
#[test]
fn zstd_is_refused_without_the_feature() {
    let path = scratch("no-zstd");
    let out = tactus(&[
        "run",
        WIPE,
        "--log",
        path.to_str().unwrap(),
        "--log-compression",
        "zstd",
    ]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("--features zstd") && stderr.contains("--log-compression lz4"),
        "{stderr}"
    );
    assert!(!path.exists(), "no log file is made");
}

/// A chunk compressed in a way this build cannot decompress is named as such by
/// `tactus plot`, not called damage: an lz4 log whose chunks claim `xz4`, the same length,
/// stands in for a zstd log read without the `zstd` feature.
#[test]
fn an_unknown_compression_is_named_by_the_reader() {
    let (_, bytes) = logged_run_with(WIPE, "xz4", &["--log-compression", "lz4"]);
    let (from, to) = (b"\x03\x00\x00\x00lz4", b"\x03\x00\x00\x00xz4");
    let mut crafted = Vec::with_capacity(bytes.len());
    let mut i = 0;
    let mut replaced = 0;
    while i < bytes.len() {
        if bytes[i..].starts_with(from) {
            crafted.extend_from_slice(to);
            i += from.len();
            replaced += 1;
        } else {
            crafted.push(bytes[i]);
            i += 1;
        }
    }
    assert!(replaced >= 2, "the chunks and their indexes name lz4");
    let err = tactus::log::replay::from_bytes(Path::new("x.mcap"), &crafted).expect_err("xz4 is unknown");
    let message = err.to_string();
    assert!(
        message.contains("`x.mcap` has xz4-compressed chunks, which this tactus cannot read"),
        "{message}"
    );
    let path = scratch("xz4-plot");
    std::fs::write(&path, &crafted).unwrap();
    let out_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("log-test-{}-xz4", std::process::id()));
    let out = tactus(&["plot", path.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_ne!(out.status.code(), Some(0), "{stderr}");
    assert!(stderr.contains("xz4-compressed chunks"), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn logging_does_not_change_the_run() {
    let plain = tactus(&["run", WIPE]);
    assert_eq!(plain.status.code(), Some(0));
    let (logged, _) = logged_run(WIPE, "same");
    assert_eq!(String::from_utf8(plain.stdout).unwrap(), logged);
}

#[test]
fn every_program_runs_with_a_log() {
    for program in [
        "programs/wipe_whiteboard.tact",
        "programs/grind_plate.tact",
        "programs/deburr_edge.tact",
    ] {
        let (_, bytes) = logged_run(program, program.rsplit('/').next().unwrap());
        assert_eq!(schemas(&bytes).len(), EXPECTED_SCHEMAS.len(), "{program}");
    }
}

#[test]
fn an_existing_log_file_is_refused_and_left_alone() {
    let path = scratch("exists");
    std::fs::write(&path, b"keep me").unwrap();
    let out = tactus(&["run", WIPE, "--log", path.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("already exists"), "{stderr}");
    assert!(out.stdout.is_empty(), "nothing was run");
    assert_eq!(std::fs::read(&path).unwrap(), b"keep me");
    let _ = std::fs::remove_file(&path);
}

/// Python's `mcap` reader (installed by `.ci/run`) sees the same schema names.
#[test]
fn python_mcap_reads_the_schema_names() {
    if !python_has("mcap", "the `mcap` package") {
        return;
    }
    let (_, bytes) = logged_run(WIPE, "python");
    let script = "import sys\nfrom mcap.reader import make_reader\n\
        with open(sys.argv[1], 'rb') as f:\n    s = make_reader(f).get_summary()\n\
        for c in sorted(s.channels.values(), key=lambda c: c.topic):\n    print(c.topic, s.schemas[c.schema_id].name)\n";
    let expected: String = EXPECTED_SCHEMAS.iter().map(|(t, s)| format!("{t} {s}\n")).collect();
    assert_eq!(python_on_log(script, &bytes, "python-read"), expected);
}

/// Whether `python3` can import `module` (`.ci/run` installs the packages); says so when not.
fn python_has(module: &str, what: &str) -> bool {
    let available = Command::new("python3")
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    if !available {
        eprintln!("skipped: python3 with {what} is not installed");
    }
    available
}

/// Runs the Python `script` with a log file of `bytes` (scratch file `name`) as its argument;
/// its standard output, once it has succeeded.
fn python_on_log(script: &str, bytes: &[u8], name: &str) -> String {
    let path = scratch(name);
    std::fs::write(&path, bytes).unwrap();
    let out = Command::new("python3")
        .args(["-c", script, path.to_str().unwrap()])
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// The official protobuf decoding (`mcap-protobuf-support`, from the file's own descriptors)
/// reads every `/tick`, field by field: the hybrid ticks carry their sample, the others not.
#[test]
fn python_decodes_the_tick_messages_from_the_files_descriptors() {
    if !python_has("mcap_protobuf.decoder", "`mcap-protobuf-support`") {
        return;
    }
    let (summary, bytes) = logged_run(WIPE, "python-decode");
    let script = "import sys\nfrom mcap.reader import make_reader\n\
        from mcap_protobuf.decoder import DecoderFactory\n\
        n = s = 0\n\
        with open(sys.argv[1], 'rb') as f:\n\
        \x20   for _, c, m, d in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=['/tick']):\n\
        \x20       n += 1\n\
        \x20       if d.HasField('sample'):\n\
        \x20           s += 1\n\
        \x20           assert d.policy != 'joint' and d.sample.step == d.step\n\
        \x20       assert len(d.joints.torque) == 6 and len(d.s) == 6\n\
        print(n, s)\n";
    let text = python_on_log(script, &bytes, "python-decode-read");
    let counts: Vec<usize> = text.split_whitespace().map(|w| w.parse().unwrap()).collect();
    let ticks = (duration(&summary) * 1000.0).round() as usize;
    assert_eq!(counts[0], ticks, "every tick decoded");
    assert!(
        counts[1] > 1000 && counts[1] < ticks,
        "{} ticks with a sample",
        counts[1]
    );
}

/// `tactus run WIPE --live --port 0 --realtime` plus `extra`, and a WebSocket client
/// connected to the address it prints, asking for `foxglove.sdk.v1`; stderr is drained so
/// the run never blocks on a full pipe.
fn live_run(
    extra: &[&str],
) -> (
    std::process::Child,
    tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<std::net::TcpStream>>,
    tungstenite::handshake::client::Response,
) {
    use tungstenite::client::IntoClientRequest;
    let mut child = Command::new(env!("CARGO_BIN_EXE_tactus"))
        .args(["run", WIPE, "--live", "--port", "0", "--realtime"])
        .args(extra)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = BufReader::new(child.stderr.take().unwrap());
    let mut url = None;
    for _ in 0..20 {
        let mut line = String::new();
        if stderr.read_line(&mut line).unwrap() == 0 {
            break;
        }
        url = line
            .split_whitespace()
            .find(|w| w.starts_with("ws://127.0.0.1:"))
            .map(str::to_string);
        if url.is_some() {
            break;
        }
    }
    let url = url.expect("the live view's address on stderr");
    std::thread::spawn(move || std::io::copy(&mut stderr, &mut std::io::sink()));
    let mut request = url.as_str().into_client_request().unwrap();
    request
        .headers_mut()
        .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
    let (socket, response) = tungstenite::connect(request).unwrap();
    (child, socket, response)
}

/// A Foxglove client's view of a live run: `tactus run --live --port 0 --realtime` prints
/// its port, a client asking for `foxglove.sdk.v1` gets the channel advertisements,
/// subscribes to all, receives a message on each, and the run ends by itself.
#[test]
fn the_live_view_serves_every_topic_to_a_websocket_client() {
    use tungstenite::Message;
    let (mut child, mut socket, response) = live_run(&[]);
    assert_eq!(response.headers()["Sec-WebSocket-Protocol"], "foxglove.sdk.v1");
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    }

    let deadline = Instant::now() + Duration::from_secs(60);
    let mut topics: HashMap<u32, String> = HashMap::new(); // subscription id → topic
    let mut received: BTreeSet<String> = BTreeSet::new();
    while Instant::now() < deadline && (topics.is_empty() || received.len() < topics.len()) {
        let Ok(msg) = socket.read() else { break };
        match msg {
            Message::Text(text) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                if v["op"] != "advertise" {
                    continue;
                }
                let mut subscriptions = Vec::new();
                for c in v["channels"].as_array().unwrap() {
                    let id = topics.len() as u32 + 1;
                    topics.insert(id, c["topic"].as_str().unwrap().to_string());
                    subscriptions.push(serde_json::json!({"id": id, "channelId": c["id"]}));
                }
                let subscribe = serde_json::json!({"op": "subscribe", "subscriptions": subscriptions});
                socket.send(Message::text(subscribe.to_string())).unwrap();
            }
            Message::Binary(data) if data.first() == Some(&1) && data.len() >= 13 => {
                let id = u32::from_le_bytes(data[1..5].try_into().unwrap());
                if let Some(topic) = topics.get(&id) {
                    received.insert(topic.clone());
                }
            }
            _ => {}
        }
    }
    let advertised: BTreeSet<String> = topics.values().cloned().collect();
    let expected: BTreeSet<String> = EXPECTED_SCHEMAS.iter().map(|(t, _)| t.to_string()).collect();
    assert_eq!(advertised, expected, "the advertised channels");
    assert_eq!(received, expected, "a message on every topic");
    drop(socket);

    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the live run ends by itself");
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(status.success());
}

/// `/plan` is latched: sent to a client when it subscribes, but once per connection. A
/// client that subscribed and unsubscribed again and again without reading had a copy
/// queued each time (tester round 12: a mesh part's `/parts`, 23 MB a copy, grew the
/// server by 170 MB/s); subscribed five times, it gets one (and the run's own, if it
/// subscribed before the run logged it).
#[test]
fn a_latched_topic_is_sent_once_per_connection_however_often_it_is_subscribed() {
    use tungstenite::Message;
    let (mut child, mut socket, _) = live_run(&["-q"]);
    if let tungstenite::stream::MaybeTlsStream::Plain(tcp) = socket.get_ref() {
        tcp.set_read_timeout(Some(Duration::from_millis(500))).unwrap();
    }
    let deadline = Instant::now() + Duration::from_secs(30);
    let mut subscribed = 0u32;
    let mut plans = 0;
    let mut quiet_since = None;
    while Instant::now() < deadline {
        match socket.read() {
            Ok(Message::Text(text)) => {
                let v: serde_json::Value = serde_json::from_str(&text).unwrap();
                if v["op"] != "advertise" || subscribed > 0 {
                    continue;
                }
                let plan = v["channels"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .find(|c| c["topic"] == "/plan")
                    .map(|c| c["id"].clone())
                    .expect("/plan advertised");
                for id in 1..=5u32 {
                    let subscribe =
                        serde_json::json!({"op": "subscribe", "subscriptions": [{"id": id, "channelId": plan}]});
                    socket.send(Message::text(subscribe.to_string())).unwrap();
                    let unsubscribe = serde_json::json!({"op": "unsubscribe", "subscriptionIds": [id]});
                    if id < 5 {
                        socket.send(Message::text(unsubscribe.to_string())).unwrap();
                    }
                    subscribed = id;
                }
            }
            Ok(Message::Binary(data)) if data.first() == Some(&1) => plans += 1,
            Ok(_) => {}
            Err(_) if subscribed > 0 => {
                // Half a second without a message after the subscriptions: all is in.
                if *quiet_since.get_or_insert_with(Instant::now) <= Instant::now() {
                    break;
                }
            }
            Err(_) => {}
        }
    }
    drop(socket);
    let _ = child.kill();
    let _ = child.wait();
    assert_eq!(subscribed, 5);
    // The latched copy once, and the run's own `/plan` too when the client subscribed
    // before the run logged it (it is logged at t = 0, as the server starts): never one
    // a subscription (5).
    assert!(
        (1..=2).contains(&plans),
        "{plans} /plan messages for five subscriptions"
    );
}

/// `docs/foxglove-layout.json` plots fields that the log has: each path's topic is logged
/// and each field name is in that topic's schema.
#[test]
fn the_foxglove_layout_plots_logged_fields() {
    let layout: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string("docs/foxglove-layout.json").unwrap()).unwrap();
    let (_, bytes) = logged_run(WIPE, "layout");
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let schema = |topic: &str| {
        let c = summary.channels.values().find(|c| c.topic == topic);
        c.and_then(|c| c.schema.clone()).map(|s| s.data.to_vec())
    };
    let configs = layout["configById"].as_object().unwrap();
    assert!(configs.keys().any(|k| k.starts_with("3D!")), "a 3D panel");
    let mut paths = 0;
    for (id, config) in configs.iter().filter(|(k, _)| k.starts_with("Plot!")) {
        for p in config["paths"].as_array().unwrap() {
            let path = p["value"].as_str().unwrap();
            let (topic, fields) = path.split_once('.').unwrap();
            let data = schema(topic).unwrap_or_else(|| panic!("{id}: `{topic}` is not logged"));
            for field in fields.split('.') {
                let found = data.windows(field.len()).any(|w| w == field.as_bytes());
                assert!(found, "{id}: `{path}`: no field `{field}` in the schema");
            }
            paths += 1;
        }
    }
    assert!(paths >= 4, "the normal force and the moments are plotted");
}

/// Written by the control thread itself (what a run on one core gets) or by a writer
/// thread handed batches of records (two cores), the log is the same file, byte for byte;
/// the writer thread is handed one batch of `BATCH` records at a time, never a tick at a
/// time, and inline nothing is handed over at all.
#[test]
fn inline_and_threaded_writers_write_the_same_file_handing_over_batches_not_ticks() {
    use tactus::log::{LogOptions, RunLog, WriterMode, BATCH};
    let plan = crate::common::program_plan("wipe_whiteboard");
    let run = |writer, name| {
        let path = scratch(name);
        let options = LogOptions {
            file: Some(path.clone()),
            writer,
            ..Default::default()
        };
        let mut log = RunLog::start(&plan, &options).unwrap();
        {
            let mut session = tactus::runtime::Session::simulated(&plan, Default::default()).unwrap();
            session.record_to(&mut log);
            session.run();
        }
        let report = log.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        (report, bytes)
    };
    let (inline, a) = run(WriterMode::Inline, "inline");
    let (thread, b) = run(WriterMode::Thread, "thread");
    assert!(a == b, "the same file ({} and {} bytes)", a.len(), b.len());
    assert_eq!(inline.stats.per_topic, thread.stats.per_topic);
    let ticks = inline.stats.per_topic[0];
    assert!(ticks > 8000, "{ticks} ticks");
    assert_eq!(
        (inline.stats.handovers, inline.stats.cpu),
        (0, None),
        "inline: no hand-over"
    );
    // A tick, its sample and the events are a record each: under two records a tick.
    let most = 2 * ticks / BATCH as u64 + 1;
    assert!(
        thread.stats.handovers > 0 && thread.stats.handovers <= most,
        "{} hand-overs for {ticks} ticks (at most {most})",
        thread.stats.handovers
    );
}

/// A mesh part is drawn once, on `/parts` at t = 0, not on every `/scene` message: a
/// tester's 2-million-triangle dome made 2.7 GB of log per simulated second when each of
/// the 50 `/scene` messages a second carried its 53 MB of triangles. Here: the housing's
/// triangles in the one `/parts` message, none in any `/scene` message, each of which stays
/// as small as the whiteboard's.
#[test]
fn a_mesh_part_is_logged_once_on_parts_not_at_every_scene_message() {
    let plan = crate::common::program_plan("deburr_housing");
    let tactus::plan::ShapeSpec::Mesh(mesh) = &plan.workpieces[0].shape else {
        panic!("the housing is a mesh part")
    };
    let triangles = mesh.mesh.triangles.len();
    let (_, bytes) = logged_run("programs/deburr_housing.tact", "mesh_parts");
    let all = messages(&bytes);
    let parts: Vec<_> = all.iter().filter(|m| m.channel.topic == "/parts").collect();
    assert_eq!(parts.len(), 1, "one /parts message");
    assert_eq!(parts[0].log_time, 0);
    let update = foxglove::messages::SceneUpdate::decode(&parts[0].data[..]).unwrap();
    let drawn: usize = update
        .entities
        .iter()
        .flat_map(|e| &e.triangles)
        .map(|t| t.indices.len() / 3)
        .sum();
    assert_eq!(drawn, triangles, "the housing's triangles, every one");
    let scenes: Vec<_> = all.iter().filter(|m| m.channel.topic == "/scene").collect();
    assert!(scenes.len() > 100, "{} /scene messages", scenes.len());
    for m in &scenes {
        let update = foxglove::messages::SceneUpdate::decode(&m.data[..]).unwrap();
        assert!(
            update.entities.iter().all(|e| e.triangles.is_empty()),
            "triangles on /scene"
        );
        assert!(m.data.len() < 8_000, "a /scene message of {} bytes", m.data.len());
    }
}
