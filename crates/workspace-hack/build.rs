//! Empty: the build script only exists so that the `syn` build-dependency takes part in the host
//! feature resolution (see `Cargo.toml`).
fn main() {}
