//! [`NodeRegistry`]: the names a behavior file's `"node"` entries may use.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use serde_json::Value;

use crate::actions::BuiltinAction;
use crate::behavior::BoxedBehavior;

type Factory = dyn Fn(Value) -> anyhow::Result<BoxedBehavior> + Send + Sync;

#[derive(Clone)]
pub(crate) enum Entry {
    Builtin(BuiltinAction),
    Custom(Arc<Factory>),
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
        self.entries
            .insert(name.into(), Entry::Custom(Arc::new(factory)));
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
