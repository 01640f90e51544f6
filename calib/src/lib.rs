//! Stereo rig calibration from images of a chessboard or a ChArUco-like board.
//!
//! | module | role |
//! |---|---|
//! | [`board`] | board geometry (YAML), corner numbering, printed reflectance |
//! | [`poses`] | board poses in the working volume |
//! | [`render`] | the board as a camera sees it, with the scan renderer's physics |
//! | [`capture`] | render many views, write a calibration directory |
//! | [`dictionary`] | the markers' 4×4-bit codes (minimum distance 4), decoding |
//! | [`markers`] | markers in an image: threshold, quads, decoded ids |
//! | [`charuco`] | a ChArUco-like board's corners named by the markers around them |
//! | [`detect`] | board corners to sub-pixel accuracy, rejections with reasons |
//! | [`zhang`] | homographies, Zhang's intrinsics, initial poses |
//! | [`bundle`] | the bundle adjustment over both cameras and its covariance |
//! | [`solve`] | directory → calibrated rig file, report, detected corners |
//! | [`hand_eye`] | the scanner's pose on a robot flange from board views and flange poses |

pub mod board;
pub mod bundle;
pub mod capture;
pub mod charuco;
pub mod detect;
pub mod dictionary;
mod error;
mod fimage;
mod grid;
pub mod hand_eye;
pub mod hand_eye_capture;
mod lm;
pub mod markers;
pub mod model;
pub mod poses;
mod rays;
pub mod render;
pub mod report;
pub mod solve;
mod subpix;
pub mod zhang;

pub use board::{load_board, parse_board, Board, BoardKind};
pub use capture::{capture, load_manifest, Manifest};
pub use error::{Error, Result};
pub use poses::{working_volume_poses, PoseRanges};
pub use rays::RayTable;
pub use solve::{solve, Calibration};
