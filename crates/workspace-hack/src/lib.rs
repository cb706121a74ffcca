//! No code: a dependency that unifies the workspace's features (see `Cargo.toml`).
#![no_std]
