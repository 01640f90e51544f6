//! The camera's point-spread function: diffraction at the working f-number plus
//! defocus, integrated over the pixel area. Each supersample is splatted with a
//! separable kernel; kernels are tabulated by blur level and sample offset.

use crate::rig::Optics;

use super::noise::normal_cdf;

/// Largest kernel radius, pixels.
pub const MAX_RADIUS: usize = 4;
const SIGMA_STEP_PX: f64 = 0.02;

/// Blur sigma (camera pixels) of a point at `depth_m` along the optical axis:
/// Gaussian approximation of the Airy disc (σ ≈ 0.42 λ N) combined with the
/// defocus disc (diameter c = f² |d − s| / (N (s − f) d), σ = c / 4).
pub fn blur_sigma_px(optics: &Optics, depth_m: f64, extra_px: f64) -> f64 {
    let n = optics.f_number;
    let diffraction_um = 0.42 * optics.wavelength_nm * 1e-3 * n;
    let f_mm = optics.focal_length_mm;
    let s_mm = optics.focus_distance_m * 1e3;
    let d_mm = (depth_m * 1e3).max(f_mm * 1.01);
    let coc_um = f_mm * f_mm / (n * (s_mm - f_mm)) * (d_mm - s_mm).abs() / d_mm * 1e3;
    let defocus_um = coc_um / 4.0;
    let sigma_px = diffraction_um.hypot(defocus_um) / optics.pixel_pitch_um;
    sigma_px.hypot(extra_px)
}

/// Tabulated separable kernels.
#[derive(Clone, Debug)]
pub struct KernelTable {
    pub radius: usize,
    supersample: usize,
    levels: usize,
    /// `[level][offset]` → weights over `2·radius+1` pixels.
    weights: Vec<[f32; 2 * MAX_RADIUS + 1]>,
}

impl KernelTable {
    /// Kernels for sigmas up to `max_sigma_px` and `supersample` offsets per axis.
    pub fn new(max_sigma_px: f64, supersample: u32) -> KernelTable {
        let levels = ((max_sigma_px / SIGMA_STEP_PX).ceil() as usize + 1).max(1);
        let radius = ((3.0 * max_sigma_px + 0.5).ceil() as usize).clamp(1, MAX_RADIUS);
        let ss = supersample as usize;
        let mut weights = Vec::with_capacity(levels * ss);
        for l in 0..levels {
            let sigma = (l as f64 * SIGMA_STEP_PX).max(1e-3);
            for a in 0..ss {
                let off = (a as f64 + 0.5) / ss as f64 - 0.5;
                let mut w = [0f32; 2 * MAX_RADIUS + 1];
                let mut sum = 0.0;
                for (k, wk) in w.iter_mut().enumerate().take(2 * radius + 1) {
                    let x = k as f64 - radius as f64 - off;
                    let v = normal_cdf((x + 0.5) / sigma) - normal_cdf((x - 0.5) / sigma);
                    *wk = v as f32;
                    sum += v;
                }
                for wk in w.iter_mut() {
                    *wk = (f64::from(*wk) / sum) as f32;
                }
                weights.push(w);
            }
        }
        KernelTable {
            radius,
            supersample: ss,
            levels,
            weights,
        }
    }

    /// Blur level index of a sigma.
    pub fn level(&self, sigma_px: f64) -> u16 {
        ((sigma_px / SIGMA_STEP_PX).round() as usize).min(self.levels - 1) as u16
    }

    /// Weights for a level and a sample offset index along one axis.
    #[inline]
    pub fn weights(&self, level: u16, offset: usize) -> &[f32; 2 * MAX_RADIUS + 1] {
        &self.weights[level as usize * self.supersample + offset]
    }
}
