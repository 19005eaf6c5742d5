//! [`NodeRegistry`]: the names a behavior file's `"node"` entries may use.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use mecha10_jsonc::{Document, JsonPath};
use serde::de::DeserializeOwned;
use serde_json::Value;

use crate::actions::BuiltinAction;
use crate::behavior::BoxedBehavior;
use crate::sync_action::BoxedSyncAction;

type Factory = dyn Fn(Value) -> anyhow::Result<Built> + Send + Sync;
type TypedFactory = dyn Fn(&ConfigSource<'_>) -> Result<Built, mecha10_jsonc::Error> + Send + Sync;

/// What a custom action's factory made.
pub(crate) enum Built {
    /// A [`BehaviorNode`](crate::BehaviorNode): its tick is awaited.
    Async(BoxedBehavior),
    /// A [`SyncAction`](crate::SyncAction): ticked in place.
    Sync(BoxedSyncAction),
}

#[derive(Clone)]
pub(crate) enum Entry {
    Builtin(BuiltinAction),
    Custom(Arc<Factory>),
    Typed(Arc<TypedFactory>),
}

/// Where a node's config is, for factories that deserialize it themselves.
pub(crate) struct ConfigSource<'a> {
    pub(crate) doc: &'a Document,
    /// The `{"type": "node", ...}` object.
    pub(crate) node_path: &'a JsonPath,
    pub(crate) present: bool,
    pub(crate) action: &'a str,
}

impl ConfigSource<'_> {
    fn deserialize<C: DeserializeOwned>(&self) -> Result<C, mecha10_jsonc::Error> {
        if self.present {
            return self
                .doc
                .deserialize_at(&self.node_path.clone().key("config"));
        }
        serde_json::from_value(Value::Object(Default::default())).map_err(|e| {
            let hint = Some(r#"add "config": {...} with the action's settings"#.to_owned());
            mecha10_jsonc::Error::at(self.doc, self.node_path, format!("config: {e}"), hint)
        })
    }

    fn rejected(&self, e: &anyhow::Error) -> mecha10_jsonc::Error {
        let at = if self.present {
            self.node_path.clone().key("config")
        } else {
            self.node_path.clone()
        };
        let message = format!("action `{}` rejected its config: {e:#}", self.action);
        mecha10_jsonc::Error::at(self.doc, &at, message, None)
    }
}

/// Maps action names (`"move"`, `"my_custom_action"`) to how to build them from their
/// `config`. Start empty, add the built-ins with [`register_builtin_actions`], then your own.
///
/// ```
/// use mecha10_behavior_runtime::{register_builtin_actions, NodeRegistry};
///
/// let mut registry = NodeRegistry::new();
/// register_builtin_actions(&mut registry);
/// assert!(registry.contains("wander"));
/// assert_eq!(registry.names().count(), 6);
/// ```
#[derive(Clone, Default)]
pub struct NodeRegistry {
    entries: BTreeMap<String, Entry>,
}

impl NodeRegistry {
    /// An empty registry.
    pub fn new() -> Self {
        Self::default()
    }

    /// Registers `name`; `factory` gets the node's `config` (`{}` when absent) and builds it.
    /// A later registration of the same name replaces the earlier one, built-ins included.
    pub fn register<F>(&mut self, name: impl Into<String>, factory: F)
    where
        F: Fn(Value) -> anyhow::Result<BoxedBehavior> + Send + Sync + 'static,
    {
        let build = move |config: Value| factory(config).map(Built::Async);
        self.entries
            .insert(name.into(), Entry::Custom(Arc::new(build)));
    }

    /// Registers `name` as a [`SyncAction`](crate::SyncAction): an action whose tick never
    /// waits, ticked by the tree in place like a built-in action (no boxed future per tick).
    /// `factory` gets the node's `config` (`{}` when absent).
    ///
    /// ```
    /// use mecha10_behavior_runtime::{BehaviorLoader, NodeRegistry, NodeStatus, SyncAction, Tick};
    ///
    /// struct Done;
    ///
    /// impl SyncAction for Done {
    ///     fn tick(&mut self, _tick: &mut Tick<'_>) -> anyhow::Result<NodeStatus> {
    ///         Ok(NodeStatus::Success)
    ///     }
    /// }
    ///
    /// let mut registry = NodeRegistry::new();
    /// registry.register_sync("done", |_config| Ok(Box::new(Done)));
    /// let text = r#"{"root": {"type": "node", "node": "done"}}"#;
    /// assert!(BehaviorLoader::new(registry).load_from_str("d.json", text).is_ok());
    /// ```
    pub fn register_sync<F>(&mut self, name: impl Into<String>, factory: F)
    where
        F: Fn(Value) -> anyhow::Result<BoxedSyncAction> + Send + Sync + 'static,
    {
        let build = move |config: Value| factory(config).map(Built::Sync);
        self.entries
            .insert(name.into(), Entry::Custom(Arc::new(build)));
    }

    /// [`register_sync`](NodeRegistry::register_sync) with a typed config, checked as
    /// [`register_with_config`](NodeRegistry::register_with_config) checks it.
    pub fn register_sync_with_config<C, F>(&mut self, name: impl Into<String>, factory: F)
    where
        C: DeserializeOwned + 'static,
        F: Fn(C) -> anyhow::Result<BoxedSyncAction> + Send + Sync + 'static,
    {
        let build = move |source: &ConfigSource<'_>| -> Result<Built, mecha10_jsonc::Error> {
            let config = source.deserialize::<C>()?;
            factory(config)
                .map(Built::Sync)
                .map_err(|e| source.rejected(&e))
        };
        self.entries
            .insert(name.into(), Entry::Typed(Arc::new(build)));
    }

    /// Registers `name` with a typed config: the loader deserializes `config` into `C`
    /// itself, so a mistake in it is reported like one in a built-in's config, at the field
    /// with its JSON path (use `#[serde(deny_unknown_fields)]` to get "did you mean" for
    /// misspelt fields). An error from `factory` is reported at the `config`.
    ///
    /// ```
    /// use mecha10_behavior_runtime::{BehaviorLoader, BehaviorNode, NodeRegistry, NodeStatus};
    ///
    /// #[derive(serde::Deserialize)]
    /// #[serde(deny_unknown_fields)]
    /// struct BeepConfig { times: u32 }
    ///
    /// struct Beep { times: u32 }
    ///
    /// #[async_trait::async_trait]
    /// impl BehaviorNode for Beep {
    ///     async fn tick(&mut self, _ctx: &mecha10_core::Context) -> anyhow::Result<NodeStatus> {
    ///         Ok(NodeStatus::Success)
    ///     }
    /// }
    ///
    /// let mut registry = NodeRegistry::new();
    /// registry.register_with_config("beep", |c: BeepConfig| Ok(Box::new(Beep { times: c.times })));
    /// let text = r#"{"root": {"type": "node", "node": "beep", "config": {"tmes": 2}}}"#;
    /// let error = BehaviorLoader::new(registry).load_from_str("b.json", text).unwrap_err();
    /// assert_eq!(
    ///     error.errors()[0].to_string(),
    ///     "b.json:1:54: root.config.tmes: unknown field `tmes`; did you mean `times`?"
    /// );
    /// ```
    pub fn register_with_config<C, F>(&mut self, name: impl Into<String>, factory: F)
    where
        C: DeserializeOwned + 'static,
        F: Fn(C) -> anyhow::Result<BoxedBehavior> + Send + Sync + 'static,
    {
        let build = move |source: &ConfigSource<'_>| -> Result<Built, mecha10_jsonc::Error> {
            let config = source.deserialize::<C>()?;
            factory(config)
                .map(Built::Async)
                .map_err(|e| source.rejected(&e))
        };
        self.entries
            .insert(name.into(), Entry::Typed(Arc::new(build)));
    }

    /// Whether `name` is registered.
    pub fn contains(&self, name: &str) -> bool {
        self.entries.contains_key(name)
    }

    /// Every registered name, sorted.
    pub fn names(&self) -> impl Iterator<Item = &str> + '_ {
        self.entries.keys().map(String::as_str)
    }

    pub(crate) fn get(&self, name: &str) -> Option<&Entry> {
        self.entries.get(name)
    }

    fn insert_builtin(&mut self, action: BuiltinAction) {
        self.entries
            .insert(action.name().to_owned(), Entry::Builtin(action));
    }
}

impl fmt::Debug for NodeRegistry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

/// Registers the built-in actions: `wander`, `move`, `timer`, `sensor_check`, `stop` and
/// `idle`. They run without a heap allocation or a boxed future per tick.
pub fn register_builtin_actions(registry: &mut NodeRegistry) {
    for action in BuiltinAction::ALL {
        registry.insert_builtin(action);
    }
}
