//! The local scatter of a flow field: how far each pixel's horizontal flow lies
//! from a plane fitted to its neighbours. It is the feature the flow uncertainty
//! is made from ([`super::UncertaintyModel`]).
//!
//! Over the `(2r+1)²` window around a pixel, with `n` pixels of finite flow, the
//! horizontal flow `u` is fitted by least squares with `u ≈ a + b·dx + c·dy`. The
//! scatter is `sqrt(SSR / (n − 3))`, the unbiased estimate of the noise standard
//! deviation under that plane. Where fewer than `min_samples` neighbours have flow
//! (silhouettes, holes, the image border) there is no estimate: NaN. A depth step
//! inside the window makes the plane fit badly and the scatter large, which is
//! what it should say about a pixel there.
//!
//! ```
//! use scan::io::FlowImage;
//! use scan::uncertainty::{local_scatter_px, LocalScatterParams};
//! // A perfect plane of flow has no scatter; a missing neighbourhood has no estimate.
//! let mut f = FlowImage::new_invalid(9, 9);
//! for y in 0..9 { for x in 0..6 { f.data[y * 9 + x] = [30.0 + 0.1 * x as f32 - 0.05 * y as f32, 0.0]; } }
//! let s = local_scatter_px(&f, &LocalScatterParams::default());
//! assert!(s[4 * 9 + 2] < 1e-4);
//! assert!(s[4 * 9 + 8].is_nan());
//! ```

use rayon::prelude::*;

use crate::io::FlowImage;
use crate::solve3::solve3;

/// Window of the local plane fit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalScatterParams {
    /// Half width `r` of the `(2r+1)²` window, pixels.
    pub half_window_px: usize,
    /// Fewest pixels with flow in the window for an estimate (at least 4: three
    /// parameters and one degree of freedom).
    pub min_samples: usize,
}

impl Default for LocalScatterParams {
    /// A 5 × 5 window with at least 12 of its 25 pixels: a pixel more than one
    /// pixel inside a surface always has them, one on a silhouette does not.
    fn default() -> Self {
        LocalScatterParams {
            half_window_px: 2,
            min_samples: 12,
        }
    }
}

/// Local scatter of the horizontal flow, px, one value per pixel (NaN where the
/// pixel has no flow or too few neighbours with flow).
pub fn local_scatter_px(flow: &FlowImage, p: &LocalScatterParams) -> Vec<f32> {
    let (w, h) = (flow.width, flow.height);
    let r = p.half_window_px as isize;
    let min_n = p.min_samples.max(4);
    (0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            (0..w).map(move |x| {
                if !flow.get(x, y)[0].is_finite() {
                    return f32::NAN;
                }
                scatter_at(flow, x as isize, y as isize, r, min_n).unwrap_or(f32::NAN)
            })
        })
        .collect()
}

fn scatter_at(flow: &FlowImage, x: isize, y: isize, r: isize, min_n: usize) -> Option<f32> {
    let (w, h) = (flow.width as isize, flow.height as isize);
    let centre = f64::from(flow.get(x as usize, y as usize)[0]);
    // Normal equations of u − u0 = a + b dx + c dy, accumulated about the centre
    // value for precision.
    let mut m = [[0f64; 3]; 3];
    let mut v = [0f64; 3];
    let mut uu = 0f64;
    let mut n = 0usize;
    for dy in -r..=r {
        let yy = y + dy;
        if yy < 0 || yy >= h {
            continue;
        }
        for dx in -r..=r {
            let xx = x + dx;
            if xx < 0 || xx >= w {
                continue;
            }
            let u = flow.get(xx as usize, yy as usize)[0];
            if !u.is_finite() {
                continue;
            }
            let u = f64::from(u) - centre;
            let basis = [1.0, dx as f64, dy as f64];
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += basis[i] * basis[j];
                }
                v[i] += basis[i] * u;
            }
            uu += u * u;
            n += 1;
        }
    }
    if n < min_n {
        return None;
    }
    let coef = solve3(m, v)?;
    // SSR = uᵀu − coefᵀ Mᵀ... for the least-squares solution: SSR = uᵀu − coef · v.
    let ssr = (uu - (coef[0] * v[0] + coef[1] * v[1] + coef[2] * v[2])).max(0.0);
    Some((ssr / (n - 3) as f64).sqrt() as f32)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Gaussian noise of known σ on a tilted plane: the scatter's mean square is
    /// σ² (it is the unbiased estimator), so over many pixels its RMS lies within
    /// a few per cent of σ (4 000 windows, each with 22 degrees of freedom; windows
    /// overlap, so the tolerance is wider than the independent-sample 1 %).
    #[test]
    fn scatter_of_white_noise_on_a_plane_is_its_sigma() {
        let (w, h) = (80usize, 60usize);
        let sigma = 0.05f64;
        let mut f = FlowImage::new_invalid(w, h);
        // Deterministic normal samples: Box–Muller over a linear congruential generator.
        let mut state = 12345u64;
        let mut uniform = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        for y in 0..h {
            for x in 0..w {
                let (u1, u2) = (uniform(), uniform());
                let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                f.data[y * w + x] = [
                    (40.0 + 0.3 * x as f64 - 0.2 * y as f64 + sigma * n) as f32,
                    0.0,
                ];
            }
        }
        let s = local_scatter_px(&f, &LocalScatterParams::default());
        let inner: Vec<f64> = (2..h - 2)
            .flat_map(|y| (2..w - 2).map(move |x| (x, y)))
            .map(|(x, y)| f64::from(s[y * w + x]))
            .collect();
        let rms = (inner.iter().map(|v| v * v).sum::<f64>() / inner.len() as f64).sqrt();
        assert!(
            (rms / sigma - 1.0).abs() < 0.05,
            "rms {rms} against σ {sigma}"
        );
    }

    #[test]
    fn a_depth_step_in_the_window_makes_the_scatter_large() {
        let (w, h) = (20usize, 10usize);
        let mut f = FlowImage::new_invalid(w, h);
        for y in 0..h {
            for x in 0..w {
                f.data[y * w + x] = [if x < 10 { 30.0 } else { 35.0 }, 0.0];
            }
        }
        let s = local_scatter_px(&f, &LocalScatterParams::default());
        assert!(s[5 * w + 3] < 1e-4);
        assert!(s[5 * w + 10] > 1.0, "{}", s[5 * w + 10]);
    }
}
