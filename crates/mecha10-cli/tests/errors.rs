//! Bad input gets a clear error naming file, line:column and field, a non-zero exit, and never
//! a panic.

mod support;

use support::{assert_fails_with, TestProject};

const SPEAKER: &str = "configs/nodes/@mecha10/speaker/config.json";
const LISTENER: &str = "configs/nodes/@mecha10/listener/config.json";

fn dev(project: &TestProject) -> std::process::Output {
    project.run(&["dev", "--for", "1"])
}

#[test]
fn invalid_json_in_mecha10_json_names_line_and_column() {
    let p = TestProject::init("robot");
    let text =
        p.read("mecha10.json")
            .replacen("\"version\": \"0.1.0\",", "\"version\": \"0.1.0\"", 1);
    p.write("mecha10.json", &text);
    assert_fails_with(
        &dev(&p),
        1,
        &[
            "mecha10.json:4:3:",
            "expected `,` or `}`",
            "is a `,` missing at the end of line 3?",
        ],
    );
}

#[test]
fn invalid_json_in_a_node_config_names_line_and_column() {
    let p = TestProject::init("robot");
    for file in [SPEAKER, LISTENER] {
        let original = p.read(file);
        p.write(file, &original.replacen('{', "{ oops", 1));
        assert_fails_with(&dev(&p), 1, &[&format!("{file}:1:3:")]);
        p.write(file, &original);
    }
}

#[test]
fn wrong_field_type_is_named_with_its_path() {
    let p = TestProject::init("robot");
    p.write(
        SPEAKER,
        &p.read(SPEAKER)
            .replacen("\"interval_secs\": 2,", "\"interval_secs\": \"2\",", 1),
    );
    assert_fails_with(
        &dev(&p),
        1,
        &[
            &format!("{SPEAKER}:3:22: dev.interval_secs: expected a number, found a string \"2\""),
            "^^^",
            "write it without quotes: 2",
        ],
    );
}

#[test]
fn unknown_field_gets_a_did_you_mean() {
    let p = TestProject::init("robot");
    p.write(
        SPEAKER,
        &p.read(SPEAKER)
            .replacen("\"message_prefix\"", "\"mesage_prefix\"", 1),
    );
    assert_fails_with(&dev(&p), 1, &[&format!("{SPEAKER}:4:5: dev.mesage_prefix: unknown field `mesage_prefix`; did you mean `message_prefix`?")]);
}

#[test]
fn missing_environment_section_is_an_error() {
    let p = TestProject::init("robot");
    p.write(
        LISTENER,
        r#"{ "dev": { "topics": { "subscribes": [{ "input": "/chatter" }] } } }"#,
    );
    assert_fails_with(
        &dev(&p),
        1,
        &[&format!("{LISTENER}:1:1:"), "missing `production` section"],
    );
    p.write(LISTENER, r#"{ "dev": {}, "prod": {} }"#);
    assert_fails_with(
        &dev(&p),
        1,
        &["unknown section `prod`", "did you mean `production`?"],
    );
}

#[test]
fn bad_topic_path_is_named() {
    let p = TestProject::init("robot");
    p.write(
        LISTENER,
        &p.read(LISTENER).replacen("\"/chatter\"", "\"chatter\"", 1),
    );
    assert_fails_with(
        &dev(&p),
        1,
        &[
            &format!("{LISTENER}:4:33: dev.topics.subscribes[0].input:"),
            "starts with `/`",
        ],
    );
}

#[test]
fn unknown_mode_suggests_the_close_one() {
    let p = TestProject::init("robot");
    assert_fails_with(
        &p.run(&["dev", "--mode", "simulaton", "--for", "1"]),
        1,
        &["unknown mode `simulaton`", "did you mean `simulation`?"],
    );
    assert_fails_with(
        &p.run(&["dev", "--mode", "zzz", "--for", "1"]),
        1,
        &[
            "unknown mode `zzz`",
            "the modes are: dev, sim-teleop, simulation, teleop",
        ],
    );
}

#[test]
fn unknown_nodes_are_named_in_mecha10_json() {
    let p = TestProject::init("robot");
    p.edit_project(|v| v["lifecycle"]["modes"]["dev"]["nodes"][1] = "@mecha10/speakr".into());
    assert_fails_with(
        &dev(&p),
        1,
        &[
            "mecha10.json:",
            "lifecycle.modes.dev.nodes[1]: unknown framework node `@mecha10/speakr`",
            "did you mean `@mecha10/speaker`?",
        ],
    );
    p.edit_project(|v| v["lifecycle"]["modes"]["dev"]["nodes"][1] = "speaker".into());
    assert_fails_with(
        &dev(&p),
        1,
        &[
            "unknown node `speaker`",
            "did you mean the framework node `@mecha10/speaker`?",
        ],
    );
}

#[test]
fn unknown_field_in_mecha10_json_gets_a_did_you_mean() {
    let p = TestProject::init("robot");
    p.edit_project(|v| {
        let object = v.as_object_mut().expect("object");
        let lifecycle = object.remove("lifecycle").expect("lifecycle");
        object.insert("lifecycles".into(), lifecycle);
    });
    assert_fails_with(
        &dev(&p),
        1,
        &[
            "mecha10.json:",
            "unknown field `lifecycles`; did you mean `lifecycle`?",
        ],
    );
}

#[test]
fn a_malformed_network_endpoint_is_named_in_mecha10_json() {
    let p = TestProject::init("robot");
    p.edit_project(|v| {
        v["network"] = serde_json::json!({"connect": ["tcp/192.168.1.20:7447", "192.168.1.20"]});
    });
    assert_fails_with(
        &dev(&p),
        1,
        &[
            "mecha10.json:",
            "network.connect[1]: `192.168.1.20` names no transport",
            "tcp/192.168.1.20:7447",
        ],
    );
}

#[test]
fn a_malformed_endpoint_in_the_environment_stops_a_node_with_a_config_error() {
    let p = TestProject::init("robot");
    let out = p.run_env(
        &["node", "run", "@mecha10/speaker"],
        &[("MECHA10_ZENOH_CONNECT", "127.0.0.1:7447")],
    );
    assert_fails_with(
        &out,
        78,
        &[
            "node speaker: network connect: `127.0.0.1:7447` names no transport",
            "MECHA10_ZENOH_CONNECT",
        ],
    );
}

#[test]
fn unknown_environment_is_an_error() {
    let p = TestProject::init("robot");
    let out = p.run_env(&["dev", "--for", "1"], &[("MECHA10_ENVIRONMENT", "prod")]);
    assert_fails_with(
        &out,
        1,
        &[
            "MECHA10_ENVIRONMENT=`prod` is not an environment",
            "did you mean `production`?",
        ],
    );
}

#[test]
fn init_refuses_a_non_empty_directory_unless_forced() {
    let p = TestProject::init("robot");
    let parent = p.root.parent().expect("parent").to_path_buf();
    let out = support::mecha10(&parent)
        .args(["init", "robot"])
        .output()
        .expect("run");
    assert_fails_with(
        &out,
        2,
        &["robot already exists and is not empty", "--force"],
    );
    let forced = support::mecha10(&parent)
        .args(["init", "robot", "--force"])
        .output()
        .expect("run");
    support::assert_success(&forced, "mecha10 init --force");
}

#[test]
fn outside_a_project_dev_says_so() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = support::mecha10(dir.path())
        .args(["dev", "--for", "1"])
        .output()
        .expect("run");
    assert_fails_with(&out, 1, &["not a Mecha10 project: no mecha10.json"]);
}

#[test]
fn bad_usage_exits_with_code_2() {
    let dir = tempfile::tempdir().expect("tmp");
    let out = support::mecha10(dir.path())
        .args(["dev", "--for", "-3"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
    let out = support::mecha10(dir.path())
        .args(["frobnicate"])
        .output()
        .expect("run");
    assert_eq!(out.status.code(), Some(2));
}
