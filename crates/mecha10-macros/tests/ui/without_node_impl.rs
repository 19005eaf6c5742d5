use mecha10_core::prelude::*;

// Named, but `init` and `run` were never written.
#[derive(Debug, Node)]
#[node(name = "my-custom-node")]
pub struct MyCustomNode {
    rate_hz: f32,
}

fn main() {}
