//! [`Merged`]: documents laid over one another, each value remembering the file it came from.

use serde::de::DeserializeOwned;
use serde_json::{Map, Value};

use crate::de::{Failure, PathNode, ValueDeserializer};
use crate::document::Document;
use crate::error::{Error, Result};
use crate::path::{JsonPath, Segment};

/// How an overlay's array meets the array at the same place below it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Arrays {
    /// The overlay's array replaces the one below whole: a list that names everything there
    /// is (spawn points, objects), and a fixed-size value (`[x, y, z]`).
    Replace,
    /// The elements are objects that name themselves by their string member `key`:
    /// - an element whose `key` matches one below is merged over it;
    /// - an element without `key` is merged over the element at its own position;
    /// - an element with a new `key` is added at the end, merged over the first element below
    ///   (so a new one needs to say only how it differs), or alone when there is none.
    ///
    /// Nothing is removed. `noun` names an element in errors ("a new camera needs a `name`").
    MatchBy {
        /// The member that names an element, such as `name`.
        key: &'static str,
        /// What an element is, for errors: `camera`.
        noun: &'static str,
    },
}

/// Documents merged into one value, each part of which knows the file and the path it came
/// from, so that decoding the whole and checking its values report a mistake where it is
/// written.
///
/// Objects merge member by member at every depth; a member the overlay names replaces the
/// one below, unless both are objects (merged in turn) or both arrays (merged as the
/// overlay's [`Arrays`] rule says). Anything else replaces what is below, `null` included.
///
/// ```
/// use mecha10_jsonc::{Arrays, Document, JsonPath, Merged};
///
/// #[derive(serde::Deserialize, Debug)]
/// #[serde(deny_unknown_fields)]
/// struct Robot { speed: f64, wheels: u32 }
///
/// let builtin = Document::parse("builtin.json", r#"{"speed": 0.5, "wheels": 2}"#)?;
/// let local = Document::parse("model.json", "{\n  \"speed\": 1.0\n}")?;
/// let merged = Merged::new(&builtin).over(&local, |_| Arrays::Replace)?;
/// let robot: Robot = merged.deserialize()?;
/// assert_eq!((robot.speed, robot.wheels), (1.0, 2));
///
/// let error = merged.error_at(&JsonPath::root().key("speed"), "too fast", None);
/// assert_eq!(error.to_string(), "model.json:2:12: speed: too fast");
///
/// let typo = Document::parse("model.json", "{\n  \"sped\": 1.0\n}")?;
/// let error = Merged::new(&builtin).over(&typo, |_| Arrays::Replace)?.deserialize::<Robot>();
/// assert_eq!(
///     error.unwrap_err().to_string(),
///     "model.json:2:3: sped: unknown field `sped`; did you mean `speed`?"
/// );
/// # Ok::<(), mecha10_jsonc::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Merged<'d> {
    layers: Vec<&'d Document>,
    root: Node,
    value: Value,
}

/// A merged value and where it came from: `path` in layer `layer`. An object both layers
/// have is the overlay's (a missing member is the overlay's to add).
#[derive(Debug, Clone)]
struct Node {
    layer: usize,
    path: JsonPath,
    tree: Tree,
}

#[derive(Debug, Clone)]
enum Tree {
    Scalar(Value),
    Object(Vec<(String, Node)>),
    Array(Vec<Node>),
}

impl<'d> Merged<'d> {
    /// `base` alone.
    pub fn new(base: &'d Document) -> Merged<'d> {
        let root = Node::of(base.value(), 0, JsonPath::root());
        Merged {
            layers: vec![base],
            value: base.value().clone(),
            root,
        }
    }

    /// `overlay` merged over what is here; `arrays` says, for the path of each array both
    /// have (as in the merged value), how their elements meet.
    ///
    /// Fails only for an overlay element that [`Arrays::MatchBy`] cannot place: one without
    /// the key beyond the end of the array below.
    pub fn over(
        mut self,
        overlay: &'d Document,
        arrays: impl Fn(&JsonPath) -> Arrays,
    ) -> Result<Merged<'d>> {
        let layer = Layer {
            doc: overlay,
            index: self.layers.len(),
            arrays: &arrays,
        };
        layer.merge(
            &mut self.root,
            overlay.value(),
            JsonPath::root(),
            &JsonPath::root(),
        )?;
        self.layers.push(overlay);
        self.value = self.root.to_value();
        Ok(self)
    }

    /// The merged value.
    pub fn value(&self) -> &Value {
        &self.value
    }

    /// Deserializes the merged value into `T`, as [`Document::deserialize`] does one file: a
    /// mistake is reported in the file that holds it, at its line:column and by its path in
    /// that file, with a "did you mean" for a misspelt name.
    pub fn deserialize<T: DeserializeOwned>(&self) -> Result<T> {
        let root = PathNode::Root;
        T::deserialize(ValueDeserializer::new(&self.value, &root)).map_err(|e| {
            let failure = Failure::of(&self.value, &JsonPath::root(), e);
            let (doc, path) = self.source(&failure.path);
            let range = failure.range_in(doc, &path);
            Error::located(failure.kind, doc, Some(path), range, failure.hint)
        })
    }

    /// An error about the merged value at `path` (a rule it breaks), as [`Error::at`] gives
    /// for one file: in the file and at the place that value came from.
    pub fn error_at(
        &self,
        path: &JsonPath,
        message: impl Into<String>,
        hint: Option<String>,
    ) -> Error {
        let (doc, path) = self.source(path);
        Error::at(doc, &path, message, hint)
    }

    /// Of `paths` (in the merged value), the first that the latest file to set any of them
    /// set: where a rule about several values (`min` below `max`) is best reported, since
    /// that file changed it. `None` for no paths.
    pub fn latest<'p>(&self, paths: &'p [JsonPath]) -> Option<&'p JsonPath> {
        let newest = paths.iter().map(|p| self.node(p).0.layer).max()?;
        paths.iter().find(|p| self.node(p).0.layer == newest)
    }

    /// The file and the path in it that the merged value at `path` came from. Below the
    /// merged values (a member no file has), the path goes on from its nearest ancestor's.
    pub fn source(&self, path: &JsonPath) -> (&'d Document, JsonPath) {
        let (node, rest) = self.node(path);
        (
            self.layers[node.layer],
            node.path.join(&JsonPath::from(rest.to_vec())),
        )
    }

    /// The node at `path`, or at its nearest ancestor with the segments left over.
    fn node<'p>(&self, path: &'p JsonPath) -> (&Node, &'p [Segment]) {
        let mut node = &self.root;
        let mut rest = path.segments();
        while let Some((segment, tail)) = rest.split_first() {
            match node.child(segment) {
                Some(child) => {
                    node = child;
                    rest = tail;
                }
                None => break,
            }
        }
        (node, rest)
    }
}

impl Node {
    fn of(value: &Value, layer: usize, path: JsonPath) -> Node {
        let tree = match value {
            Value::Object(members) => Tree::Object(
                members
                    .iter()
                    .map(|(k, v)| (k.clone(), Node::of(v, layer, path.clone().key(k))))
                    .collect(),
            ),
            Value::Array(elements) => Tree::Array(
                elements
                    .iter()
                    .enumerate()
                    .map(|(i, v)| Node::of(v, layer, path.clone().index(i)))
                    .collect(),
            ),
            scalar => Tree::Scalar(scalar.clone()),
        };
        Node { layer, path, tree }
    }

    fn child(&self, segment: &Segment) -> Option<&Node> {
        match (&self.tree, segment) {
            (Tree::Object(members), Segment::Key(key)) => {
                members.iter().find(|(k, _)| k == key).map(|(_, n)| n)
            }
            (Tree::Array(elements), Segment::Index(i)) => elements.get(*i),
            _ => None,
        }
    }

    /// The string member `key` of an object.
    fn name(&self, key: &str) -> Option<&str> {
        match self.child(&Segment::Key(key.to_owned()))?.tree {
            Tree::Scalar(Value::String(ref s)) => Some(s),
            _ => None,
        }
    }

    fn to_value(&self) -> Value {
        match &self.tree {
            Tree::Scalar(value) => value.clone(),
            Tree::Object(members) => Value::Object(
                members
                    .iter()
                    .map(|(k, n)| (k.clone(), n.to_value()))
                    .collect::<Map<_, _>>(),
            ),
            Tree::Array(elements) => Value::Array(elements.iter().map(Node::to_value).collect()),
        }
    }
}

/// One overlay being merged.
struct Layer<'a, F> {
    doc: &'a Document,
    index: usize,
    arrays: &'a F,
}

impl<F: Fn(&JsonPath) -> Arrays> Layer<'_, F> {
    /// Merges `over` (at `at` in the overlay) into `node` (at `merged` in the merged value).
    fn merge(&self, node: &mut Node, over: &Value, at: JsonPath, merged: &JsonPath) -> Result<()> {
        match (&mut node.tree, over) {
            (Tree::Object(members), Value::Object(over_members)) => {
                for (key, value) in over_members {
                    let at = at.clone().key(key);
                    match members.iter_mut().find(|(k, _)| k == key) {
                        Some((_, child)) => {
                            self.merge(child, value, at, &merged.clone().key(key))?
                        }
                        None => members.push((key.clone(), Node::of(value, self.index, at))),
                    }
                }
                node.layer = self.index;
                node.path = at;
            }
            (Tree::Array(elements), Value::Array(items)) => match (self.arrays)(merged) {
                Arrays::MatchBy { key, noun } => {
                    self.match_by(elements, items, &at, merged, key, noun)?;
                    node.layer = self.index;
                    node.path = at;
                }
                Arrays::Replace => *node = Node::of(over, self.index, at),
            },
            _ => *node = Node::of(over, self.index, at),
        }
        Ok(())
    }

    fn match_by(
        &self,
        elements: &mut Vec<Node>,
        items: &[Value],
        at: &JsonPath,
        merged: &JsonPath,
        key: &str,
        noun: &str,
    ) -> Result<()> {
        let template = elements.first().cloned();
        for (j, item) in items.iter().enumerate() {
            let at = at.clone().index(j);
            let name = item.get(key).and_then(Value::as_str);
            // Two of the file's elements with one name would both change the same one, the
            // second undoing the first without a word.
            let first = name.and_then(|name| {
                items[..j]
                    .iter()
                    .position(|earlier| earlier.get(key).and_then(Value::as_str) == Some(name))
            });
            if let (Some(name), Some(first)) = (name, first) {
                return Err(Error::at(
                    self.doc,
                    &at.clone().key(key),
                    format!("a second {noun} named `{name}` in this file (the first is [{first}])"),
                    Some(format!("give each {noun} its own `{key}`")),
                ));
            }
            let found = match name {
                Some(name) => elements.iter().position(|e| e.name(key) == Some(name)),
                None if j < elements.len() || !item.is_object() => Some(j),
                None => {
                    let hint = template.as_ref().and_then(|t| t.name(key)).map(|first| {
                        format!("name an existing {noun}, such as {first:?}, to change it")
                    });
                    return Err(Error::at(
                        self.doc,
                        &at,
                        format!("a new {noun} needs a `{key}`"),
                        hint,
                    ));
                }
            };
            match found {
                Some(i) if i < elements.len() => {
                    self.merge(&mut elements[i], item, at, &merged.clone().index(i))?
                }
                // A new element, or one that is not an object (for decoding to refuse).
                _ => {
                    let i = elements.len();
                    match (&template, item.is_object()) {
                        (Some(template), true) => {
                            let mut element = template.clone();
                            self.merge(&mut element, item, at, &merged.clone().index(i))?;
                            elements.push(element);
                        }
                        _ => elements.push(Node::of(item, self.index, at)),
                    }
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests;
