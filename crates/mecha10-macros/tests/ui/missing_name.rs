use mecha10_core::prelude::*;

#[derive(Debug, Node)]
pub struct MyCustomNode;

fn main() {}
