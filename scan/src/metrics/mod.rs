//! Accuracy metrics in the paper's terms: flow end-point error (EPE, px) against
//! ground-truth flow, and surface distance (SD, mm) against the ground-truth mesh.

mod epe;
mod hole_distance;
mod sets;
mod surface;

pub use epe::{epe, EpeStats};
pub use hole_distance::{chessboard_distance, epe_by_hole_distance, HoleBin, HOLE_BIN_EDGES_PX};
pub use sets::{epe_over, score_methods, FlowScores, MethodFlow, SetEpe};
pub use surface::{surface_distance, SurfaceStats};

/// The `q`-quantile (0–1) of `v` (sorted in place; nearest rank).
pub(crate) fn quantile(v: &mut [f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_unstable_by(f64::total_cmp);
    let i = ((q * (v.len() - 1) as f64).round() as usize).min(v.len() - 1);
    v[i]
}
