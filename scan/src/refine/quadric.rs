//! Robust local quadric fit: a classical smoother of a flow that keeps its pixels
//! and, unlike [`plane_fit`](super::plane_fit), its curvature.
//!
//! At each pixel with flow, a weighted least-squares quadric
//! `u = a + b·dx + c·dy + d·dx² + e·dx·dy + f·dy²` (per channel) is fitted over a
//! Gaussian window of the pixel's neighbours with flow, and the pixel takes the
//! quadric's value at its centre, `a`. A plane fit's value on a curved surface is
//! biased by the window's second moment times the curvature (on a Ø 60 mm sphere
//! at 0.7 m with σ = 2 px, a radius about 16 µm short); a quadric has the curvature
//! in its span, so the smoothing pools noise without shrinking spheres.
//!
//! Depth steps and gross outliers in the window are ignored instead of smeared:
//! the first fit weighs each neighbour by how far its flow is from the pixel's own
//! (a Gaussian of [`QuadricFitParams::range_sigma_px`], wide enough for the slope
//! of a tilted surface across the window), and each of
//! [`QuadricFitParams::iterations`] refits weighs it by its residual to the last
//! fit (a Gaussian of [`QuadricFitParams::residual_sigma_px`]).
//!
//! The window covers the same patch of surface at every image scale: `sigma_px`
//! applies at [`QuadricFitParams::reference_width_px`] (the rig's full 1328 px) and
//! is scaled by the flow's width over it, to at least 1 px. At `--scale 0.5` the
//! unscaled σ = 2 px spans twice the surface, and on the metrology spheres the
//! limb's higher-order terms then shrink them (README, Metrology).
//!
//! Where the window is too thinly supported (silhouettes, rims of holes, isolated
//! pixels: valid weight below [`QuadricFitParams::min_support`] of the full
//! window's) the pixel keeps its input value: a one-sided quadric extrapolates, and
//! its noise there is larger than the input's. The output is valid exactly where
//! the input is: nothing is completed.
//!
//! ```
//! use scan::io::FlowImage;
//! use scan::refine::{quadric_fit, QuadricFitParams};
//! // A paraboloid of flow is in the model's span: it comes back unchanged.
//! let (w, h) = (24, 20);
//! let u = |x: f32, y: f32| 100.0 + 0.3 * x - 0.2 * y + 0.01 * (x - 12.0).powi(2) + 0.02 * (y - 9.0).powi(2);
//! let flow = FlowImage {
//!     width: w,
//!     height: h,
//!     data: (0..w * h).map(|k| [u((k % w) as f32, (k / w) as f32), 0.0]).collect(),
//! };
//! let p = QuadricFitParams { reference_width_px: 0.0, ..QuadricFitParams::default() };
//! assert_eq!(p.sigma_for_width(w), 2.0); // absolute: σ as given
//! assert_eq!(QuadricFitParams::default().sigma_for_width(664), 1.0); // half the rig's width
//! let out = quadric_fit(&flow, None, &p);
//! let k = 10 * w + 12;
//! assert!((out.data[k][0] - flow.data[k][0]).abs() < 1e-3);
//! ```

use nalgebra::{Matrix6, Vector6};
use rayon::prelude::*;

use crate::io::FlowImage;

/// Parameters of [`quadric_fit`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct QuadricFitParams {
    /// Gaussian window sigma, px (the window reaches 3 sigma).
    pub sigma_px: f64,
    /// Range scale of the first fit, px: a neighbour whose flow differs from the
    /// pixel's own by `d` weighs `exp(-d² / (2 s²))` times its window weight.
    pub range_sigma_px: f64,
    /// Residual scale of the re-weighting, px: a neighbour `r` off the previous fit
    /// weighs `exp(-r² / (2 s²))` times its window weight.
    pub residual_sigma_px: f64,
    /// Re-weighting passes after the first, unweighted fit (0 = plain least squares).
    pub iterations: usize,
    /// Weight reduction where the texture changes sharply, as in
    /// [`PlaneFitParams::texture_weight`](super::PlaneFitParams::texture_weight)
    /// (0 = off).
    pub texture_weight: f64,
    /// Least share of the full window's weight that must have flow for the fit to
    /// replace the pixel's value (0–1).
    pub min_support: f64,
    /// Image width at which `sigma_px` applies, px; the window scales with the
    /// flow's width over it (at least 1 px). 0 = `sigma_px` at every width.
    pub reference_width_px: f64,
}

/// The rig's full image width (Table 1), where the default window applies.
pub const FULL_WIDTH_PX: f64 = 1328.0;

impl QuadricFitParams {
    /// The window's σ for a flow `width_px` wide (see [`Self::reference_width_px`]).
    pub fn sigma_for_width(&self, width_px: usize) -> f64 {
        if self.reference_width_px > 0.0 {
            (self.sigma_px * width_px as f64 / self.reference_width_px).max(1.0)
        } else {
            self.sigma_px
        }
    }
}

impl Default for QuadricFitParams {
    fn default() -> Self {
        QuadricFitParams {
            sigma_px: 2.0,
            range_sigma_px: 0.5,
            residual_sigma_px: 0.1,
            iterations: 2,
            texture_weight: 0.0,
            min_support: 0.6,
            reference_width_px: FULL_WIDTH_PX,
        }
    }
}

/// The quadric's basis at an offset.
fn basis(dx: f64, dy: f64) -> Vector6<f64> {
    Vector6::new(1.0, dx, dy, dx * dx, dx * dy, dy * dy)
}

/// The upper triangle of `a·aᵀ` (21 entries, row by row), precomputed per window
/// offset: the normal matrix of a fit is then 21 weighted sums.
fn upper_outer(a: &Vector6<f64>) -> [f64; 21] {
    let mut o = [0.0; 21];
    let mut n = 0;
    for i in 0..6 {
        for j in i..6 {
            o[n] = a[i] * a[j];
            n += 1;
        }
    }
    o
}

/// The symmetric matrix of an [`upper_outer`] sum.
fn symmetric(u: &[f64; 21]) -> Matrix6<f64> {
    let mut m = Matrix6::zeros();
    let mut n = 0;
    for i in 0..6 {
        for j in i..6 {
            m[(i, j)] = u[n];
            m[(j, i)] = u[n];
            n += 1;
        }
    }
    m
}

/// Robust local quadric fit of `flow` (see the module doc). `texture_grad` is
/// [`texture_gradient`](super::texture_gradient) of the left texture (read when
/// `texture_weight > 0`).
pub fn quadric_fit(
    flow: &FlowImage,
    texture_grad: Option<&[f32]>,
    p: &QuadricFitParams,
) -> FlowImage {
    let (w, h) = (flow.width, flow.height);
    let sigma_px = p.sigma_for_width(w);
    let r = (3.0 * sigma_px).ceil().max(1.0) as isize;
    let g: Vec<f64> = (-r..=r)
        .map(|d| (-(d * d) as f64 / (2.0 * sigma_px * sigma_px)).exp())
        .collect();
    let total: f64 = g.iter().sum::<f64>().powi(2);
    let tw = |q: usize| -> f64 {
        match texture_grad {
            Some(t) if p.texture_weight > 0.0 => {
                1.0 / (1.0 + p.texture_weight * f64::from(t[q]) / 255.0)
            }
            _ => 1.0,
        }
    };
    let rs2 = 2.0 * p.residual_sigma_px * p.residual_sigma_px;
    let range2 = 2.0 * p.range_sigma_px * p.range_sigma_px;
    // Per window offset (row-major over dy, dx): the basis and its outer product.
    let side = 2 * r + 1;
    let bases: Vec<Vector6<f64>> = (0..side * side)
        .map(|o| basis((o % side - r) as f64, (o / side - r) as f64))
        .collect();
    let outers: Vec<[f64; 21]> = bases.iter().map(upper_outer).collect();
    let data: Vec<[f32; 2]> = (0..w * h)
        .into_par_iter()
        .map_init(Vec::new, |nb: &mut Vec<(usize, [f64; 2], f64)>, k| {
            let own = flow.data[k];
            if !(own[0].is_finite() && own[1].is_finite()) {
                return [f32::NAN; 2];
            }
            let (x, y) = ((k % w) as isize, (k / w) as isize);
            nb.clear();
            for dy in -r..=r {
                let yy = y + dy;
                if yy < 0 || yy >= h as isize {
                    continue;
                }
                for dx in -r..=r {
                    let xx = x + dx;
                    if xx < 0 || xx >= w as isize {
                        continue;
                    }
                    let q = yy as usize * w + xx as usize;
                    let f = flow.data[q];
                    if f[0].is_finite() && f[1].is_finite() {
                        nb.push((
                            ((dy + r) * side + dx + r) as usize,
                            [f64::from(f[0] - own[0]), f64::from(f[1] - own[1])],
                            g[(dy + r) as usize] * g[(dx + r) as usize] * tw(q),
                        ));
                    }
                }
            }
            let support: f64 = nb.iter().map(|n| n.2).sum::<f64>() / total;
            if nb.len() < 12 || support < p.min_support {
                return own;
            }
            let mut coeffs: Option<[Vector6<f64>; 2]> = None;
            for pass in 0..=p.iterations {
                let mut m = [0.0f64; 21];
                let mut bu = Vector6::<f64>::zeros();
                let mut bv = Vector6::<f64>::zeros();
                for &(o, d, wg) in nb.iter() {
                    let a = &bases[o];
                    let wgt = match &coeffs {
                        Some([cu, cv]) if pass > 0 => {
                            let ru = d[0] - a.dot(cu);
                            let rv = d[1] - a.dot(cv);
                            wg * (-(ru * ru + rv * rv) / rs2).exp()
                        }
                        _ => wg * (-(d[0] * d[0] + d[1] * d[1]) / range2).exp(),
                    };
                    for (mi, oi) in m.iter_mut().zip(&outers[o]) {
                        *mi += wgt * oi;
                    }
                    bu += a * (wgt * d[0]);
                    bv += a * (wgt * d[1]);
                }
                match symmetric(&m).cholesky() {
                    Some(c) => coeffs = Some([c.solve(&bu), c.solve(&bv)]),
                    // Degenerate support (a line of pixels, or every neighbour
                    // re-weighted away): keep the last fit, or the input.
                    None => break,
                }
            }
            match coeffs {
                Some([cu, cv]) if cu[0].is_finite() && cv[0].is_finite() => {
                    [own[0] + cu[0] as f32, own[1] + cv[0] as f32]
                }
                _ => own,
            }
        })
        .collect();
    FlowImage {
        width: w,
        height: h,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The defaults with σ = 2 px at any width (the test images are small).
    fn absolute() -> QuadricFitParams {
        QuadricFitParams {
            reference_width_px: 0.0,
            ..QuadricFitParams::default()
        }
    }

    fn image(w: usize, h: usize, u: impl Fn(usize, usize) -> f32) -> FlowImage {
        FlowImage {
            width: w,
            height: h,
            data: (0..w * h).map(|k| [u(k % w, k / w), 0.5]).collect(),
        }
    }

    #[test]
    fn a_quadric_is_kept_where_a_plane_fit_would_flatten_it() {
        // u = 0.05·(x² + y²) about the centre: a plane fit's centre value is off by
        // 0.05 · 2σ² = 0.4 px (σ = 2); the quadric's must be exact to f32 precision
        // (values ≤ 100 px: ulp 8e-6; 1e-3 leaves room for accumulation).
        let (w, h) = (31, 31);
        let f = image(w, h, |x, y| {
            let (dx, dy) = (x as f32 - 15.0, y as f32 - 15.0);
            50.0 + 0.05 * (dx * dx + dy * dy)
        });
        let out = quadric_fit(&f, None, &absolute());
        let c = 15 * w + 15;
        assert!((out.data[c][0] - 50.0).abs() < 1e-3, "{}", out.data[c][0]);
        let plane = super::super::plane_fit(&f, None, &super::super::PlaneFitParams::default());
        assert!(plane.data[c][0] - 50.0 > 0.3, "{}", plane.data[c][0]);
    }

    #[test]
    fn a_depth_step_is_not_smeared() {
        // Two flat levels 2 px apart, the step at x = 10: a pixel next to it must stay
        // on its own level. The other level weighs exp(-(2/0.5)²/2) = 3e-4 of its
        // window weight in the first fit and exp(-(2/0.1)²/2) ≈ 0 in the refits.
        let f = image(20, 15, |x, _| if x < 10 { 30.0 } else { 32.0 });
        let out = quadric_fit(&f, None, &absolute());
        let k = 7 * 20 + 9;
        assert!((out.data[k][0] - 30.0).abs() < 0.01, "{}", out.data[k][0]);
        let k = 7 * 20 + 10;
        assert!((out.data[k][0] - 32.0).abs() < 0.01, "{}", out.data[k][0]);
    }

    #[test]
    fn pixels_without_flow_stay_without_and_thin_support_keeps_the_input() {
        let mut f = image(20, 15, |x, y| 10.0 + 0.1 * x as f32 + 0.01 * (x * y) as f32);
        f.data[7 * 20 + 5] = [f32::NAN; 2];
        // An isolated pixel far from the rest: its window is almost empty.
        for k in 0..20 * 15 {
            if k % 20 > 14 && k != 7 * 20 + 18 {
                f.data[k] = [f32::NAN; 2];
            }
        }
        f.data[7 * 20 + 18] = [99.0, 0.5];
        let out = quadric_fit(&f, None, &absolute());
        assert!(out.data[7 * 20 + 5][0].is_nan());
        assert!(out.data[7 * 20 + 16][0].is_nan());
        assert_eq!(out.data[7 * 20 + 18][0], 99.0);
    }

    #[test]
    fn noise_is_pooled() {
        // Deterministic pseudo-noise of RMS ≈ 0.029 px on a tilted plane: the fit's
        // centre values must scatter less than a third of it. From the window's
        // moments (σ = 2, reach 6 px), a quadric's centre value has 0.052 of the
        // input's variance, an RMS ratio of 0.23 (a plane fit's: 0.020, 0.14).
        let (w, h) = (60, 50);
        let noise = |k: usize| {
            let x = (k as f32 * 12.9898).sin() * 43758.547;
            (x - x.floor()) * 0.1 - 0.05
        };
        let clean = |x: usize, y: usize| 20.0 + 0.2 * x as f32 + 0.1 * y as f32;
        let f = FlowImage {
            width: w,
            height: h,
            data: (0..w * h)
                .map(|k| [clean(k % w, k / w) + noise(k), 0.0])
                .collect(),
        };
        let out = quadric_fit(&f, None, &absolute());
        let (mut e_in, mut e_out, mut n) = (0.0f64, 0.0f64, 0);
        for y in 8..h - 8 {
            for x in 8..w - 8 {
                let k = y * w + x;
                e_in += f64::from(f.data[k][0] - clean(x, y)).powi(2);
                e_out += f64::from(out.data[k][0] - clean(x, y)).powi(2);
                n += 1;
            }
        }
        let (e_in, e_out) = ((e_in / n as f64).sqrt(), (e_out / n as f64).sqrt());
        assert!(e_out < e_in / 3.0, "in {e_in}, out {e_out}");
    }
}
