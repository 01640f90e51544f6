//! Pictures for people: colour-coded flow and heat maps (PNG-ready RGB images).

use image::RgbImage;

use crate::io::FlowImage;

/// A perceptually ordered colour map (blue → cyan → green → yellow → red) at `t ∈ [0, 1]`.
pub fn heat(t: f64) -> [u8; 3] {
    let t = t.clamp(0.0, 1.0);
    let stops: [[f64; 3]; 5] = [
        [0.0, 0.0, 0.6],
        [0.0, 0.7, 1.0],
        [0.1, 0.8, 0.2],
        [1.0, 0.9, 0.0],
        [0.85, 0.0, 0.0],
    ];
    let x = t * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f64;
    let c = |k: usize| ((stops[i][k] * (1.0 - f) + stops[i + 1][k] * f) * 255.0).round() as u8;
    [c(0), c(1), c(2)]
}

/// Heat map of a per-pixel value (NaN drawn black), scaled so `max` is red.
pub fn heat_map(width: usize, height: usize, values: &[f64], max: f64) -> RgbImage {
    RgbImage::from_fn(width as u32, height as u32, |x, y| {
        let v = values[y as usize * width + x as usize];
        image::Rgb(if v.is_finite() {
            heat(v / max)
        } else {
            [0, 0, 0]
        })
    })
}

/// Colour-coded flow: the horizontal component (disparity-like) as a heat map
/// between its 1st and 99th percentile, the vertical component modulating
/// brightness slightly. NaN is black.
pub fn flow_picture(flow: &FlowImage) -> RgbImage {
    let mut xs: Vec<f64> = flow
        .data
        .iter()
        .filter(|f| f[0].is_finite())
        .map(|f| f64::from(f[0]))
        .collect();
    if xs.is_empty() {
        return RgbImage::new(flow.width as u32, flow.height as u32);
    }
    xs.sort_unstable_by(f64::total_cmp);
    let lo = xs[xs.len() / 100];
    let hi = xs[xs.len() * 99 / 100].max(lo + 1e-6);
    RgbImage::from_fn(flow.width as u32, flow.height as u32, |x, y| {
        let f = flow.get(x as usize, y as usize);
        if !f[0].is_finite() {
            return image::Rgb([0, 0, 0]);
        }
        image::Rgb(heat((f64::from(f[0]) - lo) / (hi - lo)))
    })
}

/// Per-pixel end-point error (NaN where either flow is invalid).
pub fn epe_per_pixel(estimate: &FlowImage, truth: &FlowImage) -> Vec<f64> {
    estimate
        .data
        .iter()
        .zip(&truth.data)
        .map(|(e, t)| {
            let d = (f64::from(e[0]) - f64::from(t[0])).hypot(f64::from(e[1]) - f64::from(t[1]));
            if d.is_finite() {
                d
            } else {
                f64::NAN
            }
        })
        .collect()
}
