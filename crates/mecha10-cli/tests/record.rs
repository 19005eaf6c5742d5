//! `mecha10 record`, `record info` and `mecha10 replay` against a real `mecha10 dev` session:
//! of the template's default mode, its speaker made fast (100 Hz) so that seconds of
//! recording hold hundreds of messages, and of its simulation, whose camera, lidar and
//! odometry are written in Foxglove's shapes. The files are read back with the `mcap` crate's
//! own reader, with `record info`, and with Python's `mcap` and `jsonschema` packages.

mod support;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use mecha10_core::messages::{Image, ImageEncoding};
use serde_json::Value;
use support::{assert_success, text, TestProject};

/// A running child (`mecha10 dev`, a recorder), stopped with SIGINT when dropped.
struct Running {
    child: Option<Child>,
}

impl Running {
    fn spawn(command: &mut Command) -> Running {
        let child = command
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start mecha10");
        Running { child: Some(child) }
    }

    fn signal(&self, signal: libc::c_int) {
        if let Some(child) = &self.child {
            // SAFETY: kill(2) on our own child's pid, not yet reaped.
            unsafe {
                libc::kill(child.id() as libc::pid_t, signal);
            }
        }
    }

    /// Its output once it has exited, after `signal`; fails the test (and kills it) if it
    /// has not within 20 s.
    fn stop_with(mut self, signal: libc::c_int) -> std::process::Output {
        self.signal(signal);
        let exited = (0..400).any(|_| {
            let done = self
                .child
                .as_mut()
                .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))));
            if !done {
                std::thread::sleep(Duration::from_millis(50));
            }
            done
        });
        if !exited {
            self.signal(libc::SIGKILL);
        }
        let child = self.child.take().expect("a running child");
        let out = child.wait_with_output().expect("wait for mecha10");
        assert!(
            exited,
            "mecha10 did not stop on signal {signal}:\n{}",
            text(&out)
        );
        out
    }

    /// SIGINT, then its output once it has exited.
    fn stop(self) -> std::process::Output {
        self.stop_with(libc::SIGINT)
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        self.signal(libc::SIGINT);
        if let Some(child) = self.child.as_mut() {
            let _ = child.wait();
        }
    }
}

/// The tests take turns: what the round trip checks is the replay's timing, to a
/// millisecond, and two other sessions at 100 Hz on the same two cores would compete with it.
static ONE_SESSION_AT_A_TIME: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn until(what: &str, ready: impl FnMut() -> bool) {
    support::until(what, Duration::from_secs(30), ready);
}

/// The template's project with its speaker at 100 Hz, and a `mecha10 dev` whose speaker the
/// listener hears.
/// The guard comes first so that it is dropped last, after the session has stopped.
fn session() -> (std::sync::MutexGuard<'static, ()>, TestProject, Running) {
    let turn = ONE_SESSION_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let project = TestProject::init("robot");
    let env = r#"{ "interval_secs": 0.01 }"#;
    project.write(
        "configs/nodes/@mecha10/speaker/config.json",
        &format!(r#"{{ "dev": {env}, "production": {env} }}"#),
    );
    let mut dev = support::mecha10(&project.root);
    dev.args(["dev", "--headless", "--for", "120"]);
    // Nobody reads its output, which would fill a pipe.
    dev.stdout(Stdio::null()).stderr(Stdio::null());
    let child = dev.spawn().expect("start mecha10 dev");
    let dev = Running { child: Some(child) };
    until("the listener's first message", || {
        project.log("listener").contains("heard: ")
    });
    (turn, project, dev)
}

/// The template's project and a `mecha10 dev --mode simulation` whose bridge has started
/// simulating. The guard comes first so that it is dropped last.
fn simulation() -> (std::sync::MutexGuard<'static, ()>, TestProject, Running) {
    let turn = ONE_SESSION_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let project = TestProject::init("robot");
    let mut dev = support::mecha10(&project.root);
    dev.args([
        "dev",
        "--mode",
        "simulation",
        "--headless",
        "--no-web",
        "--for",
        "120",
    ]);
    dev.stdout(Stdio::null()).stderr(Stdio::null());
    let child = dev.spawn().expect("start mecha10 dev");
    let dev = Running { child: Some(child) };
    until("the simulation's first pose", || {
        project.log("simulation-bridge").contains("pose x=")
    });
    (turn, project, dev)
}

/// The camera resolution of the project's robot model, as the simulation bridge reads it.
fn camera_resolution(project: &TestProject) -> [u32; 2] {
    let setup = mecha10_nodes::simulation_bridge::SimulationSetup::load(
        &project.root,
        mecha10_core::config::Environment::Dev,
    )
    .expect("the project's simulation");
    setup
        .model
        .primary_camera()
        .expect("the model's camera")
        .properties
        .resolution
}

/// One message as the `mcap` crate reads it.
#[derive(Debug, Clone)]
struct Read {
    topic: String,
    /// The channel's schema's name.
    schema: Option<String>,
    publisher: String,
    log_time: u64,
    sequence: u32,
    data: Vec<u8>,
}

/// Every message the `mcap` crate's stream reads from `path`, up to the end or the first
/// record it cannot read (an unfinished or cut file); none before the file exists.
fn read_messages(path: &Path) -> Vec<Read> {
    let Ok(bytes) = std::fs::read(path) else {
        return Vec::new();
    };
    let Ok(stream) =
        mcap::MessageStream::new_with_options(&bytes, mcap::read::Options::IgnoreEndMagic.into())
    else {
        return Vec::new();
    };
    stream
        .map_while(Result::ok)
        .map(|m| Read {
            topic: m.channel.topic.clone(),
            schema: m.channel.schema.as_ref().map(|s| s.name.clone()),
            publisher: m
                .channel
                .metadata
                .get("mecha10.publisher")
                .cloned()
                .unwrap_or_default(),
            log_time: m.log_time,
            sequence: m.sequence,
            data: m.data.into_owned(),
        })
        .collect()
}

/// `mecha10 record info --json FILE` and whether it exited 0.
fn info(project: &TestProject, file: &Path) -> (Value, std::process::Output) {
    let out = project.run(&["record", "info", "--json", &file.display().to_string()]);
    let doc = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("record info --json: {e}\n{}", text(&out)));
    (doc, out)
}

fn topic_count(doc: &Value, topic: &str) -> u64 {
    doc["topics"]
        .as_array()
        .and_then(|t| t.iter().find(|t| t["topic"] == topic))
        .and_then(|t| t["messages"].as_u64())
        .unwrap_or(0)
}

/// A recorder, started once it has said that it records.
fn recorder(project: &TestProject, args: &[&str]) -> Running {
    let mut command = support::mecha10(&project.root);
    command.arg("record").args(args);
    Running::spawn(&mut command)
}

/// Waits until the (unfinished) recording at `file` holds `enough` messages.
fn until_recorded(file: &Path, what: &str, enough: impl Fn(&[Read]) -> bool) {
    until(what, || enough(&read_messages(file)));
}

/// Reads a recording with Python's `mcap` package: every message's data must parse as the
/// JSON its channel says it is; prints the counts as JSON.
const PYTHON_READER: &str = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    reader = make_reader(f)
    header = reader.get_header()
    summary = reader.get_summary()
    count, topics, schemas = 0, set(), set()
    for schema, channel, message in reader.iter_messages():
        assert channel.message_encoding == "json", channel.message_encoding
        json.loads(message.data)
        count += 1
        topics.add(channel.topic)
        schemas.add(schema.name)
print(json.dumps({
    "profile": header.profile,
    "messages": count,
    "summary_messages": summary.statistics.message_count,
    "topics": sorted(topics),
    "schemas": sorted(schemas),
}))
"#;

#[test]
fn record_info_counts_chatter_and_a_cut_file_keeps_its_prefix() {
    let (_turn, project, _dev) = session();
    let file = project.path("chatter.mcap");
    let out = project.run(&[
        "record",
        "/chatter",
        "--duration",
        "2",
        "-o",
        &file.display().to_string(),
    ]);
    assert_success(&out, "record --duration 2");
    let summary = String::from_utf8_lossy(&out.stdout).to_string();

    let messages = read_messages(&file);
    assert!(
        messages.len() >= 100,
        "{} messages:\n{summary}",
        messages.len()
    );
    assert!(messages.iter().all(|m| m.topic == "/chatter"));
    // A recording of one publisher without drops: consecutive sequence numbers.
    for pair in messages.windows(2) {
        assert_eq!(pair[1].sequence, pair[0].sequence + 1, "{summary}");
    }
    let (doc, out) = info(&project, &file);
    assert_success(&out, "record info");
    assert_eq!(
        topic_count(&doc, "/chatter"),
        messages.len() as u64,
        "{doc}"
    );
    assert_eq!(doc["damage"], Value::Null);
    assert_eq!(doc["profile"], "mecha10");
    let schema = &doc["topics"][0]["schema"];
    assert_eq!(schema, "mecha10.Chatter", "{doc}");
    // The summary says the same, with no drops.
    let row = summary
        .lines()
        .find(|l| l.starts_with("/chatter"))
        .unwrap_or_else(|| panic!("no /chatter row in\n{summary}"));
    let cells: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(cells[1], messages.len().to_string(), "{summary}");
    assert_eq!(cells[3], "0", "{summary}");
    let out = project.run(&["record", "info", &file.display().to_string()]);
    assert_success(&out, "record info");
    assert!(
        text(&out).contains("mecha10.Chatter (json)"),
        "{}",
        text(&out)
    );

    // The reference reader, Python's `mcap`, reads the same messages, summary and all.
    let python = support::shared_test_venv().join("bin/python");
    let out = Command::new(python)
        .args(["-c", PYTHON_READER, &file.display().to_string()])
        .output()
        .expect("run python");
    assert_success(&out, "python mcap reader");
    let said: Value = serde_json::from_slice(&out.stdout).expect("python's json");
    assert_eq!(said["messages"], messages.len(), "{said}");
    assert_eq!(said["summary_messages"], messages.len(), "{said}");
    assert_eq!(said["topics"], serde_json::json!(["/chatter"]), "{said}");
    assert_eq!(
        said["schemas"],
        serde_json::json!(["mecha10.Chatter"]),
        "{said}"
    );
    assert_eq!(said["profile"], "mecha10", "{said}");

    // Cut in the middle: the error names the file and the offset; the prefix reads.
    let bytes = std::fs::read(&file).expect("read");
    let cut = project.path("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).expect("write");
    let (doc, out) = info(&project, &cut);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    let stderr = String::from_utf8_lossy(&out.stderr);
    let offset = doc["damage"]["offset"].as_u64().expect("an offset");
    assert!(offset as usize <= bytes.len() / 2, "{doc}");
    assert!(
        stderr.contains(&format!("cut.mcap: damaged at offset {offset}: ")),
        "{stderr}"
    );
    let prefix = topic_count(&doc, "/chatter") as usize;
    assert!(prefix > 0 && prefix < messages.len(), "{doc}");
    let read = read_messages(&cut);
    assert_eq!(read.len(), prefix, "the mcap crate reads the same prefix");
    for (a, b) in read.iter().zip(&messages) {
        assert_eq!(a.data, b.data);
    }
}

#[test]
fn record_lz4_reliable_writes_lz4_chunks_and_tells_best_effort_publishers() {
    let (_turn, project, _dev) = session();
    let file = project.path("lz4.mcap");
    let out = project.run(&[
        "record",
        "/chatter",
        "--compression",
        "lz4",
        "--reliable",
        "--duration",
        "2",
        "-o",
        &file.display().to_string(),
    ]);
    assert_success(&out, "record --compression lz4 --reliable");
    let bytes = std::fs::read(&file).expect("read the recording");
    let summary = mcap::Summary::read(&bytes)
        .expect("a summary")
        .expect("a finished file has one");
    assert!(!summary.chunk_indexes.is_empty());
    for chunk in &summary.chunk_indexes {
        assert_eq!(chunk.compression, "lz4", "{chunk:?}");
    }
    let messages = read_messages(&file);
    assert!(messages.len() >= 100, "{} messages", messages.len());
    for pair in messages.windows(2) {
        assert_eq!(pair[1].sequence, pair[0].sequence + 1);
    }
    let (doc, out) = info(&project, &file);
    assert_success(&out, "record info of an lz4 file");
    assert_eq!(
        topic_count(&doc, "/chatter"),
        messages.len() as u64,
        "{doc}"
    );
    // The speaker publishes best effort: a reliable recorder cannot change that, and the
    // speaker's log says so.
    until("the speaker's warning about the reliable recorder", || {
        project
            .log("speaker")
            .contains("asks for reliable delivery, but publisher")
    });
}

#[test]
fn record_replay_record_gives_the_same_payloads_at_the_same_relative_times() {
    let (_turn, project, _dev) = session();
    let first = project.path("first.mcap");
    let second = project.path("second.mcap");
    let recording = recorder(&project, &["/chatter", "-o", &first.display().to_string()]);
    until_recorded(&first, "150 messages in the first recording", |m| {
        m.len() >= 150
    });
    let out = recording.stop();
    assert_success(&out, "the first record");
    let original = read_messages(&first);

    // The second recorder hears the bus before the replay starts.
    let recording = recorder(&project, &["/chatter", "-o", &second.display().to_string()]);
    until_recorded(&second, "the second recorder's first message", |m| {
        !m.is_empty()
    });
    let out = project.run(&["replay", &first.display().to_string()]);
    assert_success(&out, "replay");
    let replay_said = String::from_utf8_lossy(&out.stderr).to_string();
    let replayed = |m: &[Read]| -> Vec<Read> {
        m.iter()
            .filter(|m| m.publisher == "mecha10-replay")
            .cloned()
            .collect()
    };
    until_recorded(&second, "every replayed message", |m| {
        replayed(m).len() >= original.len()
    });
    let out = recording.stop();
    assert_success(&out, "the second record");
    let again = replayed(&read_messages(&second));
    assert_eq!(again.len(), original.len());
    let (t0, u0) = (original[0].log_time as i64, again[0].log_time as i64);
    let mut errors: Vec<(i64, usize)> = Vec::new();
    for (k, (a, b)) in original.iter().zip(&again).enumerate() {
        assert_eq!(
            a.data, b.data,
            "message {k}: the same payload, in the same order"
        );
        errors.push((
            ((b.log_time as i64 - u0) - (a.log_time as i64 - t0)).abs(),
            k,
        ));
    }
    errors.sort();
    let at = |q: f64| errors[((errors.len() - 1) as f64 * q) as usize];
    let (median, p99, worst) = (at(0.5), at(0.99), at(1.0));
    let said = format!(
        "relative time errors: median {} ns, p99 {} ns, worst {} ns (message {} of {}); the replay said:\n{replay_said}",
        median.0, p99.0, worst.0, worst.1, again.len()
    );
    // Within 1 ms, all but the odd message: accumulated sleep error would put most of them
    // out. The odd one is a replay thread the scheduler held back at its deadline (the
    // replay reports it as lateness), which a process without real-time priority cannot
    // rule out on two busy cores; it is bounded, not excused.
    assert!(median.0 <= 200_000, "{said}");
    assert!(p99.0 <= 1_000_000, "{said}");
    assert!(worst.0 <= 20_000_000, "{said}");
    eprintln!("{said}");
}

#[test]
fn kill_9_of_the_recorder_loses_at_most_the_last_second() {
    let (_turn, project, _dev) = session();
    let file = project.path("killed.mcap");
    let recording = recorder(&project, &["--all", "-o", &file.display().to_string()]);
    until_recorded(&file, "2.5 s of /chatter", |m| {
        let chatter: Vec<&Read> = m.iter().filter(|m| m.topic == "/chatter").collect();
        chatter.len() >= 2
            && chatter[chatter.len() - 1].log_time - chatter[0].log_time >= 2_500_000_000
    });
    let killed_at = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("clock")
        .as_nanos() as u64;
    recording.stop_with(libc::SIGKILL);

    let messages = read_messages(&file);
    let chatter: Vec<&Read> = messages.iter().filter(|m| m.topic == "/chatter").collect();
    let last = chatter.last().expect("chatter").log_time;
    assert!(
        last + 1_000_000_000 >= killed_at,
        "the newest message is {} ms older than the kill",
        (killed_at - last) / 1_000_000
    );
    for pair in chatter.windows(2) {
        assert_eq!(
            pair[1].sequence,
            pair[0].sequence + 1,
            "no gap before the kill"
        );
    }
    // `record info` reads the same, and says the file was not finished.
    let (doc, out) = info(&project, &file);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out));
    assert_eq!(topic_count(&doc, "/chatter"), chatter.len() as u64, "{doc}");
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("killed.mcap: damaged at offset"),
        "{}",
        text(&out)
    );

    // `record recover` makes it a sound file with the same messages.
    let out = project.run(&["record", "recover", &file.display().to_string()]);
    assert_success(&out, "record recover");
    let recovered = project.path("killed.recovered.mcap");
    let said = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(
        said.starts_with(&format!("recovered {} message(s) ", messages.len()))
            && said.contains("killed.mcap (damaged at offset ")
            && said
                .trim_end()
                .ends_with(&format!("into {}", recovered.display())),
        "{said}"
    );
    let (doc, out) = info(&project, &recovered);
    assert_success(&out, "record info of the recovered file");
    assert_eq!(doc["damage"], Value::Null, "{doc}");
    assert_eq!(topic_count(&doc, "/chatter"), chatter.len() as u64, "{doc}");
    let again = read_messages(&recovered);
    assert_eq!(again.len(), messages.len());
    for (a, b) in again.iter().zip(&messages) {
        assert_eq!(
            (
                &a.topic,
                &a.schema,
                &a.publisher,
                a.log_time,
                a.sequence,
                &a.data
            ),
            (
                &b.topic,
                &b.schema,
                &b.publisher,
                b.log_time,
                b.sequence,
                &b.data
            )
        );
    }
    // Python's `mcap` reads it with its summary.
    let python = support::shared_test_venv().join("bin/python");
    let out = Command::new(python)
        .args(["-c", PYTHON_READER, &recovered.display().to_string()])
        .output()
        .expect("run python");
    assert_success(&out, "python mcap reader of the recovered file");
    let said: Value = serde_json::from_slice(&out.stdout).expect("python's json");
    assert_eq!(said["summary_messages"], messages.len(), "{said}");
}

/// The bus payload a recorded message holds, read as docs/VISUALIZE.md says: a Foxglove
/// image's `M10I` frame rebuilt from its fields, the `mecha10` member a LaserScan or a
/// PoseInFrame starts with, cut out as it is; any other message is the payload.
fn bus_payload(m: &Read) -> Vec<u8> {
    let json = || -> Value { serde_json::from_slice(&m.data).expect("a JSON message") };
    let image = |v: &Value, width: &Value, height: &Value, encoding| {
        use base64::Engine as _;
        let data = base64::engine::general_purpose::STANDARD
            .decode(v["data"].as_str().expect("data"))
            .expect("base64");
        let number = |n: &Value| n.as_u64().expect("a number");
        Image {
            width: number(width) as u32,
            height: number(height) as u32,
            timestamp_ns: number(&v["mecha10"]["timestamp_ns"]),
            encoding,
            data,
        }
        .to_bytes()
    };
    match m.schema.as_deref() {
        Some("foxglove.RawImage") => {
            let v = json();
            assert_eq!(v["encoding"], "rgb8");
            image(&v, &v["width"], &v["height"], ImageEncoding::Rgb8)
        }
        Some("foxglove.CompressedImage") => {
            let v = json();
            let encoding = match v["format"].as_str() {
                Some("jpeg") => ImageEncoding::Jpeg,
                _ => ImageEncoding::Png,
            };
            image(
                &v,
                &v["mecha10"]["width"],
                &v["mecha10"]["height"],
                encoding,
            )
        }
        Some("foxglove.LaserScan" | "foxglove.PoseInFrame") => {
            let rest = m
                .data
                .strip_prefix(br#"{"mecha10":"#)
                .expect("the message starts with its `mecha10` member");
            let mut values =
                serde_json::Deserializer::from_slice(rest).into_iter::<serde::de::IgnoredAny>();
            values.next().expect("a member").expect("JSON");
            rest[..values.byte_offset()].to_vec()
        }
        _ => m.data.clone(),
    }
}

/// `check_recording.py` on `file`: what Python's `mcap` and `jsonschema` make of it.
fn python_check(file: &Path) -> Value {
    let python = support::shared_test_venv().join("bin/python");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_recording.py");
    let out = Command::new(python)
        .arg(&script)
        .arg(file)
        .output()
        .expect("run python");
    assert_success(&out, "check_recording.py");
    serde_json::from_slice(&out.stdout).expect("check_recording.py's JSON")
}

#[test]
fn a_simulation_recording_reads_in_python_and_every_message_fits_its_channels_schema() {
    let (_turn, project, _dev) = simulation();
    let file = project.path("sim.mcap");
    // Behavior commands while it records, bare and as objects in turn, which one schema
    // takes both of (`mecha10.BehaviorControl`). `resume` changes nothing of a running tree.
    let recording = std::sync::atomic::AtomicBool::new(true);
    let out = std::thread::scope(|scope| {
        scope.spawn(|| {
            let commands = [r#""resume""#, r#"{"command": "resume"}"#];
            for command in commands.iter().cycle() {
                if !recording.load(std::sync::atomic::Ordering::Relaxed) {
                    break;
                }
                let _ = project.run(&["topics", "pub", "/behavior/control", command]);
                std::thread::sleep(std::time::Duration::from_millis(200));
            }
        });
        let out = project.run(&[
            "record",
            "--all",
            "--duration",
            "3",
            "-o",
            &file.display().to_string(),
        ]);
        recording.store(false, std::sync::atomic::Ordering::Relaxed);
        out
    });
    assert_success(&out, "record --all --duration 3");

    let said = python_check(&file);
    assert_eq!(said["invalid"], 0, "{said}");
    assert_eq!(said["profile"], "mecha10", "{said}");
    assert_eq!(said["messages"], said["summary_messages"], "{said}");
    let topics = said["topics"].as_object().expect("topics");
    for (topic, schema) in [
        ("/camera/rgb", "foxglove.RawImage"),
        ("/scan", "foxglove.LaserScan"),
        ("/odom", "foxglove.PoseInFrame"),
        ("/tf", "foxglove.FrameTransform"),
        ("/behavior/status", "mecha10.BehaviorStatus"),
        ("/behavior/control", "mecha10.BehaviorControl"),
        ("/sim/state", "mecha10.SimState"),
        ("/sim/arena", "foxglove.SceneUpdate"),
        ("/log", "foxglove.Log"),
        ("/imu", "mecha10.Imu"),
    ] {
        assert_eq!(
            topics[topic]["schemas"],
            serde_json::json!([schema]),
            "{topic}: {said}"
        );
    }
    for (topic, entry) in topics {
        assert_eq!(
            entry["message_encodings"],
            serde_json::json!(["json"]),
            "{topic}: every channel of a simulation is JSON: {said}"
        );
    }
    assert_eq!(
        topics["/tf"]["messages"], topics["/odom"]["messages"],
        "a transform beside each /odom: {said}"
    );
    // Published in turn, so any two in a row are one bare and one object.
    let commands = topics["/behavior/control"]["messages"]
        .as_u64()
        .unwrap_or(0);
    assert!(commands >= 2, "{commands} behavior commands: {said}");
    // Every camera frame is an image of the size the robot model gives its camera.
    let [width, height] = camera_resolution(&project);
    let frames = topics["/camera/rgb"]["messages"].as_u64().unwrap_or(0);
    assert!(frames >= 10, "{frames} frames in 3 s: {said}");
    assert_eq!(
        said["images"],
        serde_json::json!({ format!("{width}x{height} rgb8"): frames }),
        "{said}"
    );

    // `record info` names the schemas.
    let out = project.run(&["record", "info", &file.display().to_string()]);
    assert_success(&out, "record info");
    let table = String::from_utf8_lossy(&out.stdout).to_string();
    for (topic, schema) in [
        ("/camera/rgb", "foxglove.RawImage (json)"),
        ("/odom", "foxglove.PoseInFrame (json)"),
        ("/tf", "foxglove.FrameTransform (json)"),
    ] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("{topic} ")))
            .unwrap_or_else(|| panic!("no {topic} row in\n{table}"));
        assert!(row.ends_with(schema), "{row}\n{table}");
    }
}

#[test]
fn record_replay_record_of_a_simulation_gives_back_the_camera_lidar_and_odometry_byte_for_byte() {
    let (_turn, project, _dev) = simulation();
    let topics = ["/odom", "/scan", "/camera/rgb", "/behavior/status"];
    let first = project.path("first.mcap");
    let second = project.path("second.mcap");
    let args = |file: &Path| {
        let mut args: Vec<String> = topics.iter().map(|t| t.to_string()).collect();
        args.extend(["-o".into(), file.display().to_string()]);
        args
    };
    let recording = recorder(
        &project,
        &args(&first).iter().map(String::as_str).collect::<Vec<_>>(),
    );
    until_recorded(&first, "2 s of camera frames", |m| {
        m.iter().filter(|m| m.topic == "/camera/rgb").count() >= 20
    });
    let out = recording.stop();
    assert_success(&out, "the first record");
    let original: Vec<Read> = read_messages(&first)
        .into_iter()
        .filter(|m| m.topic != "/tf")
        .collect();

    let recording = recorder(
        &project,
        &args(&second).iter().map(String::as_str).collect::<Vec<_>>(),
    );
    until_recorded(&second, "the second recorder's first message", |m| {
        !m.is_empty()
    });
    let out = project.run(&["replay", &first.display().to_string()]);
    assert_success(&out, "replay");
    let replayed = |m: &[Read]| -> Vec<Read> {
        m.iter()
            .filter(|m| m.publisher == "mecha10-replay" && m.topic != "/tf")
            .cloned()
            .collect()
    };
    until_recorded(&second, "every replayed message", |m| {
        replayed(m).len() >= original.len()
    });
    let out = recording.stop();
    assert_success(&out, "the second record");
    let again = replayed(&read_messages(&second));
    for topic in topics {
        let of = |m: &[Read]| -> Vec<Vec<u8>> {
            m.iter()
                .filter(|m| m.topic == topic)
                .map(bus_payload)
                .collect()
        };
        let (before, after) = (of(&original), of(&again));
        assert!(!before.is_empty(), "nothing recorded on {topic}");
        assert_eq!(before.len(), after.len(), "{topic}");
        for (k, (a, b)) in before.iter().zip(&after).enumerate() {
            assert!(a == b, "{topic} message {k}: a different payload");
        }
    }
    // The replay published the payloads; the second recorder shaped them as the first did.
    let schemas = |m: &[Read]| -> std::collections::BTreeSet<(String, Option<String>)> {
        m.iter()
            .map(|m| (m.topic.clone(), m.schema.clone()))
            .collect()
    };
    assert_eq!(schemas(&original), schemas(&again));
}

/// Writes `messages` (topic, bus encoding, payload), 10 ms apart, as `mecha10 record` wrote
/// files before the Foxglove shapes: camera frames as `mecha10.raw` bytes with no schema,
/// JSON under a `mecha10.*` schema that takes any value.
fn write_old_format(path: &Path, messages: &[(&str, &str, Vec<u8>)]) {
    let file = std::fs::File::create(path).expect("create");
    let mut writer = mcap::WriteOptions::new()
        .profile("mecha10")
        .create(std::io::BufWriter::new(file))
        .expect("an mcap writer");
    let mut channels = std::collections::HashMap::new();
    let start = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("clock")
        .as_nanos() as u64;
    for (k, (topic, encoding, payload)) in messages.iter().enumerate() {
        let id = *channels.entry(*topic).or_insert_with(|| {
            let metadata = std::collections::BTreeMap::from([
                ("mecha10.publisher".to_owned(), "yesterday".to_owned()),
                ("mecha10.encoding".to_owned(), encoding.to_string()),
            ]);
            let (schema, message_encoding) = match *encoding {
                "json" => {
                    let name = format!("mecha10.topic{topic}");
                    let data = format!(r#"{{"title":"{name}"}}"#);
                    let id = writer
                        .add_schema(&name, "jsonschema", data.as_bytes())
                        .expect("a schema");
                    (id, "json")
                }
                _ => (0, "mecha10.raw"),
            };
            writer
                .add_channel(schema, topic, message_encoding, &metadata)
                .expect("a channel")
        });
        let at = start + k as u64 * 10_000_000;
        writer
            .write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: id,
                    sequence: k as u32,
                    log_time: at,
                    publish_time: at,
                },
                payload,
            )
            .expect("a message");
    }
    writer.finish().expect("finish");
}

#[test]
fn a_recording_from_before_the_foxglove_shapes_still_replays_byte_for_byte() {
    let (_turn, project, _dev) = session();
    let frame = |k: u8| {
        Image {
            width: 8,
            height: 2,
            timestamp_ns: 1_000 + k as u64,
            encoding: ImageEncoding::Rgb8,
            data: (0..48).map(|i| i ^ k).collect(),
        }
        .to_bytes()
    };
    let odom = |k: u8| {
        format!(
            r#"{{"timestamp":{k}.5,"x":{k},"y":0,"theta":0.25,"linear_vel":0.1,"angular_vel":0}}"#
        )
        .into_bytes()
    };
    let mut messages = Vec::new();
    for k in 0..10u8 {
        messages.push(("/camera/rgb", "raw", frame(k)));
        messages.push(("/odom", "json", odom(k)));
    }
    let old = project.path("old.mcap");
    write_old_format(&old, &messages);

    let again = project.path("again.mcap");
    // The speaker's chatter says when the recorder hears the bus.
    let recording = recorder(
        &project,
        &[
            "/camera/rgb",
            "/odom",
            "/chatter",
            "-o",
            &again.display().to_string(),
        ],
    );
    until_recorded(&again, "the recorder's first message", |m| !m.is_empty());
    let out = project.run(&["replay", &old.display().to_string()]);
    assert_success(&out, "replay of the old file");
    let replayed = |m: &[Read]| -> Vec<Read> {
        m.iter()
            .filter(|m| m.publisher == "mecha10-replay" && m.topic != "/tf")
            .cloned()
            .collect()
    };
    until_recorded(&again, "every replayed message", |m| {
        replayed(m).len() >= messages.len()
    });
    let out = recording.stop();
    assert_success(&out, "record");
    let again = replayed(&read_messages(&again));
    for topic in ["/camera/rgb", "/odom"] {
        let before: Vec<&Vec<u8>> = messages
            .iter()
            .filter(|m| m.0 == topic)
            .map(|m| &m.2)
            .collect();
        let after: Vec<Vec<u8>> = again
            .iter()
            .filter(|m| m.topic == topic)
            .map(bus_payload)
            .collect();
        assert_eq!(before.len(), after.len(), "{topic}");
        for (k, (a, b)) in before.iter().zip(&after).enumerate() {
            assert!(*a == b, "{topic} message {k}");
        }
    }
    assert!(again
        .iter()
        .any(|m| m.schema.as_deref() == Some("foxglove.RawImage")));
}

/// The template's project with its speaker at 100 Hz, for a session that records itself.
fn fast_speaker_project() -> (std::sync::MutexGuard<'static, ()>, TestProject) {
    let turn = ONE_SESSION_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let project = TestProject::init("robot");
    let env = r#"{ "interval_secs": 0.01 }"#;
    project.write(
        "configs/nodes/@mecha10/speaker/config.json",
        &format!(r#"{{ "dev": {env}, "production": {env} }}"#),
    );
    (turn, project)
}

/// The `/chatter` row's message count in a recorder's summary.
fn summary_count(summary: &str, topic: &str) -> u64 {
    let row = summary
        .lines()
        .find(|l| l.starts_with(&format!("{topic} ")))
        .unwrap_or_else(|| panic!("no {topic} row in\n{summary}"));
    row.split_whitespace()
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {row}"))
}

#[test]
fn dev_record_records_the_session_into_a_file_that_record_info_reads() {
    let (_turn, project) = fast_speaker_project();
    let file = project.path("session.mcap");
    let out = project.run(&[
        "dev",
        "--for",
        "4",
        "--headless",
        "--no-web",
        "--record",
        &file.display().to_string(),
    ]);
    assert_success(&out, "dev --record");
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(
        stderr.contains(&format!("mecha10 dev: recording into {}", file.display())),
        "{stderr}"
    );
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let summary = &stdout[stdout
        .find("recorded ")
        .unwrap_or_else(|| panic!("no summary:\n{}", text(&out)))..];
    let (doc, info_out) = info(&project, &file);
    assert_success(&info_out, "record info");
    assert_eq!(doc["damage"], Value::Null, "the file was finished: {doc}");
    let chatter = topic_count(&doc, "/chatter");
    // 100 Hz for most of 4 s.
    assert!(chatter >= 100, "{chatter} /chatter messages: {doc}");
    assert_eq!(summary_count(summary, "/chatter"), chatter, "{summary}");
    assert!(
        summary.starts_with(&format!(
            "recorded {} message(s), ",
            doc["messages"].as_u64().unwrap_or(0)
        )) && summary
            .lines()
            .next()
            .is_some_and(|l| l.ends_with(&format!("into {}", file.display()))),
        "{summary}\n{doc}"
    );
}

#[test]
fn run_record_without_a_file_writes_recordings_utc_time_mcap_in_the_project() {
    let (_turn, project) = fast_speaker_project();
    let out = project.run(&["run", "--for", "2", "--no-web", "--record"]);
    assert_success(&out, "run --record");
    let files: Vec<std::path::PathBuf> = std::fs::read_dir(project.path("recordings"))
        .expect("recordings/")
        .map(|e| e.expect("an entry").path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let name = files[0]
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string();
    // 20261224T025614Z.mcap
    let stamp = name
        .strip_suffix("Z.mcap")
        .unwrap_or_else(|| panic!("{name}"));
    assert!(
        stamp.len() == 15
            && stamp.as_bytes()[8] == b'T'
            && stamp.chars().filter(char::is_ascii_digit).count() == 14,
        "{name}"
    );
    let (doc, info_out) = info(&project, &files[0]);
    assert_success(&info_out, "record info");
    assert!(topic_count(&doc, "/chatter") > 0, "{doc}");
}

#[test]
fn a_recording_split_by_duration_is_files_each_complete_whose_counts_add_up() {
    let (_turn, project, _dev) = session();
    let output = project.path("split.mcap");
    let out = project.run(&[
        "record",
        "/chatter",
        "--duration",
        "3.5",
        "--split-duration",
        "1",
        "-o",
        &output.display().to_string(),
    ]);
    assert_success(&out, "record --split-duration 1");
    let summary = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(!output.exists(), "a split recording has no unsplit file");
    let mut files = Vec::new();
    for k in 0.. {
        let file = project.path(&format!("split_{k:03}.mcap"));
        if !file.exists() {
            break;
        }
        files.push(file);
    }
    assert!(files.len() >= 2, "{files:?}\n{summary}");
    let mut sum = 0;
    let mut last_end = 0;
    for file in &files {
        let (doc, info_out) = info(&project, file);
        assert_success(&info_out, "record info of a split file");
        assert_eq!(doc["damage"], Value::Null, "{doc}");
        assert_eq!(
            doc["topics"][0]["schema"], "mecha10.Chatter",
            "each file has its schema: {doc}"
        );
        let count = topic_count(&doc, "/chatter");
        // The summary lists each file with its messages.
        let name = file.display().to_string();
        let row = summary
            .lines()
            .find(|l| l.starts_with(&format!("{name} ")))
            .unwrap_or_else(|| panic!("no {name} row in\n{summary}"));
        assert_eq!(
            row.split_whitespace().nth(1),
            Some(count.to_string().as_str()),
            "{summary}"
        );
        sum += count;
        // In order, and no file spans more than a second.
        let (start, end) = (
            doc["start_ns"].as_u64().unwrap_or(0),
            doc["end_ns"].as_u64().unwrap_or(0),
        );
        assert!(start > last_end, "{doc}");
        assert!(end - start < 1_000_000_000, "{doc}");
        last_end = end;
    }
    assert_eq!(sum, summary_count(&summary, "/chatter"), "{summary}");
    assert!(
        summary
            .lines()
            .next()
            .is_some_and(|l| l.ends_with(&format!("into {} file(s)", files.len()))),
        "{summary}"
    );
}

#[test]
fn replay_remap_publishes_a_recorded_topic_on_another() {
    let (_turn, project, _dev) = session();
    let file = project.path("chatter.mcap");
    let out = project.run(&[
        "record",
        "/chatter",
        "--duration",
        "1",
        "-o",
        &file.display().to_string(),
    ]);
    assert_success(&out, "record --duration 1");
    let recorded = read_messages(&file);
    assert!(!recorded.is_empty());

    let said = project.path("echo.stderr");
    let mut echo = support::mecha10(&project.root);
    echo.args([
        "topics",
        "echo",
        "/chatter2",
        "--json",
        "-n",
        &recorded.len().to_string(),
    ]);
    echo.stderr(std::fs::File::create(&said).expect("create"));
    let echo = Running {
        child: Some(
            echo.stdout(Stdio::piped())
                .spawn()
                .expect("start mecha10 topics echo"),
        ),
    };
    until("the echo's subscription", || {
        std::fs::read_to_string(&said).is_ok_and(|s| s.contains("echoing /chatter2"))
    });
    let out = project.run(&[
        "replay",
        &file.display().to_string(),
        "--remap",
        "/chatter:=/chatter2",
    ]);
    assert_success(&out, "replay --remap");
    let mut echo = echo;
    until("the echo to hear every replayed message", || {
        echo.child
            .as_mut()
            .is_some_and(|c| matches!(c.try_wait(), Ok(Some(_))))
    });
    let out = echo.stop();
    assert_success(&out, "topics echo /chatter2");
    let heard: Vec<Value> = String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(heard.len(), recorded.len());
    for (h, r) in heard.iter().zip(&recorded) {
        assert_eq!(h["topic"], "/chatter2", "{h}");
        assert_eq!(h["publisher"], "mecha10-replay", "{h}");
        let payload: Value = serde_json::from_slice(&r.data).expect("JSON");
        assert_eq!(h["data"], payload, "the recorded payload, in order");
    }

    // A remap that is not one is a usage error naming it, before anything is published.
    for (bad, why) in [
        ("/chatter=/chatter2", "no `:=`"),
        ("/chatter:=chatter2", "`chatter2` is not a topic"),
    ] {
        let out = project.run(&["replay", &file.display().to_string(), "--remap", bad]);
        support::assert_fails_with(&out, 2, &[&format!("mecha10: --remap `{bad}`: {why}")]);
    }
}

#[test]
fn dev_record_stopped_by_ctrl_c_finishes_its_file_and_prints_the_summary() {
    let (_turn, project) = fast_speaker_project();
    let file = project.path("stopped.mcap");
    let mut dev = support::mecha10(&project.root);
    dev.args([
        "dev",
        "--headless",
        "--no-web",
        "--for",
        "120",
        "--record",
        &file.display().to_string(),
    ]);
    let dev = Running::spawn(&mut dev);
    until_recorded(&file, "the session's first /chatter", |m| {
        m.iter().any(|m| m.topic == "/chatter")
    });
    let out = dev.stop();
    assert_success(&out, "dev --record, stopped with SIGINT");
    let (doc, info_out) = info(&project, &file);
    assert_success(&info_out, "record info");
    assert_eq!(doc["damage"], Value::Null, "{doc}");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let summary = &stdout[stdout
        .find("recorded ")
        .unwrap_or_else(|| panic!("no summary:\n{}", text(&out)))..];
    assert_eq!(
        summary_count(summary, "/chatter"),
        topic_count(&doc, "/chatter"),
        "{summary}"
    );
}

/// The `tick` and log time of every `/behavior/status` in `file`.
fn status_ticks(file: &Path) -> Vec<(u64, u64)> {
    read_messages(file)
        .iter()
        .filter(|m| m.topic == "/behavior/status")
        .map(|m| {
            let status: Value = serde_json::from_slice(&m.data).expect("a status");
            (status["tick"].as_u64().expect("its tick"), m.log_time)
        })
        .collect()
}

#[test]
fn a_replay_at_rate_10_drives_a_bus_clock_executor_to_the_recorded_tick_count() {
    let _turn = ONE_SESSION_AT_A_TIME
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let project = TestProject::init("robot");
    project.edit_project(|p| {
        p["lifecycle"]["modes"]["bt"] = serde_json::json!({
            "description": "the behavior executor alone",
            "nodes": ["@mecha10/behavior-executor"]
        });
    });
    // The original: the executor at its 5 Hz on the wall clock, recorded for 3 s.
    let original = project.path("original.mcap");
    let out = project.run(&[
        "dev",
        "--mode",
        "bt",
        "--headless",
        "--no-web",
        "--for",
        "3",
        "--record",
        &original.display().to_string(),
    ]);
    assert_success(&out, "the original session");
    let recorded = status_ticks(&original);
    let recorded_ticks = recorded.last().expect("statuses were recorded").0;
    assert!(recorded_ticks >= 10, "{recorded:?}");

    // A session on the bus clock: it ticks once at its time 0, then waits for /clock. (Its
    // log starts afresh; the original's goes first, so that the wait below is for this one.)
    std::fs::remove_file(project.path("logs/behavior-executor.log")).expect("the original's log");
    let replayed = project.path("replayed.mcap");
    let mut dev = support::mecha10(&project.root);
    dev.args([
        "dev",
        "--mode",
        "bt",
        "--headless",
        "--no-web",
        "--for",
        "120",
        "--clock",
        "bus",
        "--record",
    ])
    .arg(&replayed);
    let session = Running::spawn(&mut dev);
    until("the bus-clock executor's start", || {
        project.log("behavior-executor").contains("ticking at 5 Hz")
    });
    // Time for the session's recorder to join, and for a wall clock to show itself.
    std::thread::sleep(Duration::from_millis(1500));
    let before = status_ticks(&replayed);
    assert!(
        before.iter().all(|(tick, _)| *tick <= 1),
        "the clock stands still without /clock: {before:?}"
    );

    // Ten times as fast, the recorded time alone.
    let started = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .expect("time")
        .as_nanos() as u64;
    let out = project.run(&[
        "replay",
        &original.display().to_string(),
        "--rate",
        "10",
        "--clock",
        "--topics",
        "/clock",
    ]);
    assert_success(&out, "replay --clock");
    until("the executor's last replayed tick", || {
        status_ticks(&replayed)
            .last()
            .is_some_and(|(tick, _)| *tick >= recorded_ticks)
    });
    // Time stands still again after the replay: no tick beyond the recorded count.
    std::thread::sleep(Duration::from_millis(1000));
    let out = session.stop();
    assert_success(&out, "the bus-clock session");
    let ticks = status_ticks(&replayed);
    assert_eq!(
        ticks.last().expect("a status").0,
        recorded_ticks,
        "the replayed session ticked as often as the recorded one: {ticks:?} vs {recorded:?}"
    );
    // Every tick after the first came with the replay's clock, in its tenth of the time.
    for (tick, at) in &ticks {
        if *tick >= 2 {
            assert!(*at >= started, "tick {tick} before the replay started");
        }
    }
}
