//! The `mecha10` binary: all of it lives in the library, so tests can call it.
fn main() -> std::process::ExitCode {
    mecha10_cli::main()
}
