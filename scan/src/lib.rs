//! LineMatch core: the ROS-agnostic library behind the nodes.
//!
//! | module | role |
//! |---|---|
//! | [`rig`] | cameras, projector, calibration file, two-view geometry |
//! | [`scene`] | meshes, materials, built-in objects, mesh import, ray casting |
//! | [`sim`] | the physically based scan simulator and its ground truth |
//! | [`dataset`] | ZebraScan-like dataset layout, EXR/PNG I/O, splits |
//! | [`refine`] | LineMatchGAN inference (ONNX Runtime) and classical flow filters |
//! | [`uncertainty`] | per-pixel flow uncertainty, its calibration, per-point σ in metres |

pub mod dataset;
mod error;
pub mod io;
pub mod matching;
pub mod metrics;
pub mod pipeline;
pub mod recon;
pub mod refine;
pub mod rig;
pub mod scene;
pub mod sim;
mod solve3;
pub mod stripe;
pub mod uncertainty;
pub mod viz;

pub use error::{Error, Result};
