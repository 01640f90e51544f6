//! End-point error of a flow field against ground truth.

use serde::{Deserialize, Serialize};

use crate::io::FlowImage;
use crate::{Error, Result};

/// EPE statistics over pixels valid in the ground truth.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpeStats {
    /// Mean end-point error, px, over pixels valid in both.
    pub mean_px: f64,
    pub median_px: f64,
    pub p95_px: f64,
    /// Share of ground-truth pixels that have an estimate, 0–1.
    pub coverage: f64,
    /// Pixels valid in both.
    pub count: usize,
    /// Pixels valid in the ground truth.
    pub gt_count: usize,
}

/// EPE of `estimate` against `truth` (same size). A pixel counts where the
/// ground truth is finite; it has an estimate where both components are finite.
///
/// ```
/// use scan::io::FlowImage;
/// use scan::metrics::epe;
/// let gt = FlowImage { width: 2, height: 1, data: vec![[1.0, 0.0], [2.0, 0.0]] };
/// let est = FlowImage { width: 2, height: 1, data: vec![[1.0, 0.5], [f32::NAN, 0.0]] };
/// let s = epe(&est, &gt).unwrap();
/// assert_eq!(s.mean_px, 0.5);
/// assert_eq!(s.coverage, 0.5);
/// ```
pub fn epe(estimate: &FlowImage, truth: &FlowImage) -> Result<EpeStats> {
    if estimate.width != truth.width || estimate.height != truth.height {
        return Err(Error::invalid(
            "flow",
            format!(
                "estimate is {}x{}, ground truth {}x{}",
                estimate.width, estimate.height, truth.width, truth.height
            ),
        ));
    }
    let mut errs = Vec::new();
    let mut gt_count = 0usize;
    for (e, t) in estimate.data.iter().zip(&truth.data) {
        if !(t[0].is_finite() && t[1].is_finite()) {
            continue;
        }
        gt_count += 1;
        if e[0].is_finite() && e[1].is_finite() {
            let dx = f64::from(e[0]) - f64::from(t[0]);
            let dy = f64::from(e[1]) - f64::from(t[1]);
            errs.push(dx.hypot(dy));
        }
    }
    let count = errs.len();
    let mean = if count > 0 {
        errs.iter().sum::<f64>() / count as f64
    } else {
        f64::NAN
    };
    let median = super::quantile(&mut errs, 0.5);
    let p95 = super::quantile(&mut errs, 0.95);
    Ok(EpeStats {
        mean_px: mean,
        median_px: median,
        p95_px: p95,
        coverage: if gt_count > 0 {
            count as f64 / gt_count as f64
        } else {
            0.0
        },
        count,
        gt_count,
    })
}
