//! The scanner rig: two cameras and a line projector, their calibration file and
//! the two-view geometry between them.
//!
//! Frames: the *rig* frame has its origin at the middle of the camera baseline, x
//! along the baseline towards the right camera, y down, z towards the object. The
//! *left-camera* frame is the one outputs (depth, point clouds, meshes) are given in.

mod camera;
mod distortion;
mod file;
mod stereo;

pub use camera::Camera;
pub use distortion::Distortion;
pub use file::{load_rig, parse_rig, rig_to_yaml};
pub use stereo::{depth_from_flow, flow_from_depth, Stereo};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// Lens and sensor properties the simulator needs beyond the calibration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Optics {
    /// Sensor pixel pitch, micrometres (Sony IMX035: 3.63).
    pub pixel_pitch_um: f64,
    /// Lens focal length, millimetres.
    pub focal_length_mm: f64,
    /// Aperture f-number.
    pub f_number: f64,
    /// Distance the lens is focused at, metres.
    pub focus_distance_m: f64,
    /// Exposure time, milliseconds (recorded; the static scene makes it irrelevant to blur).
    pub exposure_ms: f64,
    /// Mean wavelength of the projector light, nanometres (for the diffraction blur).
    pub wavelength_nm: f64,
}

/// The calibrated rig: left and right cameras, projector, optics.
#[derive(Clone, Debug, PartialEq)]
pub struct Rig {
    pub left: Camera,
    pub right: Camera,
    pub projector: Camera,
    pub optics: Optics,
}

/// Baseline of the paper's rig, metres.
pub const TABLE1_BASELINE_M: f64 = 0.300;
/// Distance the paper's cameras converge on, metres.
pub const TABLE1_CONVERGENCE_M: f64 = 0.700;

impl Rig {
    /// The paper's rig (Table 1): 1328×1048 px cameras with 3.63 µm pixels and 8 mm
    /// lenses at f/5.6, 300 mm baseline converged on 700 mm, a 1280×720 projector
    /// midway between them. Distortion coefficients are small, plausible values for
    /// an 8 mm machine-vision lens (so the distortion code paths are exercised).
    pub fn table1() -> Rig {
        let optics = Optics {
            pixel_pitch_um: 3.63,
            focal_length_mm: 8.0,
            f_number: 5.6,
            focus_distance_m: TABLE1_CONVERGENCE_M,
            exposure_ms: 16.6,
            wavelength_nm: 550.0,
        };
        let f_px = optics.focal_length_mm * 1e3 / optics.pixel_pitch_um;
        let half_b = TABLE1_BASELINE_M / 2.0;
        let toe_in = half_b.atan2(TABLE1_CONVERGENCE_M);
        let pose = |x: f64, yaw: f64| {
            Isometry3::from_parts(
                Translation3::new(x, 0.0, 0.0),
                UnitQuaternion::from_axis_angle(&Vector3::y_axis(), yaw),
            )
        };
        let camera = |name: &str, x: f64, yaw: f64, d: [f64; 5]| Camera {
            name: name.to_string(),
            width_px: 1328,
            height_px: 1048,
            fx_px: f_px,
            fy_px: f_px,
            cx_px: 663.5,
            cy_px: 523.5,
            distortion: Distortion::from_opencv(d),
            rig_from_camera: pose(x, yaw),
        };
        Rig {
            left: camera("left", -half_b, toe_in, [-0.045, 0.08, 2e-4, -1e-4, 0.0]),
            right: camera("right", half_b, -toe_in, [-0.05, 0.09, -1e-4, 2e-4, 0.0]),
            projector: Camera {
                name: "projector".to_string(),
                width_px: 1280,
                height_px: 720,
                fx_px: 1600.0,
                fy_px: 1600.0,
                cx_px: 639.5,
                cy_px: 359.5,
                distortion: Distortion::default(),
                rig_from_camera: Isometry3::identity(),
            },
            optics,
        }
    }

    /// The same rig with every image (cameras and projector) scaled by `s`; pixel
    /// pitch grows by `1/s` so the optics stay physically consistent.
    pub fn scaled(&self, s: f64) -> Rig {
        Rig {
            left: self.left.scaled(s),
            right: self.right.scaled(s),
            projector: self.projector.scaled(s),
            optics: Optics {
                pixel_pitch_um: self.optics.pixel_pitch_um / s,
                ..self.optics
            },
        }
    }

    /// `None` when both cameras of `self` have the image sizes of `rendered`'s,
    /// else what differs ("for 664x524 px images, rendered 1328x1048 px"): a
    /// calibration made at another scale cannot match or triangulate these images.
    ///
    /// ```
    /// use scan::rig::Rig;
    /// let full = Rig::table1();
    /// assert_eq!(full.image_size_mismatch(&full), None);
    /// let why = full.scaled(0.5).image_size_mismatch(&full).unwrap();
    /// assert_eq!(why, "for 664x524 px images, rendered 1328x1048 px");
    /// ```
    pub fn image_size_mismatch(&self, rendered: &Rig) -> Option<String> {
        let size = |c: &Camera| (c.width_px, c.height_px);
        if size(&self.left) == size(&rendered.left) && size(&self.right) == size(&rendered.right) {
            return None;
        }
        Some(format!(
            "for {}x{} px images, rendered {}x{} px",
            self.left.width_px, self.left.height_px, rendered.left.width_px, rendered.left.height_px
        ))
    }

    /// Two-view geometry between the left and right cameras.
    pub fn stereo(&self) -> Stereo<'_> {
        Stereo::new(&self.left, &self.right)
    }

    /// Maps rig-frame points to the left-camera frame.
    pub fn left_from_rig(&self) -> Isometry3<f64> {
        self.left.rig_from_camera.inverse()
    }
}
