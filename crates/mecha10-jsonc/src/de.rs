//! A serde `Deserializer` over a parsed [`Value`] that knows the JSON path of every value
//! it hands out, so that a failure anywhere names the field at fault.
//!
//! The idea is serde_path_to_error's, but simpler because we own the data: each
//! deserializer carries a borrowed, linked path to its value, and the first frame that an
//! error passes through on its way out stamps it with that path. Errors made deeper down
//! are stamped first, so the stamp is always the innermost value involved; an error made
//! by a struct's visitor after its members were read (a missing field) gets the struct's
//! own path.

mod refine;
mod words;

use std::fmt;

use serde::de::value::BorrowedStrDeserializer;
use serde::de::{self, DeserializeSeed, Expected, Unexpected, Visitor};
use serde::forward_to_deserialize_any;
use serde_json::{Map, Value};

use crate::document::Document;
use crate::error::{Error, ErrorKind};
use crate::path::{JsonPath, Segment};

pub(crate) use words::describe_value;

/// A path built on the stack while descending, turned into a [`JsonPath`] only on error.
#[derive(Debug, Clone, Copy)]
pub(crate) enum PathNode<'p> {
    Root,
    Key(&'p PathNode<'p>, &'p str),
    Index(&'p PathNode<'p>, usize),
}

impl PathNode<'_> {
    fn to_path(self) -> JsonPath {
        let mut segments = Vec::new();
        let mut node = self;
        loop {
            match node {
                PathNode::Root => break,
                PathNode::Key(parent, key) => {
                    segments.push(Segment::Key(key.to_owned()));
                    node = *parent;
                }
                PathNode::Index(parent, index) => {
                    segments.push(Segment::Index(index));
                    node = *parent;
                }
            }
        }
        segments.reverse();
        JsonPath::from(segments)
    }
}

/// Whether an error is about a member's key or its value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Place {
    Key,
    Value,
}

/// What serde reported, kept structured until we know the value it is about.
#[derive(Debug)]
pub(crate) enum Problem {
    InvalidType {
        found: Found,
        expected: String,
    },
    InvalidValue {
        found: Found,
        expected: String,
    },
    InvalidLength {
        len: usize,
        expected: String,
    },
    ExtraElements {
        len: usize,
        used: usize,
    },
    UnknownVariant {
        variant: String,
        expected: &'static [&'static str],
    },
    UnknownField {
        field: String,
        expected: &'static [&'static str],
    },
    MissingField(&'static str),
    DuplicateField(&'static str),
    Custom(String),
}

/// An owned [`Unexpected`].
#[derive(Debug)]
pub(crate) enum Found {
    Bool(bool),
    Unsigned(u64),
    Signed(i64),
    Float(f64),
    Char(char),
    Str(String),
    Null,
    Seq,
    Map,
    UnitVariant,
    Other(String),
}

impl From<Unexpected<'_>> for Found {
    fn from(unexpected: Unexpected<'_>) -> Found {
        match unexpected {
            Unexpected::Bool(b) => Found::Bool(b),
            Unexpected::Unsigned(n) => Found::Unsigned(n),
            Unexpected::Signed(n) => Found::Signed(n),
            Unexpected::Float(f) => Found::Float(f),
            Unexpected::Char(c) => Found::Char(c),
            Unexpected::Str(s) => Found::Str(s.to_owned()),
            Unexpected::Unit | Unexpected::Option => Found::Null,
            Unexpected::Seq => Found::Seq,
            Unexpected::Map => Found::Map,
            Unexpected::UnitVariant => Found::UnitVariant,
            other => Found::Other(other.to_string()),
        }
    }
}

/// The error type of [`ValueDeserializer`]; becomes an [`Error`] in [`located`].
#[derive(Debug)]
pub(crate) struct DeError {
    problem: Problem,
    at: Option<(JsonPath, Place)>,
}

impl DeError {
    fn new(problem: Problem) -> DeError {
        DeError { problem, at: None }
    }

    /// Stamps the error with `path` unless a deeper frame already did.
    fn or_at(mut self, path: &PathNode<'_>, place: Place) -> DeError {
        if self.at.is_none() {
            self.at = Some((path.to_path(), place));
        }
        self
    }
}

impl fmt::Display for DeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&words::describe(&self.problem, None).0.to_string())
    }
}

impl std::error::Error for DeError {}

impl de::Error for DeError {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        DeError::new(Problem::Custom(msg.to_string()))
    }

    fn invalid_type(unexp: Unexpected<'_>, exp: &dyn Expected) -> Self {
        DeError::new(Problem::InvalidType {
            found: unexp.into(),
            expected: exp.to_string(),
        })
    }

    fn invalid_value(unexp: Unexpected<'_>, exp: &dyn Expected) -> Self {
        DeError::new(Problem::InvalidValue {
            found: unexp.into(),
            expected: exp.to_string(),
        })
    }

    fn invalid_length(len: usize, exp: &dyn Expected) -> Self {
        DeError::new(Problem::InvalidLength {
            len,
            expected: exp.to_string(),
        })
    }

    fn unknown_variant(variant: &str, expected: &'static [&'static str]) -> Self {
        DeError::new(Problem::UnknownVariant {
            variant: variant.to_owned(),
            expected,
        })
    }

    fn unknown_field(field: &str, expected: &'static [&'static str]) -> Self {
        DeError::new(Problem::UnknownField {
            field: field.to_owned(),
            expected,
        })
    }

    fn missing_field(field: &'static str) -> Self {
        DeError::new(Problem::MissingField(field))
    }

    fn duplicate_field(field: &'static str) -> Self {
        DeError::new(Problem::DuplicateField(field))
    }
}

/// Turns a deserialization failure under `base` in `doc` into a located [`Error`].
pub(crate) fn located(doc: &Document, base: &JsonPath, error: DeError) -> Error {
    let failure = Failure::of(doc.value(), base, error);
    let range = failure.range_in(doc, &failure.path);
    Error::located(failure.kind, doc, Some(failure.path), range, failure.hint)
}

/// A deserialization failure in words, at the value it is about.
pub(crate) struct Failure {
    /// The value at fault, from the root of the value deserialized.
    pub(crate) path: JsonPath,
    place: Place,
    pub(crate) kind: ErrorKind,
    pub(crate) hint: Option<String>,
}

impl Failure {
    /// `error`, made deserializing the value at `base` under `root`.
    pub(crate) fn of(root: &Value, base: &JsonPath, error: DeError) -> Failure {
        let (relative, place) = error.at.unwrap_or((JsonPath::root(), Place::Value));
        let path = base.join(&relative);
        let (path, place) = refine::refine(path.lookup(root), path, place, &error.problem);
        let (kind, hint) = words::describe(&error.problem, path.lookup(root));
        Failure {
            path,
            place,
            kind,
            hint,
        }
    }

    /// What to underline in `doc` for a failure at `path` there: the key of an unknown
    /// member, else the value.
    pub(crate) fn range_in(&self, doc: &Document, path: &JsonPath) -> std::ops::Range<usize> {
        match self.place {
            Place::Key => doc.key_range(path),
            Place::Value => doc.value_range(path),
        }
    }
}

/// Deserializes from a borrowed [`Value`], tracking the path.
pub(crate) struct ValueDeserializer<'de, 'p> {
    value: &'de Value,
    path: &'p PathNode<'p>,
}

impl<'de, 'p> ValueDeserializer<'de, 'p> {
    pub(crate) fn new(value: &'de Value, path: &'p PathNode<'p>) -> Self {
        ValueDeserializer { value, path }
    }
}

fn visit_array<'de, V: Visitor<'de>>(
    items: &'de [Value],
    path: &PathNode<'_>,
    visitor: V,
) -> Result<V::Value, DeError> {
    let mut access = SeqAccess {
        items: items.iter().enumerate(),
        path,
    };
    let value = visitor.visit_seq(&mut access)?;
    let left = access.items.len();
    if left == 0 {
        Ok(value)
    } else {
        Err(DeError::new(Problem::ExtraElements {
            len: items.len(),
            used: items.len() - left,
        }))
    }
}

fn visit_object<'de, V: Visitor<'de>>(
    members: &'de Map<String, Value>,
    path: &PathNode<'_>,
    visitor: V,
) -> Result<V::Value, DeError> {
    let mut access = MapAccess {
        members: members.iter(),
        pending: None,
        path,
    };
    let value = visitor.visit_map(&mut access)?;
    if access.members.len() == 0 {
        Ok(value)
    } else {
        Err(DeError::new(Problem::Custom(
            "the object has more members than expected".to_owned(),
        )))
    }
}

impl<'de> de::Deserializer<'de> for ValueDeserializer<'de, '_> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let result = match self.value {
            Value::Null => visitor.visit_unit(),
            Value::Bool(b) => visitor.visit_bool(*b),
            Value::Number(n) => {
                if let Some(u) = n.as_u64() {
                    visitor.visit_u64(u)
                } else if let Some(i) = n.as_i64() {
                    visitor.visit_i64(i)
                } else {
                    visitor.visit_f64(n.as_f64().unwrap_or(f64::NAN))
                }
            }
            Value::String(s) => visitor.visit_borrowed_str(s),
            Value::Array(items) => visit_array(items, self.path, visitor),
            Value::Object(members) => visit_object(members, self.path, visitor),
        };
        result.map_err(|e| e.or_at(self.path, Place::Value))
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        let path = self.path;
        let result = match self.value {
            Value::Null => visitor.visit_none(),
            _ => visitor.visit_some(self),
        };
        result.map_err(|e| e.or_at(path, Place::Value))
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let path = self.path;
        visitor
            .visit_newtype_struct(self)
            .map_err(|e| e.or_at(path, Place::Value))
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let path = self.path;
        let result = match self.value {
            Value::String(variant) => visitor.visit_enum(EnumAccess {
                variant,
                content: None,
                path,
            }),
            Value::Object(members) if members.len() == 1 => match members.iter().next() {
                Some((variant, content)) => visitor.visit_enum(EnumAccess {
                    variant,
                    content: Some(content),
                    path,
                }),
                None => Err(DeError::new(Problem::Custom("empty object".to_owned()))),
            },
            other => Err(DeError::new(Problem::InvalidType {
                found: words::found_of(other),
                expected: words::variant_choice(variants),
            })),
        };
        result.map_err(|e| e.or_at(path, Place::Value))
    }

    /// A struct is written as an object, never as an array of its fields in order (which
    /// serde would otherwise accept, silently binding values by position).
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        name: &'static str,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        match self.value {
            Value::Object(members) => visit_object(members, self.path, visitor)
                .map_err(|e| e.or_at(self.path, Place::Value)),
            other => Err(DeError::new(Problem::InvalidType {
                found: words::found_of(other),
                expected: format!("struct {name}"),
            })
            .or_at(self.path, Place::Value)),
        }
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_unit()
    }

    forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string
        bytes byte_buf unit unit_struct seq tuple tuple_struct map identifier
    }
}

struct SeqAccess<'de, 'p, I: Iterator<Item = (usize, &'de Value)>> {
    items: I,
    path: &'p PathNode<'p>,
}

impl<'de, I> de::SeqAccess<'de> for SeqAccess<'de, '_, I>
where
    I: ExactSizeIterator<Item = (usize, &'de Value)>,
{
    type Error = DeError;

    fn next_element_seed<T: DeserializeSeed<'de>>(
        &mut self,
        seed: T,
    ) -> Result<Option<T::Value>, DeError> {
        let Some((index, value)) = self.items.next() else {
            return Ok(None);
        };
        let path = PathNode::Index(self.path, index);
        // Stamped here too, for errors made after the element's deserializer returned
        // (`#[serde(try_from)]`, `deserialize_with`).
        seed.deserialize(ValueDeserializer::new(value, &path))
            .map(Some)
            .map_err(|e| e.or_at(&path, Place::Value))
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.items.len())
    }
}

struct MapAccess<'de, 'p> {
    members: serde_json::map::Iter<'de>,
    pending: Option<(&'de str, &'de Value)>,
    path: &'p PathNode<'p>,
}

impl<'de> de::MapAccess<'de> for MapAccess<'de, '_> {
    type Error = DeError;

    fn next_key_seed<K: DeserializeSeed<'de>>(
        &mut self,
        seed: K,
    ) -> Result<Option<K::Value>, DeError> {
        let Some((key, value)) = self.members.next() else {
            return Ok(None);
        };
        self.pending = Some((key, value));
        let path = PathNode::Key(self.path, key);
        seed.deserialize(KeyDeserializer { key })
            .map(Some)
            .map_err(|e| e.or_at(&path, Place::Key))
    }

    fn next_value_seed<V: DeserializeSeed<'de>>(&mut self, seed: V) -> Result<V::Value, DeError> {
        let Some((key, value)) = self.pending.take() else {
            return Err(DeError::new(Problem::Custom(
                "a value was read before its key".to_owned(),
            )));
        };
        let path = PathNode::Key(self.path, key);
        seed.deserialize(ValueDeserializer::new(value, &path))
            .map_err(|e| e.or_at(&path, Place::Value))
    }

    fn size_hint(&self) -> Option<usize> {
        Some(self.members.len())
    }
}

/// Deserializes an object key; like serde_json, keys can also stand for numbers and
/// booleans (for maps such as `HashMap<u32, T>`).
struct KeyDeserializer<'de> {
    key: &'de str,
}

macro_rules! deserialize_number_key {
    ($($method:ident)*) => {$(
        fn $method<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
            if let Ok(n) = self.key.parse::<u64>() {
                visitor.visit_u64(n)
            } else if let Ok(n) = self.key.parse::<i64>() {
                visitor.visit_i64(n)
            } else {
                visitor.visit_borrowed_str(self.key)
            }
        }
    )*};
}

impl<'de> de::Deserializer<'de> for KeyDeserializer<'de> {
    type Error = DeError;

    fn deserialize_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_borrowed_str(self.key)
    }

    deserialize_number_key! {
        deserialize_i8 deserialize_i16 deserialize_i32 deserialize_i64 deserialize_i128
        deserialize_u8 deserialize_u16 deserialize_u32 deserialize_u64 deserialize_u128
    }

    fn deserialize_f32<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        self.deserialize_f64(visitor)
    }

    fn deserialize_f64<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.key.parse::<f64>() {
            Ok(f) if f.is_finite() => visitor.visit_f64(f),
            _ => visitor.visit_borrowed_str(self.key),
        }
    }

    fn deserialize_bool<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        match self.key {
            "true" => visitor.visit_bool(true),
            "false" => visitor.visit_bool(false),
            _ => visitor.visit_borrowed_str(self.key),
        }
    }

    fn deserialize_option<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_some(self)
    }

    fn deserialize_newtype_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        visitor: V,
    ) -> Result<V::Value, DeError> {
        visitor.visit_newtype_struct(self)
    }

    fn deserialize_enum<V: Visitor<'de>>(
        self,
        _name: &'static str,
        _variants: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        visitor.visit_enum(BorrowedStrDeserializer::new(self.key))
    }

    fn deserialize_ignored_any<V: Visitor<'de>>(self, visitor: V) -> Result<V::Value, DeError> {
        visitor.visit_unit()
    }

    forward_to_deserialize_any! {
        char str string bytes byte_buf unit unit_struct seq tuple tuple_struct map struct identifier
    }
}

/// An externally tagged enum: `"Variant"` or `{"Variant": content}`.
struct EnumAccess<'de, 'p> {
    variant: &'de str,
    content: Option<&'de Value>,
    path: &'p PathNode<'p>,
}

impl<'de, 'p> de::EnumAccess<'de> for EnumAccess<'de, 'p> {
    type Error = DeError;
    type Variant = VariantAccess<'de, 'p>;

    fn variant_seed<V: DeserializeSeed<'de>>(
        self,
        seed: V,
    ) -> Result<(V::Value, Self::Variant), DeError> {
        let name = seed
            .deserialize(KeyDeserializer { key: self.variant })
            .map_err(|e| match self.content {
                // A bare string names the variant with the value itself.
                None => e.or_at(self.path, Place::Value),
                Some(_) => e.or_at(&PathNode::Key(self.path, self.variant), Place::Key),
            })?;
        let variant = VariantAccess {
            variant: self.variant,
            content: self.content,
            path: self.path,
        };
        Ok((name, variant))
    }
}

struct VariantAccess<'de, 'p> {
    variant: &'de str,
    content: Option<&'de Value>,
    path: &'p PathNode<'p>,
}

impl VariantAccess<'_, '_> {
    fn needs_content(&self, expected: &str) -> DeError {
        DeError::new(Problem::InvalidType {
            found: Found::UnitVariant,
            expected: expected.to_owned(),
        })
        .or_at(self.path, Place::Value)
    }
}

impl<'de> de::VariantAccess<'de> for VariantAccess<'de, '_> {
    type Error = DeError;

    fn unit_variant(self) -> Result<(), DeError> {
        match self.content {
            None | Some(Value::Null) => Ok(()),
            Some(_) => Err(DeError::new(Problem::Custom(format!(
                "variant `{}` takes no value; write it as the string \"{}\"",
                self.variant, self.variant
            )))
            .or_at(&PathNode::Key(self.path, self.variant), Place::Value)),
        }
    }

    fn newtype_variant_seed<T: DeserializeSeed<'de>>(self, seed: T) -> Result<T::Value, DeError> {
        match self.content {
            Some(content) => {
                let path = PathNode::Key(self.path, self.variant);
                seed.deserialize(ValueDeserializer::new(content, &path))
                    .map_err(|e| e.or_at(&path, Place::Value))
            }
            None => Err(self.needs_content("newtype variant")),
        }
    }

    fn tuple_variant<V: Visitor<'de>>(self, _len: usize, visitor: V) -> Result<V::Value, DeError> {
        let Some(content) = self.content else {
            return Err(self.needs_content("tuple variant"));
        };
        let path = PathNode::Key(self.path, self.variant);
        de::Deserializer::deserialize_seq(ValueDeserializer::new(content, &path), visitor)
    }

    fn struct_variant<V: Visitor<'de>>(
        self,
        _fields: &'static [&'static str],
        visitor: V,
    ) -> Result<V::Value, DeError> {
        let Some(content) = self.content else {
            return Err(self.needs_content("struct variant"));
        };
        let path = PathNode::Key(self.path, self.variant);
        de::Deserializer::deserialize_map(ValueDeserializer::new(content, &path), visitor)
    }
}

#[cfg(test)]
mod tests;
