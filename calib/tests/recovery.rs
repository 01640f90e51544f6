//! End to end: render board views with a known rig, solve from the images alone,
//! and compare with the rig that rendered them.
//!
//! Tolerances. The bundle adjustment's covariance `σ² (JᵀJ)⁻¹` propagates the
//! corners' scatter (σ estimated from the residuals, i.e. from the detection
//! noise that blur, sensor noise and quantisation cause) to every parameter. If
//! the solver is right, each estimate differs from the truth by a normal error
//! of that standard deviation, so |estimate − truth| < 4 σ_param holds with
//! probability 1 − 6·10⁻⁵ per parameter (24 parameters: a false failure in about
//! 1 of 650 runs; the images are deterministic, so a run that passes always
//! passes). A biased detector or a wrong model shows up as errors of many σ.
//! Integer-pixel corners would scatter by 1/√12 = 0.29 px per coordinate; the
//! sub-pixel detector must be well below: σ < 0.1 px.

use calib::model::{pose_to_params, Intrinsics, GLOBAL_NAMES};
use calib::solve::SolveOptions;
use calib::{capture, solve, working_volume_poses, Board, PoseRanges};
use scan::rig::{load_rig, Rig};
use scan::sim::SimParams;

fn truth(rig: &Rig) -> Vec<f64> {
    let cam = |c: &scan::rig::Camera| {
        Intrinsics {
            fx_px: c.fx_px,
            fy_px: c.fy_px,
            cx_px: c.cx_px,
            cy_px: c.cy_px,
            distortion: c.distortion,
        }
        .to_params()
    };
    let mut v = Vec::new();
    v.extend(cam(&rig.left));
    v.extend(cam(&rig.right));
    v.extend(pose_to_params(&rig.stereo().right_from_left));
    v
}

#[test]
fn recovers_the_rig_from_rendered_images() {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("capture");
    let poses = working_volume_poses(&board, 12, 3, &PoseRanges::default());
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    capture(&rig, &board, &poses, 3, &params, &dir, &mut |_, _| {}).unwrap();
    let cal = solve(&dir, &SolveOptions::default(), &|s| eprintln!("{s}")).unwrap();
    let r = &cal.report;
    assert_eq!(r.per_image.len(), 24);
    assert!(r.sigma_px < 0.1, "corner scatter {} px", r.sigma_px);
    let t = truth(&rig);
    let mut worst = 0.0f64;
    for (k, p) in r.parameters.iter().enumerate() {
        assert_eq!(p.name, GLOBAL_NAMES[k]);
        let z = (p.value - t[k]) / p.std;
        eprintln!(
            "{:28} {:14.6} ± {:10.6}  true {:14.6}  z {z:+.2}",
            p.name, p.value, p.std, t[k]
        );
        worst = worst.max(z.abs());
    }
    assert!(worst < 4.0, "a parameter is {worst:.1} σ from the truth");
    let baseline_z = (r.baseline_mm.value - 150.0 * 2.0) / r.baseline_mm.std;
    assert!(baseline_z.abs() < 4.0, "baseline {:?}", r.baseline_mm);
    // Epipolar distance: about √2 σ for two noisy corners; 2√2 σ allows for chance.
    assert!(
        r.epipolar.rms_px < 2.0 * std::f64::consts::SQRT_2 * r.sigma_px,
        "{:?} vs σ {}",
        r.epipolar,
        r.sigma_px
    );
    // The written rig is one the suite reads.
    let out = tmp.path().join("est.yaml");
    let (report, corners) = cal.write(&out).unwrap();
    let back = load_rig(&out).unwrap();
    assert!((back.left.fx_px - cal.rig.left.fx_px).abs() < 1e-9);
    assert!((back.stereo().baseline_m() - cal.rig.stereo().baseline_m()).abs() < 1e-12);
    assert!(report.exists() && corners.exists());
    // Detections that are not the manifest's views are refused, with both counts.
    let manifest = calib::capture::load_manifest(&dir).unwrap();
    let e = calib::solve::solve_detections(
        &manifest,
        &board,
        Vec::new(),
        &SolveOptions::default(),
        &|_| {},
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("0 views detected, the manifest has 12"), "{e}");
}
