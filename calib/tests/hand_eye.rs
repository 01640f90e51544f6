//! Hand-eye calibration (calib::hand_eye): exact recovery, recovery under stated
//! noise within the solver's own standard deviations, bad input, and OpenCV's
//! `calibrateHandEye` as an independent peer on the same views.
//!
//! Noise (stated): robot repeatability 0.03 mm and 0.005° per axis (ISO 9283
//! pose repeatability of small six-axis arms is 0.02–0.05 mm), board poses
//! measured to 0.02 mm and 0.003° per axis (the order of a stereo calibration's
//! per-view pose precision at 0.7 m). Tolerance: every component of the error
//! of X within 4 of the refinement's standard deviations (a 1-in-15,000 event
//! per component for a Gaussian estimate), and the closed forms (ours, OpenCV's)
//! within the same 4 σ of the truth.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use calib::hand_eye::{
    outline, park_martin, simulate_views, solve_hand_eye, HandEyeView, PoseNoise,
};
use calib::Board;
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

fn truth() -> (Isometry3<f64>, Isometry3<f64>) {
    // A scanner 120 mm out from the flange, offset and turned; the board 0.9 m
    // in front of the robot's base.
    let x = Isometry3::from_parts(
        Translation3::new(0.05, -0.02, 0.12),
        UnitQuaternion::from_euler_angles(0.1, -0.2, 1.5),
    );
    let y = Isometry3::from_parts(
        Translation3::new(0.9, 0.1, -0.2),
        UnitQuaternion::from_euler_angles(3.0, 0.1, -0.4),
    );
    (x, y)
}

const ROBOT: PoseNoise = PoseNoise {
    translation_m: 3e-5,
    rotation_rad: 0.005 * std::f64::consts::PI / 180.0,
};
const MEASURED: PoseNoise = PoseNoise {
    translation_m: 2e-5,
    rotation_rad: 0.003 * std::f64::consts::PI / 180.0,
};

/// Error of `est` against `x` in X's frame: (rotation vector, translation) components.
fn error(est: &Isometry3<f64>, x: &Isometry3<f64>) -> ([f64; 3], [f64; 3]) {
    let r = (x.rotation.inverse() * est.rotation).scaled_axis();
    let t = est.translation.vector - x.translation.vector;
    ([r.x, r.y, r.z], [t.x, t.y, t.z])
}

/// Every component of X's error within 4 of the refinement's σ, and those σ
/// under 0.5 mm and 0.05° (what a cell needs to place a scan on a part).
fn assert_x_within_four_sigma(est: &calib::hand_eye::HandEye, x: &Isometry3<f64>) {
    let (r, t) = error(&est.flange_from_camera, x);
    for k in 0..3 {
        let (sr, st) = (est.rotation_std_rad[k], est.translation_std_m[k]);
        assert!(
            r[k].abs() < 4.0 * sr,
            "rotation {k}: error {:.3e} rad, σ {sr:.3e}",
            r[k]
        );
        assert!(
            t[k].abs() < 4.0 * st,
            "translation {k}: error {:.3e} m, σ {st:.3e}",
            t[k]
        );
        assert!(st < 5e-4 && sr < 0.05f64.to_radians(), "σ {st} m, {sr} rad");
    }
}

#[test]
fn exact_views_give_x_and_the_board_exactly() {
    let (x, y) = truth();
    let views = simulate_views(&x, &y, 10, 3, &PoseNoise::NONE, &PoseNoise::NONE);
    let est = solve_hand_eye(&views, &outline(&Board::standard())).unwrap();
    for e in [&est.flange_from_camera, &est.park_martin] {
        let (r, t) = error(e, &x);
        assert!(r.iter().chain(&t).all(|v| v.abs() < 1e-9), "{r:?} {t:?}");
    }
    let (r, t) = error(&est.base_from_board, &y);
    assert!(r.iter().chain(&t).all(|v| v.abs() < 1e-9), "{r:?} {t:?}");
    assert!(est.rms_m < 1e-9, "{}", est.rms_m);
}

#[test]
fn noisy_views_give_x_within_four_of_its_standard_deviations() {
    let (x, y) = truth();
    let views = simulate_views(&x, &y, 20, 11, &ROBOT, &MEASURED);
    let est = solve_hand_eye(&views, &outline(&Board::standard())).unwrap();
    // The noise is tens of µm: X to well under a millimetre and 0.05°.
    assert_x_within_four_sigma(&est, &x);
    let (r, t) = error(&est.park_martin, &x);
    for k in 0..3 {
        assert!(
            r[k].abs() < 4.0 * est.rotation_std_rad[k],
            "Park–Martin rotation {k}: {r:?}"
        );
        assert!(
            t[k].abs() < 4.0 * est.translation_std_m[k],
            "Park–Martin translation {k}: {t:?}"
        );
    }
    // The residual RMS is the noise's order: the two poses' noise at the board
    // (0.7 m lever arms for the rotations), not millimetres.
    assert!(est.rms_m > 1e-6 && est.rms_m < 5e-4, "{}", est.rms_m);
    eprintln!(
        "X error: rotation {:?} mrad (σ {:?}), translation {:?} mm (σ {:?}); loop RMS {:.4} mm",
        r.map(|v| v * 1e3),
        est.rotation_std_rad.map(|v| v * 1e3),
        t.map(|v| v * 1e3),
        est.translation_std_m.map(|v| v * 1e3),
        est.rms_m * 1e3
    );
}

#[test]
fn too_few_views_one_axis_or_nan_are_refused_with_the_cause() {
    let (x, y) = truth();
    let pts = outline(&Board::standard());
    let views = simulate_views(&x, &y, 6, 5, &PoseNoise::NONE, &PoseNoise::NONE);
    let e = solve_hand_eye(&views[..2], &pts).unwrap_err().to_string();
    assert!(e.contains("at least 3"), "{e}");
    // Flange turned about one axis only: R_X is not determined.
    let one_axis: Vec<HandEyeView> = (0..5)
        .map(|i| {
            let f = Isometry3::from_parts(
                Translation3::new(0.3, 0.0, 0.5),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3 * i as f64),
            );
            HandEyeView {
                base_from_flange: f,
                camera_from_board: (f * x).inverse() * y,
            }
        })
        .collect();
    let e = solve_hand_eye(&one_axis, &pts).unwrap_err().to_string();
    assert!(e.contains("two different axes"), "{e}");
    let mut bad = views.clone();
    bad[3].camera_from_board.translation.vector.x = f64::NAN;
    let e = solve_hand_eye(&bad, &pts).unwrap_err().to_string();
    assert!(e.contains("view 3") && e.contains("non-finite"), "{e}");
}

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(
        testenv::PEERS,
        "OpenCV does not check the hand-eye calibration",
    )
}

fn pose_json(p: &Isometry3<f64>) -> Value {
    let r = p.rotation.to_rotation_matrix().into_inner();
    json!({
        "r": (0..3).map(|i| (0..3).map(|j| r[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
        "t": [p.translation.x, p.translation.y, p.translation.z],
    })
}

fn pose_from_json(v: &Value) -> Isometry3<f64> {
    let f = |x: &Value| x.as_f64().unwrap();
    let r = Matrix3::from_fn(|i, j| f(&v["r"][i][j]));
    let t = Vector3::new(f(&v["t"][0]), f(&v["t"][1]), f(&v["t"][2]));
    Isometry3::from_parts(Translation3::from(t), UnitQuaternion::from_matrix(&r))
}

#[test]
fn opencv_calibrate_hand_eye_agrees_on_the_same_views() {
    let Some(py) = peers_python() else {
        return;
    };
    let (x, y) = truth();
    let views = simulate_views(&x, &y, 20, 11, &ROBOT, &MEASURED);
    let est = solve_hand_eye(&views, &outline(&Board::standard())).unwrap();
    check_opencv(&py, &views, &x, &est);
}

/// OpenCV's `calibrateHandEye` (PARK, TSAI, DANIILIDIS) on `views`: each within
/// 4 of our refinement's σ of the truth `x`, and PARK equal to our closed form.
fn check_opencv(
    py: &std::path::Path,
    views: &[HandEyeView],
    x: &Isometry3<f64>,
    est: &calib::hand_eye::HandEye,
) {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("views.json");
    let doc = json!({"views": views.iter().map(|v| json!({
        "base_from_flange": pose_json(&v.base_from_flange),
        "camera_from_board": pose_json(&v.camera_from_board),
    })).collect::<Vec<_>>()});
    std::fs::write(&file, doc.to_string()).unwrap();
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/handeye_opencv.py");
    let o = Command::new(py).arg(script).arg(&file).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cv: Value = serde_json::from_slice(&o.stdout).unwrap();
    for method in ["park", "tsai", "daniilidis"] {
        let theirs = pose_from_json(&cv[method]);
        let (r, t) = error(&theirs, x);
        for k in 0..3 {
            assert!(
                r[k].abs() < 4.0 * est.rotation_std_rad[k],
                "OpenCV {method} rotation {k}: {r:?}"
            );
            assert!(
                t[k].abs() < 4.0 * est.translation_std_m[k],
                "OpenCV {method} translation {k}: {t:?}"
            );
        }
        let (dr, dt) = error(&theirs, &park_martin(views).unwrap());
        if method == "park" {
            // The same closed form over the same pairs: equal up to rounding.
            assert!(
                dr.iter().chain(&dt).all(|v| v.abs() < 1e-9),
                "{dr:?} {dt:?}"
            );
        }
        eprintln!(
            "OpenCV {} {method} vs our Park–Martin: rotation {:?} µrad, translation {:?} µm",
            cv["opencv"],
            dr.map(|v| v * 1e6),
            dt.map(|v| v * 1e6)
        );
    }
}

/// Hand-eye from rendered board images (issue 15: "the simulator gives the
/// robot poses"): the scanner (paper rig at scale 0.5) on the flange at X sweeps
/// a charuco board at Y; the images are rendered with the simulator's physics,
/// one solve of them gives the rig and each view's board pose, and the robot
/// reports its flange poses with the stated repeatability (ROBOT). So the board
/// poses carry detection and calibration errors, not stated noise. Tolerance as
/// above: X within 4 of the refinement's standard deviations per component, and
/// those under 0.5 mm and 0.05° (what a cell needs to place a scan on a part).
#[test]
fn hand_eye_from_rendered_board_images_recovers_the_mount() {
    use calib::hand_eye_capture::{
        load_robot_poses, reported_robot_poses, turned_about_the_view_axis, views_from_calibration,
        write_robot_poses, RobotMount,
    };
    use calib::solve::SolveOptions;
    use calib::{capture, solve, working_volume_poses, PoseRanges};
    use scan::rig::Rig;
    use scan::sim::SimParams;

    let (x, y) = truth();
    let mount = RobotMount {
        flange_from_camera: x,
        base_from_board: y,
    };
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard_charuco();
    let seed = 21;
    let poses = turned_about_the_view_axis(&working_volume_poses(
        &board,
        12,
        seed,
        &PoseRanges::default(),
    ));
    let reported = reported_robot_poses(&rig, &mount, &poses, &ROBOT, seed);
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    capture(&rig, &board, &poses, seed, &params, &dir, &mut |_, _| {}).unwrap();
    write_robot_poses(&dir, &reported).unwrap();
    let cal = solve(&dir, &SolveOptions::default(), &|s| eprintln!("{s}")).unwrap();
    let (views, ids) = views_from_calibration(&cal, &load_robot_poses(&dir).unwrap()).unwrap();
    // Poses that do not match the views one to one: refused, not paired wrongly.
    let e = views_from_calibration(&cal, &reported[..11])
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("11 flange poses for a capture of 12 views"),
        "{e}"
    );
    assert!(views.len() >= 10, "only views {ids:?} were used");
    let est = solve_hand_eye(&views, &outline(&board)).unwrap();
    let (r, t) = error(&est.flange_from_camera, &x);
    eprintln!(
        "rendered: {} views; X error rotation {:?} mrad (σ {:?}), translation {:?} mm (σ {:?}); loop RMS {:.4} mm",
        views.len(),
        r.map(|v| v * 1e3),
        est.rotation_std_rad.map(|v| v * 1e3),
        t.map(|v| v * 1e3),
        est.translation_std_m.map(|v| v * 1e3),
        est.rms_m * 1e3
    );
    assert_x_within_four_sigma(&est, &x);
    // OpenCV on the same image-derived views (under CI the peer is required).
    if let Some(py) = peers_python() {
        check_opencv(&py, &views, &x, &est);
    }
}

/// A robot poses file whose rotation is no rotation is refused, naming the pose.
#[test]
fn a_robot_poses_file_with_a_bad_rotation_is_refused_naming_the_pose() {
    use calib::hand_eye_capture::{load_robot_poses, write_robot_poses, ROBOT_POSES_FILE};
    let tmp = tempfile::tempdir().unwrap();
    write_robot_poses(tmp.path(), &[Isometry3::identity(); 3]).unwrap();
    assert_eq!(load_robot_poses(tmp.path()).unwrap().len(), 3);
    std::fs::write(
        tmp.path().join(ROBOT_POSES_FILE),
        r#"{"base_from_flange": [{"r": [[1,0,0],[0,1,0],[0,0,2]], "t": [0,0,0]}]}"#,
    )
    .unwrap();
    let e = load_robot_poses(tmp.path()).unwrap_err().to_string();
    assert!(
        e.contains("base_from_flange[0]") && e.contains("not a rotation"),
        "{e}"
    );
}
