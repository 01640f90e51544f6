//! Geometry: points, transforms and poses to and from nalgebra.

use nalgebra::{Isometry3, Point3, Quaternion as NaQuaternion, Translation3, UnitQuaternion};

use crate::geometry_msgs::{Point, Pose, Quaternion, Transform, Vector3};
use crate::RosMessage;

use super::{ConvertError, Result};

pub fn point_to_msg(p: &Point3<f64>) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

pub fn point_from_msg(p: &Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

fn quaternion_to_msg(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// A unit quaternion from a message: finite, and of norm 1 within 1e-3
/// (normalised; kept bit for bit when already unit to rounding).
fn quaternion_from_msg(
    q: &Quaternion,
    what: &'static str,
    field: &str,
) -> Result<UnitQuaternion<f64>> {
    for (c, v) in [("x", q.x), ("y", q.y), ("z", q.z), ("w", q.w)] {
        if !v.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("{field}.{c}"),
                format!("is {v}, must be finite"),
            ));
        }
    }
    let nq = NaQuaternion::new(q.w, q.x, q.y, q.z);
    let norm2 = nq.norm_squared();
    if (norm2.sqrt() - 1.0).abs() > 1e-3 {
        return Err(ConvertError::new(
            what,
            field.to_string(),
            format!("has norm {}, expected a unit quaternion", norm2.sqrt()),
        ));
    }
    if (norm2 - 1.0).abs() <= 4.0 * f64::EPSILON {
        Ok(UnitQuaternion::new_unchecked(nq))
    } else {
        Ok(UnitQuaternion::new_normalize(nq))
    }
}

/// An isometry (child → parent) as a `Transform`.
pub fn transform_from_isometry(iso: &Isometry3<f64>) -> Transform {
    let t = iso.translation.vector;
    Transform {
        translation: Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        rotation: quaternion_to_msg(&iso.rotation),
    }
}

/// A `Transform` as an isometry; the rotation must be a finite unit quaternion.
pub fn isometry_from_transform(t: &Transform) -> Result<Isometry3<f64>> {
    let what = Transform::TYPE_NAME;
    let v = &t.translation;
    for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
        if !val.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("translation.{c}"),
                format!("is {val}, must be finite"),
            ));
        }
    }
    let r = quaternion_from_msg(&t.rotation, what, "rotation")?;
    Ok(Isometry3::from_parts(Translation3::new(v.x, v.y, v.z), r))
}

/// An isometry as a `Pose`.
pub fn pose_from_isometry(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    Pose {
        position: Point {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        orientation: quaternion_to_msg(&iso.rotation),
    }
}

/// A `Pose` as an isometry; the orientation must be a finite unit quaternion.
pub fn isometry_from_pose(p: &Pose) -> Result<Isometry3<f64>> {
    let what = Pose::TYPE_NAME;
    let v = &p.position;
    for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
        if !val.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("position.{c}"),
                format!("is {val}, must be finite"),
            ));
        }
    }
    let r = quaternion_from_msg(&p.orientation, what, "orientation")?;
    Ok(Isometry3::from_parts(Translation3::new(v.x, v.y, v.z), r))
}
