//! The contract between a refinement model and this library, stored as JSON in the
//! ONNX model's metadata (`linematch.contract`) by `training/linematch_train/export.py`.

use serde::{Deserialize, Serialize};

/// Metadata key holding the contract JSON.
pub const CONTRACT_KEY: &str = "linematch.contract";

/// The only contract version this library understands.
pub const CONTRACT_VERSION: u32 = 1;

/// Input channel order the contract must state.
pub const CHANNELS: [&str; 9] = [
    "A_u_px", "A_v_px", "A_valid", "S_l_r", "S_l_g", "S_l_b", "S_r_r", "S_r_g", "S_r_b",
];

/// What a model promises about its input and output.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Contract {
    pub contract_version: u32,
    /// Name of the single input tensor, `[N, 9, H, W]` float32.
    pub input: String,
    /// Names of the outputs: refined flow `[N, 2, H, W]` (px) and validity logit
    /// `[N, 1, H, W]` (valid where > 0).
    pub outputs: Vec<String>,
    /// Input channel order ([`CHANNELS`]).
    pub channels: Vec<String>,
    /// Factor applied to 8-bit texture values (1/255).
    pub texture_scale: f64,
    /// Height and width must be multiples of this (the caller pads).
    pub size_multiple: usize,
    /// Units of flow in and out: "px".
    pub flow_units: String,
    /// Which line matcher's rough flow the model expects: "paper" or "spacetime".
    pub rough_method: String,
    /// Training preset ("linematch", "paper", …).
    #[serde(default)]
    pub preset: String,
    /// Seed and size of the training data, for the model card.
    #[serde(default)]
    pub train_dataset_seed: Option<serde_json::Value>,
    #[serde(default)]
    pub train_samples: Option<serde_json::Value>,
    /// Everything else the exporter wrote, kept for reports.
    #[serde(flatten)]
    pub extra: serde_json::Map<String, serde_json::Value>,
}

impl Contract {
    /// Parses and checks a contract; the error says which promise is broken.
    pub fn parse(text: &str) -> Result<Contract, String> {
        let c: Contract = serde_json::from_str(text)
            .map_err(|e| format!("`{CONTRACT_KEY}` is not valid: {e}"))?;
        if c.contract_version != CONTRACT_VERSION {
            return Err(format!(
                "contract version {} (this build understands {CONTRACT_VERSION})",
                c.contract_version
            ));
        }
        if c.channels != CHANNELS {
            return Err(format!(
                "input channels {:?}, expected {:?}",
                c.channels, CHANNELS
            ));
        }
        if c.outputs.len() != 2 {
            return Err(format!(
                "outputs {:?}: expected [flow, valid_logit]",
                c.outputs
            ));
        }
        if c.flow_units != "px" {
            return Err(format!("flow units `{}`, expected `px`", c.flow_units));
        }
        if !(1..=256).contains(&c.size_multiple) {
            return Err(format!("size_multiple {} out of 1–256", c.size_multiple));
        }
        if !(c.texture_scale.is_finite() && c.texture_scale > 0.0) {
            return Err(format!("texture_scale {} must be > 0", c.texture_scale));
        }
        if !matches!(c.rough_method.as_str(), "paper" | "spacetime") {
            return Err(format!(
                "rough_method `{}`: expected `paper` or `spacetime`",
                c.rough_method
            ));
        }
        Ok(c)
    }
}
