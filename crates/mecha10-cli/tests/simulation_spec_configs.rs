//! The spec's "Using Existing Models" and "Using Existing Environments" blocks, exactly as
//! written, in a new project: they name `simulation/models/model.json` and
//! `simulation/environments/basic_arena/environment.json`, which `mecha10 init` writes, with
//! the same two lines in its `mecha10.json`, as overrides that hold only the names.

mod support;

use serde_json::Value;
use support::{assert_success, text, TestProject};

/// The spec's "Configure model in `mecha10.json`" block, verbatim.
const SPEC_MODEL: &str = r#"{
"simulation": {
"model": "@mecha10/simulation-models/rover",
"model_config": "simulation/models/model.json"
}
}"#;

/// The spec's "Configure in `mecha10.json`" block of "Using Existing Environments", verbatim.
const SPEC_ENVIRONMENT: &str = r#"{
"simulation": {
"environment": "@mecha10/simulation-environments/basic_arena",
"environment_config": "simulation/environments/basic_arena/environment.json"
}
}"#;

/// `project`'s `mecha10.json` with `block`'s `simulation` fields set, as a user pastes them.
fn apply(project: &TestProject, block: &str) {
    let block: Value = serde_json::from_str(block).expect("the spec's block");
    project.edit_project(|p| {
        for (key, value) in block["simulation"].as_object().expect("simulation") {
            p["simulation"][key] = value.clone();
        }
    });
}

/// The simulated run's report, from `mecha10 sim run --headless`.
fn sim_report(project: &TestProject) -> Value {
    let out = project.run(&[
        "sim",
        "run",
        "--headless",
        "--duration",
        "1",
        "--behavior",
        "idle_wander",
    ]);
    assert_success(&out, "mecha10 sim run");
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {}", text(&out)))
}

#[test]
fn the_specs_existing_model_and_environment_blocks_work_in_a_new_project() {
    let project = TestProject::init("robot");
    let distance = |report: Value| report["distance_m"].as_f64().expect("distance_m");
    let before = distance(sim_report(&project));
    apply(&project, SPEC_MODEL);
    apply(&project, SPEC_ENVIRONMENT);
    let out = project.run(&["build"]);
    assert_success(&out, "mecha10 build with the spec's simulation blocks");
    // A new project has these lines already, and the files they name hold only the names:
    // the rover drives as far as before (the wander's turns vary from run to run, its speed
    // does not).
    let after = distance(sim_report(&project));
    assert!((after - before).abs() < 0.01, "{before} m, then {after} m");

    // And they are the files the blocks use: a slower rover in the model file drives less.
    project.write(
        "simulation/models/model.json",
        r#"{ "name": "rover", "locomotion": { "max_linear_speed": 0.05 } }"#,
    );
    let slow = distance(sim_report(&project));
    assert!(slow < 0.06 && before > 0.2, "{before} m, then {slow} m");
}

/// The first ```json block after the line `heading`, under `section`, in `readme`.
fn json_block_after(readme: &str, section: &str, heading: &str) -> Value {
    let (_, rest) = readme
        .split_once(&format!("\n{section}\n"))
        .unwrap_or_else(|| panic!("no {section:?} in the README"));
    let (_, rest) = rest
        .split_once(&format!("\n{heading}\n"))
        .unwrap_or_else(|| panic!("no {heading:?} under {section:?}"));
    let (_, block) = rest.split_once("```json\n").expect("a json block");
    let (block, _) = block.split_once("\n```").expect("the block's end");
    serde_json::from_str(block).expect("the README's block")
}

#[test]
fn the_generated_readme_quotes_the_specs_simulation_blocks() {
    let project = TestProject::init("robot");
    let readme = project.read("README.md");
    for (section, heading, spec) in [
        (
            "#### Using Existing Models",
            "**Configure model in `mecha10.json`:**",
            SPEC_MODEL,
        ),
        (
            "#### Using Existing Environments",
            "**Configure in `mecha10.json`:**",
            SPEC_ENVIRONMENT,
        ),
    ] {
        let spec: Value = serde_json::from_str(spec).expect("the spec's block");
        assert_eq!(
            json_block_after(&readme, section, heading),
            spec,
            "{section}"
        );
    }
    for file in [
        "simulation/models/model.json",
        "simulation/environments/basic_arena/environment.json",
    ] {
        assert!(project.path(file).is_file(), "init writes {file}");
    }
}
