//! `linematch calibrate hand-eye-sim` then `calibrate hand-eye`: the estimate is
//! within 4 of its own standard deviations of the simulation's truth (the
//! tolerance of calib/tests/hand_eye.rs, where the noise is stated), and a
//! views file that is not a set of poses is refused with exit 2, naming the view.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

use serde_json::Value;

fn linematch(dir: &std::path::Path, args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

fn read(p: &std::path::Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// The estimate's translation within 4 of its σ of the truth, per axis.
fn assert_translation_within_four_sigma(truth: &Value, est: &Value, log: &str) {
    for k in 0..3 {
        let t = truth["flange_from_camera"]["t"][k].as_f64().unwrap();
        let e = est["flange_from_camera"]["t"][k].as_f64().unwrap();
        let s = est["translation_std_m"][k].as_f64().unwrap();
        assert!(
            (e - t).abs() < 4.0 * s,
            "axis {k}: {e} vs {t} (σ {s})\n{log}"
        );
    }
}

#[test]
fn simulated_views_give_the_true_flange_pose_within_its_standard_deviations() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = linematch(
        d,
        &[
            "calibrate",
            "hand-eye-sim",
            "--out",
            "views.json",
            "--views",
            "20",
            "--seed",
            "3",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = linematch(
        d,
        &[
            "calibrate",
            "hand-eye",
            "--views",
            "views.json",
            "--out",
            "x.json",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (truth, est) = (read(&d.join("views.truth.json")), read(&d.join("x.json")));
    assert_translation_within_four_sigma(&truth, &est, "");
    assert_eq!(est["views"], 20);
    assert_eq!(est["view_rms_m"].as_array().unwrap().len(), 20);
}

#[test]
fn a_views_file_without_rotations_is_refused_with_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let pose = r#"{"r": [[1,0,0],[0,1,0],[0,0,1]], "t": [0,0,0]}"#;
    let scaled = r#"{"r": [[1,0,0],[0,1,0],[0,0,2]], "t": [0,0,0]}"#;
    std::fs::write(
        d.join("bad.json"),
        format!(r#"{{"views": [{{"base_from_flange": {pose}, "camera_from_board": {pose}}}, {{"base_from_flange": {scaled}, "camera_from_board": {pose}}}]}}"#),
    )
    .unwrap();
    std::fs::write(d.join("broken.json"), "{\"views\": [").unwrap();
    for (file, cause) in [
        ("bad.json", "views[1].base_from_flange: r is not a rotation"),
        ("broken.json", "broken.json"),
    ] {
        let o = linematch(
            d,
            &["calibrate", "hand-eye", "--views", file, "--out", "x.json"],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(cause), "{err}");
        assert!(!d.join("x.json").exists());
    }
}

/// The image path: `calibrate capture --robot-mounted` renders a charuco sweep
/// from the flange (scale 0.5, 12 views) and writes the robot's reported poses;
/// `calibrate hand-eye --capture DIR` solves the rig from the images and then
/// the mount. Same tolerance: 4 of the estimate's own σ, per translation axis.
#[test]
fn a_robot_mounted_capture_gives_the_true_flange_pose_from_its_images() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let board = root.join("calib/boards/charuco_9x6_30mm.yaml");
    let o = linematch(
        d,
        &[
            "calibrate",
            "capture",
            "--robot-mounted",
            "--scale",
            "0.5",
            "--poses",
            "12",
            "--seed",
            "21",
            "--board",
            board.to_str().unwrap(),
            "--out",
            "cap",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = linematch(
        d,
        &[
            "calibrate",
            "hand-eye",
            "--capture",
            "cap",
            "--out",
            "x.json",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    let (truth, est) = (
        read(&d.join("cap/truth/hand_eye.json")),
        read(&d.join("x.json")),
    );
    assert_translation_within_four_sigma(&truth, &est, &err);
    assert!(est["views"].as_u64().unwrap() >= 10, "{err}");
    // Without robot poses the capture is refused, naming the file.
    std::fs::remove_file(d.join("cap/robot_poses.json")).unwrap();
    let o = linematch(
        d,
        &[
            "calibrate",
            "hand-eye",
            "--capture",
            "cap",
            "--out",
            "y.json",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_ne!(o.status.code(), Some(0), "{err}");
    assert!(err.contains("robot_poses.json"), "{err}");
    assert!(!d.join("y.json").exists());
}
