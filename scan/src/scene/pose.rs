//! Object placement in the rig frame.

use nalgebra::{Isometry3, Translation3, UnitQuaternion};
use serde::{Deserialize, Serialize};

/// Where an object sits: translation of its origin in the rig frame (metres) and
/// yaw (about y), pitch (about x), roll (about z) in degrees, applied in that order.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    pub x_m: f64,
    pub y_m: f64,
    pub z_m: f64,
    pub yaw_deg: f64,
    pub pitch_deg: f64,
    pub roll_deg: f64,
}

impl Pose {
    /// Straight ahead of the rig at `z_m`, unrotated.
    pub fn at_distance(z_m: f64) -> Pose {
        Pose {
            x_m: 0.0,
            y_m: 0.0,
            z_m,
            yaw_deg: 0.0,
            pitch_deg: 0.0,
            roll_deg: 0.0,
        }
    }

    /// The isometry mapping object-frame points to the rig frame.
    pub fn rig_from_object(&self) -> Isometry3<f64> {
        let r = UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::y_axis(),
            self.yaw_deg.to_radians(),
        ) * UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::x_axis(),
            self.pitch_deg.to_radians(),
        ) * UnitQuaternion::from_axis_angle(
            &nalgebra::Vector3::z_axis(),
            self.roll_deg.to_radians(),
        );
        Isometry3::from_parts(Translation3::new(self.x_m, self.y_m, self.z_m), r)
    }

    /// Parses `x,y,z,yaw,pitch,roll` (metres and degrees).
    pub fn parse(s: &str) -> Option<Pose> {
        let v: Vec<f64> = s
            .split(',')
            .map(|t| t.trim().parse().ok())
            .collect::<Option<_>>()?;
        if v.len() != 6 || v.iter().any(|x| !x.is_finite()) {
            return None;
        }
        Some(Pose {
            x_m: v[0],
            y_m: v[1],
            z_m: v[2],
            yaw_deg: v[3],
            pitch_deg: v[4],
            roll_deg: v[5],
        })
    }
}
