//! The spec's own behaviors, run against a test subscriber on `/motor/cmd_vel` with a
//! simulated clock: what they command, in order, and how they end.

use std::path::{Path, PathBuf};
use std::time::Duration;

use mecha10_behavior_runtime::{
    register_builtin_actions, BehaviorLoader, BehaviorTree, NodeRegistry, NodeStatus,
};
use mecha10_core::messages::Twist;
use mecha10_core::{Clock, Context, Receiver};
use serde_json::json;

fn behaviors() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/behaviors")
}

fn load(name: &str) -> BehaviorTree {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let path = behaviors().join(format!("{name}.json"));
    BehaviorLoader::new(registry)
        .load_tree_from_file(&path)
        .unwrap_or_else(|e| panic!("{e}"))
}

struct Robot {
    clock: Clock,
    ctx: Context,
    motor: Receiver<Twist>,
}

impl Robot {
    async fn new() -> Robot {
        let clock = Clock::simulated();
        let bus = mecha10_core::messaging::Bus::in_process();
        let ctx = Context::builder("behavior-executor")
            .bus(bus.clone())
            .clock(clock.clone())
            .build()
            .await
            .unwrap();
        // The observer is another node on the same bus.
        let observer = Context::builder("observer").bus(bus).build().await.unwrap();
        let motor = observer.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
        Robot { clock, ctx, motor }
    }

    fn commands(&mut self) -> Vec<(f64, f64)> {
        let mut out = Vec::new();
        while let Some(twist) = self.motor.try_recv() {
            let twist = twist.unwrap();
            out.push((twist.linear, twist.angular));
        }
        out
    }

    async fn obstacle(&self, distance: f64) {
        self.ctx
            .publish_to("/sensors/obstacle", &json!({ "distance": distance }))
            .await
            .unwrap();
    }
}

#[tokio::test]
async fn my_behavior_moves_for_two_seconds_then_waits_one_and_succeeds() {
    let mut robot = Robot::new().await;
    let mut tree = load("my_behavior");
    // The executor's 5 Hz: a tick every 200 ms.
    let mut statuses = Vec::new();
    loop {
        let status = tree.tick(&robot.ctx).await.unwrap();
        statuses.push((robot.clock.now().as_millis(), status));
        if status.is_done() {
            break;
        }
        robot.clock.advance(Duration::from_millis(200));
    }
    assert_eq!(statuses.last(), Some(&(3000, NodeStatus::Success)));
    assert_eq!(statuses.len(), 16, "ticks at 0, 200, ..., 3000 ms");
    let mut expected = vec![(0.5, 0.0); 10];
    expected.push((0.0, 0.0));
    assert_eq!(
        robot.commands(),
        expected,
        "0.5 m/s for 2 s, then zero; nothing while the timer runs"
    );
}

#[tokio::test]
async fn explore_backs_up_while_an_obstacle_is_near_and_wanders_when_clear() {
    let mut robot = Robot::new().await;
    let mut tree = load("explore");
    let tick = Duration::from_millis(100);

    // No obstacle message yet: the sensor check fails, wander drives.
    assert_eq!(tree.tick(&robot.ctx).await.unwrap(), NodeStatus::Running);
    let wandering = robot.commands();
    assert_eq!(wandering.len(), 1);
    assert_eq!(wandering[0].0, 0.3);
    assert!(wandering[0].1.abs() <= 0.5);

    // An obstacle at 0.3 m (< 0.5): the back-up move takes over at once.
    robot.obstacle(0.3).await;
    for _ in 0..5 {
        robot.clock.advance(tick);
        assert_eq!(tree.tick(&robot.ctx).await.unwrap(), NodeStatus::Running);
    }
    assert_eq!(robot.commands(), vec![(-0.3, 0.8); 5]);
    let snapshot = tree.snapshot();
    let status_of = |path: &str| {
        snapshot
            .nodes
            .iter()
            .find(|n| n.path == path)
            .and_then(|n| n.status)
    };
    assert_eq!(
        status_of("root.children[0].children[1]"),
        Some(NodeStatus::Running)
    );
    assert_eq!(status_of("root.children[1]"), None, "wander was halted");

    // Cleared: the back-up finishes its 2 s, then the robot wanders again.
    robot.obstacle(2.0).await;
    let mut commands = Vec::new();
    for _ in 0..20 {
        robot.clock.advance(tick);
        tree.tick(&robot.ctx).await.unwrap();
        commands.extend(robot.commands());
    }
    let backing = commands.iter().take_while(|c| **c == (-0.3, 0.8)).count();
    assert_eq!(
        backing, 15,
        "the move runs 2 s in all: 20 ticks of 100 ms, 5 of them above"
    );
    assert_eq!(
        commands[backing],
        (0.0, 0.0),
        "the finished move commands zero"
    );
    assert!(
        commands[backing + 1..].iter().all(|c| c.0 == 0.3),
        "{commands:?}"
    );
}

#[tokio::test]
async fn idle_wander_wanders_forever() {
    let mut robot = Robot::new().await;
    let mut tree = load("idle_wander");
    for _ in 0..30 {
        assert_eq!(tree.tick(&robot.ctx).await.unwrap(), NodeStatus::Running);
        robot.clock.advance(Duration::from_millis(500));
    }
    let commands = robot.commands();
    assert_eq!(commands.len(), 30);
    assert!(commands.iter().all(|(l, a)| *l == 0.3 && a.abs() <= 0.5));
}

#[tokio::test]
async fn a_subtree_runs_inline_and_shows_in_the_snapshot_and_outline() {
    let mut robot = Robot::new().await;
    let mut tree = load("patrol");
    assert_eq!(tree.tick(&robot.ctx).await.unwrap(), NodeStatus::Running);
    assert_eq!(robot.commands(), [(0.4, 0.0)], "no obstacle: patrolling");
    robot.obstacle(0.2).await;
    robot.clock.advance(Duration::from_millis(100));
    tree.tick(&robot.ctx).await.unwrap();
    assert_eq!(
        robot.commands(),
        [(-0.3, 0.8)],
        "the avoid subtree took over"
    );
    let snapshot = tree.snapshot();
    let check = snapshot
        .nodes
        .iter()
        .find(|n| n.name == "obstacle near")
        .unwrap();
    assert_eq!(check.path, "root.children[0]/root.children[0]");
    assert_eq!(check.status, Some(NodeStatus::Success));
    let outline = tree.outline();
    assert!(
        outline.starts_with("patrol — Avoid obstacles first"),
        "{outline}"
    );
    assert!(
        outline.contains("├─ subtree avoid  \"avoid obstacles\"\n"),
        "{outline}"
    );
    assert!(outline.contains("│  └─ sequence\n"), "{outline}");
    assert!(outline.contains("parallel (require_n 1)"), "{outline}");
}

#[test]
fn explore_shows_as_the_guide_prints_it() {
    let outline = load("explore").outline();
    let expected = r#"explore
└─ selector
   ├─ sequence
   │  ├─ sensor_check {"field":"distance","operator":"less_than","threshold":0.5,"topic":"/sensors/obstacle"}
   │  └─ move {"angular":0.8,"duration_secs":2.0,"linear":-0.3,"topic":"/motor/cmd_vel"}
   └─ wander {"angular_speed":0.5,"change_interval_secs":3.0,"linear_speed":0.3,"topic":"/motor/cmd_vel"}
"#;
    assert_eq!(outline, expected);
}

#[test]
fn behaviors_load_by_name_and_a_wrong_name_says_which_exist() {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let loader = BehaviorLoader::new(registry).behaviors_dir(behaviors());
    assert_eq!(
        loader.load_tree_by_name("explore").unwrap().name(),
        "explore"
    );
    assert_eq!(
        loader.behavior_names(),
        ["avoid", "explore", "idle_wander", "my_behavior", "patrol"]
    );
    let error = loader
        .load_tree_by_name("idle_wandr")
        .unwrap_err()
        .to_string();
    let dir = behaviors().display().to_string();
    assert_eq!(
        error.replace(&dir, "behaviors"),
        "behaviors/idle_wandr.json: no behavior `idle_wandr` in behaviors; did you mean `idle_wander`?\n  \
         = hint: behaviors there: avoid, explore, idle_wander, my_behavior, patrol"
    );
}

#[test]
fn validate_checks_every_behavior_of_the_directory_by_default() {
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let loader = BehaviorLoader::new(registry).behaviors_dir(behaviors());
    let report = mecha10_behavior_runtime::validate_behaviors(&loader, &[]);
    assert!(report.is_ok(), "{}", report.render());
    assert_eq!(report.files.len(), 5);
    assert!(report.render().ends_with("5 behavior files valid\n"));

    let malformed =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed/many_errors_at_once.json");
    let malformed = malformed.display().to_string();
    let report =
        mecha10_behavior_runtime::validate_behaviors(&loader, &["explore", &malformed, "nope"]);
    assert!(!report.is_ok());
    let counts: Vec<usize> = report.files.iter().map(|f| f.errors.len()).collect();
    assert_eq!(counts, [0, 4, 1]);
    assert!(
        report
            .render()
            .ends_with("5 errors in 2 of 3 behavior files\n"),
        "{}",
        report.render()
    );

    // Entries named like behaviors that are not files are mistakes, not skipped.
    let odd = tempfile::tempdir().unwrap();
    std::fs::write(odd.path().join("fine.json"), r#"{"name": "fine", "root": {"type": "node", "node": "timer", "config": {"duration_secs": 1}}}"#).unwrap();
    std::fs::create_dir(odd.path().join("x.json")).unwrap();
    #[cfg(unix)]
    std::os::unix::fs::symlink("y.json", odd.path().join("y.json")).unwrap();
    let mut registry = NodeRegistry::new();
    register_builtin_actions(&mut registry);
    let odd_loader = BehaviorLoader::new(registry).behaviors_dir(odd.path());
    let report = mecha10_behavior_runtime::validate_behaviors(&odd_loader, &[]);
    let rendered = report.render();
    assert!(!report.is_ok(), "{rendered}");
    assert!(rendered.contains("x.json: is a directory"), "{rendered}");
    #[cfg(unix)]
    assert!(rendered.contains("y.json: cannot be read"), "{rendered}");

    let outline = mecha10_behavior_runtime::show_behavior(&loader, "my_behavior").unwrap();
    assert!(
        outline.starts_with("my_behavior — My custom behavior\n└─ sequence\n   ├─ move "),
        "{outline}"
    );
}
