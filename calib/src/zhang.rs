//! Zhang's closed-form initialisation (Zhang 2000, "A flexible new technique for
//! camera calibration"): a homography per view (normalised DLT), the intrinsics
//! from the image of the absolute conic `B = K⁻ᵀK⁻¹` (zero skew imposed), and each
//! view's `camera_from_board` from `K⁻¹H`. Distortion starts at zero.

use nalgebra::{
    DMatrix, Isometry3, Matrix3, Point2, Rotation3, Translation3, UnitQuaternion, Vector3,
};

/// Initial pinhole intrinsics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pinhole {
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
}

impl Pinhole {
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(
            self.fx_px, 0.0, self.cx_px, 0.0, self.fy_px, self.cy_px, 0.0, 0.0, 1.0,
        )
    }
}

/// Eigenvector of the smallest eigenvalue of `AᵀA` (the least-squares null vector).
fn null_vector(a: &DMatrix<f64>) -> nalgebra::DVector<f64> {
    let ata = a.transpose() * a;
    let eig = ata.symmetric_eigen();
    let (imin, _) =
        eig.eigenvalues.iter().enumerate().fold(
            (0, f64::MAX),
            |b, (i, v)| if *v < b.1 { (i, *v) } else { b },
        );
    eig.eigenvectors.column(imin).into_owned()
}

fn normaliser(points: &[Point2<f64>]) -> Matrix3<f64> {
    let n = points.len() as f64;
    let c = points
        .iter()
        .fold(Vector3::zeros(), |a, p| a + Vector3::new(p.x, p.y, 0.0))
        / n;
    let d = points
        .iter()
        .map(|p| ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt())
        .sum::<f64>()
        / n;
    let s = if d > 0.0 {
        std::f64::consts::SQRT_2 / d
    } else {
        1.0
    };
    Matrix3::new(s, 0.0, -s * c.x, 0.0, s, -s * c.y, 0.0, 0.0, 1.0)
}

/// Homography `image ~ H · (x, y, 1)` from board-plane points (metres) to pixels.
pub fn homography(board_xy: &[Point2<f64>], image_px: &[Point2<f64>]) -> Option<Matrix3<f64>> {
    if board_xy.len() < 4 || board_xy.len() != image_px.len() {
        return None;
    }
    let (tb, ti) = (normaliser(board_xy), normaliser(image_px));
    let mut a = DMatrix::zeros(2 * board_xy.len(), 9);
    for (k, (b, p)) in board_xy.iter().zip(image_px).enumerate() {
        let x = tb * Vector3::new(b.x, b.y, 1.0);
        let u = ti * Vector3::new(p.x, p.y, 1.0);
        let (u, v) = (u.x / u.z, u.y / u.z);
        for c in 0..3 {
            a[(2 * k, c)] = x[c];
            a[(2 * k, 6 + c)] = -u * x[c];
            a[(2 * k + 1, 3 + c)] = x[c];
            a[(2 * k + 1, 6 + c)] = -v * x[c];
        }
    }
    let h = null_vector(&a);
    let hn = Matrix3::from_row_slice(h.as_slice());
    let hm = ti.try_inverse()? * hn * tb;
    let s = hm[(2, 2)];
    (s.abs() > 1e-300).then(|| hm / s)
}

fn v_ij(h: &Matrix3<f64>, i: usize, j: usize) -> [f64; 6] {
    let (hi, hj) = (h.column(i), h.column(j));
    [
        hi[0] * hj[0],
        hi[0] * hj[1] + hi[1] * hj[0],
        hi[1] * hj[1],
        hi[2] * hj[0] + hi[0] * hj[2],
        hi[2] * hj[1] + hi[1] * hj[2],
        hi[2] * hj[2],
    ]
}

/// Zhang's intrinsics from three or more homographies, zero skew imposed.
/// Pixel coordinates are first scaled by `1/width` about the image centre for
/// conditioning.
pub fn intrinsics(homographies: &[Matrix3<f64>], width_px: u32, height_px: u32) -> Option<Pinhole> {
    if homographies.len() < 3 {
        return None;
    }
    let s = f64::from(width_px);
    let n = Matrix3::new(
        1.0 / s,
        0.0,
        -f64::from(width_px) / 2.0 / s,
        0.0,
        1.0 / s,
        -f64::from(height_px) / 2.0 / s,
        0.0,
        0.0,
        1.0,
    );
    let mut a = DMatrix::zeros(2 * homographies.len() + 1, 6);
    for (k, h) in homographies.iter().enumerate() {
        let hn = n * h;
        let hn = hn / hn.column(0).norm();
        let v12 = v_ij(&hn, 0, 1);
        let v11 = v_ij(&hn, 0, 0);
        let v22 = v_ij(&hn, 1, 1);
        for c in 0..6 {
            a[(2 * k, c)] = v12[c];
            a[(2 * k + 1, c)] = v11[c] - v22[c];
        }
    }
    // Zero skew: b12 = 0.
    a[(2 * homographies.len(), 1)] = 1.0;
    let b = null_vector(&a);
    let (b11, b12, b22, b13, b23, b33) = (b[0], b[1], b[2], b[3], b[4], b[5]);
    let den = b11 * b22 - b12 * b12;
    if den.abs() < 1e-300 || b11.abs() < 1e-300 {
        return None;
    }
    let v0 = (b12 * b13 - b11 * b23) / den;
    let lambda = b33 - (b13 * b13 + v0 * (b12 * b13 - b11 * b23)) / b11;
    let alpha2 = lambda / b11;
    let beta2 = lambda * b11 / den;
    if !(alpha2 > 0.0 && beta2 > 0.0) {
        return None;
    }
    let (alpha, beta) = (alpha2.sqrt(), beta2.sqrt());
    let u0 = -b13 * alpha2 / lambda;
    let kn = Matrix3::new(alpha, 0.0, u0, 0.0, beta, v0, 0.0, 0.0, 1.0);
    let k = n.try_inverse()? * kn;
    let p = Pinhole {
        fx_px: k[(0, 0)],
        fy_px: k[(1, 1)],
        cx_px: k[(0, 2)],
        cy_px: k[(1, 2)],
    };
    [p.fx_px, p.fy_px, p.cx_px, p.cy_px]
        .iter()
        .all(|v| v.is_finite())
        .then_some(p)
}

/// `camera_from_board` of a view from its homography and the intrinsics; the
/// rotation is the nearest one (SVD) to Zhang's `[r1 r2 r1×r2]`.
pub fn pose(h: &Matrix3<f64>, k: &Matrix3<f64>) -> Option<Isometry3<f64>> {
    let m = k.try_inverse()? * h;
    let mut lambda = 1.0 / m.column(0).norm();
    if (m.column(2) * lambda).z < 0.0 {
        lambda = -lambda;
    }
    let r1 = m.column(0) * lambda;
    let r2 = m.column(1) * lambda;
    let t = m.column(2) * lambda;
    let r3 = r1.cross(&r2);
    let r = Matrix3::from_columns(&[r1, r2, r3]);
    let svd = r.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let mut rot = u * vt;
    if rot.determinant() < 0.0 {
        rot = -rot;
    }
    Some(Isometry3::from_parts(
        Translation3::from(t),
        UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(rot)),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn recovers_intrinsics_and_poses_of_exact_projections() {
        let k = Pinhole {
            fx_px: 900.0,
            fy_px: 905.0,
            cx_px: 330.0,
            cy_px: 250.0,
        };
        let board: Vec<Point2<f64>> = (0..40)
            .map(|i| Point2::new(0.02 * (i % 8) as f64, 0.02 * (i / 8) as f64))
            .collect();
        let poses: Vec<Isometry3<f64>> = [
            (0.3, 0.1, 0.0),
            (-0.2, 0.35, 0.1),
            (0.1, -0.3, -0.2),
            (0.4, 0.2, 0.3),
        ]
        .iter()
        .map(|&(a, b, c)| {
            Isometry3::from_parts(
                Translation3::new(-0.07, -0.04, 0.7),
                UnitQuaternion::from_euler_angles(a, b, c),
            )
        })
        .collect();
        let hs: Vec<Matrix3<f64>> = poses
            .iter()
            .map(|p| {
                let img: Vec<Point2<f64>> = board
                    .iter()
                    .map(|b| {
                        let q = p.transform_point(&Point3::new(b.x, b.y, 0.0));
                        let u = k.k() * q.coords;
                        Point2::new(u.x / u.z, u.y / u.z)
                    })
                    .collect();
                homography(&board, &img).unwrap()
            })
            .collect();
        let est = intrinsics(&hs, 660, 500).unwrap();
        assert!(
            (est.fx_px - 900.0).abs() < 1e-6 && (est.fy_px - 905.0).abs() < 1e-6,
            "{est:?}"
        );
        assert!(
            (est.cx_px - 330.0).abs() < 1e-6 && (est.cy_px - 250.0).abs() < 1e-6,
            "{est:?}"
        );
        for (h, p) in hs.iter().zip(&poses) {
            let e = pose(h, &est.k()).unwrap();
            assert!((e.translation.vector - p.translation.vector).norm() < 1e-9);
            assert!(e.rotation.angle_to(&p.rotation) < 1e-9);
        }
    }
}
