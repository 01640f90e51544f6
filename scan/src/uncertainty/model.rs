//! The flow uncertainty model: a pixel's standard uncertainty (px, k = 1) from
//! its local scatter, `σ = sqrt((scale · scatter)² + floor²)`.
//!
//! The scatter alone underestimates the error: neighbouring pixels share blur,
//! the right image's interpolation and the line's shape, so their errors are
//! correlated and part of each error is common to the window. `scale` and
//! `floor_px` take that up. They are fitted on a calibration scene against the
//! simulator's true flow ([`UncertaintyModel::fit`]) and checked on other
//! scenes by decile ([`super::reliability`]). One model per output: the rough
//! flow and the refiner's output have different errors for the same scatter.

use serde::{Deserialize, Serialize};

/// `σ = sqrt((scale · scatter)² + floor²)`, px.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertaintyModel {
    pub scale: f64,
    pub floor_px: f64,
}

impl UncertaintyModel {
    /// The spacetime matcher's rough flow, from its own scatter. Fitted by
    /// `linematch bench uncertainty` on the val object (the relief, full size,
    /// default physics, perfect rig, seed 1).
    pub const SPACETIME_ROUGH: UncertaintyModel = UncertaintyModel {
        scale: 1.039,
        floor_px: 0.0048,
    };
    /// The shipped refiner's output on the rough flow's pixels, from the scatter
    /// of the rough flow it was given (the refined flow is smooth even where it
    /// is wrong, so its own scatter says little). Fitted as above.
    pub const SHIPPED_REFINED: UncertaintyModel = UncertaintyModel {
        scale: 0.512,
        floor_px: 0.0,
    };
    /// The shipped refiner's output from its own scatter, for when the rough flow
    /// is not at hand: calibrated worse (the bench's table), fitted as above.
    pub const SHIPPED_REFINED_FROM_OWN_SCATTER: UncertaintyModel = UncertaintyModel {
        scale: 1.205,
        floor_px: 0.0092,
    };

    /// The model of an output by its name (`spacetime`, `spacetime-refined`),
    /// with the rough flow's scatter as the feature; `None` for an output no
    /// model was fitted for.
    pub fn for_output(name: &str) -> Option<UncertaintyModel> {
        match name {
            "spacetime" => Some(UncertaintyModel::SPACETIME_ROUGH),
            "spacetime-refined" => Some(UncertaintyModel::SHIPPED_REFINED),
            _ => None,
        }
    }

    /// The standard uncertainty of one pixel's flow, px; NaN where the scatter is
    /// unknown (NaN), which means "not measured well enough to say".
    ///
    /// ```
    /// use scan::uncertainty::UncertaintyModel;
    /// let m = UncertaintyModel { scale: 2.0, floor_px: 0.03 };
    /// assert!((m.sigma_px(0.02) - 0.05).abs() < 1e-6);
    /// assert!(m.sigma_px(f32::NAN).is_nan());
    /// ```
    pub fn sigma_px(&self, scatter_px: f32) -> f32 {
        let s = self.scale * f64::from(scatter_px);
        s.hypot(self.floor_px) as f32
    }

    /// Applies the model to every pixel's scatter.
    pub fn sigma_image_px(&self, scatter_px: &[f32]) -> Vec<f32> {
        scatter_px.iter().map(|&s| self.sigma_px(s)).collect()
    }

    /// Fits `scale` and `floor_px` to observed errors: the pixels with a finite
    /// scatter and a finite error are sorted by scatter into `bins` equal-count
    /// bins, and `RMS(error)² = scale² · RMS(scatter)² + floor²` is fitted over the
    /// bins by least squares (a line in the squares, both coefficients kept ≥ 0).
    /// Binning first keeps a few gross errors from deciding the slope alone.
    /// `None` with fewer than `4 · bins` usable pixels.
    ///
    /// ```
    /// use scan::uncertainty::UncertaintyModel;
    /// // Errors exactly 3 × the scatter plus nothing: scale 3, floor 0.
    /// let scatter: Vec<f32> = (1..=400).map(|i| i as f32 * 1e-4).collect();
    /// let error: Vec<f32> = scatter.iter().map(|s| 3.0 * s).collect();
    /// let m = UncertaintyModel::fit(&scatter, &error, 10).unwrap();
    /// assert!((m.scale - 3.0).abs() < 1e-3 && m.floor_px < 1e-3);
    /// ```
    pub fn fit(scatter_px: &[f32], error_px: &[f32], bins: usize) -> Option<UncertaintyModel> {
        let bins = bins.max(2);
        let mut pairs: Vec<(f64, f64)> = scatter_px
            .iter()
            .zip(error_px)
            .filter(|(s, e)| s.is_finite() && e.is_finite())
            .map(|(&s, &e)| (f64::from(s), f64::from(e)))
            .collect();
        if pairs.len() < 4 * bins {
            return None;
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let per = pairs.len() / bins;
        let points: Vec<(f64, f64)> = (0..bins)
            .map(|b| {
                let chunk = &pairs[b * per..if b + 1 == bins {
                    pairs.len()
                } else {
                    (b + 1) * per
                }];
                let ms = |f: fn(&(f64, f64)) -> f64| {
                    chunk.iter().map(|p| f(p) * f(p)).sum::<f64>() / chunk.len() as f64
                };
                (ms(|p| p.0), ms(|p| p.1))
            })
            .collect();
        // Least squares of y = a x + c over the bins (x = mean scatter², y = mean error²).
        let n = points.len() as f64;
        let (sx, sy) = points
            .iter()
            .fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
        let (mx, my) = (sx / n, sy / n);
        let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
        let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let (a, c) = if sxx > 0.0 {
            let a = (sxy / sxx).max(0.0);
            let c = my - a * mx;
            if c < 0.0 {
                // No floor: a line through the origin.
                let sxy0: f64 = points.iter().map(|p| p.0 * p.1).sum();
                let sxx0: f64 = points.iter().map(|p| p.0 * p.0).sum();
                ((sxy0 / sxx0).max(0.0), 0.0)
            } else {
                (a, c)
            }
        } else {
            (0.0, my)
        };
        Some(UncertaintyModel {
            scale: a.sqrt(),
            floor_px: c.sqrt(),
        })
    }
}
