//! Speckle of a partly coherent line source (a laser line, or a projector with a
//! laser or narrow-band light source) as the sensor sees it.
//!
//! Each pixel integrates a few speckle grains, so its intensity under the line is the
//! line's mean intensity times a factor of mean 1 and standard deviation
//! `contrast` (a gamma law of shape 1 / contrast², drawn with the Wilson–Hilferty
//! cube). The grain is at most a pixel, so pixels are independent, and so are the
//! two cameras, which see the surface from different sides. As the line moves, the
//! illuminated part of each pixel's footprint changes and its speckle decorrelates
//! over `decorrelation_proj_px` of line travel: the factor is a smooth random
//! process in the line's column, so within one pixel's temporal profile it varies
//! and moves that profile's peak, as speckle moves a laser line's centroid
//! (Dorsch, Häusler and Herrmann, Appl. Opt. 33, 1994).

use super::noise::normal_quantile;
use crate::scene::hash64;

/// The speckle of one camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Speckle {
    /// Standard deviation of the factor (its mean is 1).
    pub contrast: f64,
    /// Line travel over which a pixel's factor decorrelates, projector pixels.
    pub decorrelation_proj_px: f64,
    /// Identifies the camera (and the scan) the pattern belongs to.
    pub key: u64,
}

impl Speckle {
    /// The speckle factor (≥ 0) of `pixel` with the line at projector `column`.
    ///
    /// ```
    /// use scan::sim::Speckle;
    /// let s = Speckle { contrast: 0.3, decorrelation_proj_px: 1.0, key: 7 };
    /// let n = 20_000;
    /// let f: Vec<f64> = (0..n).map(|p| s.factor(p, 100.25)).collect();
    /// let mean = f.iter().sum::<f64>() / n as f64;
    /// let sd = (f.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64).sqrt();
    /// assert!((mean - 1.0).abs() < 0.01 && (sd - 0.3).abs() < 0.01);
    /// // Continuous in the line's column.
    /// assert!((s.factor(5, 10.0) - s.factor(5, 10.001)).abs() < 0.01);
    /// ```
    pub fn factor(&self, pixel: usize, column: f64) -> f64 {
        let x = column / self.decorrelation_proj_px;
        let k = x.floor();
        let t = x - k;
        let g0 = self.knot(pixel, k as i64);
        let g1 = self.knot(pixel, k as i64 + 1);
        // Weights normalised so the variance is the knots' everywhere between them.
        let dev = ((1.0 - t) * g0 + t * g1) / ((1.0 - t).powi(2) + t * t).sqrt();
        (1.0 + dev).max(0.0)
    }

    /// Zero-mean deviation of the gamma factor at knot `k` of `pixel`.
    fn knot(&self, pixel: usize, k: i64) -> f64 {
        let h = hash64(self.key ^ hash64(((pixel as u64) << 24) ^ (k as u64)));
        let z = normal_quantile(((h >> 11) as f64 + 0.5) / (1u64 << 53) as f64);
        let m = 1.0 / (self.contrast * self.contrast);
        // Wilson–Hilferty: Gamma(m)/m ≈ (1 − 1/(9m) + z / (3√m))³.
        let a = 1.0 / (9.0 * m);
        (1.0 - a + z * a.sqrt()).max(0.0).powi(3) - 1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Pearson correlation of the factors of 20 000 pixels at two line columns.
    fn correlation(s: &Speckle, c0: f64, c1: f64) -> f64 {
        let n = 20_000;
        let a: Vec<f64> = (0..n).map(|p| s.factor(p, c0)).collect();
        let b: Vec<f64> = (0..n).map(|p| s.factor(p, c1)).collect();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / n as f64;
        let (ma, mb) = (mean(&a), mean(&b));
        let cov: f64 = a.iter().zip(&b).map(|(x, y)| (x - ma) * (y - mb)).sum();
        let va: f64 = a.iter().map(|x| (x - ma).powi(2)).sum();
        let vb: f64 = b.iter().map(|y| (y - mb).powi(2)).sum();
        cov / (va * vb).sqrt()
    }

    #[test]
    fn speckle_decorrelates_over_its_line_travel_and_differs_between_cameras() {
        let s = Speckle {
            contrast: 0.2,
            decorrelation_proj_px: 2.0,
            key: 1,
        };
        // Between knots the factor is a normalised linear blend: a tenth of the
        // travel keeps the correlation (1 − t) / √((1 − t)² + t²) = 0.99 at t = 0.1.
        assert!(correlation(&s, 10.0, 10.2) > 0.97);
        // Three knots apart the draws are independent: |r| under 5 standard errors
        // (1 / √20 000 = 0.007).
        assert!(correlation(&s, 10.0, 16.0).abs() < 0.035);
        let other = Speckle { key: 2, ..s };
        let n = 20_000;
        let same = (0..n)
            .filter(|p| (s.factor(*p, 10.0) - other.factor(*p, 10.0)).abs() < 1e-12)
            .count();
        assert_eq!(same, 0, "another camera's speckle is another pattern");
    }
}
