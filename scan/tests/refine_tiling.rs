//! Padding and tiling of `RefineModel::refine`, checked exactly with a pointwise
//! model (tests/fixtures/refine/pointwise.onnx, made by
//! `python -m linematch_train.pointwise_fixture`): each output pixel depends on
//! its own input pixel only, so however the library pads and cuts tiles, every
//! output value must be the model's closed form at that pixel:
//!
//! `u = A_u + 0.25 · S_l_r`, `v = A_v − 0.5 · S_r_g` (S = 8-bit value / 255),
//! valid exactly where the rough flow is.
//!
//! A shifted crop, a wrong pixel in the edge replication, a tile placed one pixel
//! off or blend weights that do not sum to one all break the equality.
//! Allowance: the blend divides a weighted sum of identical values by the sum of
//! the weights (f32): a few ulp, 1e-5 px on flows below 50 px.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use image::RgbImage;
use scan::io::FlowImage;
use scan::refine::RefineModel;

fn model() -> RefineModel {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/refine/pointwise.onnx");
    RefineModel::load(&path, 1).unwrap()
}

/// A deterministic rough flow (about a third invalid) and two textures.
fn inputs(w: usize, h: usize) -> (FlowImage, RgbImage, RgbImage) {
    let hash = |x: usize, y: usize, k: usize| {
        ((x * 73_856_093) ^ (y * 19_349_663) ^ (k * 83_492_791)) % 1000
    };
    let flow = FlowImage {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|q| {
                let (x, y) = (q % w, q / w);
                if hash(x, y, 0) < 330 {
                    [f32::NAN; 2]
                } else {
                    [
                        30.0 + hash(x, y, 1) as f32 * 0.01,
                        -2.0 + hash(x, y, 2) as f32 * 0.004,
                    ]
                }
            })
            .collect(),
    };
    let tex = |k: usize| {
        RgbImage::from_fn(w as u32, h as u32, |x, y| {
            let v = |c: usize| (hash(x as usize, y as usize, k + c) % 256) as u8;
            image::Rgb([v(0), v(1), v(2)])
        })
    };
    (flow, tex(3), tex(6))
}

/// Checks `out` against the closed form on every pixel.
fn check_closed_form(
    out: &scan::refine::Refined,
    flow: &FlowImage,
    left: &RgbImage,
    right: &RgbImage,
) {
    let w = flow.width;
    assert_eq!((out.flow.width, out.flow.height), (flow.width, flow.height));
    for (q, a) in flow.data.iter().enumerate() {
        let (x, y) = ((q % w) as u32, (q / w) as u32);
        let (au, av) = if a[0].is_finite() {
            (a[0], a[1])
        } else {
            (0.0, 0.0)
        };
        let want_u = au + 0.25 * f32::from(left.get_pixel(x, y)[0]) / 255.0;
        let want_v = av - 0.5 * f32::from(right.get_pixel(x, y)[1]) / 255.0;
        let got = out.unmasked.data[q];
        assert!(
            (got[0] - want_u).abs() < 1e-5 && (got[1] - want_v).abs() < 1e-5,
            "pixel ({x}, {y}): {got:?}, closed form [{want_u}, {want_v}]"
        );
        let valid = out.flow.data[q][0].is_finite();
        assert_eq!(valid, a[0].is_finite(), "validity of pixel ({x}, {y})");
    }
}

#[test]
fn a_size_that_is_no_multiple_is_padded_and_cropped_without_a_shift() {
    // 45 × 37: padded to 48 × 48 (size_multiple 16).
    let (flow, left, right) = inputs(45, 37);
    let out = model().refine(&flow, &left, &right).unwrap();
    check_closed_form(&out, &flow, &left, &right);
}

#[test]
fn blended_tiles_equal_the_untiled_output() {
    // 300 × 211 in tiles of at most 128 px (3 × 2 tiles with overlaps), each padded.
    let (flow, left, right) = inputs(300, 211);
    let mut tiled = model();
    tiled.set_max_tile_px(128);
    let a = tiled.refine(&flow, &left, &right).unwrap();
    check_closed_form(&a, &flow, &left, &right);
    let b = model().refine(&flow, &left, &right).unwrap();
    check_closed_form(&b, &flow, &left, &right);
}
