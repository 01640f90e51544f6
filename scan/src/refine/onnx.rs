//! LineMatchGAN inference with ONNX Runtime (ort, `load-dynamic`).
//!
//! The runtime library is loaded at run time: `ORT_DYLIB_PATH` names it, else the
//! library of the `onnxruntime` wheel in the project's cached Python environment
//! (`scripts/python-env.sh`) is used when one is found.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use image::RgbImage;
use ort::session::Session;
use ort::value::Tensor;

use crate::io::FlowImage;
use crate::{Error, Result};

use super::contract::{Contract, CONTRACT_KEY};

/// How to get the runtime, for error messages.
const HOW_TO_GET: &str = "install the `onnxruntime` wheel (`bash scripts/python-env.sh` does) and set \
ORT_DYLIB_PATH to its onnxruntime/capi/libonnxruntime.so.* (scripts/demo.sh and scripts/test.sh do this)";

static RUNTIME: OnceLock<std::result::Result<ort::environment::Environment, String>> =
    OnceLock::new();

/// Finds the ONNX Runtime library: `ORT_DYLIB_PATH`, else the newest
/// `libonnxruntime.so.*` in `${LINEMATCH_CACHE:-~/.cache/linematch}/venv-*`.
pub fn runtime_library_path() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("ORT_DYLIB_PATH").filter(|p| !p.is_empty()) {
        return Some(PathBuf::from(p));
    }
    let cache = std::env::var_os("LINEMATCH_CACHE")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache/linematch")))?;
    let mut found: Vec<PathBuf> = Vec::new();
    for venv in std::fs::read_dir(&cache).ok()?.flatten() {
        let lib = venv.path().join("lib");
        for py in std::fs::read_dir(&lib).into_iter().flatten().flatten() {
            let capi = py.path().join("site-packages/onnxruntime/capi");
            for f in std::fs::read_dir(&capi).into_iter().flatten().flatten() {
                let name = f.file_name().to_string_lossy().into_owned();
                if name.starts_with("libonnxruntime.so") {
                    found.push(f.path());
                }
            }
        }
    }
    found.sort();
    found.pop()
}

fn runtime() -> Result<&'static ort::environment::Environment> {
    let env = RUNTIME.get_or_init(|| {
        let Some(path) = runtime_library_path() else {
            return Err(format!("library not found: {HOW_TO_GET}"));
        };
        if !path.is_file() {
            return Err(format!(
                "ORT_DYLIB_PATH={} does not exist: {HOW_TO_GET}",
                path.display()
            ));
        }
        let builder = ort::init_from(&path)
            .map_err(|e| format!("cannot load {}: {e}; {HOW_TO_GET}", path.display()))?;
        builder
            .with_name("linematch")
            .build()
            .map_err(|e| format!("cannot start {}: {e}", path.display()))
    });
    env.as_ref().map_err(|reason| Error::Runtime {
        reason: reason.clone(),
    })
}

/// Refined flow and its validity on the left pixel grid.
#[derive(Clone, Debug)]
pub struct Refined {
    /// Refined flow, px; NaN where the model says invalid.
    pub flow: FlowImage,
    /// The model's output at every pixel, before the validity mask (completion).
    pub unmasked: FlowImage,
    /// The model's validity logit, row-major (valid where it exceeds the
    /// model's [`RefineModel::valid_threshold_logit`], 0 by default).
    pub valid_logit: Vec<f32>,
}

/// A loaded refinement model.
pub struct RefineModel {
    session: Session,
    contract: Contract,
    path: PathBuf,
    /// Largest tile side, px, before the image is processed in overlapping tiles.
    max_tile_px: usize,
    /// A pixel is valid where its validity logit exceeds this.
    valid_threshold_logit: f32,
}

/// Largest validity threshold magnitude accepted, logit: ±20 is a probability
/// within 2e-9 of 0 or 1, beyond which a float32 sigmoid saturates.
pub const MAX_VALID_THRESHOLD_LOGIT: f32 = 20.0;

/// Overlap of neighbouring tiles, px (blended linearly across it).
const TILE_OVERLAP_PX: usize = 32;

impl RefineModel {
    /// Loads `path` with `threads` intra-op threads (0 = ONNX Runtime's default) and
    /// checks its contract.
    pub fn load(path: &Path, threads: usize) -> Result<RefineModel> {
        let bad = |reason: String| Error::Model {
            path: path.to_path_buf(),
            reason,
        };
        let bytes = std::fs::read(path).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => bad("file not found".into()),
            _ => Error::io(path, e),
        })?;
        // An ONNX file is a protobuf ModelProto starting with field 1 (ir_version,
        // varint): tag byte 0x08. Anything else is not a model (text, truncated…).
        if bytes.first() != Some(&0x08) {
            return Err(bad("not an ONNX model (no ModelProto header)".into()));
        }
        let env = runtime()?;
        let mut builder = Session::builder(env).map_err(|e| Error::Runtime {
            reason: e.to_string(),
        })?;
        if threads > 0 {
            builder = builder
                .with_intra_threads(threads)
                .map_err(|e| Error::Runtime {
                    reason: e.to_string(),
                })?;
        }
        let session = builder
            .commit_from_memory(&bytes)
            .map_err(|e| bad(format!("ONNX Runtime cannot load it: {e}")))?;
        let text = session
            .metadata()
            .ok()
            .and_then(|m| m.custom(CONTRACT_KEY))
            .ok_or_else(|| {
                bad(format!(
                    "no `{CONTRACT_KEY}` metadata (not a LineMatch model)"
                ))
            })?;
        let contract = Contract::parse(&text).map_err(bad)?;
        let inputs: Vec<&str> = session.inputs().iter().map(|o| o.name()).collect();
        if inputs != [contract.input.as_str()] {
            return Err(bad(format!(
                "inputs {inputs:?} disagree with the contract's `{}`",
                contract.input
            )));
        }
        let outputs: Vec<&str> = session.outputs().iter().map(|o| o.name()).collect();
        for o in &contract.outputs {
            if !outputs.contains(&o.as_str()) {
                return Err(bad(format!(
                    "output `{o}` of the contract is missing (model outputs {outputs:?})"
                )));
            }
        }
        Ok(RefineModel {
            session,
            contract,
            path: path.to_path_buf(),
            max_tile_px: 2048,
            valid_threshold_logit: 0.0,
        })
    }

    /// The model's contract.
    pub fn contract(&self) -> &Contract {
        &self.contract
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Sets the largest tile side (px, ≥ 128); larger images are refined in
    /// overlapping tiles, which bounds memory.
    pub fn set_max_tile_px(&mut self, px: usize) {
        self.max_tile_px = px.max(128);
    }

    /// The validity threshold: a pixel is valid where the model's logit exceeds
    /// it. 0 (the default) is the training's decision boundary (probability 0.5);
    /// higher trades coverage for fewer spurious pixels (models/README.md, "validity
    /// threshold").
    pub fn valid_threshold_logit(&self) -> f32 {
        self.valid_threshold_logit
    }

    /// Sets the validity threshold (logit, finite, within ±[`MAX_VALID_THRESHOLD_LOGIT`]).
    ///
    /// ```no_run
    /// # fn main() -> scan::Result<()> {
    /// let mut m = scan::refine::RefineModel::load("models/linematchgan.onnx".as_ref(), 2)?;
    /// assert!(m.set_valid_threshold_logit(f32::NAN).is_err());
    /// m.set_valid_threshold_logit(2.0)?;
    /// assert_eq!(m.valid_threshold_logit(), 2.0);
    /// # Ok(()) }
    /// ```
    pub fn set_valid_threshold_logit(&mut self, logit: f32) -> Result<()> {
        if !(logit.is_finite() && logit.abs() <= MAX_VALID_THRESHOLD_LOGIT) {
            return Err(Error::invalid(
                "validity threshold",
                format!(
                    "{logit} logit: expected a finite value within ±{MAX_VALID_THRESHOLD_LOGIT}"
                ),
            ));
        }
        self.valid_threshold_logit = logit;
        Ok(())
    }

    /// Refines `rough` (NaN = invalid) with the texture pair. Sizes must agree;
    /// infinite flow values are an error.
    pub fn refine(
        &mut self,
        rough: &FlowImage,
        left: &RgbImage,
        right: &RgbImage,
    ) -> Result<Refined> {
        let (w, h) = (rough.width, rough.height);
        for (img, name) in [(left, "left texture"), (right, "right texture")] {
            if (img.width() as usize, img.height() as usize) != (w, h) {
                return Err(Error::invalid(
                    name,
                    format!(
                        "{}×{} px disagrees with the flow's {w}×{h} px",
                        img.width(),
                        img.height()
                    ),
                ));
            }
        }
        if w == 0 || h == 0 || rough.data.len() != w * h {
            return Err(Error::invalid(
                "rough flow",
                format!("{w}×{h} px with {} values", rough.data.len()),
            ));
        }
        if let Some(i) = rough
            .data
            .iter()
            .position(|p| p.iter().any(|v| v.is_infinite()) || (p[0].is_nan() != p[1].is_nan()))
        {
            return Err(Error::invalid(
                "rough flow",
                format!(
                    "pixel ({}, {}) is {:?}: flow must be finite, or NaN in both channels where invalid",
                    i % w,
                    i / w,
                    rough.data[i]
                ),
            ));
        }
        let m = self.contract.size_multiple;
        let tile = (self.max_tile_px / m).max(1) * m;
        let mut acc_flow = vec![[0f32; 2]; w * h];
        let mut acc_logit = vec![0f32; w * h];
        let mut acc_w = vec![0f32; w * h];
        for (x0, x1) in tile_ranges(w, tile, TILE_OVERLAP_PX) {
            for (y0, y1) in tile_ranges(h, tile, TILE_OVERLAP_PX) {
                let (tw, th) = (x1 - x0, y1 - y0);
                let (pw, ph) = (tw.div_ceil(m) * m, th.div_ceil(m) * m);
                let x = self.input(rough, left, right, (x0, y0), (tw, th), (pw, ph));
                let (flow, logit) = self.run(x, pw, ph)?;
                for ty in 0..th {
                    let wy = ramp(ty, th, y0 > 0, y1 < h);
                    for tx in 0..tw {
                        let wgt = wy * ramp(tx, tw, x0 > 0, x1 < w);
                        let (q, k) = ((y0 + ty) * w + x0 + tx, ty * pw + tx);
                        acc_flow[q][0] += wgt * flow[k];
                        acc_flow[q][1] += wgt * flow[pw * ph + k];
                        acc_logit[q] += wgt * logit[k];
                        acc_w[q] += wgt;
                    }
                }
            }
        }
        let mut out = FlowImage::new_invalid(w, h);
        let mut unmasked = FlowImage::new_invalid(w, h);
        for q in 0..w * h {
            let wq = acc_w[q].max(1e-12);
            acc_logit[q] /= wq;
            unmasked.data[q] = [acc_flow[q][0] / wq, acc_flow[q][1] / wq];
            if acc_logit[q] > self.valid_threshold_logit {
                out.data[q] = unmasked.data[q];
            }
        }
        Ok(Refined {
            flow: out,
            unmasked,
            valid_logit: acc_logit,
        })
    }

    /// Builds the `[1, 9, ph, pw]` input of one tile, edge-replicated into the padding.
    fn input(
        &self,
        rough: &FlowImage,
        left: &RgbImage,
        right: &RgbImage,
        (x0, y0): (usize, usize),
        (tw, th): (usize, usize),
        (pw, ph): (usize, usize),
    ) -> Vec<f32> {
        let plane = pw * ph;
        let mut x = vec![0f32; 9 * plane];
        let s = self.contract.texture_scale as f32;
        for py in 0..ph {
            let sy = y0 + py.min(th - 1);
            for px in 0..pw {
                let sx = x0 + px.min(tw - 1);
                let k = py * pw + px;
                let a = rough.data[sy * rough.width + sx];
                if a[0].is_finite() {
                    x[k] = a[0];
                    x[plane + k] = a[1];
                    x[2 * plane + k] = 1.0;
                }
                let l = left.get_pixel(sx as u32, sy as u32).0;
                let r = right.get_pixel(sx as u32, sy as u32).0;
                for c in 0..3 {
                    x[(3 + c) * plane + k] = f32::from(l[c]) * s;
                    x[(6 + c) * plane + k] = f32::from(r[c]) * s;
                }
            }
        }
        x
    }

    fn run(&mut self, x: Vec<f32>, pw: usize, ph: usize) -> Result<(Vec<f32>, Vec<f32>)> {
        let fail = |e: String| Error::Runtime {
            reason: format!("running the model: {e}"),
        };
        let tensor =
            Tensor::from_array(([1usize, 9, ph, pw], x)).map_err(|e| fail(e.to_string()))?;
        let input_name = self.contract.input.clone();
        let (flow_name, logit_name) = (
            self.contract.outputs[0].clone(),
            self.contract.outputs[1].clone(),
        );
        let path = self.path.clone();
        let outputs = self
            .session
            .run(ort::inputs![input_name.as_str() => tensor])
            .map_err(|e| fail(e.to_string()))?;
        let get = |name: &str, channels: usize| -> Result<Vec<f32>> {
            let (shape, data) = outputs[name]
                .try_extract_tensor::<f32>()
                .map_err(|e| fail(e.to_string()))?;
            let want = [1i64, channels as i64, ph as i64, pw as i64];
            if shape.iter().copied().collect::<Vec<i64>>() != want {
                return Err(Error::Model {
                    path: path.clone(),
                    reason: format!("output `{name}` has shape {shape:?}, expected {want:?}"),
                });
            }
            if data.iter().any(|v| !v.is_finite()) {
                return Err(Error::Model {
                    path: path.clone(),
                    reason: format!("output `{name}` holds NaN or infinite values"),
                });
            }
            Ok(data.to_vec())
        };
        Ok((get(&flow_name, 2)?, get(&logit_name, 1)?))
    }
}

/// Start/end of overlapping tiles covering `0..n`.
fn tile_ranges(n: usize, tile: usize, overlap: usize) -> Vec<(usize, usize)> {
    if n <= tile {
        return vec![(0, n)];
    }
    let step = tile - overlap.min(tile / 2);
    let mut out = Vec::new();
    let mut s = 0;
    loop {
        let e = (s + tile).min(n);
        out.push((e.saturating_sub(tile), e));
        if e == n {
            break;
        }
        s += step;
    }
    out
}

/// Blend weight across a tile: ramps up over the overlap on sides shared with a
/// neighbour tile, 1 elsewhere.
fn ramp(i: usize, len: usize, has_before: bool, has_after: bool) -> f32 {
    let o = TILE_OVERLAP_PX as f32;
    let mut wgt = 1.0f32;
    if has_before {
        wgt = wgt.min((i as f32 + 0.5) / o);
    }
    if has_after {
        wgt = wgt.min((len - i) as f32 / o);
    }
    wgt.clamp(1e-3, 1.0)
}
