//! `linematch calibrate capture` then `calibrate solve` with the ChArUco-like
//! board and board centres far enough off the axis that many views show only part
//! of it: those views are used, and the solved rig is the true one within 4 of
//! its standard deviations (the tolerance of calib/tests/recovery.rs, where it is
//! derived). A board file with a charuco kind but no markers is refused with exit
//! 2, naming the field, and so is a `--lateral-mm` without its two values.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;

use serde_json::Value;

fn linematch(dir: &Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn a_charuco_capture_with_partial_views_solves_to_the_true_rig() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let board = Path::new(env!("CARGO_MANIFEST_DIR")).join("../calib/boards/charuco_9x6_30mm.yaml");
    let o = linematch(
        d,
        &[
            "calibrate",
            "capture",
            "--scale",
            "0.5",
            "--board",
            board.to_str().unwrap(),
            "--lateral-mm",
            "150,110",
            "--poses",
            "12",
            "--seed",
            "2",
            "--out",
            "cap",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = linematch(d, &["calibrate", "solve", "cap", "--out", "est.yaml"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("est.report.json")).unwrap()).unwrap();
    let per_image = report["per_image"].as_array().unwrap();
    let partial = per_image
        .iter()
        .filter(|i| i["used"].as_bool().unwrap() && i["corners"].as_u64().unwrap() < 40)
        .count();
    assert!(partial >= 4, "{partial} partial images used");
    let truth = scan::rig::load_rig(&d.join("cap/truth/true_rig.yaml")).unwrap();
    let param = |name: &str| {
        let p = report["parameters"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap();
        (p["value"].as_f64().unwrap(), p["std"].as_f64().unwrap())
    };
    for (name, t) in [
        ("left.fx_px", truth.left.fx_px),
        ("left.cx_px", truth.left.cx_px),
        ("right.fy_px", truth.right.fy_px),
        ("right.cy_px", truth.right.cy_px),
    ] {
        let (v, s) = param(name);
        assert!((v - t).abs() < 4.0 * s, "{name}: {v} ± {s}, true {t}");
    }
    let b = &report["baseline_mm"];
    let (v, s) = (b["value"].as_f64().unwrap(), b["std"].as_f64().unwrap());
    let t = truth.stereo().baseline_m() * 1e3;
    assert!((v - t).abs() < 4.0 * s, "baseline {v} ± {s}, true {t}");
}

#[test]
fn a_charuco_board_without_markers_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("b.yaml"),
        "kind: charuco\nsquares_x: 9\nsquares_y: 6\nsquare_size_mm: 30\n",
    )
    .unwrap();
    let o = linematch(
        d,
        &[
            "calibrate",
            "capture",
            "--scale",
            "0.25",
            "--board",
            "b.yaml",
            "--poses",
            "1",
            "--out",
            "cap",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("b.yaml") && err.contains("marker_size_mm"),
        "{err}"
    );
    let o = linematch(
        d,
        &[
            "calibrate",
            "capture",
            "--lateral-mm",
            "150",
            "--poses",
            "1",
            "--out",
            "cap",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--lateral-mm") && err.contains("two values"),
        "{err}"
    );
}
