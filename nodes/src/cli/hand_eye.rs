//! `linematch calibrate hand-eye` (the scanner's pose on a robot flange from
//! flange poses and measured board poses) and `calibrate hand-eye-sim`
//! (simulated views with stated robot and measurement noise, for trying it).

use std::path::PathBuf;

use anyhow::Context;
use calib::hand_eye::{
    outline, simulate_views, solve_hand_eye, HandEyeView, PoseNoise, PoseRt, ViewsFile,
};
use calib::hand_eye_capture::{
    load_robot_poses, reported_robot_poses, views_from_calibration, write_robot_poses, RobotMount,
};
use clap::Args;
use nalgebra::{Isometry3, Translation3, UnitQuaternion};

#[derive(Args, Debug)]
#[command(group(clap::ArgGroup::new("input").required(true).args(["views", "capture"])))]
pub struct HandEyeArgs {
    /// Views file (JSON): {"views": [{"base_from_flange": {"r": [[3×3]], "t": [x,y,z]},
    /// "camera_from_board": {…}}, …]}, metres; the flange poses as the robot reports
    /// them, the board poses as the calibrated scanner measured them.
    #[arg(long, value_name = "FILE")]
    pub views: Option<PathBuf>,
    /// Or a capture directory of board images with robot_poses.json (`calibrate capture
    /// --robot-mounted`, or a real sweep laid out the same way): solved for the rig first, each
    /// used view's board pose then paired with its flange pose.
    #[arg(long, value_name = "DIR")]
    pub capture: Option<PathBuf>,
    /// Output JSON: flange_from_camera (and its standard deviations), base_from_board,
    /// Park–Martin's closed form, loop RMS and per-view RMS.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct HandEyeSimArgs {
    /// Number of views.
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub views: usize,
    /// Seed of the poses and the noise.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
    /// Robot repeatability, one σ per axis: translation, mm.
    #[arg(long, default_value_t = 0.03, value_name = "MM")]
    pub robot_noise_mm: f64,
    /// Robot repeatability, one σ per axis: rotation, degrees.
    #[arg(long, default_value_t = 0.005, value_name = "DEG")]
    pub robot_noise_deg: f64,
    /// Board-pose measurement noise, one σ per axis: translation, mm.
    #[arg(long, default_value_t = 0.02, value_name = "MM")]
    pub measurement_noise_mm: f64,
    /// Board-pose measurement noise, one σ per axis: rotation, degrees.
    #[arg(long, default_value_t = 0.003, value_name = "DEG")]
    pub measurement_noise_deg: f64,
    /// Views file to write; the true pose goes beside it as FILE.truth.json.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

pub(super) fn noise(mm: f64, deg: f64, what: &str) -> anyhow::Result<PoseNoise> {
    if !(mm.is_finite() && mm >= 0.0 && deg.is_finite() && deg >= 0.0) {
        return Err(calib::Error::invalid(
            what,
            format!("{mm} mm, {deg}°: must be finite and ≥ 0"),
        )
        .into());
    }
    Ok(PoseNoise {
        translation_m: mm * 1e-3,
        rotation_rad: deg.to_radians(),
    })
}

/// The simulation's true scanner pose on the flange and board in the base.
fn sim_truth() -> (Isometry3<f64>, Isometry3<f64>) {
    (
        Isometry3::from_parts(
            Translation3::new(0.05, -0.02, 0.12),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 1.5),
        ),
        Isometry3::from_parts(
            Translation3::new(0.9, 0.1, -0.2),
            UnitQuaternion::from_euler_angles(3.0, 0.1, -0.4),
        ),
    )
}

pub fn sim(a: HandEyeSimArgs) -> anyhow::Result<()> {
    if a.views < 3 {
        return Err(calib::Error::invalid("--views", format!("{}: at least 3", a.views)).into());
    }
    let robot = noise(a.robot_noise_mm, a.robot_noise_deg, "--robot-noise")?;
    let measured = noise(
        a.measurement_noise_mm,
        a.measurement_noise_deg,
        "--measurement-noise",
    )?;
    let (x, y) = sim_truth();
    let views = simulate_views(&x, &y, a.views, a.seed, &robot, &measured);
    let text = serde_json::to_string_pretty(&ViewsFile::from_views(&views))?;
    std::fs::write(&a.out, text).with_context(|| format!("writing {}", a.out.display()))?;
    let truth = a.out.with_extension("truth.json");
    let t = serde_json::json!({
        "flange_from_camera": PoseRt::from_isometry(&x),
        "base_from_board": PoseRt::from_isometry(&y),
        "robot_noise": robot, "measurement_noise": measured,
    });
    std::fs::write(&truth, serde_json::to_string_pretty(&t)?)
        .with_context(|| format!("writing {}", truth.display()))?;
    eprintln!(
        "wrote {} views to {} (truth: {})",
        a.views,
        a.out.display(),
        truth.display()
    );
    Ok(())
}

/// After a `--robot-mounted` capture of `rig_from_board` views: the flange poses
/// as the robot reports them (`noise` on the true ones) in DIR/robot_poses.json,
/// and the true mount in DIR/truth/hand_eye.json.
pub(super) fn write_robot_capture(
    rig: &scan::rig::Rig,
    rig_from_board: &[Isometry3<f64>],
    seed: u64,
    noise: &PoseNoise,
    dir: &std::path::Path,
) -> anyhow::Result<PathBuf> {
    let (x, y) = sim_truth();
    let mount = RobotMount {
        flange_from_camera: x,
        base_from_board: y,
    };
    let reported = reported_robot_poses(rig, &mount, rig_from_board, noise, seed);
    let path = write_robot_poses(dir, &reported)?;
    let truth = dir.join("truth/hand_eye.json");
    let t = serde_json::json!({
        "flange_from_camera": PoseRt::from_isometry(&x),
        "base_from_board": PoseRt::from_isometry(&y),
        "robot_noise": noise,
    });
    std::fs::write(&truth, serde_json::to_string_pretty(&t)?)
        .with_context(|| format!("writing {}", truth.display()))?;
    Ok(path)
}

/// The views and the board of `a`: a views file's (the standard board's outline
/// for the residuals), or a capture's, solved for the rig first.
fn load_views(a: &HandEyeArgs) -> anyhow::Result<(Vec<HandEyeView>, calib::Board, PathBuf)> {
    if let Some(dir) = &a.capture {
        let board = calib::load_board(&dir.join("board.yaml"))?;
        let robot = load_robot_poses(dir)?;
        let cal = calib::solve(dir, &calib::solve::SolveOptions::default(), &|line| {
            eprintln!("  {line}")
        })
        .with_context(|| format!("solving the calibration of {}", dir.display()))?;
        let (views, used) = views_from_calibration(&cal, &robot)?;
        let r = &cal.report;
        eprintln!(
            "calibration: {} of {} views used, stereo RMS {:.4} px, baseline {:.3} ± {:.3} mm; \
             hand-eye on views {used:?}",
            r.views_used, r.views, r.rms.stereo_px, r.baseline_mm.value, r.baseline_mm.std
        );
        return Ok((views, board, dir.clone()));
    }
    let path = a.views.clone().unwrap_or_default();
    Ok((ViewsFile::load(&path)?, calib::Board::standard(), path))
}

pub fn solve(a: HandEyeArgs) -> anyhow::Result<()> {
    let (views, board, source) = load_views(&a)?;
    let est = solve_hand_eye(&views, &outline(&board))
        .with_context(|| format!("solving the hand-eye calibration of {}", source.display()))?;
    let x = &est.flange_from_camera;
    let out = serde_json::json!({
        "flange_from_camera": PoseRt::from_isometry(x),
        "flange_from_camera_quaternion_xyzw": [x.rotation.i, x.rotation.j, x.rotation.k, x.rotation.w],
        "translation_std_m": est.translation_std_m,
        "rotation_std_rad": est.rotation_std_rad,
        "base_from_board": PoseRt::from_isometry(&est.base_from_board),
        "park_martin": PoseRt::from_isometry(&est.park_martin),
        "loop_rms_m": est.rms_m,
        "view_rms_m": est.view_rms_m,
        "views": views.len(),
    });
    std::fs::write(&a.out, serde_json::to_string_pretty(&out)?)
        .with_context(|| format!("writing {}", a.out.display()))?;
    let t = x.translation.vector * 1e3;
    let std_mm = est.translation_std_m.map(|v| v * 1e3);
    eprintln!(
        "{} views: flange_from_camera t = [{:.3}, {:.3}, {:.3}] mm (σ {:.3}, {:.3}, {:.3} mm), \
         rotation σ {:.4}°, {:.4}°, {:.4}°; loop RMS {:.3} mm; wrote {}",
        views.len(),
        t.x,
        t.y,
        t.z,
        std_mm[0],
        std_mm[1],
        std_mm[2],
        est.rotation_std_rad[0].to_degrees(),
        est.rotation_std_rad[1].to_degrees(),
        est.rotation_std_rad[2].to_degrees(),
        est.rms_m * 1e3,
        a.out.display()
    );
    Ok(())
}
