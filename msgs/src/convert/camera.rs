//! Cameras and the rig: `sensor_msgs/CameraInfo` and `tf2_msgs/TFMessage` (`/tf_static`).

use nalgebra::Isometry3;
use scan::rig::{Camera, Distortion, Optics, Rig};

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::TransformStamped;
use crate::sensor_msgs::{distortion_models, CameraInfo, RegionOfInterest};
use crate::std_msgs::Header;
use crate::tf2_msgs::TFMessage;
use crate::RosMessage;

use super::*;
use super::{ConvertError, Result};

/// A camera's calibration as `CameraInfo` for its raw (distorted, unrectified)
/// images: `plumb_bob` with D = `[k1, k2, p1, p2, k3]`, K, R = identity,
/// P = `[K | 0]`, no binning, full-image ROI.
pub fn camera_info_from_camera(cam: &Camera, header: Header) -> CameraInfo {
    let (fx, fy, cx, cy) = (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px);
    CameraInfo {
        header,
        height: cam.height_px,
        width: cam.width_px,
        distortion_model: distortion_models::PLUMB_BOB.to_string(),
        d: cam.distortion.to_opencv().to_vec(),
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

/// A camera from its `CameraInfo` plus its pose in the rig (which CameraInfo does
/// not carry; see [`lookup_transform`]). Accepted: `plumb_bob` with 5
/// coefficients, K = `[fx 0 cx; 0 fy cy; 0 0 1]` with fx, fy > 0, no binning, no
/// ROI (or one covering the whole image). R and P describe rectification, which
/// the core does not use; they must only be finite.
pub fn camera_from_camera_info(
    info: &CameraInfo,
    name: impl Into<String>,
    rig_from_camera: Isometry3<f64>,
) -> Result<Camera> {
    let what = CameraInfo::TYPE_NAME;
    if info.width == 0 {
        return Err(ConvertError::new(what, "width", "is zero"));
    }
    if info.height == 0 {
        return Err(ConvertError::new(what, "height", "is zero"));
    }
    if info.distortion_model != distortion_models::PLUMB_BOB {
        return Err(ConvertError::new(
            what,
            "distortion_model",
            format!(
                "`{}` is not supported (expected plumb_bob)",
                info.distortion_model
            ),
        ));
    }
    if info.d.len() != 5 {
        return Err(ConvertError::new(
            what,
            "d",
            format!(
                "has {} coefficients, plumb_bob needs 5 (k1 k2 p1 p2 k3)",
                info.d.len()
            ),
        ));
    }
    let finite = |field: &str, vals: &[f64]| -> Result<()> {
        match vals.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(ConvertError::new(
                what,
                format!("{field}[{i}]"),
                format!("is {}, must be finite", vals[i]),
            )),
            None => Ok(()),
        }
    };
    finite("d", &info.d)?;
    finite("k", &info.k)?;
    finite("r", &info.r)?;
    finite("p", &info.p)?;
    let k = &info.k;
    if k[0] == 0.0 {
        return Err(ConvertError::new(
            what,
            "k[0]",
            "is 0: the camera is uncalibrated",
        ));
    }
    if k[0] < 0.0 || k[4] <= 0.0 {
        let (i, v) = if k[0] < 0.0 { (0, k[0]) } else { (4, k[4]) };
        return Err(ConvertError::new(
            what,
            format!("k[{i}]"),
            format!("focal length {v} must be positive"),
        ));
    }
    for (i, expected) in [(1, 0.0), (3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
        if k[i] != expected {
            return Err(ConvertError::new(
                what,
                format!("k[{i}]"),
                format!(
                    "is {}, expected {expected} (K = [fx 0 cx; 0 fy cy; 0 0 1]{})",
                    k[i],
                    if i == 1 {
                        "; skew is not supported"
                    } else {
                        ""
                    }
                ),
            ));
        }
    }
    for (field, b) in [("binning_x", info.binning_x), ("binning_y", info.binning_y)] {
        if b > 1 {
            return Err(ConvertError::new(
                what,
                field,
                format!("is {b}; binned images are not supported"),
            ));
        }
    }
    let roi = &info.roi;
    let full = *roi == RegionOfInterest::default()
        || (roi.x_offset == 0
            && roi.y_offset == 0
            && roi.width == info.width
            && roi.height == info.height);
    if !full {
        return Err(ConvertError::new(
            what,
            "roi",
            "a region of interest smaller than the image is not supported",
        ));
    }
    let d = &info.d;
    Ok(Camera {
        name: name.into(),
        width_px: info.width,
        height_px: info.height,
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        distortion: Distortion::from_opencv([d[0], d[1], d[2], d[3], d[4]]),
        rig_from_camera,
    })
}

/// TF frame names of the rig. Point clouds and meshes are in the `left` frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RigFrames {
    /// The rig frame: origin at the baseline midpoint, x towards the right camera,
    /// y down, z towards the object.
    pub rig: String,
    /// Optical frames (x right, y down, z forward) of the devices.
    pub left: String,
    pub right: String,
    pub projector: String,
}

impl Default for RigFrames {
    fn default() -> RigFrames {
        RigFrames {
            rig: "scanner_rig".to_string(),
            left: "scanner_left_optical".to_string(),
            right: "scanner_right_optical".to_string(),
            projector: "scanner_projector_optical".to_string(),
        }
    }
}

/// The rig's static transforms (rig → left, rig → right, rig → projector), each
/// the device's pose in the rig frame: what `/tf_static` carries.
pub fn rig_to_tf(rig: &Rig, frames: &RigFrames, stamp: Time) -> TFMessage {
    let tf = |child: &str, cam: &Camera| TransformStamped {
        header: Header::new(stamp, frames.rig.clone()),
        child_frame_id: child.to_string(),
        transform: transform_from_isometry(&cam.rig_from_camera),
    };
    TFMessage {
        transforms: vec![
            tf(&frames.left, &rig.left),
            tf(&frames.right, &rig.right),
            tf(&frames.projector, &rig.projector),
        ],
    }
}

/// The transform `parent` → `child` (the child's pose in the parent frame) found
/// directly in `tf`, or its inverse when `tf` holds `child` → `parent`.
pub fn lookup_transform(tf: &TFMessage, parent: &str, child: &str) -> Result<Isometry3<f64>> {
    let what = TFMessage::TYPE_NAME;
    for (i, t) in tf.transforms.iter().enumerate() {
        let forward = t.header.frame_id == parent && t.child_frame_id == child;
        let backward = t.header.frame_id == child && t.child_frame_id == parent;
        if forward || backward {
            let iso = isometry_from_transform(&t.transform).map_err(|e| match e {
                ConvertError::Field { field, reason, .. } => {
                    ConvertError::new(what, format!("transforms[{i}].transform.{field}"), reason)
                }
            })?;
            return Ok(if forward { iso } else { iso.inverse() });
        }
    }
    Err(ConvertError::new(
        what,
        "transforms",
        format!("no transform between `{parent}` and `{child}`"),
    ))
}

/// Rebuilds a rig from the three devices' `CameraInfo` and the rig's transforms
/// (as [`rig_to_tf`] writes them); `optics` is not on the wire.
pub fn rig_from_msgs(
    left: &CameraInfo,
    right: &CameraInfo,
    projector: &CameraInfo,
    tf: &TFMessage,
    frames: &RigFrames,
    optics: Optics,
) -> Result<Rig> {
    let device = |info: &CameraInfo, name: &str, frame: &str| -> Result<Camera> {
        let pose = lookup_transform(tf, &frames.rig, frame)?;
        camera_from_camera_info(info, name, pose)
    };
    Ok(Rig {
        left: device(left, "left", &frames.left)?,
        right: device(right, "right", &frames.right)?,
        projector: device(projector, "projector", &frames.projector)?,
        optics,
    })
}
