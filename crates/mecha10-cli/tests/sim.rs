//! `mecha10 sim run` and `mecha10 dev --mode simulation` end to end, with the real binary on
//! a fresh project.

mod support;

use serde_json::Value;
use support::{assert_fails_with, assert_success, text, TestProject};

/// The README's `explore` tree: back away from anything nearer than 0.5 m, else wander.
const EXPLORE: &str = r#"{
  "name": "explore",
  "root": {
    "type": "selector",
    "children": [
      {
        "type": "sequence",
        "children": [
          {
            "type": "node",
            "node": "sensor_check",
            "config": {
              "topic": "/sensors/obstacle",
              "field": "distance",
              "operator": "less_than",
              "threshold": 0.5
            }
          },
          {
            "type": "node",
            "node": "move",
            "config": {
              "topic": "/motor/cmd_vel",
              "linear": -0.3,
              "angular": 0.8,
              "duration_secs": 2.0
            }
          }
        ]
      },
      {
        "type": "node",
        "node": "wander",
        "config": {
          "topic": "/motor/cmd_vel",
          "linear_speed": 0.3,
          "angular_speed": 0.5,
          "change_interval_secs": 3.0
        }
      }
    ]
  }
}"#;

/// `basic_arena` with eight 1 m boxes scattered over it (file coordinates: y up, z = -world y).
const BOXES: &str = r##"{
  // Obstacles for explore to avoid.
  "objects": [
    {"type": "box", "position": [2.0, 0.5, 0.0], "properties": {"color": "#FF0000"}},
    {"type": "box", "position": [-2.0, 0.5, -2.0], "properties": {"color": "#00AA00"}},
    {"type": "box", "position": [0.0, 0.5, 3.0], "properties": {"color": "#0000FF"}},
    {"type": "box", "position": [3.0, 0.5, -3.0], "properties": {"color": "#FFAA00"}},
    {"type": "box", "position": [-3.0, 0.5, 2.5], "properties": {"color": "#AA00AA"}},
    {"type": "box", "position": [1.0, 0.5, -2.0], "scale": [1.5, 1, 0.5], "properties": {"color": "#00AAAA"}},
    {"type": "box", "position": [-1.5, 0.5, 0.5], "properties": {"color": "#888800"}},
    {"type": "cylinder", "position": [3.0, 0.5, 2.0], "properties": {"color": "#444444"}}
  ]
}"##;

fn report(project: &TestProject, args: &[&str]) -> Value {
    let out = project.run(args);
    assert_success(&out, &args.join(" "));
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("report is not JSON: {e}\n{}", text(&out)))
}

fn headless(behavior: &str, secs: &str, seed: &str) -> Vec<String> {
    [
        "sim",
        "run",
        "--headless",
        "--behavior",
        behavior,
        "--duration",
        secs,
        "--speed",
        "max",
        "--seed",
        seed,
    ]
    .iter()
    .map(|s| s.to_string())
    .collect()
}

fn run_report(project: &TestProject, args: &[String]) -> Value {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    report(project, &args)
}

fn pose(v: &Value) -> (f64, f64) {
    (v["x"].as_f64().expect("x"), v["y"].as_f64().expect("y"))
}

/// Sets the behavior executor's `on_finish` in both environments of the project's config.
fn set_on_finish(project: &TestProject, on_finish: &str) {
    let file = "configs/nodes/@mecha10/behavior-executor/config.json";
    let config = project.read(file);
    assert_eq!(
        config.matches(r#""on_finish": "restart""#).count(),
        2,
        "{config}"
    );
    project.write(
        file,
        &config.replace(
            r#""on_finish": "restart""#,
            &format!(r#""on_finish": "{on_finish}""#),
        ),
    );
}

#[test]
fn patrol_simple_keeps_patrolling_after_its_first_square() {
    let project = TestProject::init("robot");
    let r = run_report(&project, &headless("patrol_simple", "60", "1"));
    eprintln!(
        "patrol_simple, restarting: {} completions, {} collisions, {:.2} m driven",
        r["completions"],
        r["collisions"],
        r["distance_m"].as_f64().unwrap_or(0.0)
    );
    assert_eq!(r["on_finish"], "restart", "{r:#}");
    // A square takes 20 s; at 5 Hz a run starts on the tick after the last one ended, so
    // 60 s holds two whole squares and nearly all of a third.
    assert_eq!(
        r["completions"],
        serde_json::json!({"success": 2, "failure": 0}),
        "{r:#}"
    );
    assert_eq!(r["collisions"], 0, "{r:#}");
    let driven = r["distance_m"].as_f64().expect("distance_m");
    assert!((11.0..12.6).contains(&driven), "drove {driven} m: {r:#}");
    let (sx, sy) = pose(&r["start_pose"]);
    let (fx, fy) = pose(&r["final_pose"]);
    let off = (fx - sx).hypot(fy - sy);
    assert!(off < 1.0, "ended {off} m from the start: {r:#}");
}

#[test]
fn on_finish_stop_drives_patrol_simple_once_and_ends_near_its_start() {
    let project = TestProject::init("robot");
    set_on_finish(&project, "stop");
    let r = run_report(&project, &headless("patrol_simple", "60", "1"));
    let (sx, sy) = pose(&r["start_pose"]);
    let (fx, fy) = pose(&r["final_pose"]);
    let off = (fx - sx).hypot(fy - sy);
    eprintln!("patrol_simple: ends {off:.3} m from its start, {} collisions, {:.2} m driven, real-time factor {:.0}", r["collisions"], r["distance_m"].as_f64().unwrap_or(0.0), r["real_time_factor"].as_f64().unwrap_or(0.0));
    assert!(off < 0.5, "ended {off} m from the start: {r:#}");
    assert_eq!(r["collisions"], 0, "{r:#}");
    // It went round the square (4 m) rather than standing still.
    let driven = r["distance_m"].as_f64().expect("distance_m");
    assert!((3.8..4.3).contains(&driven), "drove {driven} m: {r:#}");
    assert_eq!(r["behavior_status"], "success", "{r:#}");
    assert_eq!(
        r["completions"],
        serde_json::json!({"success": 1, "failure": 0}),
        "{r:#}"
    );
    assert_eq!(r["on_finish"], "stop", "{r:#}");
    for key in [
        "sim_seconds",
        "wall_seconds",
        "real_time_factor",
        "ticks",
        "coverage",
    ] {
        assert!(r[key].is_number(), "report lacks {key}: {r:#}");
    }
    assert_eq!(r["ticks"], 6000);
}

/// `idle_wander` with its obstacle sensor ignored (`avoid_distance: 0`): it drives into what
/// is ahead and pushes against it, as `wander` did before it turned away.
fn write_blind_wander(project: &TestProject) {
    let mut tree: Value =
        serde_json::from_str(&project.read("behaviors/idle_wander.json")).expect("idle_wander");
    tree["name"] = "blind_wander".into();
    tree["root"]["config"]["avoid_distance"] = 0.into();
    project.write(
        "behaviors/blind_wander.json",
        &serde_json::to_string_pretty(&tree).expect("json"),
    );
}

#[test]
fn explore_and_idle_wander_collide_far_less_than_a_blind_wander_among_boxes() {
    let project = TestProject::init("robot");
    project.write("behaviors/explore.json", EXPLORE);
    write_blind_wander(&project);
    // The README's explore is a reactive loop: its selector succeeds once a back-off ends,
    // and the runner (like the executor) restarts a finished tree on the next tick.
    project.write("simulation/environments/boxes/environment.json", BOXES);
    project.edit_project(|p| {
        p["simulation"]["environment_config"] =
            "simulation/environments/boxes/environment.json".into();
    });
    let run = |behavior: &str, seed: u64| {
        let mut args = headless(behavior, "60", &seed.to_string());
        args.push("--no-camera".into());
        run_report(&project, &args)
    };
    let first = run("explore", 1);
    assert!(
        first["completions"]["success"].as_u64() > Some(1),
        "explore backs off, finishes and starts again: {first:#}"
    );
    // The blind wander drives into the first box or wall and pushes against it; explore backs
    // off at 0.5 m, and idle_wander turns away there, so both touch only what the sensor's
    // cone misses. Eight seeds of 60 s each: seeds are deterministic, so the totals are exact
    // for this code.
    let mut runs: [(&str, Vec<u64>, usize); 3] = [
        ("explore", Vec::new(), 0),
        ("idle_wander", Vec::new(), 0),
        ("blind_wander", Vec::new(), 0),
    ];
    for (behavior, collisions, stuck) in &mut runs {
        for seed in 1..=8 {
            let r = run(behavior, seed);
            collisions.push(r["collisions"].as_u64().expect("collisions"));
            *stuck += usize::from(r["final_in_contact"] == true);
        }
    }
    let total = |i: usize| runs[i].1.iter().sum::<u64>();
    let (e, w, b) = (total(0), total(1), total(2));
    eprintln!(
        "collisions over 8 seeds x 60 s among 8 obstacles (runs ending in contact): {runs:?}"
    );
    assert!(
        b >= 8,
        "the blind wander should hit something in most runs: {runs:?}"
    );
    assert!(
        e * 2 < b && w < b,
        "explore should collide less than half as often, idle_wander less: {runs:?}"
    );
    assert!(runs[2].2 >= 6, "the blind wander ends stuck: {runs:?}");
    assert_eq!(
        (runs[0].2, runs[1].2),
        (0, 0),
        "explore and idle_wander end clear of everything: {runs:?}"
    );
}

/// The template's first simulation drove `idle_wander` into a wall within about 25 s, and it
/// stayed there. One seed for 60 s tells the two apart: stuck, it ends touching the wall
/// having driven under 8.1 m (seeds 1 to 5); turning away, it ends clear after 15 m or more.
#[test]
fn idle_wander_does_not_end_against_a_wall() {
    let project = TestProject::init("robot");
    let mut args = headless("idle_wander", "60", "1");
    args.push("--no-camera".into());
    let r = run_report(&project, &args);
    let driven = r["distance_m"].as_f64().expect("distance_m");
    eprintln!(
        "idle_wander, seed 1, 60 s: {driven:.2} m, {} collisions, ends in contact: {}",
        r["collisions"], r["final_in_contact"]
    );
    assert_eq!(r["final_in_contact"], false, "{r:#}");
    assert!(driven > 12.0, "drove only {driven} m: {r:#}");
    // The same project's blind wander is what idle_wander was: it ends at a wall.
    write_blind_wander(&project);
    let mut args = headless("blind_wander", "60", "1");
    args.push("--no-camera".into());
    let blind = run_report(&project, &args);
    assert_eq!(blind["final_in_contact"], true, "{blind:#}");
    assert!(blind["distance_m"].as_f64() < Some(8.1), "{blind:#}");
}

/// A generated override file (`model.json`, `environment.json`) as a user edits it: `fields`
/// added after its `name`, under its comments.
fn edit_generated_file(project: &TestProject, file: &str, name: &str, fields: &str) {
    let text = project.read(file);
    let line = format!("\"name\": \"{name}\"");
    assert_eq!(text.matches(&line).count(), 1, "{file}:\n{text}");
    project.write(file, &text.replace(&line, &format!("{line},\n  {fields}")));
}

#[test]
fn editing_the_generated_model_json_changes_the_distance_sim_run_drives() {
    let project = TestProject::init("robot");
    let mut args = headless("idle_wander", "10", "1");
    args.push("--no-camera".into());
    let before = run_report(&project, &args)["distance_m"]
        .as_f64()
        .expect("distance_m");
    // idle_wander asks for 0.3 m/s; the rover's own limit is 0.5.
    assert!((2.8..=3.0).contains(&before), "{before} m at 0.3 m/s");
    edit_generated_file(
        &project,
        "simulation/models/model.json",
        "rover",
        r#""locomotion": { "max_linear_speed": 0.1 }"#,
    );
    let after = run_report(&project, &args)["distance_m"]
        .as_f64()
        .expect("distance_m");
    assert!(
        (0.9..=1.0).contains(&after),
        "{after} m at 0.1 m/s, {before} m before"
    );
}

#[test]
fn editing_the_generated_environment_json_changes_the_arena() {
    let project = TestProject::init("robot");
    let mut args = headless("idle_wander", "20", "1");
    args.push("--no-camera".into());
    let before = run_report(&project, &args);
    edit_generated_file(
        &project,
        "simulation/environments/basic_arena/environment.json",
        "basic_arena",
        r#""dimensions": { "arena_size": [3.0, 3.0] },
  "spawn_points": [{ "position": [0.0, 0.5, 0.0], "rotation": [0.0, 0.0, 0.0] }]"#,
    );
    let after = run_report(&project, &args);
    // The same path covers a larger share of a ninth of the floor...
    let coverage = |r: &Value| r["coverage"].as_f64().expect("coverage");
    assert!(
        coverage(&after) > 4.0 * coverage(&before),
        "coverage {} in 3 x 3 m against {} in 10 x 10 m",
        coverage(&after),
        coverage(&before)
    );
    // ...and the walls 1.5 m out keep the robot in.
    let (x, y) = pose(&after["final_pose"]);
    assert!(
        x.abs() < 1.5 && y.abs() < 1.5,
        "ends at ({x}, {y}): {after:#}"
    );
}

#[test]
fn same_seed_same_run() {
    let project = TestProject::init("robot");
    let mut args = headless("idle_wander", "30", "7");
    args.push("--no-camera".into());
    let a = run_report(&project, &args);
    let b = run_report(&project, &args);
    assert_eq!(a["final_pose"], b["final_pose"]);
    assert_eq!(a["distance_m"], b["distance_m"]);
    // Without --seed, the simulation's seed (0 in a new project) is the report's, and the run
    // repeats too, as the one with that seed given.
    let unseeded: Vec<String> = args
        .iter()
        .map(|a| if a == "7" { "0".to_string() } else { a.clone() })
        .collect();
    let given = run_report(&project, &unseeded);
    let mut unseeded = unseeded;
    let at = unseeded.iter().position(|a| a == "--seed").unwrap();
    unseeded.drain(at..at + 2);
    let (c, d) = (
        run_report(&project, &unseeded),
        run_report(&project, &unseeded),
    );
    assert_eq!(c["seed"], 0);
    assert_eq!(
        (&c["final_pose"], &c["distance_m"]),
        (&d["final_pose"], &d["distance_m"])
    );
    assert_eq!(c["final_pose"], given["final_pose"]);
}

/// The messages `mecha10 record info --json` counts on `topic`.
fn recorded_messages(project: &TestProject, file: &str, topic: &str) -> u64 {
    let info = report(project, &["record", "info", "--json", file]);
    info["topics"]
        .as_array()
        .expect("topics")
        .iter()
        .filter(|t| t["topic"] == topic)
        .map(|t| t["messages"].as_u64().expect("messages"))
        .sum()
}

#[test]
fn a_recorded_batch_re_simulates_to_its_trajectory_bit_for_bit() {
    let project = TestProject::init("robot");
    let record = |seed: &str, file: &str| {
        let mut args = headless("idle_wander", "5", seed);
        args.extend(["--no-camera", "--record", file].map(String::from));
        run_report(&project, &args)
    };
    let a = record("3", "a.mcap");
    let b = record("4", "b.mcap");
    let hash = |v: &Value| v["trajectory_hash"].as_str().expect("a hash").to_owned();
    assert_eq!(hash(&a).len(), 16, "{a}");
    // Seeded differently, the wander drives elsewhere: the hash tells them apart.
    assert_ne!(hash(&a), hash(&b));
    assert_ne!(a["final_pose"], b["final_pose"]);

    // The batch was recorded on its simulated clock: the file spans the 5 s it simulated,
    // however fast it ran.
    let info = report(&project, &["record", "info", "--json", "a.mcap"]);
    assert_eq!(info["duration_s"], 5.0, "{info}");
    let commands = recorded_messages(&project, "a.mcap", "/motor/cmd_vel");
    assert!(commands >= 10, "{info}");

    // Fed back its own commands, with no tree, the simulator drives the same path to the last
    // bit, as long as the recording lasts; and again.
    for _ in 0..2 {
        let resim = report(
            &project,
            &["sim", "run", "--inputs", "a.mcap", "--seed", "3"],
        );
        assert_eq!(hash(&resim), hash(&a), "{resim}\n{a}");
        assert_eq!(resim["final_pose"], a["final_pose"]);
        assert_eq!(resim["distance_m"], a["distance_m"]);
        assert_eq!(resim["sim_seconds"], 5.0);
        assert_eq!(resim["behavior"], Value::Null);
        assert_eq!(resim["behavior_ticks"], 0);
        assert_eq!(resim["inputs_fed"], commands);
    }
    let resim = report(
        &project,
        &["sim", "run", "--inputs", "b.mcap", "--seed", "4"],
    );
    assert_eq!(hash(&resim), hash(&b));

    // A shorter run feeds fewer of them, and drives a prefix: another hash.
    let short = report(
        &project,
        &["sim", "run", "--inputs", "a.mcap", "--duration", "2.5"],
    );
    assert!(short["inputs_fed"].as_u64().unwrap() < commands, "{short}");
    assert_ne!(hash(&short), hash(&a));

    // A file with no commands, or none at all, says so and names it.
    project.write(
        "behaviors/still.json",
        r#"{"name": "still", "root": {"type": "node", "node": "idle"}}"#,
    );
    let out = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "1",
        "--no-camera",
        "--behavior",
        "still",
        "--record",
        "idle.mcap",
    ]);
    assert_success(&out, "an idle run recorded");
    assert_fails_with(
        &project.run(&["sim", "run", "--inputs", "idle.mcap"]),
        1,
        &["idle.mcap: no commands to feed", "/motor/cmd_vel"],
    );
    project.write("junk.mcap", "not a recording");
    assert_fails_with(
        &project.run(&["sim", "run", "--inputs", "junk.mcap"]),
        1,
        &["junk.mcap", "offset 0", "not an MCAP file"],
    );
}

#[test]
fn trajectory_is_a_png_and_report_can_go_to_a_file() {
    let project = TestProject::init("robot");
    let png = project.path("out.png");
    let json = project.path("report.json");
    let mut args = headless("patrol_simple", "30", "1");
    args.extend([
        "--trajectory".into(),
        png.display().to_string(),
        "--report".into(),
        json.display().to_string(),
    ]);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let out = project.run(&args);
    assert_success(&out, "sim run --trajectory");
    assert!(
        out.stdout.is_empty(),
        "the report went to the file, not stdout:\n{}",
        text(&out)
    );
    let r: Value = serde_json::from_str(&project.read("report.json")).expect("report file is JSON");
    assert_eq!(r["sim_seconds"], 30.0);
    let bytes = std::fs::read(&png).expect("png written");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&bytes[12..16], b"IHDR");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    assert!(
        (200..=4000).contains(&width) && (200..=4000).contains(&height),
        "{width}x{height}"
    );
    assert!(bytes.len() > 2000, "{} bytes", bytes.len());
}

#[test]
fn bad_model_json_is_named_by_file_line_column_and_field() {
    let project = TestProject::init("robot");
    project.write(
        "simulation/models/rover/model.json",
        "{\n  // faster rover\n  \"locomotion\": {\n    \"max_linear_sped\": 1.0\n  }\n}\n",
    );
    project.edit_project(|p| {
        p["simulation"]["model_config"] = "simulation/models/rover/model.json".into();
    });
    let out = project.run(&[
        "sim",
        "run",
        "--headless",
        "--behavior",
        "patrol_simple",
        "--duration",
        "1",
    ]);
    assert_fails_with(
        &out,
        1,
        &[
            "simulation/models/rover/model.json:4:5",
            "max_linear_sped",
            "max_linear_speed",
        ],
    );
}

#[test]
fn bad_environment_json_is_named_by_file_line_column_and_field() {
    let project = TestProject::init("robot");
    project.write(
        "simulation/environments/basic_arena/environment.json",
        "{\n  \"dimensions\": {\n    \"arena_size\": [10, \"ten\"]\n  }\n}\n",
    );
    project.edit_project(|p| {
        p["simulation"]["environment_config"] =
            "simulation/environments/basic_arena/environment.json".into();
    });
    let out = project.run(&[
        "sim",
        "run",
        "--headless",
        "--behavior",
        "patrol_simple",
        "--duration",
        "1",
    ]);
    assert_fails_with(
        &out,
        1,
        &[
            "simulation/environments/basic_arena/environment.json:3:",
            "arena_size",
        ],
    );
}

#[test]
fn senseless_flag_combinations_are_usage_errors() {
    let project = TestProject::init("robot");
    let cases: &[&[&str]] = &[
        &["sim", "run", "--headless", "--behavior", "patrol_simple"],
        &["sim", "run", "--report", "r.json", "--duration", "1"],
        &["sim", "run", "--trajectory", "t.png", "--duration", "1"],
        &["sim", "run", "--speed", "max", "--duration", "1"],
        &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "1",
            "--speed",
            "0",
        ],
        &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "1",
            "--speed",
            "fast",
        ],
        &[
            "sim",
            "run",
            "--headless",
            "--duration",
            "-3",
            "--behavior",
            "patrol_simple",
        ],
        // A re-simulation ticks no tree.
        &[
            "sim",
            "run",
            "--inputs",
            "a.mcap",
            "--behavior",
            "patrol_simple",
        ],
    ];
    for args in cases {
        let out = project.run(args);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?} should be a usage error:\n{}",
            text(&out)
        );
    }
    let out = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "1",
        "--behavior",
        "patrol_simpel",
    ]);
    assert_fails_with(
        &out,
        1,
        &[
            "no behavior `patrol_simpel`",
            "did you mean `patrol_simple`?",
        ],
    );
}

/// The pose lines the bridge logs every 2 s: `pose x=0.123 y=-0.456 ...`.
fn logged_poses(log: &str) -> Vec<(f64, f64)> {
    log.lines()
        .filter_map(|l| {
            let rest = l.split("pose x=").nth(1)?;
            let mut it = rest.split_whitespace();
            let x = it.next()?.parse().ok()?;
            let y = it.next()?.strip_prefix("y=")?.parse().ok()?;
            Some((x, y))
        })
        .collect()
}

#[test]
fn simulation_mode_moves_the_rover_across_processes() {
    let project = TestProject::init("robot");
    let out = project.run(&["dev", "--mode", "simulation", "--for", "10"]);
    assert_success(&out, "mecha10 dev --mode simulation");
    assert!(
        text(&out).contains("simulation: configs/simulation/config.json (dev)"),
        "the plan names the simulation file the bridge reads:\n{}",
        text(&out)
    );
    let log = project.log("simulation-bridge");
    let poses = logged_poses(&log);
    eprintln!("bridge poses: {poses:?}");
    assert!(
        poses.len() >= 3,
        "the bridge logged too few poses:\n{log}\n{}",
        text(&out)
    );
    let (first, last) = (poses[0], poses[poses.len() - 1]);
    let moved = (last.0 - first.0).hypot(last.1 - first.1);
    assert!(moved > 0.5, "the rover moved only {moved} m: the executor's commands did not reach the bridge\n{log}\n{}", text(&out));
}

#[test]
fn a_live_run_restarts_a_finished_tree_or_stops_as_on_finish_says() {
    let project = TestProject::init("robot");
    project.write(
        "behaviors/nudge.json",
        r#"{"name": "nudge", "root": {"type": "node", "node": "move", "config": {"linear": 0.2, "duration_secs": 0.3}}}"#,
    );
    let live = [
        "sim",
        "run",
        "--behavior",
        "nudge",
        "--duration",
        "2",
        "--no-camera",
    ];
    let out = project.run(&live);
    assert_success(&out, "mecha10 sim run (live)");
    let log = text(&out);
    assert!(
        log.contains("behavior `nudge` finished: success (run 2); restarting"),
        "{log}"
    );
    set_on_finish(&project, "stop");
    let out = project.run(&live);
    assert_success(&out, "mecha10 sim run (live, on_finish stop)");
    let log = text(&out);
    assert!(
        log.contains("behavior `nudge` finished: success (run 1); on_finish is `stop`"),
        "{log}"
    );
    assert!(!log.contains("(run 2)"), "{log}");
}

/// The width and height of the PNG at `path`, from its header.
fn png_size(path: &std::path::Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is a PNG",
        path.display()
    );
    let word =
        |at: usize| u32::from_be_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    (word(16), word(20))
}

/// Replaces the project's local environment with `json` (over `basic_arena`).
fn write_environment(project: &TestProject, json: &str) {
    project.write("simulation/environments/basic_arena/environment.json", json);
}

fn eval_json(project: &TestProject, args: &[&str]) -> Value {
    let mut all = vec!["sim", "eval", "--json"];
    all.extend_from_slice(args);
    report(project, &all)
}

#[test]
fn sim_eval_sums_up_seeds_the_same_each_time_and_gates_on_the_success_interval() {
    let project = TestProject::init("robot");
    // A goal 2 m ahead of the centre spawn point, which faces +x.
    write_environment(
        &project,
        r#"{"goals": [{"name": "ahead", "position": [2.0, 0.0, 0.0], "radius": 0.6}]}"#,
    );
    project.write(
        "behaviors/to_goal.json",
        r#"{"name": "to_goal", "root": {"type": "node", "node": "move", "config": {"linear": 0.5, "duration_secs": 8.0}}}"#,
    );
    project.write(
        "behaviors/into_wall.json",
        r#"{"name": "into_wall", "root": {"type": "node", "node": "move", "config": {"linear": -0.8, "duration_secs": 60.0}}}"#,
    );

    // The same summary twice, whatever the jobs: nothing in it depends on the machine.
    let seeds = [
        "--seeds",
        "0..20",
        "--duration",
        "20",
        "--behavior",
        "idle_wander",
    ];
    let one = eval_json(&project, &[&seeds[..], &["--jobs", "1"]].concat());
    let two = eval_json(
        &project,
        &[&seeds[..], &["--jobs", "2", "--out", "eval"]].concat(),
    );
    assert_eq!(one, two);
    assert_eq!(one["episodes"], 20);
    assert_eq!(one["seeds"], "0..20");
    let metrics = &one["metrics"]["path_length_m"];
    assert_eq!(metrics["n"], 20);
    let (lo, median, hi) = (
        metrics["ci95"][0].as_f64().unwrap(),
        metrics["median"].as_f64().unwrap(),
        metrics["ci95"][1].as_f64().unwrap(),
    );
    assert!(lo <= median && median <= hi && lo > 0.0, "{metrics}");
    assert_eq!(one["success"]["trials"], 20, "{one}");

    // Episode 13 is `sim run --seed 13`, to the last bit.
    let lines = project.read("eval/episodes.jsonl");
    let episodes: Vec<Value> = lines
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    assert_eq!(episodes.len(), 20);
    let thirteen = episodes.iter().find(|e| e["seed"] == 13).expect("seed 13");
    let run = run_report(&project, &headless("idle_wander", "20", "13"));
    assert_eq!(run["trajectory_hash"], thirteen["trajectory_hash"]);
    assert_eq!(run["collisions"], thirteen["collisions"]);
    assert_eq!(
        serde_json::from_str::<Value>(&project.read("eval/summary.json")).unwrap(),
        one
    );
    assert!(project
        .read("eval/summary.md")
        .contains("| path_length_m | 20 |"));
    // Every episode's line has the metrics, the path and where collisions began.
    for episode in &episodes {
        for field in [
            "success",
            "collisions",
            "time_to_goal_s",
            "displacement_m",
            "path_length_m",
            "coverage",
            "min_clearance_m",
            "ticks",
            "completions",
            "wall_s",
        ] {
            assert!(episode.get(field).is_some(), "`{field}` in {episode}");
        }
        assert!(episode["path"].as_array().is_some_and(|p| p.len() > 10));
        assert_eq!(
            episode["collision_points"].as_array().map(Vec::len),
            episode["collisions"].as_u64().map(|n| n as usize),
            "{episode}"
        );
        let clearance = episode["min_clearance_m"].as_f64().unwrap();
        assert_eq!(clearance == 0.0, episode["collisions"] != 0, "{episode}");
    }
    assert_eq!(run["min_clearance_m"], thirteen["min_clearance_m"]);
    // The pictures: every episode on one sheet, and the histogram of the time to the goal.
    let (w, h) = png_size(&project.path("eval/contact_sheet.png"));
    // 20 tiles: five columns and four rows of about 160 px.
    assert!(
        (800..1000).contains(&w) && (650..850).contains(&h),
        "{w} × {h}"
    );
    let (w, h) = png_size(&project.path("eval/histogram.png"));
    assert!(w >= 500 && h >= 300, "{w} × {h}");

    // Backing into the wall never reaches the goal: 0 of 20, the interval below 20 %.
    let wall = eval_json(
        &project,
        &[
            "--seeds",
            "0..20",
            "--duration",
            "15",
            "--behavior",
            "into_wall",
        ],
    );
    assert_eq!(wall["success"]["successes"], 0, "{wall}");
    assert!(wall["success"]["ci95"][1].as_f64().unwrap() < 0.2, "{wall}");
    assert!(wall["metrics"]["collisions"]["min"].as_f64().unwrap() >= 1.0);
    let gated = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..20",
        "--duration",
        "15",
        "--behavior",
        "into_wall",
        "--min-success",
        "0.5",
    ]);
    assert_fails_with(
        &gated,
        1,
        &["the success rate's 95 % interval starts at 0.000, below --min-success 0.5"],
    );
    assert!(
        text(&gated).contains("Gate: --min-success 0.5 FAILED"),
        "{}",
        text(&gated)
    );

    // Driving to it succeeds every time, and passes the gate.
    let goal = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..20",
        "--duration",
        "15",
        "--behavior",
        "to_goal",
        "--min-success",
        "0.5",
    ]);
    assert_success(&goal, "the goal-seeker passes the gate");
    let said = text(&goal);
    assert!(
        said.contains("**Success: 20 of 20 (100.0 %), 95 % interval 83.9–100.0 %**"),
        "{said}"
    );
    assert!(said.contains("Gate: --min-success 0.5 passed"), "{said}");

    // Compared over the same seeds, the goal-seeker comes first, and surely.
    let compared = eval_json(
        &project,
        &[
            "--seeds",
            "0..20",
            "--duration",
            "15",
            "--compare",
            "into_wall",
            "to_goal",
        ],
    );
    assert_eq!(
        compared["ranking"],
        serde_json::json!(["to_goal", "into_wall"]),
        "{compared}"
    );
    assert_eq!(compared["decided_by"], "success");
    let success = &compared["paired"]["success"];
    assert_eq!(success["mean_difference"], 1.0, "{success}");
    assert!(success["p_b_better"].as_f64().unwrap() > 0.95, "{success}");
    assert_eq!(compared["a"]["behavior"], "into_wall");
    assert_eq!(compared["b"]["success"]["successes"], 20);

    // The wanderer against the goal-seeker, as the docs show it: the goal-seeker first.
    let compared = eval_json(
        &project,
        &[
            "--seeds",
            "0..20",
            "--duration",
            "15",
            "--compare",
            "idle_wander",
            "to_goal",
        ],
    );
    assert_eq!(
        compared["ranking"],
        serde_json::json!(["to_goal", "idle_wander"]),
        "{compared}"
    );
    assert!(
        compared["paired"]["success"]["p_b_better"].as_f64() > Some(0.95),
        "{compared}"
    );

    // Yesterday's version of a tree, from its file, against today's.
    project.write(
        "old/to_goal.json",
        &project
            .read("behaviors/into_wall.json")
            .replace("into_wall", "to_goal"),
    );
    let compared = eval_json(
        &project,
        &[
            "--seeds",
            "0..8",
            "--duration",
            "15",
            "--compare",
            "old/to_goal.json",
            "to_goal",
            "--out",
            "ab",
        ],
    );
    assert_eq!(
        compared["ranking"],
        serde_json::json!(["to_goal", "old/to_goal.json"]),
        "{compared}"
    );
    assert_eq!(compared["a"]["success"]["successes"], 0, "{compared}");
    for file in [
        "contact_sheet-a.png",
        "contact_sheet-b.png",
        "histogram-a.png",
        "episodes-b.jsonl",
    ] {
        assert!(project.path(&format!("ab/{file}")).is_file(), "ab/{file}");
    }
    let out = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..2",
        "--compare",
        "to_goal",
        "gone/to_goal.json",
    ]);
    assert_fails_with(&out, 2, &["there is no behavior file gone/to_goal.json"]);

    // The same tree under two simulation configs: the second puts a wall of boxes across
    // the way to the goal.
    project.write(
        "simulation/environments/blocked.json",
        r#"{"goals": [{"name": "ahead", "position": [2.0, 0.0, 0.0], "radius": 0.6}],
            "objects": [{"type": "box", "position": [1.0, 0.5, 0.0], "scale": [0.3, 1, 3]}]}"#,
    );
    project.write(
        "configs/simulation/blocked.json",
        r#"{"dev": {"environment_config": "simulation/environments/blocked.json"}, "production": {}}"#,
    );
    let compared = eval_json(
        &project,
        &[
            "--seeds",
            "0..6",
            "--duration",
            "10",
            "--behavior",
            "to_goal",
            "--compare-configs",
            "configs/simulation/config.json",
            "configs/simulation/blocked.json",
        ],
    );
    assert_eq!(
        compared["ranking"],
        serde_json::json!([
            "to_goal with configs/simulation/config.json",
            "to_goal with configs/simulation/blocked.json"
        ]),
        "{compared}"
    );
    assert_eq!(compared["a"]["success"]["successes"], 6, "{compared}");
    assert_eq!(compared["b"]["success"]["successes"], 0, "{compared}");
    let out = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..2",
        "--compare-configs",
        "configs/simulation/config.json",
        "configs/simulation/nope.json",
    ]);
    assert_fails_with(
        &out,
        2,
        &["there is no simulation config configs/simulation/nope.json"],
    );
}

#[test]
fn sim_eval_refuses_an_empty_range_no_jobs_and_a_gate_without_goals() {
    let project = TestProject::init("robot");
    for (args, says) in [
        (&["--seeds", "5..1"][..], "holds no seed"),
        (&["--seeds", "0..4", "--jobs", "0"][..], "--jobs"),
        (
            &["--seeds", "0..4", "--min-success", "1.5"][..],
            "not a fraction",
        ),
    ] {
        let out = project.run(&[&["sim", "eval"][..], args].concat());
        assert_fails_with(&out, 2, &[says]);
    }
    let out = project.run(&["sim", "eval", "--seeds", "0..4", "--min-success", "0.5"]);
    assert_fails_with(&out, 2, &["--min-success needs goals", "basic_arena"]);
}

#[test]
fn four_shards_of_an_evaluation_merge_into_the_summary_of_one_run() {
    let project = TestProject::init("robot");
    write_environment(
        &project,
        r#"{"goals": [{"position": [2.0, 0.0, 0.0], "radius": 1.0}]}"#,
    );
    let common = [
        "--seeds",
        "0..40",
        "--duration",
        "10",
        "--behavior",
        "idle_wander",
    ];
    let whole = eval_json(&project, &[&common[..], &["--out", "whole"]].concat());
    let mut dirs = Vec::new();
    for k in 1..=4 {
        let dir = format!("shard-{k}");
        let shard = format!("{k}/4");
        let part = eval_json(
            &project,
            &[&common[..], &["--shard", &shard, "--out", &dir]].concat(),
        );
        assert_eq!(part["episodes"], 10, "{part}");
        assert_eq!(part["shard"]["seeds"], "0..40");
        dirs.push(dir);
    }
    let dirs: Vec<&str> = dirs.iter().map(String::as_str).collect();
    // In any order: the slices say which they are.
    let shuffled = [dirs[2], dirs[0], dirs[3], dirs[1]];
    let merged = report(
        &project,
        &[
            &["sim", "eval", "merge"][..],
            &shuffled,
            &["--json", "--out", "merged"],
        ]
        .concat(),
    );
    assert_eq!(merged, whole);
    // The same pictures, to the byte, and the same episodes but for their wall time.
    for file in ["contact_sheet.png", "histogram.png"] {
        assert!(
            std::fs::read(project.path(&format!("merged/{file}"))).unwrap()
                == std::fs::read(project.path(&format!("whole/{file}"))).unwrap(),
            "merged/{file} is whole/{file}"
        );
    }
    let episodes = |dir: &str| -> Vec<Value> {
        project
            .read(&format!("{dir}/episodes.jsonl"))
            .lines()
            .map(|l| {
                let mut e: Value = serde_json::from_str(l).expect("a JSON line");
                e["wall_s"] = Value::Null;
                e
            })
            .collect()
    };
    assert_eq!(episodes("merged"), episodes("whole"));
    assert!(
        merged["success"]["successes"].as_u64().is_some(),
        "{merged}"
    );

    // A slice missing, or given twice, is named.
    let out = project.run(&["sim", "eval", "merge", dirs[0], dirs[1], dirs[3]]);
    assert_fails_with(&out, 1, &["slice(s) 3/4 are missing"]);
    let out = project.run(&["sim", "eval", "merge", dirs[0], dirs[0]]);
    assert_fails_with(&out, 1, &["slice 1/4 is given twice"]);
    let out = project.run(&["sim", "eval", "merge", "nowhere"]);
    assert_fails_with(&out, 1, &["cannot read nowhere/summary.json"]);
    // A shard writes where merge reads: --out is required.
    let out = project.run(&["sim", "eval", "--seeds", "0..4", "--shard", "1/2"]);
    assert_fails_with(&out, 2, &["--out"]);
}

#[test]
fn a_randomize_section_varies_the_spawn_point_and_objects_by_seed_and_sim_run_repeats_it() {
    let project = TestProject::init("robot");
    write_environment(
        &project,
        r#"{
  "objects": [{"type": "box", "position": [0.0, 0.5, 2.5], "scale": [1, 1, 1]}],
  "randomize": {
    "spawn_point": true,
    "spawn_jitter": {"position": 0.4, "yaw": 30},
    "objects": [{"object": 0, "x": [-3.0, 3.0]}]
  }
}"#,
    );
    let summary = eval_json(
        &project,
        &[
            "--seeds",
            "0..12",
            "--duration",
            "5",
            "--behavior",
            "idle_wander",
            "--out",
            "eval",
        ],
    );
    assert_eq!(summary["episodes"], 12);
    let episodes: Vec<Value> = project
        .read("eval/episodes.jsonl")
        .lines()
        .map(|l| serde_json::from_str(l).expect("a JSON line"))
        .collect();
    let starts: std::collections::BTreeSet<String> = episodes
        .iter()
        .map(|e| e["start_pose"].to_string())
        .collect();
    // Three spawn points, each jittered: every seed starts somewhere of its own.
    assert_eq!(starts.len(), 12, "{starts:?}");
    for seed in [3, 8] {
        let episode = &episodes[seed];
        let run = run_report(&project, &headless("idle_wander", "5", &seed.to_string()));
        assert_eq!(run["start_pose"], episode["start_pose"], "seed {seed}");
        assert_eq!(
            run["trajectory_hash"], episode["trajectory_hash"],
            "seed {seed}"
        );
    }
    // A bound outside the arena is named where it is written.
    write_environment(
        &project,
        r#"{"objects": [{"type": "box", "position": [0, 0.5, 2.5]}], "randomize": {"objects": [{"object": 0, "x": [-3, 9]}]}}"#,
    );
    let out = project.run(&[
        "sim",
        "eval",
        "--seeds",
        "0..2",
        "--behavior",
        "idle_wander",
    ]);
    assert_fails_with(
        &out,
        1,
        &["randomize.objects[0].x: [-3, 9] is not a range inside the arena"],
    );
}
