//! Hand-eye calibration of a scanner on a robot flange (eye in hand): the
//! scanner's pose on the flange, `flange_from_camera` (X), from views of a board
//! fixed in the robot's base frame, each with the flange pose the robot reports.
//!
//! Every view `i` closes the loop `base_from_flange_i · X · camera_from_board_i =
//! base_from_board` (Y, constant). For two views, `A X = X B` with
//! `A = flange_j_from_flange_i = F_j⁻¹ F_i` and `B = camera_j_from_camera_i =
//! C_j C_i⁻¹`.
//!
//! 1. **Park & Martin** (1994), closed form over every pair of views: the
//!    rotation logs satisfy `α = R_X β`, so `R_X` is the orthogonal Procrustes
//!    solution of `Σ β αᵀ` (SVD, determinant corrected); then
//!    `(R_A − I) t_X = R_X t_B − t_A`, stacked, by least squares.
//! 2. **Joint refinement**: X and Y by Levenberg–Marquardt over the 3D distance
//!    between each board point carried around the loop and where Y puts it
//!    (`F_i X C_i p − Y p`, metres), which weighs rotation and translation
//!    errors as the scan's points feel them. The covariance of X comes from
//!    `JᵀJ` scaled by the residual variance.
//!
//! ```
//! use calib::hand_eye::{simulate_views, solve_hand_eye, PoseNoise};
//! use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
//! let x = Isometry3::from_parts(
//!     Translation3::new(0.05, -0.02, 0.12),
//!     UnitQuaternion::from_euler_angles(0.1, -0.2, 1.5),
//! );
//! let y = Isometry3::translation(0.9, 0.1, -0.2);
//! let views = simulate_views(&x, &y, 12, 7, &PoseNoise::NONE, &PoseNoise::NONE);
//! let points = calib::hand_eye::outline(&calib::Board::standard());
//! let est = solve_hand_eye(&views, &points).unwrap();
//! assert!((est.flange_from_camera.translation.vector - x.translation.vector).norm() < 1e-9);
//! ```

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{
    DMatrix, DVector, Isometry3, Matrix3, Point3, Translation3, UnitQuaternion, Vector3,
};
use serde::{Deserialize, Serialize};

use crate::lm::Lm;
use crate::poses::mix64;
use crate::{Error, Result};

/// One view: the flange pose the robot reported and the board pose the
/// calibrated scanner measured.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandEyeView {
    pub base_from_flange: Isometry3<f64>,
    pub camera_from_board: Isometry3<f64>,
}

/// The result of [`solve_hand_eye`].
#[derive(Clone, Debug, Serialize)]
pub struct HandEye {
    /// The scanner's camera frame on the flange (refined).
    pub flange_from_camera: Isometry3<f64>,
    /// The board in the robot's base frame (refined).
    pub base_from_board: Isometry3<f64>,
    /// Park & Martin's closed form, before the refinement.
    pub park_martin: Isometry3<f64>,
    /// Standard deviations of X: translation (m, flange axes) and rotation
    /// (rad, about the flange axes), from the refinement's covariance.
    pub translation_std_m: [f64; 3],
    pub rotation_std_rad: [f64; 3],
    /// RMS of the loop-closure distances of the board points, m.
    pub rms_m: f64,
    /// Per view: RMS of its board points' loop-closure distances, m (a bad view
    /// stands out here).
    pub view_rms_m: Vec<f64>,
}

/// Robot or measurement pose noise, one standard deviation per axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseNoise {
    pub translation_m: f64,
    pub rotation_rad: f64,
}

impl PoseNoise {
    pub const NONE: PoseNoise = PoseNoise {
        translation_m: 0.0,
        rotation_rad: 0.0,
    };
}

/// Park & Martin's closed form of X; `None` when the views' rotations do not
/// determine it (fewer than two pairs with distinct rotation axes).
pub fn park_martin(views: &[HandEyeView]) -> Option<Isometry3<f64>> {
    let pairs = pairs(views);
    let mut m = Matrix3::zeros();
    for (a, b) in &pairs {
        let alpha = a.rotation.scaled_axis();
        let beta = b.rotation.scaled_axis();
        m += beta * alpha.transpose();
    }
    // max Σ αᵀ R β = tr(R M): R = V Uᵀ for M = U S Vᵀ, with det(R) = +1.
    let svd = m.svd(true, true);
    let (u, v_t) = (svd.u?, svd.v_t?);
    if svd.singular_values.min() < 1e-9 * svd.singular_values.max().max(1e-300) {
        return None;
    }
    let mut d = Matrix3::identity();
    if (v_t.transpose() * u.transpose()).determinant() < 0.0 {
        d[(2, 2)] = -1.0;
    }
    let r = v_t.transpose() * d * u.transpose();
    let rotation = UnitQuaternion::from_matrix(&r);
    // (R_A − I) t_X = R_X t_B − t_A, stacked.
    let n = pairs.len();
    let mut lhs = DMatrix::zeros(3 * n, 3);
    let mut rhs = DVector::zeros(3 * n);
    for (k, (a, b)) in pairs.iter().enumerate() {
        let ra = a.rotation.to_rotation_matrix().into_inner() - Matrix3::identity();
        let rb = rotation * b.translation.vector - a.translation.vector;
        lhs.view_mut((3 * k, 0), (3, 3)).copy_from(&ra);
        rhs.rows_mut(3 * k, 3).copy_from(&rb);
    }
    let t = lhs.svd(true, true).solve(&rhs, 1e-12).ok()?;
    Some(Isometry3::from_parts(
        Translation3::new(t[0], t[1], t[2]),
        rotation,
    ))
}

/// The board's four outermost inner corners (board frame, m): where
/// [`solve_hand_eye`] can measure the loop closure.
pub fn outline(board: &crate::Board) -> Vec<Point3<f64>> {
    let (nx, n) = (board.corners_x(), board.num_corners());
    [0, nx - 1, n - nx, n - 1]
        .iter()
        .map(|&i| board.corner_board_m(i))
        .collect()
}

/// Every pair (i < j) of views as (A, B).
fn pairs(views: &[HandEyeView]) -> Vec<(Isometry3<f64>, Isometry3<f64>)> {
    let mut out = Vec::new();
    for i in 0..views.len() {
        for j in i + 1..views.len() {
            let a = views[j].base_from_flange.inverse() * views[i].base_from_flange;
            let b = views[j].camera_from_board * views[i].camera_from_board.inverse();
            out.push((a, b));
        }
    }
    out
}

/// Hand-eye calibration from `views` (at least 3, with rotations about at least
/// two axes); `board_points` (board frame, m) are where the loop closure is
/// measured, e.g. the board's corners.
pub fn solve_hand_eye(views: &[HandEyeView], board_points: &[Point3<f64>]) -> Result<HandEye> {
    if views.len() < 3 {
        return Err(Error::invalid(
            "hand-eye views",
            format!("{} views: at least 3 are needed", views.len()),
        ));
    }
    if board_points.is_empty() {
        return Err(Error::invalid("hand-eye board points", "none given"));
    }
    let finite = |p: &Isometry3<f64>| {
        p.translation.vector.iter().all(|v| v.is_finite())
            && p.rotation.coords.iter().all(|v| v.is_finite())
    };
    if let Some(i) = views
        .iter()
        .position(|v| !finite(&v.base_from_flange) || !finite(&v.camera_from_board))
    {
        return Err(Error::invalid(
            "hand-eye views",
            format!("view {i} holds a non-finite pose"),
        ));
    }
    let pm = park_martin(views).ok_or_else(|| {
        Error::invalid(
            "hand-eye views",
            "the flange rotations do not determine the camera's rotation: move the robot about at least two different axes",
        )
    })?;
    // Y from X: the average of the views' loops (rotation by quaternion mean).
    let loops: Vec<Isometry3<f64>> = views
        .iter()
        .map(|v| v.base_from_flange * pm * v.camera_from_board)
        .collect();
    let y0 = mean_pose(&loops);
    let mut problem = Loop {
        views: views.to_vec(),
        points: board_points.to_vec(),
        params: DVector::from_iterator(12, pose_params(&pm).into_iter().chain(pose_params(&y0))),
    };
    let m = problem.residual_count();
    if m <= 12 {
        return Err(Error::invalid(
            "hand-eye views",
            format!("{m} residuals for 12 parameters"),
        ));
    }
    let (solved, report) = LevenbergMarquardt::new()
        .with_ftol(1e-15)
        .with_xtol(1e-15)
        .with_patience(200)
        .minimize(Lm(problem));
    problem = solved.0;
    if report.termination.was_usage_issue() {
        return Err(Error::invalid(
            "hand-eye refinement",
            format!("{:?}", report.termination),
        ));
    }
    let r = problem.all_residuals(&problem.params);
    let sigma2 = r.norm_squared() / (m - 12) as f64;
    let j = problem.numeric_jacobian();
    let jtj = j.transpose() * &j;
    let cov = jtj
        .clone()
        .cholesky()
        .map(|c| c.inverse() * sigma2)
        .unwrap_or_else(|| DMatrix::from_element(12, 12, f64::NAN));
    let std = |k: usize| cov[(k, k)].max(0.0).sqrt();
    let per_view = 3 * board_points.len();
    let view_rms_m = (0..views.len())
        .map(|i| (r.rows(i * per_view, per_view).norm_squared() / board_points.len() as f64).sqrt())
        .collect();
    Ok(HandEye {
        flange_from_camera: pose_from(&problem.params, 0),
        base_from_board: pose_from(&problem.params, 6),
        park_martin: pm,
        rotation_std_rad: [std(0), std(1), std(2)],
        translation_std_m: [std(3), std(4), std(5)],
        rms_m: (r.norm_squared() / (m / 3) as f64).sqrt(),
        view_rms_m,
    })
}

/// Mean of poses close to each other: translations averaged, rotations by the
/// normalised sum of sign-aligned quaternions.
fn mean_pose(poses: &[Isometry3<f64>]) -> Isometry3<f64> {
    let n = poses.len().max(1) as f64;
    let t = poses
        .iter()
        .fold(Vector3::zeros(), |s, p| s + p.translation.vector)
        / n;
    let q0 = poses
        .first()
        .map_or(UnitQuaternion::identity(), |p| p.rotation);
    let sum = poses.iter().fold(nalgebra::Vector4::zeros(), |s, p| {
        let c = p.rotation.coords;
        if c.dot(&q0.coords) < 0.0 {
            s - c
        } else {
            s + c
        }
    });
    let q = UnitQuaternion::from_quaternion(nalgebra::Quaternion::from(sum));
    Isometry3::from_parts(Translation3::from(t), q)
}

/// Rotation vector then translation.
fn pose_params(p: &Isometry3<f64>) -> [f64; 6] {
    let r = p.rotation.scaled_axis();
    let t = p.translation.vector;
    [r.x, r.y, r.z, t.x, t.y, t.z]
}

fn pose_from(x: &DVector<f64>, at: usize) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x[at + 3], x[at + 4], x[at + 5]),
        UnitQuaternion::from_scaled_axis(Vector3::new(x[at], x[at + 1], x[at + 2])),
    )
}

/// The loop-closure least squares: parameters X (6) then Y (6).
struct Loop {
    views: Vec<HandEyeView>,
    points: Vec<Point3<f64>>,
    params: DVector<f64>,
}

impl Loop {
    fn residual_count(&self) -> usize {
        3 * self.points.len() * self.views.len()
    }

    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        let (fc, bb) = (pose_from(x, 0), pose_from(x, 6));
        let mut r = DVector::zeros(self.residual_count());
        let mut k = 0;
        for v in &self.views {
            let chain = v.base_from_flange * fc * v.camera_from_board;
            for p in &self.points {
                let d = chain * p - bb * p;
                r.rows_mut(k, 3).copy_from(&d);
                k += 3;
            }
        }
        r
    }

    /// Central differences (12 parameters, cheap residuals).
    fn numeric_jacobian(&self) -> DMatrix<f64> {
        let m = self.residual_count();
        let mut j = DMatrix::zeros(m, 12);
        for c in 0..12 {
            let h = 1e-7;
            let mut up = self.params.clone();
            up[c] += h;
            let mut down = self.params.clone();
            down[c] -= h;
            let d = (self.all_residuals(&up) - self.all_residuals(&down)) / (2.0 * h);
            j.column_mut(c).copy_from(&d);
        }
        j
    }
}

impl crate::lm::Residuals for Loop {
    fn params(&self) -> &DVector<f64> {
        &self.params
    }

    fn params_mut(&mut self) -> &mut DVector<f64> {
        &mut self.params
    }

    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        Loop::all_residuals(self, x)
    }

    fn jacobian_at_params(&self) -> DMatrix<f64> {
        self.numeric_jacobian()
    }
}

/// A standard normal draw from (seed, view, k) (Box–Muller on mix64).
fn normal(seed: u64, view: u64, k: u64) -> f64 {
    let u = |s: u64| ((mix64(s) >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    let base = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(view.wrapping_mul(1_000_003))
        .wrapping_add(k.wrapping_mul(2));
    let (u1, u2) = (u(base), u(base ^ 0xD1B5_4A32_D192_ED03));
    (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
}

/// The salt of the robot's noise draws ([`perturb`]), apart from the board
/// poses' measurement noise.
pub(crate) const ROBOT_SALT: u64 = 0x51;

/// `p` moved by a random rotation and translation of `noise` (one σ per axis),
/// drawn from (seed, view, salt).
pub(crate) fn perturb(
    p: &Isometry3<f64>,
    noise: &PoseNoise,
    seed: u64,
    view: u64,
    salt: u64,
) -> Isometry3<f64> {
    let g = |k: u64| normal(seed ^ salt, view, k);
    let dr = Vector3::new(g(0), g(1), g(2)) * noise.rotation_rad;
    let dt = Vector3::new(g(3), g(4), g(5)) * noise.translation_m;
    Isometry3::from_parts(Translation3::from(dt), UnitQuaternion::from_scaled_axis(dr)) * p
}

/// `n` simulated views of a board at `base_from_board` by a scanner at
/// `flange_from_camera`: camera poses from the calibration's working volume
/// (board 0.6–0.8 m ahead, tilted up to 35°, rolled up to 15°, and turned about
/// the view axis by up to ±60° so the flange rotates about every axis), the
/// flange poses that put the camera there, then `robot` noise on each flange pose
/// (the robot's repeatability) and `measurement` noise on each board pose.
pub fn simulate_views(
    flange_from_camera: &Isometry3<f64>,
    base_from_board: &Isometry3<f64>,
    n: usize,
    seed: u64,
    robot: &PoseNoise,
    measurement: &PoseNoise,
) -> Vec<HandEyeView> {
    let board = crate::Board::standard();
    let camera_from_board =
        crate::working_volume_poses(&board, n, seed, &crate::PoseRanges::default());
    camera_from_board
        .iter()
        .enumerate()
        .map(|(i, c)| {
            let turn = (normal(seed, i as u64, 40) * 0.6).clamp(-1.05, 1.05);
            let c = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), turn) * c;
            let flange = base_from_board * c.inverse() * flange_from_camera.inverse();
            HandEyeView {
                base_from_flange: perturb(&flange, robot, seed, i as u64, ROBOT_SALT),
                camera_from_board: perturb(&c, measurement, seed, i as u64, 0xA7),
            }
        })
        .collect()
}

/// A pose as robot controllers and OpenCV write it: rotation matrix (row by
/// row) and translation in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseRt {
    pub r: [[f64; 3]; 3],
    pub t: [f64; 3],
}

impl PoseRt {
    pub fn from_isometry(p: &Isometry3<f64>) -> PoseRt {
        let m = p.rotation.to_rotation_matrix().into_inner();
        PoseRt {
            r: [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)])),
            t: [p.translation.x, p.translation.y, p.translation.z],
        }
    }

    /// The isometry, or why not: non-finite values, or a rotation that is not
    /// orthonormal with determinant +1 (within 1e-6).
    pub fn to_isometry(&self) -> std::result::Result<Isometry3<f64>, String> {
        let m = Matrix3::from_fn(|i, j| self.r[i][j]);
        if m.iter().chain(&self.t).any(|v| !v.is_finite()) {
            return Err("non-finite value".into());
        }
        let off = (m.transpose() * m - Matrix3::identity()).abs().max();
        if off > 1e-6 || (m.determinant() - 1.0).abs() > 1e-6 {
            return Err(format!(
                "r is not a rotation (|RᵀR − I| = {off:.2e}, det {:.6})",
                m.determinant()
            ));
        }
        Ok(Isometry3::from_parts(
            Translation3::new(self.t[0], self.t[1], self.t[2]),
            UnitQuaternion::from_matrix(&m),
        ))
    }
}

/// One view in a views file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewRt {
    pub base_from_flange: PoseRt,
    pub camera_from_board: PoseRt,
}

/// A hand-eye views file (JSON): `{"views": [{"base_from_flange": {"r": [[…]], "t": […]},
/// "camera_from_board": {…}}, …]}`, metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViewsFile {
    pub views: Vec<ViewRt>,
}

impl ViewsFile {
    pub fn from_views(views: &[HandEyeView]) -> ViewsFile {
        ViewsFile {
            views: views
                .iter()
                .map(|v| ViewRt {
                    base_from_flange: PoseRt::from_isometry(&v.base_from_flange),
                    camera_from_board: PoseRt::from_isometry(&v.camera_from_board),
                })
                .collect(),
        }
    }

    /// Reads and checks a views file; errors name the file and the view.
    pub fn load(path: &std::path::Path) -> Result<Vec<HandEyeView>> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let f: ViewsFile = serde_json::from_str(&text).map_err(|e| Error::Parse {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        f.views
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let pose = |p: &PoseRt, name: &str| {
                    p.to_isometry().map_err(|why| Error::Parse {
                        path: path.to_path_buf(),
                        reason: format!("views[{i}].{name}: {why}"),
                    })
                };
                Ok(HandEyeView {
                    base_from_flange: pose(&v.base_from_flange, "base_from_flange")?,
                    camera_from_board: pose(&v.camera_from_board, "camera_from_board")?,
                })
            })
            .collect()
    }
}
