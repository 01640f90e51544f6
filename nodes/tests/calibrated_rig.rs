//! `--calibrated-rig` on `metrology` and `dataset generate`: rendered with the
//! true rig, matched and triangulated with another.
//!
//! The check is exact physics, not a tolerance from a run: a rig whose camera
//! translations are those of the true rig scaled by (1 + ε) about the rig origin
//! (the baseline lengthened by ε, directions and intrinsics unchanged) has the
//! true rig's epipolar geometry, so the matcher finds the same flow, and every
//! triangulated point is the true rig's scaled by (1 + ε) about the left camera.
//! A fitted sphere's diameter and form error therefore scale by (1 + ε) exactly
//! (the 0.3 % worst points rejected are the same: residuals scale too). The
//! allowance is the points' f32 storage: below 1 m a coordinate rounds by at most
//! half an ulp, 2^-25 m = 0.03 µm, so two runs' residuals differ by at most ~0.1 µm
//! and a max − min figure by 0.2 µm: 0.0002 mm.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::{Command, Output};

const EPS: f64 = 0.001;

fn linematch(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

/// The quarter-size true rig and the same rig with its baseline scaled by 1 + EPS.
fn rigs(dir: &Path) {
    let o = linematch(dir, &["rig", "--scale", "0.25"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    std::fs::write(dir.join("true.yaml"), &text).unwrap();
    let half = 0.15 * (1.0 + EPS);
    let est = text
        .replace("\n    - -0.15\n", &format!("\n    - -{half}\n"))
        .replace("\n    - 0.15\n", &format!("\n    - {half}\n"));
    assert_ne!(est, text, "the rig YAML's camera translations moved");
    std::fs::write(dir.join("est.yaml"), est).unwrap();
}

fn sphere_fits(json: &Path) -> Vec<(u64, f64, f64)> {
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    v["scans"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let r = &s["variants"][0];
            (
                r["valid_pixels"].as_u64().unwrap(),
                r["fit"]["diameter_mm"].as_f64().unwrap(),
                r["fit"]["form_error_mm"].as_f64().unwrap(),
            )
        })
        .collect()
}

#[test]
fn metrology_with_a_longer_baseline_measures_spheres_larger_by_exactly_that_factor() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rigs(d);
    let base = [
        "metrology",
        "--no-refine",
        "--positions",
        "small",
        "--artefacts",
        "sphere",
        "--rig",
        "true.yaml",
    ];
    let o = linematch(d, &[&base[..], &["--out", "perfect"]].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = linematch(
        d,
        &[&base[..], &["--out", "cal", "--calibrated-rig", "est.yaml"]].concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let perfect = sphere_fits(&d.join("perfect/metrology.json"));
    let cal = sphere_fits(&d.join("cal/metrology.json"));
    assert_eq!(perfect.len(), 2);
    for ((n0, dia0, pf0), (n1, dia1, pf1)) in perfect.iter().zip(&cal) {
        assert_eq!(n0, n1, "the same flow: epipolar geometry is unchanged");
        const F32_MM: f64 = 0.0002;
        assert!(
            (dia1 - dia0 * (1.0 + EPS)).abs() < F32_MM,
            "diameter {dia0} -> {dia1}"
        );
        assert!(
            (pf1 - pf0 * (1.0 + EPS)).abs() < F32_MM,
            "form error {pf0} -> {pf1}"
        );
        // The scaled diameter is what a real cell would misreport: 60 mm × ε = 0.06 mm.
        assert!(dia1 - dia0 > 0.5 * 60.0 * EPS, "diameter {dia0} -> {dia1}");
    }
    let md = std::fs::read_to_string(d.join("cal/metrology.md")).unwrap();
    assert!(
        md.contains("matched and triangulated with the calibrated rig `est.yaml`"),
        "{md}"
    );
    let md = std::fs::read_to_string(d.join("perfect/metrology.md")).unwrap();
    assert!(md.contains("Perfect rig"), "{md}");
}

#[test]
fn a_calibrated_rig_of_another_image_size_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rigs(d);
    let o = linematch(d, &["rig", "--scale", "0.5"]);
    std::fs::write(d.join("half.yaml"), o.stdout).unwrap();
    for args in [
        &[
            "metrology",
            "--out",
            "m",
            "--rig",
            "true.yaml",
            "--calibrated-rig",
            "half.yaml",
        ][..],
        &[
            "dataset",
            "generate",
            "--out",
            "ds",
            "--samples",
            "1",
            "--rig",
            "true.yaml",
            "--calibrated-rig",
            "half.yaml",
        ][..],
    ] {
        let o = linematch(d, args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains("calibrate at the same --scale"),
            "{args:?}: {err}"
        );
    }
    assert!(!d.join("m").exists() && !d.join("ds").exists() && !d.join("ds.partial").exists());
    let o = linematch(
        d,
        &[
            "metrology",
            "--scan-dir",
            "x.ply",
            "--artefact",
            "plane",
            "--calibrated-rig",
            "est.yaml",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--scan-dir"), "{err}");
}

#[test]
fn a_calibrated_dataset_keeps_the_true_rig_apart_and_evaluates_with_the_calibrated_one() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    rigs(d);
    let o = linematch(
        d,
        &[
            "dataset",
            "generate",
            "--out",
            "ds",
            "--samples",
            "1",
            "--rig",
            "true.yaml",
            "--calibrated-rig",
            "est.yaml",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let right_x = |p: &Path| {
        scan::rig::load_rig(p)
            .unwrap()
            .right
            .rig_from_camera
            .translation
            .vector
            .x
    };
    let sample = d.join("ds/train/000000");
    let sample = if sample.is_dir() {
        sample
    } else {
        std::fs::read_dir(d.join("ds"))
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.is_dir())
            .flat_map(|p| {
                std::fs::read_dir(p)
                    .unwrap()
                    .filter_map(|e| e.ok().map(|e| e.path()))
            })
            .find(|p| p.join("meta.json").is_file())
            .unwrap()
    };
    let est_x = 0.15 * (1.0 + EPS);
    for (file, x) in [
        (d.join("ds/rig.yaml"), est_x),
        (d.join("ds/true_rig.yaml"), 0.15),
        (sample.join("rig.yaml"), est_x),
        (sample.join("true_rig.yaml"), 0.15),
    ] {
        assert!(
            (right_x(&file) - x).abs() < 1e-12,
            "{}: {}",
            file.display(),
            right_x(&file)
        );
    }
    let manifest = std::fs::read_to_string(d.join("ds/dataset.json")).unwrap();
    assert!(manifest.contains("calibrated rig"), "{manifest}");
    // `eval` of it says its figures are a calibrated rig's.
    let split = sample
        .parent()
        .and_then(|p| p.file_name())
        .and_then(|n| n.to_str())
        .unwrap()
        .to_string();
    let o = linematch(d, &["eval", "--dataset", "ds", "--split", &split]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(d.join(format!("ds/eval_{split}.md"))).unwrap();
    assert!(md.contains("Rig: calibrated"), "{md}");
}

/// `--calibration-board` names the board `--calibrate-first` renders: the
/// calibration folder then holds that board and a solve from its views (a
/// ChArUco-like board at half size, where its markers are 4–5 px a cell). The
/// metrology report names the board.
#[test]
fn calibrate_first_renders_and_solves_the_board_calibration_board_names() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = linematch(d, &["rig", "--scale", "0.5"]);
    assert!(o.status.success());
    std::fs::write(d.join("half.yaml"), &o.stdout).unwrap();
    let board = Path::new(env!("CARGO_MANIFEST_DIR")).join("../calib/boards/charuco_9x6_30mm.yaml");
    let o = linematch(
        d,
        &[
            "metrology",
            "--no-refine",
            "--positions",
            "small",
            "--artefacts",
            "sphere",
            "--rig",
            "half.yaml",
            "--calibrate-first",
            "6",
            "--calibration-board",
            board.to_str().unwrap(),
            "--out",
            "cal",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let written = std::fs::read_to_string(d.join("cal/calibration/board.yaml")).unwrap();
    assert!(written.contains("kind: charuco"), "{written}");
    let report: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("cal/calibration/est.report.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(report["views"].as_u64(), Some(6), "{report}");
    assert!(report["views_used"].as_u64().unwrap() >= 3, "{report}");
    let json = std::fs::read_to_string(d.join("cal/metrology.json")).unwrap();
    assert!(json.contains("charuco_9x6_30mm.yaml"), "{json}");
}

/// A `--calibration-board` that does not parse is refused, naming the file,
/// before anything is rendered or written.
#[test]
fn a_broken_calibration_board_is_refused_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(d.join("board.yaml"), "kind: charuco\nsquares_x: [\n").unwrap();
    let o = linematch(
        d,
        &[
            "metrology",
            "--no-refine",
            "--positions",
            "small",
            "--artefacts",
            "sphere",
            "--scale",
            "0.25",
            "--calibrate-first",
            "6",
            "--calibration-board",
            "board.yaml",
            "--out",
            "cal",
        ],
    );
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("board.yaml"), "{err}");
    assert!(
        !d.join("cal").exists(),
        "an output folder was written: {err}"
    );
}
