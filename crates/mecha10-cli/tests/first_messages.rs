//! A fresh `mecha10 dev` loses no first message: the static topology says the listener
//! subscribes to `/chatter`, so the speaker's first message waits until the listener is
//! matched. Twenty start-ups, message #1 heard every time.

mod support;

use support::{assert_success, TestProject};

#[test]
fn the_listener_hears_the_speakers_first_message_on_every_start() {
    let project = TestProject::init("robot");
    let mut missed = Vec::new();
    for run in 1..=20 {
        let _ = std::fs::remove_file(project.path("logs/listener.log"));
        let out = project.run(&["dev", "--for", "3"]);
        assert_success(&out, "mecha10 dev --for 3");
        let log = project.log("listener");
        if !log
            .lines()
            .any(|l| l.ends_with("heard: Hello from speaker #1"))
        {
            missed.push((run, log));
        }
    }
    assert!(missed.is_empty(), "message #1 missed in runs: {missed:#?}");
}
