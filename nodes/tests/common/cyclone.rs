//! A Cyclone DDS Python peer (tests/interop/*.py) beside our nodes: start it,
//! wait for its `ready` line, close its stdin to let it finish.

#![allow(clippy::unwrap_used, dead_code)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// The interop venv's Python (LINEMATCH_INTEROP_PYTHON, set by scripts/test.sh);
/// `None`, said on stderr, outside CI when it is not set; under CI a failure.
pub fn interop_python() -> Option<PathBuf> {
    testenv::peer_python(testenv::INTEROP, "the Cyclone DDS peer does not run")
}

pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Starts `tests/interop/<script>` with `args` on `domain` and waits for its
/// `ready` line (its readers / writers exist).
pub fn start_peer(python: &Path, script: &str, args: &[&str], domain: u32) -> Child {
    let mut child = Command::new(python)
        .arg(root().join("tests/interop").join(script))
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {} {script}: {e}", python.display()));
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert!(
        line.starts_with("ready"),
        "{script} did not start: `{line}`"
    );
    eprintln!("[{script}] {}", line.trim());
    child
}

/// Closes the peer's stdin (its signal to finish) and waits up to `secs` for it.
pub fn finish_peer(mut child: Child, secs: u64) {
    drop(child.stdin.take());
    let Some(st) = wait_at_most(&mut child, secs) else {
        panic!("the Cyclone DDS peer did not finish in {secs} s")
    };
    let mut rest = String::new();
    if let Some(out) = child.stdout.as_mut() {
        std::io::Read::read_to_string(out, &mut rest).ok();
    }
    eprintln!("[peer] {}", rest.trim());
    assert!(st.success(), "the Cyclone DDS peer exited with {st:?}");
}

/// Waits up to `secs` for `child` to exit; kills it and gives `None` if it has not.
pub fn wait_at_most(child: &mut Child, secs: u64) -> Option<std::process::ExitStatus> {
    let end = Instant::now() + Duration::from_secs(secs);
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return Some(st);
        }
        if Instant::now() > end {
            child.kill().ok();
            child.wait().ok();
            return None;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}
