//! The dataset layout (ZebraScan-like) and sample planning.
//!
//! ```text
//! DIR/
//!   dataset.json            written last: seed, sample list, split table
//!   rig.yaml                the rig every sample was rendered with
//!   train/000000/           one sample (val/, test/ alike)
//!     S_l.png  S_r.png      texture pair, rgb8, uniform light
//!     B.exr                 ground-truth flow (channels u, v; px; NaN invalid)
//!     B_valid.png           validity of B (255 valid)
//!     depth.exr             ground-truth depth along the left optical axis (Z, m)
//!     mesh.ply              ground-truth mesh, left-camera frame, metres
//!     meta.json             object, pose, seeds, material, renderer parameters
//!     A.exr, A_valid.png    rough flow of the line matcher (when it is run)
//!     A_spacetime.exr, …    the spacetime matcher's rough flow (datasets)
//!     edge_band.png         255 where the surface lies within 0.5 mm of an albedo edge
//!     frames/left_0000.png  optional frame sequences Q_l, Q_r (mono8)
//!     frames/right_0000.png
//! ```

mod sample;
mod split;

pub use sample::{
    plan_samples, write_meta, write_sample, EffectDraw, EffectRanges, Physics, PhysicsDraw,
    PhysicsRanges, PlanOptions, SampleMeta, SampleObject, SamplePlan, ShapeGenerator,
    EDGE_BAND_RADIUS_M, FORMAT_VERSION,
};
pub use split::Split;
