//! One interface over every refiner (classical filters and learned models), so the
//! CLI, the evaluation and the nodes chain them the same way.

use image::RgbImage;

use crate::io::FlowImage;
use crate::Result;

use super::{
    normalized_convolution, plane_fit, quadric_fit, texture_gradient, PlaneFitParams,
    QuadricFitParams, RefineModel,
};

/// A refiner of rough flow.
pub enum Refiner {
    /// Zero-order normalised Gaussian convolution (no completion, no edges).
    NormalizedConvolution { sigma_px: f64 },
    /// Edge-aware local plane fit with completion.
    PlaneFit(PlaneFitParams),
    /// Robust local quadric fit on the flow's own pixels (no completion).
    QuadricFit(QuadricFitParams),
    /// A LineMatchGAN model (ONNX).
    Model(Box<RefineModel>),
}

/// What a refiner returns: the masked flow (NaN = no estimate) and, for refiners
/// that predict at every pixel, the unmasked output.
#[derive(Clone, Debug)]
pub struct RefinerOutput {
    pub flow: FlowImage,
    pub unmasked: Option<FlowImage>,
}

impl Refiner {
    /// Short name for tables and folders (`nc`, `planefit`, `quadfit`, `gan`).
    pub fn kind(&self) -> &'static str {
        match self {
            Refiner::NormalizedConvolution { .. } => "nc",
            Refiner::PlaneFit(_) => "planefit",
            Refiner::QuadricFit(_) => "quadfit",
            Refiner::Model(_) => "gan",
        }
    }

    /// Refines `rough` with the texture pair.
    pub fn apply(
        &mut self,
        rough: &FlowImage,
        left: &RgbImage,
        right: &RgbImage,
    ) -> Result<RefinerOutput> {
        Ok(match self {
            Refiner::NormalizedConvolution { sigma_px } => RefinerOutput {
                flow: normalized_convolution(rough, *sigma_px),
                unmasked: None,
            },
            Refiner::PlaneFit(p) => {
                let grad = (p.texture_weight > 0.0).then(|| texture_gradient(left));
                RefinerOutput {
                    flow: plane_fit(rough, grad.as_deref(), p),
                    unmasked: None,
                }
            }
            Refiner::QuadricFit(p) => {
                let grad = (p.texture_weight > 0.0).then(|| texture_gradient(left));
                RefinerOutput {
                    flow: quadric_fit(rough, grad.as_deref(), p),
                    unmasked: None,
                }
            }
            Refiner::Model(m) => {
                let r = m.refine(rough, left, right)?;
                RefinerOutput {
                    flow: r.flow,
                    unmasked: Some(r.unmasked),
                }
            }
        })
    }
}
