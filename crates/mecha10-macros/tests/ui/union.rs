use mecha10_core::prelude::*;

#[derive(Node)]
#[node(name = "raw")]
pub union Raw {
    bits: u32,
    value: f32,
}

fn main() {}
