//! `linematch calibrate`: render board views with a (true) rig and solve a rig
//! calibration from the images (the calib crate).

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use scan::sim::SimParams;

use super::common::RigArgs;

#[derive(Subcommand, Debug)]
pub enum CalibrateCommand {
    /// Render a board (chessboard or ChArUco-like) at N poses in the working volume (0.6–0.8 m)
    /// into left/right PNGs, with the rig kept apart under DIR/truth/ for checking only.
    Capture(CaptureArgs),
    /// Detect the board in DIR's images and solve both cameras and the stereo extrinsics;
    /// writes the rig YAML, EST.report.json and EST.corners.json.
    Solve(SolveArgs),
    /// The scanner's pose on a robot flange (eye in hand) from flange poses and measured
    /// board poses: Park–Martin, then a joint refinement, with standard deviations.
    HandEye(super::hand_eye::HandEyeArgs),
    /// Write simulated hand-eye views (stated robot and measurement noise) to try hand-eye on.
    HandEyeSim(super::hand_eye::HandEyeSimArgs),
}

#[derive(Args, Debug)]
pub struct CaptureArgs {
    #[command(flatten)]
    pub rig: RigArgs,
    /// Board YAML ([kind: chessboard | charuco,] squares_x, squares_y, square_size_mm, margin_mm
    /// [, marker_size_mm]); default: a 9×6 chessboard of 20 mm squares
    /// (calib/boards/chessboard_9x6_20mm.yaml); calib/boards/charuco_9x6_30mm.yaml has markers,
    /// so that views of part of it count.
    #[arg(long, value_name = "FILE")]
    pub board: Option<PathBuf>,
    /// Largest offset of the board centre across and up/down from the rig's axis, millimetres.
    /// Beyond about (image width − board width) / 2 the board is partly out of view: a chessboard
    /// view is then rejected, a charuco one still counts.
    #[arg(long, value_delimiter = ',', default_values_t = [40.0, 30.0], value_name = "X,Y")]
    pub lateral_mm: Vec<f64>,
    /// Number of board poses (image pairs).
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub poses: usize,
    /// Seed of the poses and the sensor noise.
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
    /// Camera supersampling per pixel axis, 1–4.
    #[arg(long, default_value_t = 4, value_name = "S")]
    pub supersample: u32,
    /// Extra Gaussian blur beyond the optics' (diffraction + defocus), camera pixels.
    #[arg(long, default_value_t = 0.0, value_name = "PX")]
    pub extra_blur: f64,
    /// Render as a robot-mounted scanner sweeping a fixed board: the poses also turn about the
    /// rig's axis, and DIR/robot_poses.json gets each view's flange pose as the robot reports
    /// it (the true one moved by the robot's repeatability, --robot-noise-*), the true mount
    /// DIR/truth/hand_eye.json. Then `linematch calibrate hand-eye --capture DIR`.
    #[arg(long)]
    pub robot_mounted: bool,
    /// With --robot-mounted: the robot's repeatability, one σ per axis, translation, mm.
    #[arg(long, default_value_t = 0.03, value_name = "MM")]
    pub robot_noise_mm: f64,
    /// With --robot-mounted: the robot's repeatability, one σ per axis, rotation, degrees.
    #[arg(long, default_value_t = 0.005, value_name = "DEG")]
    pub robot_noise_deg: f64,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

#[derive(Args, Debug)]
pub struct SolveArgs {
    /// A directory written by `calibrate capture` (or laid out the same way).
    pub dir: PathBuf,
    /// The calibrated rig YAML to write (the report and corners go beside it).
    #[arg(long, value_name = "EST.yaml")]
    pub out: PathBuf,
    /// Reject views whose median edge spread (Gaussian sigma) exceeds this, pixels.
    #[arg(long, default_value_t = calib::detect::DetectOptions::default().max_edge_sigma_px, value_name = "PX")]
    pub max_blur: f64,
    /// Reject views whose board normal is further than this from the line of sight, degrees.
    #[arg(long, default_value_t = calib::solve::SolveOptions::default().max_obliquity_deg, value_name = "DEG")]
    pub max_obliquity: f64,
    /// Least identified corners for a view of a charuco board (a chessboard view needs them all).
    #[arg(long, default_value_t = calib::detect::DEFAULT_MIN_CORNERS, value_name = "N")]
    pub min_corners: usize,
    /// Use only views both cameras detected, and in them the corners both identified (the problem OpenCV's stereoCalibrate solves).
    #[arg(long)]
    pub stereo_only: bool,
}

pub fn run(command: CalibrateCommand) -> anyhow::Result<()> {
    match command {
        CalibrateCommand::Capture(a) => capture(a),
        CalibrateCommand::Solve(a) => solve(a),
        CalibrateCommand::HandEye(a) => super::hand_eye::solve(a),
        CalibrateCommand::HandEyeSim(a) => super::hand_eye::sim(a),
    }
}

fn capture(a: CaptureArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let board = match &a.board {
        Some(p) => calib::load_board(p).with_context(|| "loading the board")?,
        None => calib::Board::standard(),
    };
    if a.poses == 0 {
        anyhow::bail!("--poses must be at least 1");
    }
    let params = SimParams {
        supersample: a.supersample,
        extra_blur_px: a.extra_blur,
        ..SimParams::default()
    };
    let [x_mm, y_mm] = a.lateral_mm[..] else {
        return Err(calib::Error::invalid(
            "--lateral-mm",
            format!(
                "takes two values, X,Y (millimetres), got {}",
                a.lateral_mm.len()
            ),
        )
        .into());
    };
    if !(x_mm.is_finite() && y_mm.is_finite() && x_mm >= 0.0 && y_mm >= 0.0) {
        return Err(calib::Error::invalid(
            "--lateral-mm",
            format!("{x_mm},{y_mm}: offsets must be finite and ≥ 0"),
        )
        .into());
    }
    let ranges = calib::PoseRanges {
        lateral_m: (x_mm * 1e-3, y_mm * 1e-3),
        ..calib::PoseRanges::default()
    };
    let mut poses = calib::working_volume_poses(&board, a.poses, a.seed, &ranges);
    let robot_noise = a
        .robot_mounted
        .then(|| super::hand_eye::noise(a.robot_noise_mm, a.robot_noise_deg, "--robot-noise"))
        .transpose()?;
    if robot_noise.is_some() {
        poses = calib::hand_eye_capture::turned_about_the_view_axis(&poses);
    }
    eprintln!(
        "calibrate capture: {} poses of a {:?} {}×{} board ({} mm squares), {}×{} px, into {}",
        a.poses,
        board.kind,
        board.squares_x,
        board.squares_y,
        board.square_size_mm,
        rig.left.width_px,
        rig.left.height_px,
        a.out.display()
    );
    let t0 = std::time::Instant::now();
    calib::capture(
        &rig,
        &board,
        &poses,
        a.seed,
        &params,
        &a.out,
        &mut |done, total| {
            eprintln!("  rendered view {done}/{total}");
        },
    )
    .with_context(|| format!("capturing into {}", a.out.display()))?;
    eprintln!(
        "wrote {} image pairs, capture.yaml, board.yaml and truth/ in {:.1} s",
        a.poses,
        t0.elapsed().as_secs_f64()
    );
    if let Some(noise) = robot_noise {
        let path = super::hand_eye::write_robot_capture(&rig, &poses, a.seed, &noise, &a.out)?;
        eprintln!(
            "wrote {} (robot repeatability {} mm, {}° per axis) and truth/hand_eye.json",
            path.display(),
            a.robot_noise_mm,
            a.robot_noise_deg
        );
    }
    Ok(())
}

fn solve(a: SolveArgs) -> anyhow::Result<()> {
    let opts = calib::solve::SolveOptions {
        detect: calib::detect::DetectOptions {
            max_edge_sigma_px: a.max_blur,
            min_corners: a.min_corners,
        },
        max_obliquity_deg: a.max_obliquity,
        stereo_views_only: a.stereo_only,
    };
    let t0 = std::time::Instant::now();
    let cal = calib::solve(&a.dir, &opts, &|line| eprintln!("  {line}"))
        .with_context(|| format!("solving the calibration of {}", a.dir.display()))?;
    let (report, corners) = cal
        .write(&a.out)
        .with_context(|| format!("writing {}", a.out.display()))?;
    for im in cal.report.per_image.iter().filter(|i| !i.used) {
        eprintln!(
            "  view {} {}: not used: {}",
            im.view,
            im.camera,
            im.rejected.as_deref().unwrap_or("no pose")
        );
    }
    let r = &cal.report;
    eprintln!(
        "{} of {} views used ({} by both cameras); RMS left {:.4} px, right {:.4} px, stereo {:.4} px; \
         baseline {:.3} ± {:.3} mm; epipolar RMS {:.4} px; {:.1} s",
        r.views_used,
        r.views,
        r.stereo_views_used,
        r.rms.left_px,
        r.rms.right_px,
        r.rms.stereo_px,
        r.baseline_mm.value,
        r.baseline_mm.std,
        r.epipolar.rms_px,
        t0.elapsed().as_secs_f64()
    );
    eprintln!(
        "wrote {}, {} and {}",
        a.out.display(),
        report.display(),
        corners.display()
    );
    Ok(())
}
