//! The executor against a simulated clock and an in-process bus: a test subscriber on
//! `/motor/cmd_vel` and `/behavior/status`, control commands on `/behavior/control`.

use super::*;
use mecha10_core::messages::Twist;
use mecha10_core::messaging::Bus;
use serde_json::json;

/// The spec's `my_behavior`: move at 0.5 m/s for 2 s, then wait 1 s.
const MY_BEHAVIOR: &str = r#"{
  "$schema": "https://mecha10.dev/schemas/behavior-composition-v1.json",
  "name": "my_behavior",
  "description": "My custom behavior",
  "root": {
    "type": "sequence",
    "children": [
      {
        "type": "node",
        "node": "move",
        "config": {
          "topic": "/motor/cmd_vel",
          "linear": 0.5,
          "angular": 0.0,
          "duration_secs": 2.0
        }
      },
      {
        "type": "node",
        "node": "timer",
        "config": {
          "duration_secs": 1.0
        }
      }
    ]
  }
}"#;

/// A behavior that moves forever at `linear`, `angular`.
fn cruise(name: &str, linear: f64, angular: f64) -> String {
    json!({
        "name": name,
        "root": {"type": "node", "node": "move",
                 "config": {"linear": linear, "angular": angular, "duration_secs": 1000.0}}
    })
    .to_string()
}

const PERIOD: Duration = Duration::from_millis(200);
const WAIT: Duration = Duration::from_secs(5);

struct Harness {
    dir: tempfile::TempDir,
    clock: Clock,
    observer: Context,
    motor: Receiver<Twist>,
    status: Receiver<BehaviorStatus>,
    /// The highest tick a status has reported.
    seen: u64,
    task: tokio::task::JoinHandle<Result<()>>,
}

impl Harness {
    /// Writes `files` into a behaviors directory and starts an executor on `behavior` at
    /// 5 Hz; `edit` adjusts the config, `watch` turns hot reload on.
    async fn start(
        files: &[(&str, &str)],
        behavior: &str,
        watch: bool,
        edit: impl FnOnce(&mut BehaviorExecutorConfig),
    ) -> Harness {
        let dir = tempfile::tempdir().unwrap();
        for (name, text) in files {
            std::fs::write(dir.path().join(format!("{name}.json")), text).unwrap();
        }
        let mut config = BehaviorExecutorConfig::new(behavior);
        config.behaviors_dir = dir.path().to_owned();
        config.tick_rate_hz = Hz::literal(5.0);
        config.log_stats = false;
        edit(&mut config);
        let bus = Bus::in_process();
        let clock = Clock::simulated();
        let observer = Context::builder("observer")
            .bus(bus.clone())
            .build()
            .await
            .unwrap();
        let motor = observer.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
        let status = observer
            .subscribe::<BehaviorStatus>("/behavior/status")
            .await
            .unwrap();
        // The table `run_node` gives the node: its config's `topics`, which are the node's
        // `default_topics` unless `edit` changed them.
        let ctx = Context::builder("behavior-executor")
            .bus(bus)
            .clock(clock.clone())
            .topics(config.topics.clone())
            .build()
            .await
            .unwrap();
        let mut executor = BehaviorExecutor::init(config).await.unwrap();
        if !watch {
            executor.reload_poll = None;
        }
        let task = tokio::spawn(executor.run(ctx));
        Harness {
            dir,
            clock,
            observer,
            motor,
            status,
            seen: 0,
            task,
        }
    }

    async fn next_status(&mut self) -> BehaviorStatus {
        let status = tokio::time::timeout(WAIT, self.status.recv())
            .await
            .expect("a status within 5 s")
            .expect("status topic open")
            .expect("a status message");
        self.seen = self.seen.max(status.tick);
        status
    }

    /// Statuses until one satisfies `want`.
    async fn status_where(&mut self, want: impl Fn(&BehaviorStatus) -> bool) -> BehaviorStatus {
        loop {
            let status = self.next_status().await;
            if want(&status) {
                return status;
            }
        }
    }

    async fn tick_reported(&mut self, tick: u64) -> BehaviorStatus {
        self.status_where(|s| s.tick >= tick).await
    }

    /// Moves the clock one period and waits for the tick it causes.
    async fn step(&mut self) -> BehaviorStatus {
        let expected = self.seen + 1;
        self.clock.advance(PERIOD);
        self.tick_reported(expected).await
    }

    async fn command(&self, command: BehaviorControl) {
        self.observer
            .publish_to("/behavior/control", &command)
            .await
            .unwrap();
    }

    async fn twist(&mut self) -> Twist {
        tokio::time::timeout(WAIT, self.motor.recv())
            .await
            .expect("a command within 5 s")
            .expect("motor topic open")
            .expect("a Twist")
    }

    fn no_more_twists(&mut self) {
        assert_eq!(self.motor.try_recv().map(|t| t.unwrap()), None);
    }

    /// Replaces a behavior file in one step, as editors do, so the executor never reads
    /// it half-written.
    fn write(&self, name: &str, text: &str) {
        let temporary = self.dir.path().join(format!(".{name}.tmp"));
        std::fs::write(&temporary, text).unwrap();
        std::fs::rename(temporary, self.dir.path().join(format!("{name}.json"))).unwrap();
    }
}

fn twist(linear: f64, angular: f64) -> Twist {
    Twist { linear, angular }
}

#[tokio::test]
async fn on_finish_stop_runs_my_behavior_once_and_waits_for_resume() {
    let mut h = Harness::start(&[("my_behavior", MY_BEHAVIOR)], "my_behavior", false, |c| {
        c.on_finish = OnFinish::Stop
    })
    .await;
    let first = h.tick_reported(1).await;
    assert_eq!(
        (first.state, first.status),
        (ExecutorState::Running, Some(NodeStatus::Running))
    );
    let mut last = first;
    while last.state == ExecutorState::Running {
        h.clock.advance(PERIOD);
        last = h.tick_reported(last.tick + 1).await;
    }
    assert_eq!(last.status, Some(NodeStatus::Success));
    assert_eq!(last.behavior, "my_behavior");
    assert_eq!(
        last.completions,
        Completions {
            success: 1,
            failure: 0
        }
    );
    // Move for ticks 1..=10 (t = 0.0 .. 1.8 s), zero at t = 2.0 s, the timer until 3.0 s.
    assert_eq!(last.tick, 16);
    assert_eq!(h.clock.now(), Duration::from_secs(3));
    let tree = last.tree.expect("a snapshot");
    assert_eq!(tree.nodes.len(), 3);
    assert!(tree
        .nodes
        .iter()
        .all(|n| n.status == Some(NodeStatus::Success)));
    for _ in 0..10 {
        assert_eq!(h.twist().await, twist(0.5, 0.0));
    }
    assert_eq!(h.twist().await, twist(0.0, 0.0));
    h.no_more_twists();
    // Finished: the executor idles, and time passing ticks nothing. A command it answers
    // (a load that fails, leaving everything else as it is) says which tick it is at,
    // without sleeping to see whether a tick comes.
    h.clock.advance(Duration::from_secs(2));
    h.command(BehaviorControl::Load {
        behavior: "missing".into(),
    })
    .await;
    let idle = h.status_where(|s| s.error.is_some()).await;
    assert_eq!(
        (idle.tick, idle.state),
        (16, ExecutorState::Finished),
        "ticked after finishing"
    );
    assert!(!h.task.is_finished());
    // `resume` starts the finished tree over.
    h.command(BehaviorControl::Resume).await;
    let resumed = h.tick_reported(17).await;
    assert_eq!(resumed.state, ExecutorState::Running);
    assert_eq!(h.twist().await, twist(0.5, 0.0));
    h.task.abort();
}

/// Steps the clock until a status reports tick `tick`, returning every status on the way.
async fn run_to(h: &mut Harness, tick: u64) -> Vec<BehaviorStatus> {
    let mut seen = vec![h.tick_reported(1).await];
    while h.seen < tick {
        seen.push(h.step().await);
    }
    seen
}

#[tokio::test]
async fn a_finished_root_restarts_on_the_next_tick_by_default() {
    let mut h = Harness::start(
        &[("my_behavior", MY_BEHAVIOR)],
        "my_behavior",
        false,
        |_| {},
    )
    .await;
    let seen = run_to(&mut h, 33).await;
    let at = |tick: u64| seen.iter().find(|s| s.tick == tick).expect("reported");
    // Tick 16 (t = 3.0 s) ends the first run; the executor keeps running and tick 17 is
    // the second run's first move.
    let end = at(16);
    assert_eq!(
        (end.state, end.status, end.completions.success),
        (ExecutorState::Running, Some(NodeStatus::Success), 1)
    );
    assert_eq!(at(15).completions, Completions::default());
    let again = at(17);
    assert_eq!(
        (again.state, again.status),
        (ExecutorState::Running, Some(NodeStatus::Running))
    );
    assert_eq!(at(32).completions.success, 2);
    assert_eq!(
        at(33).completions,
        Completions {
            success: 2,
            failure: 0
        }
    );
    assert!(seen.iter().all(|s| s.state == ExecutorState::Running));
    // Each run: ten moves and the stop at its end.
    let mut twists = Vec::new();
    for _ in 0..(2 * 11 + 1) {
        twists.push(h.twist().await);
    }
    let run: Vec<Twist> = (0..10)
        .map(|_| twist(0.5, 0.0))
        .chain([twist(0.0, 0.0)])
        .collect();
    assert_eq!(twists[..11], run[..]);
    assert_eq!(twists[11..22], run[..]);
    assert_eq!(twists[22], twist(0.5, 0.0), "the third run has begun");
    h.task.abort();
}

#[tokio::test]
async fn failures_are_counted_apart_and_restart_too() {
    let fails = json!({
        "name": "fails",
        "root": {"type": "inverter",
                 "child": {"type": "node", "node": "timer", "config": {"duration_secs": 0.2}}}
    })
    .to_string();
    let mut h = Harness::start(&[("fails", &fails)], "fails", false, |_| {}).await;
    let seen = run_to(&mut h, 6).await;
    let statuses: Vec<_> = seen.iter().map(|s| s.status).collect();
    use NodeStatus::{Failure, Running};
    assert_eq!(
        statuses,
        [
            Some(Running),
            Some(Failure),
            Some(Running),
            Some(Failure),
            Some(Running),
            Some(Failure)
        ]
    );
    assert_eq!(
        seen[5].completions,
        Completions {
            success: 0,
            failure: 3
        }
    );
    assert_eq!(seen[5].state, ExecutorState::Running);
    h.task.abort();
}

#[tokio::test]
async fn max_ticks_ends_a_restarting_tree() {
    let mut h = Harness::start(&[("my_behavior", MY_BEHAVIOR)], "my_behavior", false, |c| {
        c.max_ticks = Some(20)
    })
    .await;
    let seen = run_to(&mut h, 20).await;
    let last = seen.last().expect("statuses");
    assert_eq!((last.tick, last.state), (20, ExecutorState::Finished));
    assert_eq!(last.completions.success, 1);
    tokio::time::timeout(WAIT, &mut h.task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
}

#[test]
fn on_finish_reads_restart_or_stop_and_rejects_anything_else() {
    let read = |v: serde_json::Value| serde_json::from_value::<BehaviorExecutorConfig>(v);
    let stop = read(json!({"behavior_name": "x", "on_finish": "stop"})).unwrap();
    assert_eq!(stop.on_finish, OnFinish::Stop);
    let text = r#"{"behavior_name": "x", "on_finish": "loop"}"#;
    let doc = mecha10_jsonc::Document::parse("executor.json", text).unwrap();
    let err = doc
        .deserialize_at::<BehaviorExecutorConfig>(&mecha10_jsonc::JsonPath::root())
        .unwrap_err();
    let headline = err.to_string();
    assert_eq!(
        headline,
        "executor.json:1:37: on_finish: unknown variant `loop`"
    );
    let rendered = format!("{err:#}");
    assert!(
        rendered.contains("restart") && rendered.contains("stop"),
        "{rendered}"
    );
}

#[tokio::test]
async fn max_ticks_stops_after_exactly_that_many_ticks_commanding_zero() {
    let mut h = Harness::start(&[("my_behavior", MY_BEHAVIOR)], "my_behavior", false, |c| {
        c.max_ticks = Some(3)
    })
    .await;
    h.tick_reported(1).await;
    h.step().await;
    let last = h.step().await;
    assert_eq!((last.tick, last.state), (3, ExecutorState::Finished));
    assert_eq!(last.status, None, "halted");
    tokio::time::timeout(WAIT, &mut h.task)
        .await
        .unwrap()
        .unwrap()
        .unwrap();
    for _ in 0..3 {
        assert_eq!(h.twist().await, twist(0.5, 0.0));
    }
    assert_eq!(
        h.twist().await,
        twist(0.0, 0.0),
        "the halted move commands zero"
    );
    h.no_more_twists();
}

#[tokio::test]
async fn reload_swaps_in_the_edited_tree_at_a_tick_boundary() {
    let mut h = Harness::start(
        &[("cruise", &cruise("cruise", 0.5, 0.0))],
        "cruise",
        false,
        |_| {},
    )
    .await;
    h.tick_reported(1).await;
    h.step().await;
    h.write("cruise", &cruise("cruise", 0.2, 0.1));
    h.command(BehaviorControl::Reload).await;
    let reloaded = h.status_where(|s| s.status.is_none()).await;
    assert_eq!((reloaded.tick, reloaded.error.as_deref()), (2, None));
    h.clock.advance(PERIOD);
    h.tick_reported(3).await;
    let seen = [
        h.twist().await,
        h.twist().await,
        h.twist().await,
        h.twist().await,
    ];
    assert_eq!(
        seen,
        [
            twist(0.5, 0.0),
            twist(0.5, 0.0),
            twist(0.0, 0.0),
            twist(0.2, 0.1)
        ],
        "old tree, halted old tree, new tree"
    );
    h.task.abort();
}

#[tokio::test]
async fn an_invalid_edit_keeps_the_old_tree_running_and_reports_the_error() {
    let mut h = Harness::start(
        &[("cruise", &cruise("cruise", 0.5, 0.0))],
        "cruise",
        true,
        |_| {},
    )
    .await;
    h.tick_reported(1).await;
    h.write(
        "cruise",
        "{\n  \"name\": \"cruise\",\n  \"root\": {\"type\": \"node\", \"node\": \"mvoe\"}\n}\n",
    );
    let broken = h.status_where(|s| s.error.is_some()).await;
    let error = broken.error.unwrap();
    assert!(error.contains("cruise.json:3:"), "{error}");
    assert!(error.contains("root.node"), "{error}");
    assert!(error.contains("did you mean `move`"), "{error}");
    assert_eq!(broken.state, ExecutorState::Running);
    assert_eq!(broken.behavior, "cruise");
    h.clock.advance(PERIOD);
    let after = h.tick_reported(2).await;
    assert_eq!(after.status, Some(NodeStatus::Running));
    assert_eq!([h.twist().await, h.twist().await], [twist(0.5, 0.0); 2]);
    // Fixing the file brings the new tree in and clears the error.
    h.write("cruise", &cruise("cruise", 0.3, 0.0));
    let fixed = h
        .status_where(|s| s.error.is_none() && s.status.is_none())
        .await;
    assert_eq!(fixed.state, ExecutorState::Running);
    assert_eq!(h.twist().await, twist(0.0, 0.0));
    h.clock.advance(PERIOD);
    h.tick_reported(3).await;
    assert_eq!(h.twist().await, twist(0.3, 0.0));
    h.task.abort();
}

#[tokio::test]
async fn disable_halts_to_zero_and_enable_starts_again() {
    let mut h = Harness::start(
        &[("cruise", &cruise("cruise", 0.5, 0.0))],
        "cruise",
        false,
        |_| {},
    )
    .await;
    h.tick_reported(1).await;
    h.command(BehaviorControl::Disable).await;
    let disabled = h.status_where(|s| s.state == ExecutorState::Disabled).await;
    assert_eq!((disabled.tick, disabled.status), (1, None));
    assert_eq!(
        [h.twist().await, h.twist().await],
        [twist(0.5, 0.0), twist(0.0, 0.0)]
    );
    h.clock.advance(Duration::from_secs(1));
    tokio::time::sleep(Duration::from_millis(50)).await;
    h.no_more_twists();
    // `resume` does not undo `disable`.
    h.command(BehaviorControl::Resume).await;
    assert_eq!(h.next_status().await.state, ExecutorState::Disabled);
    h.command(BehaviorControl::Enable).await;
    let enabled = h.tick_reported(2).await;
    assert_eq!(enabled.state, ExecutorState::Running);
    assert_eq!(h.twist().await, twist(0.5, 0.0));
    // Interrupt pauses the same way; resume continues.
    h.command(BehaviorControl::Interrupt).await;
    h.status_where(|s| s.state == ExecutorState::Interrupted)
        .await;
    assert_eq!(h.twist().await, twist(0.0, 0.0));
    h.command(BehaviorControl::Resume).await;
    assert_eq!(h.tick_reported(3).await.state, ExecutorState::Running);
    assert_eq!(h.twist().await, twist(0.5, 0.0));
    h.task.abort();
}

#[tokio::test]
async fn load_switches_to_another_behavior_by_name() {
    let files = [
        ("cruise", cruise("cruise", 0.5, 0.0)),
        ("spin", cruise("spin", 0.0, 1.0)),
    ];
    let files: Vec<(&str, &str)> = files.iter().map(|(n, t)| (*n, t.as_str())).collect();
    let mut h = Harness::start(&files, "cruise", false, |_| {}).await;
    h.tick_reported(1).await;
    h.command(BehaviorControl::Load {
        behavior: "spni".into(),
    })
    .await;
    let missing = h.status_where(|s| s.error.is_some()).await;
    assert_eq!(missing.behavior, "cruise");
    assert!(missing.error.unwrap().contains("did you mean `spin`"));
    h.command(BehaviorControl::Load {
        behavior: "spin".into(),
    })
    .await;
    let switched = h.status_where(|s| s.behavior == "spin").await;
    assert_eq!(
        (switched.error, switched.state),
        (None, ExecutorState::Running)
    );
    h.clock.advance(PERIOD);
    h.tick_reported(2).await;
    let seen = [h.twist().await, h.twist().await, h.twist().await];
    assert_eq!(seen, [twist(0.5, 0.0), twist(0.0, 0.0), twist(0.0, 1.0)]);
    h.task.abort();
}

#[tokio::test]
async fn status_is_batched_above_ten_hertz() {
    let mut h = Harness::start(
        &[("cruise", &cruise("cruise", 0.5, 0.0))],
        "cruise",
        false,
        |c| c.tick_rate_hz = Hz::literal(40.0),
    )
    .await;
    assert_eq!(h.next_status().await.tick, 0);
    h.twist().await;
    for _ in 0..8 {
        h.clock.advance(Duration::from_millis(25));
        h.twist().await;
    }
    let ticks: Vec<u64> = [h.next_status().await, h.next_status().await]
        .iter()
        .map(|s| s.tick)
        .collect();
    assert_eq!(ticks, [4, 8], "one status every 4 ticks at 40 Hz");
    assert!(h.status.try_recv().is_none());
    h.task.abort();
}

#[test]
fn config_defaults_follow_the_spec_and_behavior_name_is_required() {
    let config: BehaviorExecutorConfig =
        serde_json::from_value(json!({"behavior_name": "idle_wander"})).unwrap();
    assert_eq!(config.behaviors_dir, PathBuf::from("behaviors"));
    assert_eq!(
        (
            config.tick_rate_hz.get(),
            config.max_ticks,
            config.on_finish,
            config.log_stats
        ),
        (10.0, None, OnFinish::Restart, true)
    );
    assert_eq!(
        serde_json::to_value(&config.topics).unwrap(),
        json!({"publishes": [{"status": "/behavior/status"}], "subscribes": [{"control": "/behavior/control"}]})
    );
    let missing = serde_json::from_value::<BehaviorExecutorConfig>(json!({"tick_rate_hz": 5.0}))
        .unwrap_err()
        .to_string();
    assert!(
        missing.contains("missing field `behavior_name`"),
        "{missing}"
    );
    let unknown = serde_json::from_value::<BehaviorExecutorConfig>(
        json!({"behavior_name": "x", "tick_hz": 5.0}),
    )
    .unwrap_err()
    .to_string();
    assert!(unknown.contains("unknown field `tick_hz`"), "{unknown}");
}

#[tokio::test]
async fn a_bad_behavior_at_start_is_a_config_error_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.json"),
        "{\n  \"name\": \"bad\",\n  \"root\": {\"type\": \"selectr\", \"children\": []}\n}\n",
    )
    .unwrap();
    let mut config = BehaviorExecutorConfig::new("bad");
    config.behaviors_dir = dir.path().to_owned();
    let err = BehaviorExecutor::init(config).await.unwrap_err();
    let Some(mecha10_core::Error::Config(located)) = err.downcast_ref::<mecha10_core::Error>()
    else {
        panic!("not a config error: {err:#}");
    };
    let rendered = located.render();
    assert!(rendered.contains("bad.json:3:"), "{rendered}");
    assert!(rendered.contains("root.type"), "{rendered}");

    let mut config = BehaviorExecutorConfig::new("");
    config.behaviors_dir = dir.path().to_owned();
    let err = BehaviorExecutor::init(config).await.unwrap_err();
    assert!(
        matches!(
            err.downcast_ref::<mecha10_core::Error>(),
            Some(mecha10_core::Error::InvalidField { field, .. }) if field == "behavior_name"
        ),
        "{err:#}"
    );
}

#[test]
fn out_of_range_tick_rates_are_located_errors() {
    for rate in ["0", "-5", "1e300", "1e-300", "\"fast\""] {
        let text = format!(r#"{{"behavior_name": "x", "tick_rate_hz": {rate}}}"#);
        let doc = mecha10_jsonc::Document::parse("executor.json", text).unwrap();
        let err = doc
            .deserialize_at::<BehaviorExecutorConfig>(&mecha10_jsonc::JsonPath::root())
            .unwrap_err()
            .to_string();
        assert!(
            err.starts_with("executor.json:1:40: tick_rate_hz: expected"),
            "{err}"
        );
    }
}

#[test]
fn default_config_file_is_the_spec_example() {
    let expected = |rate: f64, stats: bool| {
        json!({
            "behavior_name": "idle_wander",
            "behaviors_dir": "behaviors",
            "tick_rate_hz": rate,
            "max_ticks": null,
            "on_finish": "restart",
            "log_stats": stats,
            "topics": {
                "publishes": [{ "status": "/behavior/status" }],
                "subscribes": [{ "control": "/behavior/control" }]
            }
        })
    };
    assert_eq!(
        default_config_file(),
        json!({"dev": expected(5.0, true), "production": expected(20.0, false)})
    );
    let template: serde_json::Value = serde_json::from_str(include_str!(
        "../../../../templates/project/configs/nodes/@mecha10/behavior-executor/config.json"
    ))
    .unwrap();
    assert_eq!(
        template,
        default_config_file(),
        "the template's config is the default"
    );
}

/// The executor's config as a file gives it, with `topics` remapping `cmd_vel`.
fn remapping_config(dir: &Path) -> serde_json::Value {
    json!({
        "behavior_name": "my_behavior",
        "behaviors_dir": dir,
        "tick_rate_hz": 5.0,
        "max_ticks": 1,
        "log_stats": false,
        "topics": {
            "publishes": [{ "status": "/behavior/status" }, { "cmd_vel": "/robot2/cmd_vel" }],
            "subscribes": [{ "control": "/behavior/control" }]
        }
    })
}

#[tokio::test]
async fn a_cmd_vel_entry_in_the_executors_topics_moves_the_behaviors_commands() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("my_behavior.json"), MY_BEHAVIOR).unwrap();
    let bus = Bus::in_process();
    let observer = Context::builder("observer")
        .bus(bus.clone())
        .build()
        .await
        .unwrap();
    let mut moved = observer
        .subscribe::<Twist>("/robot2/cmd_vel")
        .await
        .unwrap();
    let mut default = observer.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
    let (_stop, shutdown) = tokio::sync::watch::channel(false);
    let launch = mecha10_core::NodeLaunch {
        config: remapping_config(dir.path()),
        config_source: None,
        bus,
        clock: Clock::simulated(),
        shutdown,
        traffic: Default::default(),
    };
    // One tick at time 0 (`move` commands 0.5 m/s), then `max_ticks` halts it to zero.
    tokio::time::timeout(WAIT, mecha10_core::run_node::<BehaviorExecutor>(launch))
        .await
        .expect("the executor ends after max_ticks")
        .unwrap();
    let mut commands = Vec::new();
    while let Some(twist) = moved.try_recv() {
        commands.push(twist.unwrap());
    }
    assert_eq!(commands, [twist(0.5, 0.0), twist(0.0, 0.0)]);
    assert!(default.try_recv().is_none(), "nothing on /motor/cmd_vel");
}
