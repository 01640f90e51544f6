//! Classical refiners of rough flow: the baselines any learned refiner must beat.
//!
//! - [`normalized_convolution`]: zero-order normalised Gaussian convolution of the
//!   valid pixels (Knutsson & Westin 1993); no edge awareness, no completion.
//! - [`plane_fit`]: the edge-aware alternative: at each pixel a weighted
//!   least-squares plane `u = a + b·dx + c·dy` (per channel) over a Gaussian
//!   window, with bilateral weights on the flow (so depth discontinuities are not
//!   smoothed across) and optionally lower weights where the texture changes
//!   sharply (where Algorithm 1's centres are biased); it fills holes up to the
//!   window's reach where the fit is well supported.

use rayon::prelude::*;

use crate::io::FlowImage;
use crate::solve3::solve3;

/// Zero-order normalised convolution with a Gaussian of `sigma_px`; output valid
/// exactly where the input is.
pub fn normalized_convolution(flow: &FlowImage, sigma_px: f64) -> FlowImage {
    let (w, h) = (flow.width, flow.height);
    let r = (3.0 * sigma_px).ceil() as isize;
    let g: Vec<f64> = (-r..=r)
        .map(|d| (-(d * d) as f64 / (2.0 * sigma_px * sigma_px)).exp())
        .collect();
    let data: Vec<[f32; 2]> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            if !flow.data[k][0].is_finite() {
                return [f32::NAN; 2];
            }
            let (x, y) = ((k % w) as isize, (k / w) as isize);
            let (mut s, mut su, mut sv) = (0.0, 0.0, 0.0);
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
                    let q = flow.data[yy as usize * w + xx as usize];
                    if q[0].is_finite() {
                        let wgt = g[(dy + r) as usize] * g[(dx + r) as usize];
                        s += wgt;
                        su += wgt * f64::from(q[0]);
                        sv += wgt * f64::from(q[1]);
                    }
                }
            }
            [(su / s) as f32, (sv / s) as f32]
        })
        .collect();
    FlowImage {
        width: w,
        height: h,
        data,
    }
}

/// Parameters of [`plane_fit`]. The defaults are the values chosen on the
/// validation split (`linematch tune-classical`, README "Refinement").
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PlaneFitParams {
    /// Gaussian window sigma, px.
    pub sigma_px: f64,
    /// Bilateral range sigma on the flow, px (a neighbour whose flow differs from
    /// the local median by several of these is ignored: depth edges stay sharp).
    pub range_sigma_px: f64,
    /// Weight reduction where the texture changes sharply: a neighbour's weight is
    /// divided by `1 + texture_weight · |∇S_l|/255` (0 = off).
    pub texture_weight: f64,
    /// Fill invalid pixels whose window holds at least this share of valid weight
    /// (0–1; 1 = no completion).
    pub fill_min_support: f64,
}

impl Default for PlaneFitParams {
    fn default() -> Self {
        // Chosen on the validation split (15 val samples of the 500-sample
        // randomised dataset, grid sigma {1, 1.5, 2, 3} × range {0.25, 0.5, 1, ∞} ×
        // texture weight {0, 4}; `linematch eval --split val --tune-classical`): the
        // lowest summed EPE of both rough methods was sigma 2, no range term, texture
        // weight 4 (paper 0.0450 px, spacetime 0.0187 px on the rough flows' pixels).
        PlaneFitParams {
            sigma_px: 2.0,
            range_sigma_px: 1e6,
            texture_weight: 4.0,
            fill_min_support: 0.3,
        }
    }
}

/// Gradient magnitude of the texture's luminance (DN per px), row-major.
pub fn texture_gradient(texture: &image::RgbImage) -> Vec<f32> {
    let (w, h) = (texture.width() as usize, texture.height() as usize);
    let lum: Vec<f32> = texture
        .pixels()
        .map(|p| 0.2126 * f32::from(p[0]) + 0.7152 * f32::from(p[1]) + 0.0722 * f32::from(p[2]))
        .collect();
    (0..w * h)
        .map(|k| {
            let (x, y) = (k % w, k / w);
            let gx = lum[y * w + (x + 1).min(w - 1)] - lum[y * w + x.saturating_sub(1)];
            let gy = lum[(y + 1).min(h - 1) * w + x] - lum[y.saturating_sub(1) * w + x];
            0.5 * gx.hypot(gy)
        })
        .collect()
}

/// Edge-aware local plane fit with completion (see the module doc). `texture_grad`
/// is [`texture_gradient`] of the left texture (needed when `texture_weight > 0`).
pub fn plane_fit(flow: &FlowImage, texture_grad: Option<&[f32]>, p: &PlaneFitParams) -> FlowImage {
    let (w, h) = (flow.width, flow.height);
    let r = (3.0 * p.sigma_px).ceil() as isize;
    let g: Vec<f64> = (-r..=r)
        .map(|d| (-(d * d) as f64 / (2.0 * p.sigma_px * p.sigma_px)).exp())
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
    let data: Vec<[f32; 2]> = (0..w * h)
        .into_par_iter()
        .map(|k| {
            let (x, y) = ((k % w) as isize, (k / w) as isize);
            // Reference flow for the range weights: the pixel's own, or for a hole
            // the median of its valid neighbours' u (robust to a far surface).
            let mut nb: Vec<(isize, isize, [f32; 2], f64)> =
                Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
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
                    if f[0].is_finite() {
                        nb.push((
                            dx,
                            dy,
                            f,
                            g[(dy + r) as usize] * g[(dx + r) as usize] * tw(q),
                        ));
                    }
                }
            }
            let own = flow.data[k];
            let support: f64 = nb.iter().map(|n| n.3).sum::<f64>() / total;
            if nb.len() < 4 || (!own[0].is_finite() && support < p.fill_min_support) {
                return [f32::NAN; 2];
            }
            let reference = if own[0].is_finite() {
                own
            } else {
                let mut us: Vec<(f32, [f32; 2])> = nb.iter().map(|n| (n.2[0], n.2)).collect();
                us.sort_by(|a, b| a.0.total_cmp(&b.0));
                us[us.len() / 2].1
            };
            // Weighted normal equations of the plane, shared by both channels.
            let mut m = [[0f64; 3]; 3];
            let mut bu = [0f64; 3];
            let mut bv = [0f64; 3];
            let rs2 = 2.0 * p.range_sigma_px * p.range_sigma_px;
            for &(dx, dy, f, wg) in &nb {
                let du = f64::from(f[0] - reference[0]);
                let dv = f64::from(f[1] - reference[1]);
                let wgt = wg * (-(du * du + dv * dv) / rs2).exp();
                let a = [1.0, dx as f64, dy as f64];
                for i in 0..3 {
                    for j in 0..3 {
                        m[i][j] += wgt * a[i] * a[j];
                    }
                    bu[i] += wgt * a[i] * du;
                    bv[i] += wgt * a[i] * dv;
                }
            }
            match (solve3(m, bu), solve3(m, bv)) {
                (Some(cu), Some(cv)) => [reference[0] + cu[0] as f32, reference[1] + cv[0] as f32],
                // Degenerate support (a line of pixels): fall back to the weighted mean.
                _ if m[0][0] > 0.0 => [
                    reference[0] + (bu[0] / m[0][0]) as f32,
                    reference[1] + (bv[0] / m[0][0]) as f32,
                ],
                _ => [f32::NAN; 2],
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

    fn ramp_flow(w: usize, h: usize) -> FlowImage {
        FlowImage {
            width: w,
            height: h,
            data: (0..w * h)
                .map(|k| [100.0 + 0.3 * (k % w) as f32 - 0.2 * (k / w) as f32, 0.5])
                .collect(),
        }
    }

    #[test]
    fn plane_fit_reproduces_a_plane_and_fills_a_small_hole() {
        // A plane is in the model's span: the fit must return it to float precision
        // (f32 flow of ~100 px: ulp 8e-6 px; 1e-3 px leaves room for accumulation).
        let mut f = ramp_flow(20, 16);
        let truth = f.clone();
        f.data[8 * 20 + 10] = [f32::NAN; 2];
        let out = plane_fit(&f, None, &PlaneFitParams::default());
        for k in 0..out.data.len() {
            assert!(
                (out.data[k][0] - truth.data[k][0]).abs() < 1e-3,
                "pixel {k}"
            );
        }
    }

    #[test]
    fn normalized_convolution_keeps_validity() {
        let mut f = ramp_flow(12, 10);
        f.data[5] = [f32::NAN; 2];
        let out = normalized_convolution(&f, 1.0);
        assert!(out.data[5][0].is_nan());
        assert!(out.data[6][0].is_finite());
    }
}
