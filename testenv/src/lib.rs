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
