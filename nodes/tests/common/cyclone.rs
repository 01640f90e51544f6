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
    match std::env::var_os("LINEMATCH_INTEROP_PYTHON") {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            assert!(
                std::env::var_os("CI").is_none(),
                "LINEMATCH_INTEROP_PYTHON is not set under CI (scripts/test.sh sets it)"
            );
            eprintln!(
                "SKIPPED: LINEMATCH_INTEROP_PYTHON is not set; scripts/test.sh sets it; by hand: \
                 export LINEMATCH_INTEROP_PYTHON=\"$(bash scripts/python-env.sh tests/interop/requirements.txt)/bin/python\""
            );
            None
        }
    }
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
    child
}

/// Closes the peer's stdin (its signal to finish) and waits up to `secs` for it.
pub fn finish_peer(mut child: Child, secs: u64) {
    drop(child.stdin.take());
    let end = Instant::now() + Duration::from_secs(secs);
    let st = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if Instant::now() > end {
            child.kill().ok();
            child.wait().ok();
            panic!("the Cyclone DDS peer did not finish in {secs} s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut rest = String::new();
    if let Some(out) = child.stdout.as_mut() {
        std::io::Read::read_to_string(out, &mut rest).ok();
    }
    eprintln!("[peer] {}", rest.trim());
    assert!(st.success(), "the Cyclone DDS peer exited with {st:?}");
}
