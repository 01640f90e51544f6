//! OpenCV as an independent peer: `cv2.calibrateCameraExtended` and
//! `cv2.stereoCalibrate` (tests/peers/calib_opencv.py) on the corners our solver
//! detected and used.
//!
//! Needs the Python of the peers venv in `LINEMATCH_PEERS_PYTHON` (set by
//! scripts/test.sh; by hand: `export LINEMATCH_PEERS_PYTHON="$(bash
//! scripts/python-env.sh tests/peers/requirements.txt)/bin/python"`). Under CI
//! (env `CI`) a missing peer fails the test; elsewhere it is skipped with a note.
//!
//! Tolerances.
//! - Stereo: with `--stereo-only` our bundle adjustment and `stereoCalibrate`
//!   (intrinsics guessed from the mono runs, nothing fixed) minimise the same sum
//!   of squared reprojection errors of the same corners under the same model
//!   (pinhole without skew, plumb_bob k1 k2 p1 p2 k3), so they must reach the
//!   same minimum: every parameter within one of our standard deviations
//!   (the criterion; convergence differences are orders smaller), and the
//!   RMS: ours no higher than OpenCV's, OpenCV's above ours by at most what a
//!   solution one σ away in every parameter costs (derived at `check_stereo`).
//! - Mono: `calibrateCamera` solves each camera alone, without the stereo
//!   constraint, so its estimate differs from our joint one by an error of
//!   variance σ_mono² − σ_joint² ≤ σ_mono²: within 4 σ_mono. σ_mono is OpenCV's
//!   own standard deviation, or our joint one where that is larger: OpenCV 4.13
//!   reported k3 ± 0.019 for the left camera where our joint solve (more
//!   constrained than any mono one) gives ± 67 — k2 and k3 are nearly collinear
//!   on a 8 mm lens's field — so OpenCV's k3 σ cannot be right. Its RMS cannot
//!   exceed ours (the unconstrained minimum
//!   of the same residuals is at most the constrained one).
//! - Charuco, partial views: both comparisons; the stereo one on the corners
//!   both cameras identified (see `opencv_agrees_on_partial_charuco_views`).

#![allow(clippy::unwrap_used)]

use std::process::Command;

use calib::solve::SolveOptions;
use calib::{capture, solve, working_volume_poses, Board, PoseRanges};
use scan::rig::Rig;
use scan::sim::SimParams;
use serde_json::Value;

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(testenv::PEERS, "OpenCV does not check the calibration")
}

fn f(v: &Value) -> f64 {
    v.as_f64()
        .unwrap_or_else(|| panic!("OpenCV output: not a number: {v}"))
}

/// `[fx fy cx cy k1 k2 p1 p2 k3]` from an OpenCV K (3×3 nested) and distortion.
fn camera_params(k: &Value, d: &Value) -> Vec<f64> {
    let mut v = vec![f(&k[0][0]), f(&k[1][1]), f(&k[0][2]), f(&k[1][2])];
    v.extend((0..5).map(|i| f(&d[i])));
    v
}

/// Runs tests/peers/calib_opencv.py on the corners file of `cal`.
fn opencv(py: &std::path::Path, cal: &calib::Calibration, tmp: &std::path::Path) -> Value {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let (_, corners) = cal.write(&tmp.join("est.yaml")).unwrap();
    let o = Command::new(py)
        .arg(root.join("tests/peers/calib_opencv.py"))
        .arg(&corners)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "calib_opencv.py: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn opencv_agrees_with_our_calibration() {
    let Some(py) = peers_python() else {
        return;
    };
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    let poses = working_volume_poses(&board, 10, 5, &PoseRanges::default());
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    capture(&rig, &board, &poses, 5, &params, &dir, &mut |_, _| {}).unwrap();
    let opts = SolveOptions {
        stereo_views_only: true,
        ..SolveOptions::default()
    };
    let cal = solve(&dir, &opts, &|s| eprintln!("{s}")).unwrap();
    let cv = opencv(&py, &cal, tmp.path());
    check_stereo(&cv, &cal.report);
    check_mono(&cv, &cal.report);
}

/// `stereoCalibrate` against our solve with `stereo_views_only` (see the module
/// doc): the same views and corners, so the same minimum.
fn check_stereo(cv: &Value, r: &calib::report::Report) {
    let ours: Vec<f64> = r.parameters.iter().map(|p| p.value).collect();
    let std: Vec<f64> = r.parameters.iter().map(|p| p.std).collect();
    let s = &cv["stereo"];
    assert_eq!(s["views"].as_u64().unwrap() as usize, r.stereo_views_used);
    let mut theirs = camera_params(&s["K1"], &s["D1"]);
    theirs.extend(camera_params(&s["K2"], &s["D2"]));
    theirs.extend((0..3).map(|i| f(&s["rvec"][i])));
    theirs.extend((0..3).map(|i| f(&s["T"][i])));
    for k in 0..ours.len() {
        let z = (ours[k] - theirs[k]) / std[k];
        eprintln!(
            "{:28} ours {:14.7} opencv {:14.7} σ {:10.7} z {z:+.3}",
            r.parameters[k].name, ours[k], theirs[k], std[k]
        );
        assert!(z.abs() < 1.0, "{}: {z:.2} σ apart", r.parameters[k].name);
    }
    let rms_cv = f(&s["rms_px"]);
    let rms_ours = r.rms.stereo_px;
    // The same cost over the same residuals: ours must reach the minimum at least
    // as well (float noise aside), and OpenCV's may lie above it by what a
    // solution within the estimate's own uncertainty costs. A displacement of
    // Mahalanobis distance D from the minimum raises the sum of squares S by
    // D² s², s² = S / (m − n) (m residuals, n parameters, as our covariance is
    // scaled), so the RMS by the fraction D² / (2 (m − n)); D² ≤ n (one σ in
    // every parameter at once, the "within their standard deviations").
    let m = 2 * r.observations;
    let n = r.parameters.len() + 6 * r.stereo_views_used;
    let allowance = n as f64 / (2.0 * (m - n) as f64);
    eprintln!(
        "stereo RMS ours {rms_ours} opencv {rms_cv} (OpenCV above by {:.4} %, allowance {:.3} %)",
        100.0 * (rms_cv / rms_ours - 1.0),
        100.0 * allowance
    );
    assert!(
        rms_ours <= rms_cv * (1.0 + 1e-9),
        "stereo RMS ours {rms_ours} above OpenCV's {rms_cv}: our solve stopped short"
    );
    assert!(
        rms_cv <= rms_ours * (1.0 + allowance),
        "stereo RMS OpenCV {rms_cv} above ours {rms_ours} by more than {:.3} %",
        100.0 * allowance
    );
}

/// `calibrateCamera` per camera against our joint solve (see the module doc).
fn check_mono(cv: &Value, r: &calib::report::Report) {
    let ours: Vec<f64> = r.parameters.iter().map(|p| p.value).collect();
    let std: Vec<f64> = r.parameters.iter().map(|p| p.std).collect();
    for (c, side, rms_ours) in [
        (0usize, "left", r.rms.left_px),
        (1, "right", r.rms.right_px),
    ] {
        let m = &cv["mono"][side];
        let theirs = camera_params(&m["K"], &m["dist"]);
        for i in 0..9 {
            let sd = f(&m["std"][i]).max(std[9 * c + i]);
            let z = (ours[9 * c + i] - theirs[i]) / sd;
            eprintln!(
                "mono {:24} ours {:14.7} opencv {:14.7} σ {sd:10.7} z {z:+.3}",
                r.parameters[9 * c + i].name,
                ours[9 * c + i],
                theirs[i]
            );
            assert!(z.abs() < 4.0, "{side} {i}: {z:.2} σ apart");
        }
        let rms_mono = f(&m["rms_px"]);
        assert!(
            rms_mono <= rms_ours * (1.0 + 1e-6),
            "{side}: mono RMS {rms_mono} above our joint {rms_ours}"
        );
    }
}

/// The ChArUco-like board with many partial views: OpenCV's `calibrateCamera` on
/// each camera's identified corners (different corners per view, board points by
/// id) and `stereoCalibrate` agree with our solve as above. `stereoCalibrate`
/// pairs the cameras' points by position, so it sees only the corners both
/// cameras identified: our `stereo_views_only` solve keeps just those, the same
/// problem (before it did, the stereo run could not be compared).
#[test]
fn opencv_agrees_on_partial_charuco_views() {
    let Some(py) = peers_python() else {
        return;
    };
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    let ranges = PoseRanges {
        lateral_m: (0.15, 0.11),
        ..PoseRanges::default()
    };
    let poses = working_volume_poses(&board, 12, 6, &ranges);
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    capture(&rig, &board, &poses, 6, &params, &dir, &mut |_, _| {}).unwrap();
    let opts = SolveOptions {
        stereo_views_only: true,
        ..SolveOptions::default()
    };
    let cal = solve(&dir, &opts, &|s| eprintln!("{s}")).unwrap();
    let partial = cal
        .report
        .per_image
        .iter()
        .filter(|i| i.used && i.corners < board.num_corners())
        .count();
    assert!(partial >= 4, "only {partial} partial images");
    let cv = opencv(&py, &cal, tmp.path());
    check_stereo(&cv, &cal.report);
    check_mono(&cv, &cal.report);
}
