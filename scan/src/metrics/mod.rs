//! Accuracy metrics in the paper's terms: flow end-point error (EPE, px) against
//! ground-truth flow, and surface distance (SD, mm) against the ground-truth mesh;
//! and in a metrologist's: the VDI/VDE 2634-2 figures from least-squares sphere and
//! plane fits ([`metrology`]).

pub mod artefact;
mod epe;
mod hole_distance;
pub mod metrology;
mod plane_fit;
mod sets;
mod sphere_fit;
mod surface;

pub use epe::{epe, EpeStats};
pub use hole_distance::{chessboard_distance, epe_by_hole_distance, HoleBin, HOLE_BIN_EDGES_PX};
pub use metrology::{
    ball_bar_figures, plane_figures, rejected_count, sphere_figures, two_clusters, within_band,
    BallBarFigures, PlaneFigures, SphereFigures, MAX_REJECTED_FRACTION,
};
pub use plane_fit::{fit_plane, PlaneFit};
pub use sets::{epe_over, score_methods, FlowScores, MethodFlow, SetEpe};
pub use sphere_fit::{fit_sphere, SphereFit};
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
