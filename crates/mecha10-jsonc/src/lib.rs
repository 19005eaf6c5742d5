//! JSON with comments, located: the reader behind every Mecha10 config and behavior file.
//!
//! A [`Document`] is a parsed file that remembers where each value came from. Its
//! syntax is JSON plus `//` and `/* */` comments and trailing commas (see
//! [`Document::parse`]). Deserializing part of it with [`Document::deserialize_at`] turns
//! any mistake into an [`Error`] that names the file, the line and column, the field as a
//! [`JsonPath`], what was expected, and, for a misspelt name, the closest known one
//! (found by [`suggest`], which other crates use for their own names too). A file laid over
//! another (a project's `model.json` over a built-in model) is merged into one value with
//! [`Merged`] and decoded once, its errors still naming the file that holds the mistake.
//!
//! ```
//! use mecha10_jsonc::{Document, JsonPath};
//! use serde::Deserialize;
//!
//! #[derive(Deserialize, Debug)]
//! struct Dev {
//!     interval_secs: f64,
//! }
//!
//! let text = r#"{
//!   "dev": {
//!     "interval_secs": "2", // seconds between announcements
//!   },
//! }"#;
//! let doc = Document::parse("configs/nodes/@mecha10/speaker/config.json", text)?;
//! let error = doc.deserialize_at::<Dev>(&JsonPath::root().key("dev")).unwrap_err();
//! assert_eq!(
//!     format!("{error:#}"),
//!     r#"configs/nodes/@mecha10/speaker/config.json:3:22: dev.interval_secs: expected a number, found a string "2"
//!   |
//! 3 |     "interval_secs": "2", // seconds between announcements
//!   |                      ^^^
//!   = hint: write it without quotes: 2"#
//! );
//! # Ok::<(), mecha10_jsonc::Error>(())
//! ```
#![warn(missing_docs, unreachable_pub)]

mod de;
mod document;
mod edit;
mod error;
mod merge;
mod parser;
mod path;
mod suggest;

#[cfg(test)]
mod proptests;

pub use crate::document::{Document, Span};
pub use crate::edit::to_string_pretty;
pub use crate::error::{Error, ErrorKind, Result};
pub use crate::merge::{Arrays, Merged};
pub use crate::parser::MAX_DEPTH;
pub use crate::path::{JsonPath, Segment};
pub use crate::suggest::suggest;
