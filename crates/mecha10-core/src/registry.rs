//! The registry of node types: `#[derive(Node)]` registers each one before `main` runs, and
//! binaries that host nodes list them with [`registered_nodes`], knowing only which crates
//! they linked.
//!
//! (Not `inventory`, whose `submit!` names a target OS this compiler does not know, which is
//! an `unexpected_cfgs` warning in every crate deriving `Node` that only a crate-level
//! `allow` silences.)

use std::sync::{Mutex, PoisonError};

use crate::error::Error;
use crate::node::NodeEntry;

/// A node type as `#[derive(Node)]` registers it.
#[derive(Debug)]
pub struct NodeRegistration {
    /// The node's name, from `#[node(name = "...")]`.
    pub name: &'static str,
    /// `module_path!()` where the node type is defined; its first part is the crate.
    pub module_path: &'static str,
    /// The node's entry point.
    pub entry: fn() -> NodeEntry,
}

impl NodeRegistration {
    /// The library crate that defines the node.
    pub fn crate_name(&self) -> &'static str {
        self.module_path
            .split("::")
            .next()
            .unwrap_or(self.module_path)
    }
}

static REGISTERED: Mutex<Vec<&'static NodeRegistration>> = Mutex::new(Vec::new());

/// Adds `registration` to the registry; `#[derive(Node)]` calls it from a static constructor
/// (an `.init_array` entry and its kin), before `main`.
#[doc(hidden)]
pub fn register(registration: &'static NodeRegistration) {
    REGISTERED
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .push(registration);
}

/// Every node registered in this binary, by name.
pub fn registrations() -> Vec<&'static NodeRegistration> {
    let mut all = REGISTERED
        .lock()
        .unwrap_or_else(PoisonError::into_inner)
        .clone();
    all.sort_by_key(|r| (r.name, r.module_path));
    all
}

/// The entry points of the nodes that the library crates `crates` define (crate names as
/// code writes them, `my_node` for the package `my-node`), by name. Two of one name are an
/// [`Error::DuplicateNode`]: a host could not tell which one to run.
///
/// ```
/// use mecha10_core::prelude::*;
///
/// #[derive(Debug, Node)]
/// #[node(name = "registered")]
/// pub struct Registered;
///
/// #[async_trait]
/// impl NodeImpl for Registered {
///     type Config = serde_json::Value;
///     async fn init(_config: Self::Config) -> Result<Self> {
///         Ok(Registered)
///     }
///     async fn run(self, _ctx: Context) -> Result<()> {
///         Ok(())
///     }
/// }
///
/// let this_crate = module_path!().split("::").next().unwrap_or_default();
/// let nodes = mecha10_core::registered_nodes(&[this_crate])?;
/// assert_eq!(nodes.iter().map(|n| n.name).collect::<Vec<_>>(), ["registered"]);
/// # Ok::<(), mecha10_core::Error>(())
/// ```
pub fn registered_nodes(crates: &[&str]) -> Result<Vec<NodeEntry>, Error> {
    nodes_of(registrations(), crates)
}

fn nodes_of(
    registrations: Vec<&NodeRegistration>,
    crates: &[&str],
) -> Result<Vec<NodeEntry>, Error> {
    let mut taken: Vec<&NodeRegistration> = Vec::new();
    for registration in registrations {
        if !crates.contains(&registration.crate_name()) {
            continue;
        }
        if let Some(first) = taken.iter().find(|t| t.name == registration.name) {
            return Err(Error::DuplicateNode {
                name: registration.name.to_string(),
                first: first.module_path.to_string(),
                second: registration.module_path.to_string(),
            });
        }
        taken.push(registration);
    }
    Ok(taken.iter().map(|r| (r.entry)()).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prelude::*;

    #[derive(Debug)]
    struct Probe;

    impl crate::Node for Probe {
        const NAME: &'static str = "probe";
    }

    #[async_trait]
    impl NodeImpl for Probe {
        type Config = serde_json::Value;
        async fn init(_config: Self::Config) -> Result<Self> {
            Ok(Probe)
        }
        async fn run(self, _ctx: Context) -> Result<()> {
            Ok(())
        }
    }

    fn registration(name: &'static str, module_path: &'static str) -> NodeRegistration {
        NodeRegistration {
            name,
            module_path,
            entry: NodeEntry::of::<Probe>,
        }
    }

    #[test]
    fn only_the_named_crates_nodes_are_taken() {
        let mine = registration("probe", "my_node::inner");
        let framework = registration("speaker", "mecha10_nodes::speaker");
        let nodes = nodes_of(vec![&mine, &framework], &["my_node"]).unwrap();
        assert_eq!(nodes.len(), 1);
        assert!(nodes_of(vec![&mine, &framework], &[]).unwrap().is_empty());
    }

    #[test]
    fn two_crates_registering_one_name_is_an_error_naming_both() {
        let a = registration("probe", "a_node");
        let b = registration("probe", "b_node::nodes");
        let err = nodes_of(vec![&a, &b], &["a_node", "b_node"]).unwrap_err();
        assert_eq!(
            err.to_string(),
            "two nodes are named `probe`: one in `a_node`, one in `b_node::nodes`"
        );
    }
}
