//! Helpers that the `ftw` test binaries share: running the binary and a
//! scratch directory per test.
//!
//! Each binary includes this module (`mod common;`); Cargo does not build
//! `tests/common/mod.rs` as a test binary of its own.

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `ftw` binary with `args`, logs at their default (`RUST_LOG` unset).
pub fn ftw(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ftw"))
        .args(args)
        .env_remove("RUST_LOG")
        .output()
        .expect("run ftw")
}

/// A fresh scratch directory `PREFIX-PID-TEST` in the system's temporary
/// directory, emptied if a previous run left it.
pub fn scratch_dir(prefix: &str, test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("{prefix}-{}-{test}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
