use mecha10_core::prelude::*;

#[derive(Node)]
#[node(nmae = "misspelt")]
pub struct Misspelt;

#[derive(Node)]
#[node(name = "first")]
#[node(name = "second")]
pub struct Twice;

#[derive(Node)]
#[node(name = 7)]
pub struct NotAString;

fn main() {}
