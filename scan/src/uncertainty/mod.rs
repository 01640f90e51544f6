//! Per-pixel flow uncertainty, its calibration against the simulator's truth, and
//! its propagation to a per-point uncertainty in metres.
//!
//! | file | role |
//! |---|---|
//! | `local_scatter.rs` | the feature: residual of a local plane fit to the rough flow |
//! | `model.rs` | σ (px) from the scatter, and its fit to observed errors |
//! | `reliability.rs` | predicted against actual error, by decile |
//! | `propagate.rs` | σ (px) → σ (m) through the triangulation; dropping uncertain points |

mod local_scatter;
mod model;
mod propagate;
mod reliability;

pub use local_scatter::{local_scatter_px, LocalScatterParams};
pub use model::UncertaintyModel;
pub use propagate::{bound_flow, drop_uncertain, point_sigma_m, Bounded};
pub use reliability::{Reliability, ReliabilityBin};
