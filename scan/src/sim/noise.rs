//! Sensor noise: shot noise (Poisson, Gaussian approximation) plus read noise, then
//! 8-bit quantisation. Random numbers come from a counter-based stream per
//! (seed, camera, frame, row), so results do not depend on thread scheduling.

use crate::scene::hash64;

/// Standard normal CDF Φ(x), from `libm`'s `erfc` (the musl implementation,
/// within about one ulp; `erfc` keeps the tails accurate where `1 + erf` cancels).
///
/// ```
/// use scan::sim::normal_cdf;
/// assert_eq!(normal_cdf(0.0), 0.5);
/// // Φ(1.96) = 0.9750021048517795 (tables of the normal distribution).
/// assert!((normal_cdf(1.96) - 0.975_002_104_851_779_5).abs() < 1e-15);
/// ```
pub fn normal_cdf(x: f64) -> f64 {
    0.5 * libm::erfc(-x / std::f64::consts::SQRT_2)
}

/// Inverse standard normal CDF: Acklam's rational approximation (rel. error <
/// 1.2e-9) refined by one Halley step on [`normal_cdf`] (Acklam's own
/// refinement; then limited by `erfc`'s accuracy).
///
/// ```
/// use scan::sim::{normal_cdf, normal_quantile};
/// assert!((normal_quantile(0.975) - 1.959_963_984_540_054).abs() < 1e-13);
/// assert!((normal_cdf(normal_quantile(1e-6)) - 1e-6).abs() < 1e-18);
/// ```
pub fn normal_quantile(p: f64) -> f64 {
    let x = acklam_quantile(p);
    if !x.is_finite() {
        return x;
    }
    let e = normal_cdf(x) - p;
    let u = e * (2.0 * std::f64::consts::PI).sqrt() * (x * x / 2.0).exp();
    x - u / (1.0 + x * u / 2.0)
}

fn acklam_quantile(p: f64) -> f64 {
    const A: [f64; 6] = [
        -3.969683028665376e1,
        2.209460984245205e2,
        -2.759285104469687e2,
        1.38357751867269e2,
        -3.066479806614716e1,
        2.506628277459239,
    ];
    const B: [f64; 5] = [
        -5.447609879822406e1,
        1.615858368580409e2,
        -1.556989798598866e2,
        6.680131188771972e1,
        -1.328068155288572e1,
    ];
    const C: [f64; 6] = [
        -7.784894002430293e-3,
        -3.223964580411365e-1,
        -2.400758277161838,
        -2.549732539343734,
        4.374664141464968,
        2.938163982698783,
    ];
    const D: [f64; 4] = [
        7.784695709041462e-3,
        3.224671290700398e-1,
        2.445134137142996,
        3.754408661907416,
    ];
    let pl = 0.02425;
    if p < pl {
        let q = (-2.0 * p.ln()).sqrt();
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    } else if p <= 1.0 - pl {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    } else {
        -acklam_quantile(1.0 - p)
    }
}

const Z_BITS: u32 = 12;
const SIGNAL_STEPS_PER_DN: f32 = 4.0;

/// Precomputed tables that turn a noiseless signal (DN) into a noisy 8-bit value.
#[derive(Clone, Debug)]
pub struct SensorNoise {
    /// Standard normal quantiles at the centres of 4096 equal-probability bins.
    z: Vec<f32>,
    /// Noise standard deviation (DN) by signal, in quarter-DN steps.
    sigma_dn: Vec<f32>,
    enabled: bool,
}

impl SensorNoise {
    /// `electrons_per_dn`: conversion gain; `read_noise_e`: read noise, electrons RMS.
    pub fn new(electrons_per_dn: f64, read_noise_e: f64, enabled: bool) -> SensorNoise {
        let n = 1usize << Z_BITS;
        let z = (0..n)
            .map(|i| normal_quantile((i as f64 + 0.5) / n as f64) as f32)
            .collect();
        let sigma_dn = (0..=(300.0 * SIGNAL_STEPS_PER_DN) as usize)
            .map(|i| {
                let s_dn = f64::from(i as u32) / f64::from(SIGNAL_STEPS_PER_DN);
                ((s_dn * electrons_per_dn + read_noise_e * read_noise_e).sqrt() / electrons_per_dn)
                    as f32
            })
            .collect();
        SensorNoise {
            z,
            sigma_dn,
            enabled,
        }
    }

    /// Quantises a row of noiseless signals (DN) into 8-bit values, adding noise
    /// from the stream keyed by `key`.
    pub fn quantise_row(&self, signal_dn: impl Iterator<Item = f32>, key: u64, out: &mut [u8]) {
        self.quantise_row_with(signal_dn, key, None, out);
    }

    /// [`SensorNoise::quantise_row`] through a sensor's fixed pattern: each signal is
    /// multiplied by its pixel's gain before the shot noise, and its offset (DN) is
    /// added after it. `None` is the ideal sensor, and gives the same values as
    /// `quantise_row`.
    pub fn quantise_row_with(
        &self,
        signal_dn: impl Iterator<Item = f32>,
        key: u64,
        pattern: Option<(&[f32], &[f32])>,
        out: &mut [u8],
    ) {
        let mut state = hash64(key);
        let mut bits = 0u64;
        let mut left = 0u32;
        let max_i = self.sigma_dn.len() - 1;
        for (i, (o, s)) in out.iter_mut().zip(signal_dn).enumerate() {
            let (s, offset) = match pattern {
                Some((gain, offset)) => (s * gain[i], offset[i]),
                None => (s, 0.0),
            };
            let mut v = s;
            if self.enabled {
                if left == 0 {
                    // wyrand
                    state = state.wrapping_add(0xa076_1d64_78bd_642f);
                    let t = u128::from(state) * u128::from(state ^ 0xe703_7ed1_a0b4_28db);
                    bits = ((t >> 64) as u64) ^ (t as u64);
                    left = 4;
                }
                let zi = ((bits & 0xffff) >> (16 - Z_BITS)) as usize;
                bits >>= 16;
                left -= 1;
                let si = ((s.max(0.0) * SIGNAL_STEPS_PER_DN) as usize).min(max_i);
                v += self.sigma_dn[si] * self.z[zi];
            }
            *o = (v + offset + 0.5).clamp(0.0, 255.0) as u8;
        }
    }
}

/// The stream key of one image row.
pub fn row_key(seed: u64, camera: u64, frame: u64, row: u64) -> u64 {
    hash64(seed ^ hash64((camera << 48) ^ (frame << 20) ^ row))
}
