//! The standalone robot binary: every enabled node of the project in one process, no CLI
//! needed on the robot.
//!
//! ```text
//! cargo build --release --features target-robot
//! ./target/release/{{project_name}} run     # start all nodes of the default mode
//! ./target/release/{{project_name}} list    # list enabled nodes
//! ./target/release/{{project_name}} info    # show project info
//! ```

#[cfg(feature = "target-robot")]
mod nodes {
    include!(concat!(env!("OUT_DIR"), "/mecha10_nodes.rs"));
}

#[cfg(feature = "target-robot")]
fn main() -> std::process::ExitCode {
    mecha10_runtime::robot_main(
        env!("CARGO_PKG_NAME"),
        nodes::LINKED_CRATES,
        nodes::UNLINKED_CUSTOM_NODES,
    )
}

#[cfg(not(feature = "target-robot"))]
fn main() {
    eprintln!(
        "{}: built without the `target-robot` feature; build the robot binary with \
         `cargo build --release --features target-robot`, or develop with `mecha10 dev`",
        env!("CARGO_PKG_NAME")
    );
    std::process::exit(2);
}
