//! [`NodeImpl`], the trait every node implements, and how a node is started.

use std::future::Future;
use std::pin::Pin;

use async_trait::async_trait;
use serde::de::DeserializeOwned;
use tokio::sync::watch;

use crate::clock::Clock;
use crate::context::Context;
use crate::error::Result;
use crate::topics::TopicsConfig;
use mecha10_messaging::Bus;

/// A node: built from its config by [`init`](NodeImpl::init), then alive in
/// [`run`](NodeImpl::run) until it returns or is stopped.
///
/// ```
/// use mecha10_core::prelude::*;
///
/// #[derive(Debug, Clone, Serialize, Deserialize)]
/// pub struct CounterConfig {
///     pub rate_hz: f32,
///     pub topics: TopicsConfig,
/// }
///
/// #[derive(Debug, Node)]
/// #[node(name = "counter")]
/// pub struct Counter {
///     config: CounterConfig,
/// }
///
/// #[async_trait]
/// impl NodeImpl for Counter {
///     type Config = CounterConfig;
///
///     async fn init(config: Self::Config) -> Result<Self> {
///         Ok(Self { config })
///     }
///
///     async fn run(self, ctx: Context) -> Result<()> {
///         for n in 0..3 {
///             ctx.publish("output", json!({ "n": n })).await?;
///         }
///         Ok(())
///     }
/// }
/// assert_eq!(<Counter as Node>::NAME, "counter");
/// ```
#[diagnostic::on_unimplemented(
    message = "`{Self}` is not a node: it has no `impl NodeImpl for {Self}`",
    label = "`#[derive(Node)]` names this type, but nothing says how it runs",
    note = "a node is `#[derive(Node)]` and an `impl NodeImpl` with its `Config`, `init` and `run`; see the docs of `mecha10_core::NodeImpl`"
)]
#[async_trait]
pub trait NodeImpl: Sized + Send + 'static {
    /// The node's configuration: the active environment's section of its config file.
    type Config: DeserializeOwned + Send + 'static;

    /// Builds the node from its configuration.
    async fn init(config: Self::Config) -> Result<Self>;

    /// The node's life. Returning ends the node; an error ends it as a failure (and the
    /// supervisor restarts it).
    async fn run(self, ctx: Context) -> Result<()>;

    /// The topic table the node's [`Context`] gets when its config has no `topics` field
    /// (or there is no config at all). Nodes with documented default topics return them here.
    /// A config's `topics` is laid over this table ([`TopicsConfig::with_defaults`]): a name
    /// the file leaves out keeps its default topic.
    fn default_topics() -> TopicsConfig {
        TopicsConfig::default()
    }
}

/// A node's identity, implemented by `#[derive(Node)]` from `#[node(name = "...")]`.
pub trait Node {
    /// The node's name: what `mecha10.json` and the log files call it.
    const NAME: &'static str;
}

/// What starting one node needs, handed to it by whoever runs it (the node process, the
/// standalone robot binary, a test).
#[derive(Debug, Clone)]
pub struct NodeLaunch {
    /// The node's config as JSON (the active environment's section), `Null` for none.
    pub config: serde_json::Value,
    /// Where the config came from, for errors that point into the file.
    pub config_source: Option<crate::config::ResolvedConfig>,
    /// The bus to talk on.
    pub bus: Bus,
    /// The clock to live by.
    pub clock: Clock,
    /// Turns `true` when the node should stop.
    pub shutdown: watch::Receiver<bool>,
    /// Where the node's context counts its messages, for the launcher to read.
    pub traffic: crate::Traffic,
}

/// A boxed future of a node's whole life.
pub type NodeFuture = Pin<Box<dyn Future<Output = Result<()>> + Send>>;

/// An entry point for a node type: its name and how to run it from a [`NodeLaunch`].
///
/// `#[derive(Node)]` registers one per node ([`crate::registered_nodes`]), which is how
/// `mecha10 dev` and the standalone robot binary find custom nodes without knowing the Rust
/// path of their types.
#[derive(Clone, Copy)]
pub struct NodeEntry {
    /// The node's name.
    pub name: &'static str,
    /// Runs the node to its end.
    pub run: fn(NodeLaunch) -> NodeFuture,
    /// Checks a config (a file's section for one environment, or `None` for the defaults)
    /// the way [`run_node`] will read it, without starting the node: it decodes as the
    /// node's config type, and its `topics` as a topic table. Errors point into the file.
    pub check: fn(Option<&crate::config::ResolvedConfig>) -> Result<()>,
}

impl std::fmt::Debug for NodeEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NodeEntry")
            .field("name", &self.name)
            .finish()
    }
}

impl NodeEntry {
    /// The entry of node type `N`.
    pub fn of<N: NodeImpl + Node>() -> NodeEntry {
        NodeEntry {
            name: N::NAME,
            run: |launch| Box::pin(run_node::<N>(launch)),
            check: check_config::<N>,
        }
    }
}

impl Context {
    /// Starts building the context of node type `N` as [`run_node`] builds it for a config
    /// without `topics`: named `N::NAME`, with [`NodeImpl::default_topics`]. Tests build a
    /// node's context this way, so the node needs no fallback of its own for a bare one.
    ///
    /// ```
    /// use mecha10_core::prelude::*;
    ///
    /// #[derive(Debug, Node)]
    /// #[node(name = "echo")]
    /// pub struct Echo;
    ///
    /// #[async_trait]
    /// impl NodeImpl for Echo {
    ///     type Config = ();
    ///     async fn init(_: ()) -> Result<Self> {
    ///         Ok(Echo)
    ///     }
    ///     async fn run(self, _ctx: Context) -> Result<()> {
    ///         Ok(())
    ///     }
    ///     fn default_topics() -> TopicsConfig {
    ///         TopicsConfig::new(&[("output", "/echo")], &[])
    ///     }
    /// }
    /// # #[tokio::main(flavor = "current_thread")]
    /// # async fn main() -> anyhow::Result<()> {
    /// let ctx = Context::builder_for::<Echo>().build().await?;
    /// assert_eq!(ctx.node_name(), "echo");
    /// assert_eq!(ctx.published_topic("output")?.as_str(), "/echo");
    /// # Ok(())
    /// # }
    /// ```
    pub fn builder_for<N: NodeImpl + Node>() -> crate::ContextBuilder {
        Context::builder(N::NAME).topics(N::default_topics())
    }
}

/// Decodes the config, builds the context, then `init` and `run` the node.
pub async fn run_node<N: NodeImpl + Node>(launch: NodeLaunch) -> Result<()> {
    let (node, ctx) = start_node::<N>(&launch).await?;
    drive_node(node, ctx, &launch).await
}

/// The first half of [`run_node`]: the node's config decoded, its context built (its inputs
/// subscribed) and the node `init`ed, ready to run. The test harness waits for this before
/// it sends the node anything.
pub(crate) async fn start_node<N: NodeImpl + Node>(launch: &NodeLaunch) -> Result<(N, Context)> {
    let config: N::Config = crate::config::decode_config(N::NAME, launch)?;
    let ctx = node_context::<N>(launch).await?;
    let node = N::init(config).await.map_err(|e| locate::<N>(launch, e))?;
    Ok((node, ctx))
}

/// The context [`run_node`] gives node type `N`: its name, the launch's bus, clock, stop
/// signal and traffic counts, and the config's `topics` laid over the node's defaults.
pub(crate) async fn node_context<N: NodeImpl + Node>(launch: &NodeLaunch) -> Result<Context> {
    let topics = match topics_of(launch)? {
        Some(table) => table.with_defaults(&N::default_topics()),
        None => N::default_topics(),
    };
    Ok(Context::builder(N::NAME)
        .bus(launch.bus.clone())
        .clock(launch.clock.clone())
        .topics(topics)
        .shutdown(launch.shutdown.clone())
        .traffic(launch.traffic.clone())
        .build()
        .await?)
}

/// The second half of [`run_node`]: the node's life, until it returns or is stopped.
pub(crate) async fn drive_node<N: NodeImpl + Node>(
    node: N,
    ctx: Context,
    launch: &NodeLaunch,
) -> Result<()> {
    let mut shutdown = launch.shutdown.clone();
    launch.traffic.mark_running();
    tokio::select! {
        result = node.run(ctx) => result.map_err(|e| locate::<N>(launch, e)),
        // Most nodes loop forever without looking at the shutdown signal; dropping their
        // future at an await point is how they stop.
        _ = shutdown.wait_for(|stop| *stop) => Ok(()),
    }
}

/// A config mistake the node found, located in its config.
fn locate<N: Node>(launch: &NodeLaunch, e: anyhow::Error) -> anyhow::Error {
    crate::config::locate_field_error(N::NAME, launch.config_source.as_ref(), &launch.config, e)
}

/// What [`NodeEntry::check`] does for node type `N`.
fn check_config<N: NodeImpl + Node>(config: Option<&crate::config::ResolvedConfig>) -> Result<()> {
    let _: N::Config = crate::config::decode_node_config(N::NAME, config)?;
    if let Some(config) = config {
        let path = config.section.clone().key("topics");
        if config.document.get(&path).is_some_and(|v| !v.is_null()) {
            let _: TopicsConfig = config.document.deserialize_at(&path)?;
        }
    }
    Ok(())
}

/// The `topics` field of the node's config; `None` when it has none.
fn topics_of(launch: &NodeLaunch) -> Result<Option<TopicsConfig>> {
    match launch.config.get("topics") {
        None | Some(serde_json::Value::Null) => Ok(None),
        Some(_) => Ok(Some(crate::config::decode_field::<TopicsConfig>(
            launch, "topics",
        )?)),
    }
}
