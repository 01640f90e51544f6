//! The bundle adjustment: reprojection residuals of every detected corner in both
//! cameras, minimised over both cameras' intrinsics and distortion, the stereo
//! extrinsics and every view's board pose by Levenberg–Marquardt (the
//! `levenberg-marquardt` crate, a port of MINPACK's `lmder`), and the covariance of
//! the result.
//!
//! The Jacobian is by central differences: a view's pose moves only that view's
//! residuals, so a Jacobian costs about `2 (24 + 6)` evaluations of the whole
//! problem, not `2 n`.

use levenberg_marquardt::LevenbergMarquardt;
use nalgebra::{DMatrix, DVector, Point3};

use crate::lm::Lm;
use crate::model::{Observation, Params, GLOBAL_PARAMS};

/// Residual of a corner that projects behind its camera, pixels (steers the
/// solver away; never part of a converged solution).
const BEHIND_CAMERA_PX: f64 = 1e4;

/// The least-squares problem.
#[derive(Clone, Debug)]
pub struct Bundle {
    pub observations: Vec<Observation>,
    /// Board corner positions, metres (board frame).
    pub corners_board_m: Vec<Point3<f64>>,
    pub params: DVector<f64>,
    /// Observation indices of each view.
    by_view: Vec<Vec<usize>>,
}

/// What the solve reports.
#[derive(Clone, Debug)]
pub struct BundleResult {
    pub params: DVector<f64>,
    /// `x_proj − x_detected` per observation, pixels.
    pub residuals_px: Vec<[f64; 2]>,
    /// Covariance of the parameters: `σ² (JᵀJ)⁻¹`, `σ² = RSS / (m − n)`.
    pub covariance: DMatrix<f64>,
    pub sigma2_px2: f64,
    pub termination: String,
    pub evaluations: usize,
}

impl Bundle {
    pub fn new(
        observations: Vec<Observation>,
        corners_board_m: Vec<Point3<f64>>,
        params: DVector<f64>,
        views: usize,
    ) -> Bundle {
        let mut by_view = vec![Vec::new(); views];
        for (k, o) in observations.iter().enumerate() {
            by_view[o.view].push(k);
        }
        Bundle {
            observations,
            corners_board_m,
            params,
            by_view,
        }
    }

    fn residual_of(&self, p: &DVector<f64>, k: usize) -> [f64; 2] {
        let o = &self.observations[k];
        match Params(p).project(o.cam, o.view, &self.corners_board_m[o.corner]) {
            Some(q) => [q.x - o.px.x, q.y - o.px.y],
            None => [BEHIND_CAMERA_PX, BEHIND_CAMERA_PX],
        }
    }

    fn all_residuals(&self, p: &DVector<f64>) -> DVector<f64> {
        let mut r = DVector::zeros(2 * self.observations.len());
        for k in 0..self.observations.len() {
            let [a, b] = self.residual_of(p, k);
            r[2 * k] = a;
            r[2 * k + 1] = b;
        }
        r
    }

    fn step(x: f64) -> f64 {
        1e-6 * x.abs().max(1.0)
    }

    fn numeric_jacobian(&self) -> DMatrix<f64> {
        let n = self.params.len();
        let m = 2 * self.observations.len();
        let mut j = DMatrix::zeros(m, n);
        let mut p = self.params.clone();
        for c in 0..GLOBAL_PARAMS {
            let h = Self::step(p[c]);
            let x = p[c];
            p[c] = x + h;
            let rp = self.all_residuals(&p);
            p[c] = x - h;
            let rm = self.all_residuals(&p);
            p[c] = x;
            j.set_column(c, &((rp - rm) / (2.0 * h)));
        }
        for (view, obs) in self.by_view.iter().enumerate() {
            for c in GLOBAL_PARAMS + 6 * view..GLOBAL_PARAMS + 6 * view + 6 {
                let h = Self::step(p[c]);
                let x = p[c];
                for &k in obs {
                    p[c] = x + h;
                    let a = self.residual_of(&p, k);
                    p[c] = x - h;
                    let b = self.residual_of(&p, k);
                    j[(2 * k, c)] = (a[0] - b[0]) / (2.0 * h);
                    j[(2 * k + 1, c)] = (a[1] - b[1]) / (2.0 * h);
                }
                p[c] = x;
            }
        }
        j
    }

    /// Minimises and computes the covariance; `None` when `JᵀJ` is singular (a
    /// parameter the views do not determine).
    pub fn solve(self) -> Result<BundleResult, String> {
        let m = 2 * self.observations.len();
        let n = self.params.len();
        if m <= n {
            return Err(format!(
                "{m} residuals for {n} parameters: too few corners for the views"
            ));
        }
        let (Lm(problem), report) = LevenbergMarquardt::new()
            .with_ftol(1e-14)
            .with_xtol(1e-14)
            .with_patience(400)
            .minimize(Lm(self));
        if report.termination.was_usage_issue() {
            return Err(format!("solver usage error: {:?}", report.termination));
        }
        let r = problem.all_residuals(&problem.params);
        let rss = r.norm_squared();
        let sigma2 = rss / (m - n) as f64;
        let j = problem.numeric_jacobian();
        let jtj = j.transpose() * &j;
        // Scale to unit diagonal for the inversion (parameters differ by 10⁹ in scale).
        let d = DVector::from_iterator(n, (0..n).map(|i| 1.0 / jtj[(i, i)].max(1e-300).sqrt()));
        let scaled = DMatrix::from_fn(n, n, |a, b| jtj[(a, b)] * d[a] * d[b]);
        let inv = scaled
            .cholesky()
            .ok_or("JᵀJ is singular: the views do not determine every parameter (add views with more tilt)")?
            .inverse();
        let covariance = DMatrix::from_fn(n, n, |a, b| inv[(a, b)] * d[a] * d[b] * sigma2);
        let residuals_px = (0..problem.observations.len())
            .map(|k| [r[2 * k], r[2 * k + 1]])
            .collect();
        Ok(BundleResult {
            params: problem.params,
            residuals_px,
            covariance,
            sigma2_px2: sigma2,
            termination: format!("{:?}", report.termination),
            evaluations: report.number_of_evaluations,
        })
    }
}

impl crate::lm::Residuals for Bundle {
    fn params(&self) -> &DVector<f64> {
        &self.params
    }

    fn params_mut(&mut self) -> &mut DVector<f64> {
        &mut self.params
    }

    fn all_residuals(&self, x: &DVector<f64>) -> DVector<f64> {
        Bundle::all_residuals(self, x)
    }

    fn jacobian_at_params(&self) -> DMatrix<f64> {
        self.numeric_jacobian()
    }
}
