//! `linematch bench inspect` beside its Open3D peer (`tests/peers/inspect_open3d.py`,
//! Open3D's point-to-plane ICP and RaycastingScene): on a small case, the peer
//! runs in the same invocation, its ICP recovers the known pose and its closest
//! points agree with ours.
//!
//! Needs the peers venv in `LINEMATCH_PEERS_PYTHON` (scripts/test.sh sets it);
//! without it the test says so and passes, except under CI, where that fails.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

/// The number after `key` in `text`.
fn number_after(text: &str, key: &str) -> f64 {
    let at = text
        .find(key)
        .unwrap_or_else(|| panic!("`{key}` not in:\n{text}"))
        + key.len();
    let tail = text[at..].trim_start();
    let end = tail
        .find(|c: char| !(c.is_ascii_digit() || ".-+e".contains(c)))
        .unwrap_or(tail.len());
    tail[..end]
        .parse()
        .unwrap_or_else(|e| panic!("`{key}` {e}: {tail}"))
}

#[test]
fn open3d_runs_in_the_same_invocation_and_agrees_with_our_distances() {
    let Some(py) = testenv::peer_python(
        testenv::PEERS,
        "the Open3D peer of bench inspect does not run",
    ) else {
        return;
    };
    let out = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args([
            "bench",
            "inspect",
            "--triangles",
            "2000",
            "--points",
            "20000",
            "--runs",
            "1",
            "--peer-python",
        ])
        .arg(&py)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(text.contains("Open3D 0.20.0 in the same run"), "{text}");
    // Unsigned distances of the same points to the same triangles: Open3D
    // computes in float32, whose rounding of coordinates under 0.1 m is under
    // 0.01 µm; 0.1 µm (1e-4 mm) leaves room for its arithmetic.
    let diff = number_after(&text, "max difference to ours");
    assert!(diff < 1e-4, "{diff} mm\n{text}");
    // Its ICP from the 5 mm / 5° guess lands on the true pose to well below the
    // scan's noise σ (0.03 mm): a fit of thousands of points averages it down.
    let err = number_after(&text, "max point error");
    assert!(err < 0.03, "ours {err} mm\n{text}");
    let row = text
        .lines()
        .find(|l| l.starts_with("| align from the 5 mm / 5° guess"))
        .unwrap();
    let peer_err = number_after(row, "max point error");
    assert!(peer_err < 0.03, "Open3D {peer_err} mm\n{text}");
}
