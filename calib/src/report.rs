//! The solve's report (JSON beside the rig file) and the detected corners it used
//! (JSON, for independent checks such as OpenCV's).

use serde::{Deserialize, Serialize};

/// A value with its standard deviation from the covariance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ValueStd {
    pub name: String,
    pub value: f64,
    pub std: f64,
}

/// RMS reprojection error over corners (`sqrt(Σ|e|² / N)`, pixels).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rms {
    pub left_px: f64,
    pub right_px: f64,
    /// Both cameras together (what OpenCV's `stereoCalibrate` returns).
    pub stereo_px: f64,
}

/// Residuals of one image, or why it was not used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ImageResidual {
    pub view: usize,
    pub camera: String,
    pub used: bool,
    pub corners: usize,
    pub rms_px: Option<f64>,
    pub max_px: Option<f64>,
    /// Median edge spread of the detected board, pixels (Gaussian σ).
    pub edge_sigma_px: Option<f64>,
    pub rejected: Option<String>,
}

/// Distance of each right corner from its left corner's epipolar line, pixels
/// (right image, undistorted), over the views both cameras used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Epipolar {
    pub pairs: usize,
    pub rms_px: f64,
    pub max_px: f64,
}

/// The report of a solve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Report {
    pub views: usize,
    pub views_used: usize,
    pub stereo_views_used: usize,
    pub observations: usize,
    pub rms: Rms,
    /// Standard deviation of one corner coordinate from the residuals, pixels.
    pub sigma_px: f64,
    /// Intrinsics, distortion and `right_from_left` with standard deviations.
    pub parameters: Vec<ValueStd>,
    pub baseline_mm: ValueStd,
    /// Angle of the rotation `right_from_left`, degrees.
    pub stereo_angle_deg: f64,
    pub epipolar: Epipolar,
    pub per_image: Vec<ImageResidual>,
    pub solver: String,
    pub evaluations: usize,
}

/// The corners of one view that the solve used (`None`: not used), and the
/// board corner index of each (`corners_board_m` row; all of them, in order, for a
/// chessboard; the identified ones for a `charuco` board).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ViewCorners {
    pub view: usize,
    pub left_px: Option<Vec<[f64; 2]>>,
    pub right_px: Option<Vec<[f64; 2]>>,
    pub left_ids: Option<Vec<usize>>,
    pub right_ids: Option<Vec<usize>>,
}

/// Everything an independent solver needs to solve the same problem.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CornersFile {
    pub image_width_px: u32,
    pub image_height_px: u32,
    /// Board-frame corner positions, metres, in corner-index order.
    pub corners_board_m: Vec<[f64; 3]>,
    pub views: Vec<ViewCorners>,
}
