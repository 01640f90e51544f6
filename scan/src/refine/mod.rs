//! Refinement of rough flow: LineMatchGAN through ONNX Runtime, and the classical
//! filters it is measured against.
//!
//! | file | role |
//! |---|---|
//! | [`contract`] | what a model promises (input channels, outputs, units), read from its metadata |
//! | [`onnx`] | loading a model with ort (`load-dynamic`), padding/tiling, inference |
//! | [`refiner`] | one interface over all refiners |
//! | [`restrict`] | a refiner's output restricted to the rough flow's pixels (no completion), or bounded to a correction of them |
//! | [`classical`] | normalised convolution and the edge-aware local plane fit |
//! | [`quadric`] | the robust local quadric fit: pools noise on a flow's own pixels, keeps curvature and steps |

pub mod classical;
pub mod contract;
pub mod onnx;
pub mod quadric;
pub mod refiner;
pub mod restrict;

pub use classical::{normalized_convolution, plane_fit, texture_gradient, PlaneFitParams};
pub use contract::{Contract, CHANNELS, CONTRACT_KEY, CONTRACT_VERSION};
pub use onnx::{runtime_library_path, RefineModel, Refined, MAX_VALID_THRESHOLD_LOGIT};
pub use quadric::{quadric_fit, QuadricFitParams};
pub use refiner::{Refiner, RefinerOutput};
pub use restrict::restrict_to_rough;
