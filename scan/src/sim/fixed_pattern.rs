//! Fixed-pattern noise of a sensor: a per-pixel gain (photo-response
//! non-uniformity, PRNU), a per-pixel offset (dark-signal non-uniformity, DSNU) and
//! the black level every pixel sits on. The pattern belongs to the sensor, not to a
//! scan: it is the same in every frame and every scan of one camera, and differs
//! between the two cameras.

use super::noise::normal_quantile;
use super::{Side, SimParams};
use crate::scene::hash64;

/// Per-pixel gain and offset of one camera's sensor.
#[derive(Clone, Debug, PartialEq)]
pub struct FixedPattern {
    /// Multiplies the photo signal (mean 1, RMS `prnu_fraction`), row-major.
    pub gain: Vec<f32>,
    /// Added after the shot noise, DN: `black_level_dn` plus a zero-mean offset of
    /// RMS `dsnu_dn`, row-major.
    pub offset_dn: Vec<f32>,
}

impl FixedPattern {
    /// The pattern of `side`'s sensor, or `None` when `params` turn all three effects
    /// off (the frames are then exactly those of an ideal sensor).
    ///
    /// ```
    /// use scan::sim::{FixedPattern, Side, SimParams};
    /// let params = SimParams { black_level_dn: 8.0, ..SimParams::default() };
    /// let p = FixedPattern::new(4, 3, Side::Left, &params).unwrap();
    /// assert!(p.gain.iter().all(|g| *g == 1.0));
    /// assert!(p.offset_dn.iter().all(|o| *o == 8.0));
    /// assert!(FixedPattern::new(4, 3, Side::Left, &SimParams::default()).is_none());
    /// ```
    pub fn new(width: usize, height: usize, side: Side, params: &SimParams) -> Option<Self> {
        if params.prnu_fraction == 0.0 && params.dsnu_dn == 0.0 && params.black_level_dn == 0.0 {
            return None;
        }
        let sensor = hash64(0x5e_4503 ^ ((side as u64) << 40));
        let normal = |pixel: usize, what: u64| {
            let h = hash64(sensor ^ hash64(((pixel as u64) << 2) | what));
            normal_quantile(((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64)
        };
        let n = width * height;
        let gain = (0..n)
            .map(|i| {
                if params.prnu_fraction == 0.0 {
                    1.0
                } else {
                    (1.0 + params.prnu_fraction * normal(i, 1)).max(0.0) as f32
                }
            })
            .collect();
        let offset_dn = (0..n)
            .map(|i| {
                let dsnu = if params.dsnu_dn == 0.0 {
                    0.0
                } else {
                    params.dsnu_dn * normal(i, 2)
                };
                (params.black_level_dn + dsnu) as f32
            })
            .collect();
        Some(FixedPattern { gain, offset_dn })
    }

    /// Gain and offset of row `j` of a `width`-pixel image.
    pub fn row(&self, j: usize, width: usize) -> (&[f32], &[f32]) {
        let r = j * width..(j + 1) * width;
        (&self.gain[r.clone()], &self.offset_dn[r])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prnu_and_dsnu_have_their_stated_rms_and_differ_between_cameras() {
        let params = SimParams {
            prnu_fraction: 0.01,
            dsnu_dn: 1.5,
            black_level_dn: 4.0,
            ..SimParams::default()
        };
        let (w, h) = (200, 100);
        let l = FixedPattern::new(w, h, Side::Left, &params).unwrap();
        let r = FixedPattern::new(w, h, Side::Right, &params).unwrap();
        let n = (w * h) as f64;
        let mean = |v: &[f32]| v.iter().map(|x| f64::from(*x)).sum::<f64>() / n;
        let rms = |v: &[f32], m: f64| {
            (v.iter().map(|x| (f64::from(*x) - m).powi(2)).sum::<f64>() / n).sqrt()
        };
        // 20 000 draws: the standard error of an RMS estimate is RMS / sqrt(2n) = 0.5 %,
        // so 3 % is over 5 standard errors.
        assert!((mean(&l.gain) - 1.0).abs() < 0.01 * 4.0 / n.sqrt());
        assert!((rms(&l.gain, 1.0) / 0.01 - 1.0).abs() < 0.03);
        assert!((mean(&l.offset_dn) - 4.0).abs() < 1.5 * 4.0 / n.sqrt());
        assert!((rms(&l.offset_dn, 4.0) / 1.5 - 1.0).abs() < 0.03);
        assert_ne!(l.gain, r.gain);
        // The pattern is the sensor's: another scan seed leaves it unchanged.
        let other = FixedPattern::new(w, h, Side::Left, &SimParams { seed: 9, ..params }).unwrap();
        assert_eq!(l, other);
    }
}
