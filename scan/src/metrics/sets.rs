//! Flow accuracy over named pixel sets, so that methods compared in one table are
//! scored on the same pixels.
//!
//! | set | pixels |
//! |---|---|
//! | `common` | valid in the ground truth **and** in every method of the table |
//! | `own` | valid in the ground truth and in this method's (masked) flow; with `coverage_own` = own / ground-truth pixels |
//! | `all` | every ground-truth-valid pixel, scored on the method's unmasked output (refiners that predict everywhere: completion); with `coverage_all` |
//! | SD common / SD own | surface distance (mm) of the triangulated points on `common` pixels / of **every point the method publishes** (its whole masked flow, pixels outside the ground truth included: spurious points count) |
//! | `edge_band_common` / `off_edge_common` | `common` within 0.5 mm of an albedo edge (the simulator's `edge_band.png`) / the rest of `common` |
//! | `all_by_hole_distance` | `all`, binned by chessboard distance (px) to the nearest pixel valid in the rough flow the refiner took (0 = its support) |

use serde::{Deserialize, Serialize};

use super::hole_distance::{epe_by_hole_distance, HoleBin};
use crate::io::FlowImage;

/// Mean, median and 95th percentile of the end-point error over one pixel set.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetEpe {
    pub mean_px: f64,
    pub median_px: f64,
    pub p95_px: f64,
    /// Pixels in the set that were scored.
    pub count: usize,
}

impl SetEpe {
    pub const EMPTY: SetEpe = SetEpe {
        mean_px: f64::NAN,
        median_px: f64::NAN,
        p95_px: f64::NAN,
        count: 0,
    };
}

/// EPE of `est` against `truth` over the pixels where `in_set` holds and both are
/// finite.
///
/// ```
/// use scan::io::FlowImage;
/// use scan::metrics::epe_over;
/// let gt = FlowImage { width: 3, height: 1, data: vec![[1.0, 0.0]; 3] };
/// let est = FlowImage { width: 3, height: 1, data: vec![[1.0, 0.3], [1.4, 0.0], [9.0, 0.0]] };
/// let s = epe_over(&est, &gt, |i| i < 2);
/// assert_eq!(s.count, 2);
/// assert!((s.mean_px - 0.35).abs() < 1e-6);
/// ```
pub fn epe_over(est: &FlowImage, truth: &FlowImage, in_set: impl Fn(usize) -> bool) -> SetEpe {
    let mut errs: Vec<f64> = est
        .data
        .iter()
        .zip(&truth.data)
        .enumerate()
        .filter(|(i, (e, t))| {
            in_set(*i) && e[0].is_finite() && e[1].is_finite() && t[0].is_finite()
        })
        .map(|(_, (e, t))| {
            (f64::from(e[0]) - f64::from(t[0])).hypot(f64::from(e[1]) - f64::from(t[1]))
        })
        .collect();
    if errs.is_empty() {
        return SetEpe::EMPTY;
    }
    let mean = errs.iter().sum::<f64>() / errs.len() as f64;
    let count = errs.len();
    SetEpe {
        mean_px: mean,
        median_px: super::quantile(&mut errs, 0.5),
        p95_px: super::quantile(&mut errs, 0.95),
        count,
    }
}

/// Scores of one method's flow on one sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FlowScores {
    pub method: String,
    pub epe_common: SetEpe,
    pub epe_own: SetEpe,
    /// Own pixels / ground-truth pixels.
    pub coverage_own: f64,
    /// Over every ground-truth pixel, from the unmasked output (NaN where the
    /// method gives no unmasked output).
    pub epe_all: SetEpe,
    /// Ground-truth pixels with an unmasked value / ground-truth pixels.
    pub coverage_all: f64,
    /// `all` binned by the distance into the holes of the refiner's input (empty
    /// for rough methods and when the input is not known).
    #[serde(default)]
    pub epe_all_by_hole_distance: Vec<HoleBin>,
    pub epe_edge_band_common: SetEpe,
    pub epe_off_edge_common: SetEpe,
    /// Intersection over union of the method's validity and the ground truth's.
    pub validity_iou: f64,
    /// Mean surface distance of the own points to the ground-truth mesh, mm.
    pub sd_mean_mm: f64,
    pub sd_rms_mm: f64,
    /// Mean surface distance of the points on `common` pixels only, mm (every
    /// method of the table on the same pixels).
    pub sd_common_mean_mm: f64,
}

/// One method's output on one sample: the masked flow (NaN = no estimate) and,
/// for refiners that predict everywhere, the unmasked flow and the rough flow they
/// took (`input`, for the completion error by hole distance).
pub struct MethodFlow<'a> {
    pub method: String,
    pub flow: &'a FlowImage,
    pub unmasked: Option<&'a FlowImage>,
    pub input: Option<&'a FlowImage>,
}

/// Scores every method on the pixel sets above. `edge_band` is row-major (true =
/// within 0.5 mm of an albedo edge); `sd` gives (mean, rms) surface distance in mm
/// of a flow's triangulated points.
pub fn score_methods(
    methods: &[MethodFlow<'_>],
    truth: &FlowImage,
    edge_band: Option<&[bool]>,
    mut sd: impl FnMut(&FlowImage) -> (f64, f64),
) -> Vec<FlowScores> {
    let n = truth.data.len();
    let gt: Vec<bool> = truth.data.iter().map(|t| t[0].is_finite()).collect();
    let gt_count = gt.iter().filter(|&&b| b).count().max(1) as f64;
    let valid = |f: &FlowImage, i: usize| f.data[i][0].is_finite() && f.data[i][1].is_finite();
    let common: Vec<bool> = (0..n)
        .map(|i| gt[i] && methods.iter().all(|m| valid(m.flow, i)))
        .collect();
    let band = |i: usize| edge_band.is_some_and(|b| b[i]);
    methods
        .iter()
        .map(|m| {
            let own_count = (0..n).filter(|&i| gt[i] && valid(m.flow, i)).count();
            let (epe_all, coverage_all) = match m.unmasked {
                Some(u) => (
                    epe_over(u, truth, |i| gt[i]),
                    (0..n).filter(|&i| gt[i] && valid(u, i)).count() as f64 / gt_count,
                ),
                None => (SetEpe::EMPTY, f64::NAN),
            };
            let inter = (0..n).filter(|&i| gt[i] && valid(m.flow, i)).count();
            let union = (0..n).filter(|&i| gt[i] || valid(m.flow, i)).count();
            let (sd_mean_mm, sd_rms_mm) = sd(m.flow);
            let on_common = FlowImage {
                width: m.flow.width,
                height: m.flow.height,
                data: (0..n)
                    .map(|i| {
                        if common[i] {
                            m.flow.data[i]
                        } else {
                            [f32::NAN; 2]
                        }
                    })
                    .collect(),
            };
            let (sd_common_mean_mm, _) = sd(&on_common);
            FlowScores {
                method: m.method.clone(),
                epe_common: epe_over(m.flow, truth, |i| common[i]),
                epe_own: epe_over(m.flow, truth, |i| gt[i]),
                coverage_own: own_count as f64 / gt_count,
                epe_all,
                coverage_all,
                epe_all_by_hole_distance: match (m.unmasked, m.input) {
                    (Some(u), Some(a)) => epe_by_hole_distance(u, a, truth),
                    _ => Vec::new(),
                },
                epe_edge_band_common: if edge_band.is_some() {
                    epe_over(m.flow, truth, |i| common[i] && band(i))
                } else {
                    SetEpe::EMPTY
                },
                epe_off_edge_common: if edge_band.is_some() {
                    epe_over(m.flow, truth, |i| common[i] && !band(i))
                } else {
                    SetEpe::EMPTY
                },
                validity_iou: inter as f64 / union.max(1) as f64,
                sd_mean_mm,
                sd_rms_mm,
                sd_common_mean_mm,
            }
        })
        .collect()
}
