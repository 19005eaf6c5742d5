// Finds the custom nodes of mecha10.json that this crate depends on, so the standalone robot
// binary (src/main.rs) can run them.
fn main() {
    mecha10_build::generate_node_table();
}
