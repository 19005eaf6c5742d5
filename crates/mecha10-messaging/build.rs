//! `cfg(m10_shm)`: the same-machine shared-memory transport is compiled in, which needs the
//! `shm` feature and Linux (its rings use `/dev/shm`, abstract-socket doorbells and
//! `/proc`). One name for the pair keeps the two conditions from drifting apart in `cfg`s.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(m10_shm)");
    let linux = std::env::var("CARGO_CFG_TARGET_OS").is_ok_and(|os| os == "linux");
    if linux && std::env::var_os("CARGO_FEATURE_SHM").is_some() {
        println!("cargo::rustc-cfg=m10_shm");
    }
}
