use mecha10_core::prelude::*;

#[derive(Node)]
#[node(name = "my node")]
pub struct Spaced;

#[derive(Node)]
#[node(name = "@local/my-node")]
pub struct Scoped;

#[derive(Node)]
#[node(name = "")]
pub struct Empty;

fn main() {}
