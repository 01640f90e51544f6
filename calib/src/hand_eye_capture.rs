//! Hand-eye calibration from board images: a robot-mounted scanner sweeps a
//! fixed board, the robot reports its flange pose at each view, and one solve of
//! the images gives both the rig's calibration and each view's board pose in the
//! left camera ([`crate::Calibration::left_from_board`]); paired with the flange
//! poses they are the views [`crate::hand_eye::solve_hand_eye`] takes.
//!
//! The simulated side ([`robot_poses_for`]) puts the scanner where a capture's
//! `rig_from_board` views need it, so `calibrate capture --robot-mounted`
//! renders with the simulator's physics (blur, noise, exposure) and the board
//! poses carry the errors of detection and calibration, not stated noise. Only
//! the robot's repeatability is stated: the reported flange poses are the true
//! ones moved by [`crate::hand_eye::PoseNoise`].
//!
//! A capture directory then holds `robot_poses.json` ([`RobotPosesFile`]: the
//! flange pose of each view, as the robot reported it) and, for checking only,
//! `truth/hand_eye.json` (the true mount and board pose).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, UnitQuaternion, Vector3};
use scan::rig::Rig;
use serde::{Deserialize, Serialize};

use crate::hand_eye::{perturb, HandEyeView, PoseNoise, PoseRt, ROBOT_SALT};
use crate::{Calibration, Error, Result};

/// The robot poses' file in a capture directory.
pub const ROBOT_POSES_FILE: &str = "robot_poses.json";

/// Where the scanner sits on the robot and where the board stands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotMount {
    /// The left camera's pose in the flange frame (the hand-eye unknown X).
    pub flange_from_camera: Isometry3<f64>,
    /// The board's pose in the robot's base frame (the other unknown, Y).
    pub base_from_board: Isometry3<f64>,
}

/// `robot_poses.json`: one flange pose per view of the capture, in view order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotPosesFile {
    pub base_from_flange: Vec<PoseRt>,
}

/// The true flange pose of each view: the one that puts the rig so that it sees
/// the board at `rig_from_board` (a capture's poses), the board being at
/// `mount.base_from_board` and the left camera at `mount.flange_from_camera`.
///
/// ```
/// use calib::hand_eye_capture::{robot_poses_for, RobotMount};
/// use nalgebra::{Isometry3, Translation3, UnitQuaternion};
/// let rig = scan::rig::Rig::table1();
/// let mount = RobotMount {
///     flange_from_camera: Isometry3::translation(0.0, 0.0, 0.1),
///     base_from_board: Isometry3::from_parts(
///         Translation3::new(0.8, 0.0, 0.0),
///         UnitQuaternion::from_euler_angles(0.0, 1.0, 0.0),
///     ),
/// };
/// let rig_from_board = Isometry3::translation(0.0, 0.0, 0.7);
/// let flange = robot_poses_for(&rig, &mount, &[rig_from_board])[0];
/// // Around the loop: base → flange → camera → board is the board's pose.
/// let camera_from_board = rig.left_from_rig() * rig_from_board;
/// let closed = flange * mount.flange_from_camera * camera_from_board;
/// assert!((closed.to_homogeneous() - mount.base_from_board.to_homogeneous()).abs().max() < 1e-12);
/// ```
pub fn robot_poses_for(
    rig: &Rig,
    mount: &RobotMount,
    rig_from_board: &[Isometry3<f64>],
) -> Vec<Isometry3<f64>> {
    let left_from_rig = rig.left_from_rig();
    rig_from_board
        .iter()
        .map(|p| {
            let camera_from_board = left_from_rig * p;
            mount.base_from_board * camera_from_board.inverse() * mount.flange_from_camera.inverse()
        })
        .collect()
}

/// The flange poses the robot reports at each view: [`robot_poses_for`]'s true
/// ones, each moved by the robot's repeatability `noise` (drawn from `seed` and
/// the view, as [`crate::hand_eye::simulate_views`] draws its robot noise).
pub fn reported_robot_poses(
    rig: &Rig,
    mount: &RobotMount,
    rig_from_board: &[Isometry3<f64>],
    noise: &PoseNoise,
    seed: u64,
) -> Vec<Isometry3<f64>> {
    robot_poses_for(rig, mount, rig_from_board)
        .iter()
        .enumerate()
        .map(|(i, f)| perturb(f, noise, seed, i as u64, ROBOT_SALT))
        .collect()
}

/// Capture poses for a robot-mounted sweep: each of `rig_from_board` turned
/// about the rig's axis by up to ±0.5 rad (a fixed sequence), so that the
/// flange rotates about every axis, not only the working volume's tilts
/// (hand-eye needs rotations about two different axes at least).
pub fn turned_about_the_view_axis(rig_from_board: &[Isometry3<f64>]) -> Vec<Isometry3<f64>> {
    rig_from_board
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let turn = 0.5 * (1.7 * i as f64 + 0.3).sin();
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn) * p
        })
        .collect()
}

/// Writes `dir/robot_poses.json`; returns its path.
pub fn write_robot_poses(dir: &Path, base_from_flange: &[Isometry3<f64>]) -> Result<PathBuf> {
    let f = RobotPosesFile {
        base_from_flange: base_from_flange.iter().map(PoseRt::from_isometry).collect(),
    };
    let path = dir.join(ROBOT_POSES_FILE);
    let text = serde_json::to_string_pretty(&f).map_err(|e| Error::Parse {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    std::fs::write(&path, text).map_err(|e| Error::io(&path, e))?;
    Ok(path)
}

/// Reads `dir/robot_poses.json`; errors name the file and the pose.
pub fn load_robot_poses(dir: &Path) -> Result<Vec<Isometry3<f64>>> {
    let path = dir.join(ROBOT_POSES_FILE);
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let f: RobotPosesFile = serde_json::from_str(&text).map_err(|e| Error::Parse {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    f.base_from_flange
        .iter()
        .enumerate()
        .map(|(i, p)| {
            p.to_isometry().map_err(|why| Error::Parse {
                path: path.clone(),
                reason: format!("base_from_flange[{i}]: {why}"),
            })
        })
        .collect()
}

/// The hand-eye views of a solved capture: each view the calibration used
/// (its board pose in the left camera) with the robot's flange pose of that
/// view. Also the view numbers, for the per-view residuals. An error when the
/// robot poses do not match the capture's views one to one.
pub fn views_from_calibration(
    cal: &Calibration,
    base_from_flange: &[Isometry3<f64>],
) -> Result<(Vec<HandEyeView>, Vec<usize>)> {
    if base_from_flange.len() != cal.left_from_board.len() {
        return Err(Error::invalid(
            ROBOT_POSES_FILE,
            format!(
                "{} flange poses for a capture of {} views",
                base_from_flange.len(),
                cal.left_from_board.len()
            ),
        ));
    }
    let (views, ids) = cal
        .left_from_board
        .iter()
        .zip(base_from_flange)
        .enumerate()
        .filter_map(|(v, (c, f))| {
            c.map(|c| {
                (
                    HandEyeView {
                        base_from_flange: *f,
                        camera_from_board: c,
                    },
                    v,
                )
            })
        })
        .unzip();
    Ok((views, ids))
}
