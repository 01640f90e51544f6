//! How well a predicted uncertainty matches the errors it predicts: the
//! reliability table, by decile of the prediction.
//!
//! Pixel set: the pixels where the prediction, the estimate and the true flow are
//! all finite. They are sorted by predicted σ into ten equal-count bins; for each
//! bin the table gives the RMS of the predicted σ and the RMS of the actual error
//! (end-point error, px). A calibrated prediction has a ratio actual / predicted
//! of 1 in every bin.

use serde::{Deserialize, Serialize};

/// One decile of the reliability table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ReliabilityBin {
    pub pixels: usize,
    /// RMS of the predicted σ in the bin, px.
    pub predicted_rms_px: f64,
    /// RMS of the actual end-point error in the bin, px.
    pub actual_rms_px: f64,
}

impl ReliabilityBin {
    /// Actual over predicted; 1 is calibrated.
    pub fn ratio(&self) -> f64 {
        self.actual_rms_px / self.predicted_rms_px
    }
}

/// The reliability table of one prediction.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Reliability {
    pub bins: Vec<ReliabilityBin>,
    /// Pixels with an estimate and a truth but no prediction (NaN σ): what the
    /// model declines to vouch for.
    pub unpredicted_pixels: usize,
}

impl Reliability {
    /// Builds the table over `bins` equal-count bins (`None` when fewer pixels
    /// than bins have a prediction and an error).
    ///
    /// ```
    /// use scan::uncertainty::Reliability;
    /// let predicted: Vec<f32> = (1..=100).map(|i| i as f32 * 0.01).collect();
    /// let actual: Vec<f32> = predicted.iter().map(|p| 1.5 * p).collect();
    /// let r = Reliability::build(&predicted, &actual, 10).unwrap();
    /// assert!(r.bins.iter().all(|b| (b.ratio() - 1.5).abs() < 1e-6));
    /// ```
    pub fn build(predicted_px: &[f32], error_px: &[f32], bins: usize) -> Option<Reliability> {
        let bins = bins.max(1);
        let mut unpredicted = 0;
        let mut pairs: Vec<(f64, f64)> = Vec::new();
        for (&p, &e) in predicted_px.iter().zip(error_px) {
            if !e.is_finite() {
                continue;
            }
            if p.is_finite() {
                pairs.push((f64::from(p), f64::from(e)));
            } else {
                unpredicted += 1;
            }
        }
        if pairs.len() < bins {
            return None;
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
        let per = pairs.len() / bins;
        let rms = |v: &mut dyn Iterator<Item = f64>, n: usize| {
            (v.map(|x| x * x).sum::<f64>() / n as f64).sqrt()
        };
        let out = (0..bins)
            .map(|b| {
                let chunk = &pairs[b * per..if b + 1 == bins {
                    pairs.len()
                } else {
                    (b + 1) * per
                }];
                ReliabilityBin {
                    pixels: chunk.len(),
                    predicted_rms_px: rms(&mut chunk.iter().map(|p| p.0), chunk.len()),
                    actual_rms_px: rms(&mut chunk.iter().map(|p| p.1), chunk.len()),
                }
            })
            .collect();
        Some(Reliability {
            bins: out,
            unpredicted_pixels: unpredicted,
        })
    }

    /// The worst bin's distance from calibration, `max |ratio − 1|`.
    pub fn worst_miscalibration(&self) -> f64 {
        self.bins
            .iter()
            .map(|b| (b.ratio() - 1.0).abs())
            .fold(0.0, f64::max)
    }

    /// A Markdown table: decile, pixels, predicted, actual, ratio.
    pub fn markdown(&self) -> String {
        let mut s = String::from(
            "| decile | pixels | predicted σ RMS (px) | actual error RMS (px) | actual / predicted |\n|---|---|---|---|---|\n",
        );
        for (i, b) in self.bins.iter().enumerate() {
            s.push_str(&format!(
                "| {} | {} | {:.4} | {:.4} | {:.2} |\n",
                i + 1,
                b.pixels,
                b.predicted_rms_px,
                b.actual_rms_px,
                b.ratio()
            ));
        }
        s
    }
}
