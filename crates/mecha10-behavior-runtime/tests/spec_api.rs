//! The spec's "Creating Custom Executors" code, as the README writes it, must compile
//! against this crate and run. Only what the README leaves to the reader is added here:
//! `MyCustomActionNode`, the executor's config struct, and the test itself.

#[rustfmt::skip]
mod custom_behaviors {
    // nodes/custom-behaviors/src/lib.rs, as in the spec:
    use mecha10_behavior_runtime::{BoxedBehavior, NodeRegistry};
    use serde_json::Value;
    pub fn register_custom_behaviors(registry: &mut NodeRegistry) {
        registry.register("my_custom_action", |config: Value| -> anyhow::Result<BoxedBehavior> {
            Ok(Box::new(MyCustomActionNode::from_json(config)?))
        });
    }

    // What the reader writes: an action that succeeds after `ticks` ticks.
    use async_trait::async_trait;
    use mecha10_behavior_runtime::{BehaviorNode, NodeStatus};
    use mecha10_core::Context;

    #[derive(Debug, serde::Deserialize)]
    struct MyCustomActionConfig {
        ticks: u32,
    }

    pub struct MyCustomActionNode {
        ticks: u32,
        done: u32,
    }

    impl MyCustomActionNode {
        pub fn from_json(config: Value) -> anyhow::Result<Self> {
            let config: MyCustomActionConfig = serde_json::from_value(config)?;
            Ok(Self { ticks: config.ticks, done: 0 })
        }
    }

    #[async_trait]
    impl BehaviorNode for MyCustomActionNode {
        async fn tick(&mut self, ctx: &Context) -> anyhow::Result<NodeStatus> {
            self.done += 1;
            ctx.publish_to("/custom/progress", &self.done).await?;
            Ok(if self.done >= self.ticks { NodeStatus::Success } else { NodeStatus::Running })
        }

        fn reset(&mut self) {
            self.done = 0;
        }
    }
}

#[rustfmt::skip]
mod my_behavior_executor {
    // nodes/my-behavior-executor/src/lib.rs, as in the spec:
    use mecha10_core::prelude::*;
    use mecha10_behavior_runtime::{BehaviorLoader, BoxedBehavior, NodeRegistry};
    #[derive(Debug, Node)]
    #[node(name = "my-behavior-executor")]
    pub struct MyBehaviorExecutorNode {
    behavior: BoxedBehavior,
    tick_rate_hz: f32,
    }
    #[async_trait]
    impl NodeImpl for MyBehaviorExecutorNode {
    type Config = MyBehaviorExecutorConfig;
    async fn init(config: Self::Config) -> Result<Self> {
    let mut registry = NodeRegistry::new();
    // Register built-in actions
    mecha10_behavior_runtime::register_builtin_actions(&mut registry);
    // Register YOUR custom nodes
    custom_behaviors::register_custom_behaviors(&mut registry);
    let behavior_path = PathBuf::from(&config.behaviors_dir)
    .join(format!("{}.json", config.behavior_name));
    let loader = BehaviorLoader::new(registry);
    let behavior = loader.load_from_file(&behavior_path)?;
    Ok(Self { behavior, tick_rate_hz: config.tick_rate_hz })
    }
    async fn run(mut self, ctx: Context) -> Result<()> {
    let mut interval = tokio::time::interval(
    tokio::time::Duration::from_secs_f32(1.0 / self.tick_rate_hz)
    );
    loop {
    interval.tick().await;
    let status = self.behavior.tick(&ctx).await?;
    match status {
    NodeStatus::Success | NodeStatus::Failure => break,
    NodeStatus::Running => continue,
    }
    }
    Ok(())
    }
    }

    // What the reader writes: the executor's config, and the crate path the spec's
    // workspace gives the custom-behaviors library.
    use super::custom_behaviors;

    #[derive(Debug, Clone, Serialize, Deserialize)]
    pub struct MyBehaviorExecutorConfig {
        pub behavior_name: String,
        pub behaviors_dir: String,
        pub tick_rate_hz: f32,
    }
}

use mecha10_core::prelude::*;
use my_behavior_executor::{MyBehaviorExecutorConfig, MyBehaviorExecutorNode};

#[tokio::test]
async fn the_spec_custom_executor_runs_a_tree_with_a_custom_action_to_success() {
    let dir = std::env::temp_dir().join(format!("mecha10-spec-api-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let tree = serde_json::json!({
        "name": "custom",
        "root": {"type": "sequence", "children": [
            {"type": "node", "node": "my_custom_action", "config": {"ticks": 3}},
            {"type": "node", "node": "stop"}
        ]}
    });
    std::fs::write(dir.join("custom.json"), tree.to_string()).unwrap();
    let config = MyBehaviorExecutorConfig {
        behavior_name: "custom".into(),
        behaviors_dir: dir.display().to_string(),
        tick_rate_hz: 200.0,
    };
    let node = MyBehaviorExecutorNode::init(config).await.unwrap();
    assert_eq!(
        <MyBehaviorExecutorNode as Node>::NAME,
        "my-behavior-executor"
    );
    assert!(
        format!("{node:?}").contains("BehaviorNode"),
        "BoxedBehavior is Debug"
    );

    let bus = mecha10_core::messaging::Bus::in_process();
    let ctx = Context::builder("my-behavior-executor")
        .bus(bus.clone())
        .build()
        .await
        .unwrap();
    let observer = Context::builder("observer").bus(bus).build().await.unwrap();
    let mut progress = observer.subscribe::<u32>("/custom/progress").await.unwrap();
    let mut motor = observer.subscribe::<Twist>("/motor/cmd_vel").await.unwrap();
    tokio::time::timeout(Duration::from_secs(10), node.run(ctx))
        .await
        .unwrap()
        .unwrap();
    let mut seen = Vec::new();
    while let Some(n) = progress.try_recv() {
        seen.push(n.unwrap());
    }
    assert_eq!(seen, [1, 2, 3]);
    assert_eq!(
        motor.try_recv().unwrap().unwrap(),
        Twist::ZERO,
        "then `stop` commanded zero"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[tokio::test]
async fn loader_errors_convert_with_question_mark_in_node_code() {
    let config = MyBehaviorExecutorConfig {
        behavior_name: "does_not_exist".into(),
        behaviors_dir: "/nonexistent".into(),
        tick_rate_hz: 5.0,
    };
    let error = MyBehaviorExecutorNode::init(config)
        .await
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with("/nonexistent/does_not_exist.json: cannot read the file"),
        "{error}"
    );
}
