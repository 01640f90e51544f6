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
//!   RMS equal to 0.1 % (the cost at one minimum; the solvers' stopping
//!   tolerances move it by far less).
//! - Mono: `calibrateCamera` solves each camera alone, without the stereo
//!   constraint, so its estimate differs from our joint one by an error of
//!   variance σ_mono² − σ_joint² ≤ σ_mono²: within 4 σ_mono. σ_mono is OpenCV's
//!   own standard deviation, or our joint one where that is larger: OpenCV 4.13
//!   reported k3 ± 0.019 for the left camera where our joint solve (more
//!   constrained than any mono one) gives ± 67 — k2 and k3 are nearly collinear
//!   on a 8 mm lens's field — so OpenCV's k3 σ cannot be right. Its RMS cannot
//!   exceed ours (the unconstrained minimum
//!   of the same residuals is at most the constrained one).
//! - Charuco, partial views: the mono comparison alone, on each camera's
//!   identified corners (see `opencv_agrees_on_partial_charuco_views`).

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
    let r = &cal.report;
    let ours: Vec<f64> = r.parameters.iter().map(|p| p.value).collect();
    let std: Vec<f64> = r.parameters.iter().map(|p| p.std).collect();
    // Stereo.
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
    eprintln!("stereo RMS ours {} opencv {rms_cv}", r.rms.stereo_px);
    assert!(
        (rms_cv - r.rms.stereo_px).abs() < 1e-3 * rms_cv,
        "stereo RMS ours {} opencv {rms_cv}",
        r.rms.stereo_px
    );
    check_mono(&cv, r);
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
/// id) agrees with our joint solve as above. The stereo run is not compared: with
/// partial views `stereoCalibrate` sees only the corners both cameras found, a
/// different problem from ours.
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
    let cal = solve(&dir, &SolveOptions::default(), &|s| eprintln!("{s}")).unwrap();
    let partial = cal
        .report
        .per_image
        .iter()
        .filter(|i| i.used && i.corners < board.num_corners())
        .count();
    assert!(partial >= 4, "only {partial} partial images");
    let cv = opencv(&py, &cal, tmp.path());
    check_mono(&cv, &cal.report);
}
