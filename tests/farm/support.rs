//! What the farm's end-to-end tests (`tests/farm.rs`) and its benchmarks
//! (`crates/cli/benches/farm.rs`) share: the `ftw` binary under test, a free
//! port, and the embedded run (`ftw design`) every farm result is compared
//! with. Both include this file as a module (the bench by `#[path]`), since
//! a test and a bench of one package share no library.

use std::path::Path;
use std::process::{Command, ExitStatus, Stdio};

/// The `ftw` binary of this build.
pub const FTW: &str = env!("CARGO_BIN_EXE_ftw");

/// A port of 127.0.0.1 that nothing listened on a moment ago.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// `ftw design JOB --out DIR`, its log discarded.
pub fn design(job: &Path, out: &Path) -> ExitStatus {
    Command::new(FTW)
        .args(["design", job.to_str().unwrap(), "--out"])
        .arg(out)
        .stderr(Stdio::null())
        .status()
        .unwrap()
}
