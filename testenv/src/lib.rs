//! What the integration tests of every crate share.
//!
//! The independent peers (rosbags, OpenCV, rerun-sdk, Cyclone DDS) run in Python
//! venvs that `scripts/test.sh` makes and names in environment variables. A test
//! that needs one asks [`peer_python`]: outside CI, a missing variable skips the
//! check and says so on stderr, so `cargo test` alone still works; under `CI` it
//! is a failure, since CI can have every peer.
//!
//! ```
//! // Set: the path it names.
//! std::env::set_var("LINEMATCH_DOCTEST_PYTHON", "/usr/bin/python3");
//! let p = testenv::peer_python("LINEMATCH_DOCTEST_PYTHON", "nothing").unwrap();
//! assert_eq!(p, std::path::PathBuf::from("/usr/bin/python3"));
//! ```

use std::path::PathBuf;

/// The venv variable of the peers in `tests/peers/` (rosbags, OpenCV, rerun-sdk).
pub const PEERS: &str = "LINEMATCH_PEERS_PYTHON";
/// The venv variable of the Cyclone DDS peers in `tests/interop/`.
pub const INTEROP: &str = "LINEMATCH_INTEROP_PYTHON";

/// The Python named by `var`; `None` when it is unset or empty, with a line on
/// stderr saying that `skipped` (what the caller does not check) and how to set
/// it.
///
/// # Panics
/// When `var` is unset and `CI` is set: CI has every peer, so a missing one is
/// a broken CI, not a skip.
pub fn peer_python(var: &str, skipped: &str) -> Option<PathBuf> {
    match std::env::var_os(var) {
        Some(p) if !p.is_empty() => Some(PathBuf::from(p)),
        _ => {
            assert!(
                std::env::var_os("CI").is_none(),
                "{var} is not set under CI (scripts/test.sh sets it), so {skipped} would be skipped"
            );
            let requirements = if var == INTEROP {
                "tests/interop/requirements.txt"
            } else {
                "tests/peers/requirements.txt"
            };
            eprintln!(
                "SKIPPED: {var} is not set, so {skipped}. scripts/test.sh sets it; by hand: \
                 export {var}=\"$(bash scripts/python-env.sh {requirements})/bin/python\""
            );
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_unset_variable_skips_outside_ci_and_fails_under_it() {
        let var = "LINEMATCH_TESTENV_UNSET_FOR_THIS_TEST";
        std::env::remove_var(var);
        let under_ci = std::env::var_os("CI").is_some();
        let r = std::panic::catch_unwind(|| peer_python(var, "nothing is checked"));
        if under_ci {
            assert!(r.is_err(), "under CI a missing peer must fail");
        } else {
            assert_eq!(r.ok().flatten(), None);
        }
    }

    #[test]
    fn an_empty_variable_counts_as_unset() {
        let var = "LINEMATCH_TESTENV_EMPTY_FOR_THIS_TEST";
        std::env::set_var(var, "");
        let r = std::panic::catch_unwind(|| peer_python(var, "nothing is checked"));
        assert!(!matches!(r, Ok(Some(_))), "an empty path is no Python");
    }
}

/// The watchdog of a test's `linematch launch` run ([`output_within`]): every
/// launch of the tests ended within a minute on the 2-core machine
/// (`nodes/tests/bags.rs`, the file with the most launches, took 47 s in all,
/// its replays about 6 s each); ten minutes is far above that under load and
/// still ends a hung pipeline well inside CI's own limit.
pub const LAUNCH_WATCHDOG: std::time::Duration = std::time::Duration::from_secs(600);

/// Runs `cmd` to its end as [`std::process::Command::output`] does, but for at
/// most `limit`: a watchdog, so a hung pipeline fails its test instead of
/// holding CI until its own limit. On expiry the process gets SIGKILL (a
/// `linematch launch` takes its nodes with it) and this panics naming `what`,
/// with the output it had written.
///
/// The limit is a liveness bound, not a speed target: give one far above any
/// run's time.
///
/// ```
/// use std::process::Command;
/// use std::time::Duration;
/// let o = testenv::output_within(Command::new("echo").arg("hi"), Duration::from_secs(30), "echo");
/// assert_eq!(o.stdout, b"hi\n");
/// let hung = std::panic::catch_unwind(|| {
///     testenv::output_within(Command::new("sleep").arg("60"), Duration::from_millis(200), "a sleep")
/// });
/// let why = hung.unwrap_err();
/// assert!(why.downcast_ref::<String>().unwrap().contains("a sleep did not end within 0.2 s"));
/// ```
///
/// # Panics
/// When `cmd` cannot be started, or is still running after `limit`.
pub fn output_within(
    cmd: &mut std::process::Command,
    limit: std::time::Duration,
    what: &str,
) -> std::process::Output {
    use std::io::Read;
    use std::process::Stdio;
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{what}: cannot start: {e}"));
    let drain = |r: Option<Box<dyn Read + Send>>| {
        std::thread::spawn(move || {
            let mut buf = Vec::new();
            if let Some(mut r) = r {
                let _ = r.read_to_end(&mut buf);
            }
            buf
        })
    };
    let out = drain(
        child
            .stdout
            .take()
            .map(|r| Box::new(r) as Box<dyn Read + Send>),
    );
    let err = drain(
        child
            .stderr
            .take()
            .map(|r| Box::new(r) as Box<dyn Read + Send>),
    );
    let started = std::time::Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(s)) => break Some(s),
            Ok(None) if started.elapsed() < limit => {
                std::thread::sleep(std::time::Duration::from_millis(20));
            }
            Ok(None) | Err(_) => break None,
        }
    };
    let Some(status) = status else {
        let _ = child.kill();
        let _ = child.wait();
        let stdout = out.join().unwrap_or_default();
        let stderr = err.join().unwrap_or_default();
        panic!(
            "{what} did not end within {:.1} s (killed). stdout:\n{}\nstderr:\n{}",
            limit.as_secs_f64(),
            String::from_utf8_lossy(&stdout),
            String::from_utf8_lossy(&stderr)
        );
    };
    std::process::Output {
        status,
        stdout: out.join().unwrap_or_default(),
        stderr: err.join().unwrap_or_default(),
    }
}
