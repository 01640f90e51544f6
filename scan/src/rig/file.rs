//! The rig calibration file (YAML).
//!
//! Each device uses the fields of an OpenCV / ROS `camera_info` YAML file
//! (`image_width`, `image_height`, `camera_matrix`, `distortion_model`,
//! `distortion_coefficients`, `rectification_matrix`, `projection_matrix`), so a
//! real calibration drops in, plus `rig_from_camera` (extrinsics) for each device.

use std::path::Path;

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

use super::{Camera, Distortion, Optics, Rig};
use crate::{Error, Result};

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct MatrixYaml {
    rows: usize,
    cols: usize,
    data: Vec<f64>,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PoseYaml {
    /// Row-major 3×3 rotation matrix.
    rotation: MatrixYaml,
    translation_m: [f64; 3],
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct DeviceYaml {
    camera_name: String,
    image_width: u32,
    image_height: u32,
    camera_matrix: MatrixYaml,
    distortion_model: String,
    distortion_coefficients: MatrixYaml,
    rectification_matrix: MatrixYaml,
    projection_matrix: MatrixYaml,
    rig_from_camera: PoseYaml,
}

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct RigYaml {
    optics: Optics,
    left: DeviceYaml,
    right: DeviceYaml,
    projector: DeviceYaml,
}

fn matrix_yaml(rows: usize, cols: usize, data: impl IntoIterator<Item = f64>) -> MatrixYaml {
    MatrixYaml {
        rows,
        cols,
        data: data.into_iter().collect(),
    }
}

fn device_yaml(c: &Camera) -> DeviceYaml {
    let k = c.k();
    let r = c.rig_from_camera.rotation.to_rotation_matrix().into_inner();
    let t = c.rig_from_camera.translation.vector;
    DeviceYaml {
        camera_name: c.name.clone(),
        image_width: c.width_px,
        image_height: c.height_px,
        camera_matrix: matrix_yaml(3, 3, (0..9).map(|i| k[(i / 3, i % 3)])),
        distortion_model: "plumb_bob".to_string(),
        distortion_coefficients: matrix_yaml(1, 5, c.distortion.to_opencv()),
        rectification_matrix: matrix_yaml(3, 3, (0..9).map(|i| f64::from(u8::from(i % 4 == 0)))),
        projection_matrix: matrix_yaml(
            3,
            4,
            (0..12).map(|i| if i % 4 == 3 { 0.0 } else { k[(i / 4, i % 4)] }),
        ),
        rig_from_camera: PoseYaml {
            rotation: matrix_yaml(3, 3, (0..9).map(|i| r[(i / 3, i % 3)])),
            translation_m: [t.x, t.y, t.z],
        },
    }
}

/// Serialises a rig to the calibration-file YAML.
pub fn rig_to_yaml(rig: &Rig) -> String {
    let y = RigYaml {
        optics: rig.optics,
        left: device_yaml(&rig.left),
        right: device_yaml(&rig.right),
        projector: device_yaml(&rig.projector),
    };
    let body = serde_yaml_ng::to_string(&y).unwrap_or_default();
    format!(
        "# LineMatch rig calibration. Frames: rig origin at the baseline midpoint, x towards\n\
         # the right camera, y down, z towards the object. Units: pixels, metres, micrometres.\n\
         # Device fields follow OpenCV / ROS camera_info YAML; rig_from_camera maps device\n\
         # coordinates to the rig frame.\n{body}"
    )
}

/// Reads and validates a rig file.
pub fn load_rig(path: &Path) -> Result<Rig> {
    // A rig file the user named but that cannot be read is bad input (exit 2).
    let text = std::fs::read_to_string(path).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        reason: format!("cannot read: {e}"),
    })?;
    parse_rig(&text, path)
}

/// Parses and validates rig YAML; `path` is only used in error messages.
pub fn parse_rig(text: &str, path: &Path) -> Result<Rig> {
    let y: RigYaml = serde_yaml_ng::from_str(text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    let cfg = |field: String, reason: String| Error::Config {
        path: path.to_path_buf(),
        field,
        reason,
    };
    let o = &y.optics;
    for (name, v) in [
        ("pixel_pitch_um", o.pixel_pitch_um),
        ("focal_length_mm", o.focal_length_mm),
        ("f_number", o.f_number),
        ("focus_distance_m", o.focus_distance_m),
        ("exposure_ms", o.exposure_ms),
        ("wavelength_nm", o.wavelength_nm),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(cfg(
                format!("optics.{name}"),
                format!("must be positive, got {v}"),
            ));
        }
    }
    let (left, right) = (
        device(&y.left, "left", &cfg)?,
        device(&y.right, "right", &cfg)?,
    );
    if (y.left.image_width, y.left.image_height) != (y.right.image_width, y.right.image_height) {
        return Err(cfg(
            "right.image_width".into(),
            format!(
                "right image {}x{} differs from left {}x{}: the stereo pair must share one size",
                y.right.image_width, y.right.image_height, y.left.image_width, y.left.image_height
            ),
        ));
    }
    Ok(Rig {
        left,
        right,
        projector: device(&y.projector, "projector", &cfg)?,
        optics: y.optics,
    })
}

fn check_matrix(
    m: &MatrixYaml,
    rows: usize,
    cols: usize,
    field: &str,
    cfg: &dyn Fn(String, String) -> Error,
) -> Result<()> {
    if m.rows != rows || m.cols != cols || m.data.len() != rows * cols {
        return Err(cfg(
            field.to_string(),
            format!(
                "expected a {rows}x{cols} matrix with {} values, got rows {} cols {} and {} values",
                rows * cols,
                m.rows,
                m.cols,
                m.data.len()
            ),
        ));
    }
    if let Some(i) = m.data.iter().position(|v| !v.is_finite()) {
        return Err(cfg(
            format!("{field}.data[{i}]"),
            format!("not finite: {}", m.data[i]),
        ));
    }
    Ok(())
}

fn device(d: &DeviceYaml, name: &str, cfg: &dyn Fn(String, String) -> Error) -> Result<Camera> {
    let f = |s: &str| format!("{name}.{s}");
    if d.image_width == 0 || d.image_height == 0 {
        return Err(cfg(f("image_width"), "image size must be positive".into()));
    }
    check_matrix(&d.camera_matrix, 3, 3, &f("camera_matrix"), cfg)?;
    check_matrix(
        &d.rectification_matrix,
        3,
        3,
        &f("rectification_matrix"),
        cfg,
    )?;
    check_matrix(&d.projection_matrix, 3, 4, &f("projection_matrix"), cfg)?;
    check_matrix(
        &d.rig_from_camera.rotation,
        3,
        3,
        &f("rig_from_camera.rotation"),
        cfg,
    )?;
    let k = &d.camera_matrix.data;
    let (fx, fy, cx, cy) = (k[0], k[4], k[2], k[5]);
    if fx.is_nan() || fx <= 0.0 {
        return Err(cfg(
            f("camera_matrix.data[0]"),
            format!("focal length fx must be positive, got {fx}"),
        ));
    }
    if fy.is_nan() || fy <= 0.0 {
        return Err(cfg(
            f("camera_matrix.data[4]"),
            format!("focal length fy must be positive, got {fy}"),
        ));
    }
    if k[1] != 0.0 || k[3] != 0.0 || k[6] != 0.0 || k[7] != 0.0 || k[8] != 1.0 {
        return Err(cfg(
            f("camera_matrix"),
            "expected [fx 0 cx; 0 fy cy; 0 0 1] (skew is not supported)".into(),
        ));
    }
    let (w, h) = (f64::from(d.image_width), f64::from(d.image_height));
    if !(cx > 0.0 && cx < w && cy > 0.0 && cy < h) {
        return Err(cfg(
            f("camera_matrix"),
            format!(
                "principal point ({cx}, {cy}) lies outside the {}x{} image: image size disagrees with K",
                d.image_width, d.image_height
            ),
        ));
    }
    let fov_deg = 2.0 * (w / 2.0 / fx).atan().to_degrees();
    if !(1.0..=170.0).contains(&fov_deg) {
        return Err(cfg(
            f("camera_matrix"),
            format!("horizontal field of view {fov_deg:.1}° from fx {fx} and width {} is implausible: image size disagrees with K", d.image_width),
        ));
    }
    let dc = &d.distortion_coefficients;
    let model = d.distortion_model.as_str();
    if model != "plumb_bob" && model != "rational_polynomial" {
        return Err(cfg(
            f("distortion_model"),
            format!("unsupported model `{model}` (use plumb_bob)"),
        ));
    }
    if dc.data.len() < 5 || dc.data[5..].iter().any(|v| *v != 0.0) {
        return Err(cfg(
            f("distortion_coefficients"),
            format!(
                "expected 5 plumb_bob coefficients [k1 k2 p1 p2 k3], got {}",
                dc.data.len()
            ),
        ));
    }
    if let Some(i) = dc.data.iter().position(|v| !v.is_finite()) {
        return Err(cfg(
            format!("{}.data[{i}]", f("distortion_coefficients")),
            "not finite".into(),
        ));
    }
    let r = &d.rectification_matrix.data;
    let identity = (0..9).all(|i| (r[i] - f64::from(u8::from(i % 4 == 0))).abs() < 1e-9);
    if !identity {
        return Err(cfg(
            f("rectification_matrix"),
            "only unrectified images (identity rectification) are supported".into(),
        ));
    }
    let rm = &d.rig_from_camera.rotation.data;
    let rot = Matrix3::from_row_slice(rm);
    let err = (rot.transpose() * rot - Matrix3::identity()).abs().max();
    if err > 1e-6 || (rot.determinant() - 1.0).abs() > 1e-6 {
        return Err(cfg(
            f("rig_from_camera.rotation"),
            format!(
                "not a rotation: |RᵀR − I| = {err:.2e}, det = {:.6}",
                rot.determinant()
            ),
        ));
    }
    let t = d.rig_from_camera.translation_m;
    if t.iter().any(|v| !v.is_finite()) {
        return Err(cfg(f("rig_from_camera.translation_m"), "not finite".into()));
    }
    let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot));
    Ok(Camera {
        name: d.camera_name.clone(),
        width_px: d.image_width,
        height_px: d.image_height,
        fx_px: fx,
        fy_px: fy,
        cx_px: cx,
        cy_px: cy,
        distortion: Distortion::from_opencv([
            dc.data[0], dc.data[1], dc.data[2], dc.data[3], dc.data[4],
        ]),
        rig_from_camera: Isometry3::from_parts(Translation3::new(t[0], t[1], t[2]), rotation),
    })
}
