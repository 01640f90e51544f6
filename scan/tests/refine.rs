//! Refinement through ONNX Runtime: parity with PyTorch on a fixture, contract and
//! bad-input handling, and the classical filters.
//!
//! The fixture (tests/fixtures/refine/) is made by
//! `python -m linematch_train.fixture --out scan/tests/fixtures/refine` (training/):
//! a tiny seeded model, its input x and PyTorch's outputs. Needs the ONNX Runtime
//! library: ORT_DYLIB_PATH, or the cached venv of scripts/python-env.sh
//! (scripts/test.sh sets ORT_DYLIB_PATH).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};

use image::RgbImage;
use scan::io::FlowImage;
use scan::refine::{plane_fit, PlaneFitParams, RefineModel, MAX_VALID_THRESHOLD_LOGIT};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/refine")
}

fn read_f32(path: &Path) -> Vec<f32> {
    std::fs::read(path)
        .unwrap()
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect()
}

/// The fixture's x as the library's inputs: rough flow (NaN where channel 2 is 0)
/// and the two textures (channels × 255, exact for the fixture's 8-bit textures).
fn fixture_inputs() -> (FlowImage, RgbImage, RgbImage, usize, usize) {
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(fixture_dir().join("fixture.json")).unwrap())
            .unwrap();
    let shape: Vec<usize> = info["shape_x"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    let (h, w) = (shape[2], shape[3]);
    let x = read_f32(&fixture_dir().join("x.bin"));
    assert_eq!(x.len(), 9 * h * w);
    let plane = h * w;
    let flow = FlowImage {
        width: w,
        height: h,
        data: (0..plane)
            .map(|k| {
                if x[2 * plane + k] > 0.5 {
                    [x[k], x[plane + k]]
                } else {
                    [f32::NAN; 2]
                }
            })
            .collect(),
    };
    let tex = |c0: usize| {
        RgbImage::from_fn(w as u32, h as u32, |i, j| {
            let k = j as usize * w + i as usize;
            image::Rgb([0, 1, 2].map(|c| (x[(c0 + c) * plane + k] * 255.0).round() as u8))
        })
    };
    (flow, tex(3), tex(6), w, h)
}

#[test]
fn ort_matches_pytorch_on_the_fixture() {
    let mut model = RefineModel::load(&fixture_dir().join("tiny.onnx"), 1).unwrap();
    assert_eq!(model.contract().rough_method, "paper");
    let (flow, left, right, w, h) = fixture_inputs();
    let out = model.refine(&flow, &left, &right).unwrap();
    let want_flow = read_f32(&fixture_dir().join("flow.bin"));
    let want_logit = read_f32(&fixture_dir().join("valid_logit.bin"));
    let plane = w * h;
    let mut max_flow = 0f32;
    let mut max_logit = 0f32;
    for k in 0..plane {
        let got = out.unmasked.data[k];
        max_flow = max_flow
            .max((got[0] - want_flow[k]).abs())
            .max((got[1] - want_flow[plane + k]).abs());
        max_logit = max_logit.max((out.valid_logit[k] - want_logit[k]).abs());
        // The mask is the logit's sign.
        assert_eq!(out.flow.data[k][0].is_finite(), out.valid_logit[k] > 0.0);
    }
    eprintln!("max |ort − torch|: flow {max_flow:.3e} px, logit {max_logit:.3e}");
    // The tolerance: 1e-4 px (float32 at ~300 px flows has an ulp of 3e-5 px).
    assert!(max_flow <= 1e-4, "flow differs by {max_flow} px");
    assert!(max_logit <= 1e-4, "logit differs by {max_logit}");
}

#[test]
fn the_validity_threshold_moves_the_mask_and_nothing_else() {
    let mut model = RefineModel::load(&fixture_dir().join("tiny.onnx"), 1).unwrap();
    assert_eq!(model.valid_threshold_logit(), 0.0);
    let (flow, left, right, _, _) = fixture_inputs();
    let at_zero = model.refine(&flow, &left, &right).unwrap();
    // The median logit as threshold: it splits the fixture's pixels, so a mask
    // that ignored the threshold would differ from `logit > t` at some pixel.
    let mut sorted = at_zero.valid_logit.clone();
    sorted.sort_by(f32::total_cmp);
    let t = sorted[sorted.len() / 2].clamp(-MAX_VALID_THRESHOLD_LOGIT, MAX_VALID_THRESHOLD_LOGIT);
    let between = at_zero
        .valid_logit
        .iter()
        .filter(|&&l| (l > 0.0) != (l > t))
        .count();
    assert!(between > 0, "threshold {t} moves no pixel of the fixture");
    model.set_valid_threshold_logit(t).unwrap();
    let at_t = model.refine(&flow, &left, &right).unwrap();
    for k in 0..at_t.valid_logit.len() {
        assert_eq!(
            at_t.flow.data[k][0].is_finite(),
            at_t.valid_logit[k] > t,
            "pixel {k}"
        );
        // The model's outputs do not depend on the threshold.
        assert_eq!(at_t.valid_logit[k], at_zero.valid_logit[k]);
        assert_eq!(at_t.unmasked.data[k], at_zero.unmasked.data[k]);
    }
    for bad in [f32::NAN, f32::INFINITY, 20.5, -21.0] {
        let e = model
            .set_valid_threshold_logit(bad)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("validity threshold"), "{e}");
        assert_eq!(
            model.valid_threshold_logit(),
            t,
            "a refused threshold changed it"
        );
    }
}

#[test]
fn sizes_that_are_not_multiples_are_padded_and_cropped() {
    // Crop the fixture to 45×37 (not multiples of 16): the output has the input's
    // size, and away from the crop border (beyond the U-Net's reach, so only far
    // from the new edge) it stays close to the uncropped result. No exact value
    // is promised near the edge, so only size and finiteness are checked here; the
    // exact check of padding and tiling is tests/refine_tiling.rs (pointwise model).
    let mut model = RefineModel::load(&fixture_dir().join("tiny.onnx"), 1).unwrap();
    let (flow, left, right, w, _) = fixture_inputs();
    let (cw, ch) = (45usize, 37usize);
    let crop = FlowImage {
        width: cw,
        height: ch,
        data: (0..cw * ch)
            .map(|k| flow.data[(k / cw) * w + k % cw])
            .collect(),
    };
    let cl = image::imageops::crop_imm(&left, 0, 0, cw as u32, ch as u32).to_image();
    let cr = image::imageops::crop_imm(&right, 0, 0, cw as u32, ch as u32).to_image();
    let out = model.refine(&crop, &cl, &cr).unwrap();
    assert_eq!((out.flow.width, out.flow.height), (cw, ch));
    assert!(out
        .unmasked
        .data
        .iter()
        .all(|p| p[0].is_finite() && p[1].is_finite()));
}

#[test]
fn bad_models_are_named_errors() {
    let t = tempfile::tempdir().unwrap();
    let missing = t.path().join("missing.onnx");
    let e = RefineModel::load(&missing, 1).err().unwrap().to_string();
    assert!(e.contains("missing.onnx") && e.contains("not found"), "{e}");
    let text = t.path().join("text.onnx");
    std::fs::write(&text, b"hello, not a model").unwrap();
    let e = RefineModel::load(&text, 1).err().unwrap().to_string();
    assert!(e.contains("not an ONNX model"), "{e}");
    let bytes = std::fs::read(fixture_dir().join("tiny.onnx")).unwrap();
    let truncated = t.path().join("truncated.onnx");
    std::fs::write(&truncated, &bytes[..bytes.len() / 3]).unwrap();
    let e = RefineModel::load(&truncated, 1).err().unwrap();
    assert!(e.is_bad_input(), "{e}");
    assert!(e.to_string().contains("truncated.onnx"), "{e}");
}

#[test]
fn bad_inputs_are_named_errors() {
    let mut model = RefineModel::load(&fixture_dir().join("tiny.onnx"), 1).unwrap();
    let (flow, left, right, _, _) = fixture_inputs();
    let small = RgbImage::new(10, 10);
    let e = model
        .refine(&flow, &small, &right)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("left texture") && e.contains("disagrees"), "{e}");
    let mut inf = flow.clone();
    inf.data[7] = [f32::INFINITY, 0.0];
    let e = model.refine(&inf, &left, &right).err().unwrap().to_string();
    assert!(e.contains("finite"), "{e}");
}

#[test]
fn plane_fit_fills_holes_only_where_supported() {
    // A 5×5 valid patch (a plane) in a large hole. Separable Gaussian weights
    // (sigma 1.5 px, radius 5): g(0..5) = 1, 0.80, 0.41, 0.135, 0.029, 0.004, whole
    // window (Σg)² ≈ 14.1. The pixel right of the patch's middle row sees
    // (0.80+0.41+0.135+0.029+0.004) × (1+2·0.80+2·0.41) = 4.7 → support 0.33 > 0.3
    // (fill_min_support): filled, on the plane. Five pixels further right the
    // nearest valid pixel is 5 px away: support < 0.001, left NaN (no invented flow).
    let (w, h) = (30usize, 30usize);
    let plane = |x: usize, y: usize| [100.0 + 0.5 * x as f32 - 0.25 * y as f32, 1.0];
    let mut f = FlowImage::new_invalid(w, h);
    for y in 12..17 {
        for x in 12..17 {
            f.data[y * w + x] = plane(x, y);
        }
    }
    let params = PlaneFitParams {
        sigma_px: 1.5,
        range_sigma_px: 1e6,
        texture_weight: 0.0,
        fill_min_support: 0.3,
    };
    let out = plane_fit(&f, None, &params);
    let next = out.data[14 * w + 17];
    assert!((next[0] - plane(17, 14)[0]).abs() < 1e-3, "{next:?}");
    assert!(out.data[14 * w + 22][0].is_nan());
}
