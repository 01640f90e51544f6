//! Helpers shared by the integration tests that run node executables.

#![allow(clippy::unwrap_used)]

use std::io::Read;
use std::process::{Child, ExitStatus};

/// Waits for a node started with `stderr(Stdio::piped())`; its exit status and log.
pub fn log_of(mut c: Child) -> (ExitStatus, String) {
    let status = c.wait().unwrap();
    let mut s = String::new();
    c.stderr.take().unwrap().read_to_string(&mut s).unwrap();
    (status, s)
}
