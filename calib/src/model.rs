//! The parameter vector of the stereo bundle adjustment and the projection it
//! models.
//!
//! Layout: `[left: fx fy cx cy k1 k2 p1 p2 k3 | right: the same |
//! right_from_left: rotation vector (rad) rx ry rz, translation (m) tx ty tz |
//! per view: left_from_board rotation vector, translation]`. A point `X` of view
//! `v` projects into the left camera as `π_l(left_from_board_v X)` and into the
//! right as `π_r(right_from_left · left_from_board_v X)`, with `π` the plumb_bob
//! pinhole of `scan::rig::Camera`.

use nalgebra::{
    DVector, Isometry3, Point2, Point3, Rotation3, Translation3, UnitQuaternion, Vector3,
};
use scan::rig::Distortion;

/// Parameters of one camera.
pub const CAMERA_PARAMS: usize = 9;
/// Parameters shared by every view.
pub const GLOBAL_PARAMS: usize = 2 * CAMERA_PARAMS + 6;
/// Names of the shared parameters, in order (units: px, 1, rad, m).
pub const GLOBAL_NAMES: [&str; GLOBAL_PARAMS] = [
    "left.fx_px",
    "left.fy_px",
    "left.cx_px",
    "left.cy_px",
    "left.k1",
    "left.k2",
    "left.p1",
    "left.p2",
    "left.k3",
    "right.fx_px",
    "right.fy_px",
    "right.cx_px",
    "right.cy_px",
    "right.k1",
    "right.k2",
    "right.p1",
    "right.p2",
    "right.k3",
    "right_from_left.rx_rad",
    "right_from_left.ry_rad",
    "right_from_left.rz_rad",
    "right_from_left.tx_m",
    "right_from_left.ty_m",
    "right_from_left.tz_m",
];

/// Which camera saw an observation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cam {
    Left = 0,
    Right = 1,
}

/// One detected corner.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    pub view: usize,
    pub cam: Cam,
    pub corner: usize,
    pub px: Point2<f64>,
}

/// Intrinsics of one camera as in the parameter vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub distortion: Distortion,
}

impl Intrinsics {
    pub fn to_params(&self) -> [f64; CAMERA_PARAMS] {
        let d = self.distortion.to_opencv();
        [
            self.fx_px, self.fy_px, self.cx_px, self.cy_px, d[0], d[1], d[2], d[3], d[4],
        ]
    }

    pub fn from_params(p: &[f64]) -> Intrinsics {
        Intrinsics {
            fx_px: p[0],
            fy_px: p[1],
            cx_px: p[2],
            cy_px: p[3],
            distortion: Distortion::from_opencv([p[4], p[5], p[6], p[7], p[8]]),
        }
    }

    /// Projects a camera-frame point; `None` behind the camera.
    pub fn project(&self, p: &Point3<f64>) -> Option<Point2<f64>> {
        if p.z <= 1e-9 {
            return None;
        }
        let d = self
            .distortion
            .distort(nalgebra::Vector2::new(p.x / p.z, p.y / p.z));
        Some(Point2::new(
            self.fx_px * d.x + self.cx_px,
            self.fy_px * d.y + self.cy_px,
        ))
    }
}

/// A pose as six parameters: rotation vector (rad), translation (m).
pub fn pose_to_params(p: &Isometry3<f64>) -> [f64; 6] {
    let r = p.rotation.scaled_axis();
    let t = p.translation.vector;
    [r.x, r.y, r.z, t.x, t.y, t.z]
}

/// The inverse of [`pose_to_params`].
pub fn pose_from_params(p: &[f64]) -> Isometry3<f64> {
    let rot = Rotation3::new(Vector3::new(p[0], p[1], p[2]));
    Isometry3::from_parts(
        Translation3::new(p[3], p[4], p[5]),
        UnitQuaternion::from_rotation_matrix(&rot),
    )
}

/// Reads the parameter vector.
#[derive(Clone, Copy, Debug)]
pub struct Params<'a>(pub &'a DVector<f64>);

impl Params<'_> {
    pub fn intrinsics(&self, cam: Cam) -> Intrinsics {
        let o = cam as usize * CAMERA_PARAMS;
        Intrinsics::from_params(&self.0.as_slice()[o..o + CAMERA_PARAMS])
    }

    pub fn right_from_left(&self) -> Isometry3<f64> {
        pose_from_params(&self.0.as_slice()[2 * CAMERA_PARAMS..GLOBAL_PARAMS])
    }

    pub fn left_from_board(&self, view: usize) -> Isometry3<f64> {
        let o = GLOBAL_PARAMS + 6 * view;
        pose_from_params(&self.0.as_slice()[o..o + 6])
    }

    /// Pixel of board point `x_board` of `view` in camera `cam`.
    pub fn project(&self, cam: Cam, view: usize, x_board: &Point3<f64>) -> Option<Point2<f64>> {
        let p_left = self.left_from_board(view).transform_point(x_board);
        let p = match cam {
            Cam::Left => p_left,
            Cam::Right => self.right_from_left().transform_point(&p_left),
        };
        self.intrinsics(cam).project(&p)
    }
}

/// Packs the initial parameter vector.
pub fn pack(
    left: &Intrinsics,
    right: &Intrinsics,
    right_from_left: &Isometry3<f64>,
    left_from_board: &[Isometry3<f64>],
) -> DVector<f64> {
    let mut v = Vec::with_capacity(GLOBAL_PARAMS + 6 * left_from_board.len());
    v.extend(left.to_params());
    v.extend(right.to_params());
    v.extend(pose_to_params(right_from_left));
    for p in left_from_board {
        v.extend(pose_to_params(p));
    }
    DVector::from_vec(v)
}
