//! Renders the board as one camera sees it, with the scan renderer's physics:
//! supersampled geometry (the board's reflectance per supersample), irradiance
//! from the projector switched fully on (uniform white light, `cos θ · (r₀/r)²`
//! fall-off, per pixel: it changes over tens of pixels) plus ambient light, the lens' point
//! spread (diffraction + defocus at each pixel's depth, `scan::sim::blur_sigma_px`)
//! integrated over the pixel area, then shot and read noise and 8-bit quantisation
//! (`scan::sim::SensorNoise`). Nothing is added to make the result look better or
//! worse: detection errors come from blur, noise and quantisation only.

use image::GrayImage;
use nalgebra::{Isometry3, Point3, Vector3};

use rayon::prelude::*;
use scan::rig::{Camera, Rig};
use scan::sim::{blur_sigma_px, normal_cdf, SensorNoise, SimParams};

use crate::board::Board;
use crate::poses::mix64;
use crate::rays::RayTable;

/// Blur levels are tabulated in steps of this many pixels (as in the scan renderer).
const SIGMA_STEP_PX: f64 = 0.02;

/// One camera's view of the board at `rig_from_board`, mono8.
///
/// `key` selects the noise stream (seed, view and camera mixed by the caller).
pub fn render_board(
    rig: &Rig,
    camera: &Camera,
    rays: &RayTable,
    board: &Board,
    rig_from_board: &Isometry3<f64>,
    params: &SimParams,
    key: u64,
) -> GrayImage {
    let (w, h, ss) = (rays.width_px, rays.height_px, rays.supersample);
    let sw = w * ss;
    let camera_from_board = camera.rig_from_camera.inverse() * rig_from_board;
    let board_from_camera = camera_from_board.inverse();
    let normal_c = camera_from_board.rotation * Vector3::z();
    let origin_c = camera_from_board.translation.vector;
    let plane_d = normal_c.dot(&origin_c);
    // The printed face looks along −z of the board.
    let face_rig = rig_from_board.rotation * -Vector3::z();
    let projector = &rig.projector;
    let peak = params.line_peak_dn;
    let ambient = params.ambient_fraction * peak;
    let hit = |n: &[f32; 2]| -> Option<Point3<f64>> {
        if !n[0].is_finite() {
            return None;
        }
        let d = Vector3::new(f64::from(n[0]), f64::from(n[1]), 1.0);
        let den = normal_c.dot(&d);
        let s = plane_d / den;
        (den.abs() > 1e-12 && s > 0.0).then(|| Point3::from(d * s))
    };
    // Reflectance of every supersample (what varies within a pixel).
    let albedo: Vec<f32> = rays
        .normalised
        .par_iter()
        .map(|n| match hit(n) {
            Some(p_c) => {
                let p_b = board_from_camera.transform_point(&p_c);
                board.albedo(p_b.x, p_b.y) as f32
            }
            None => 0.0,
        })
        .collect();
    // Irradiance (DN on a white surface) and blur of every pixel, from the mean ray
    // of its samples: both change over tens of pixels.
    let per_pixel: Vec<(f32, f64)> = (0..w * h)
        .into_par_iter()
        .map(|p| {
            let (i, j) = (p % w, p / w);
            let mut m = [0f32; 2];
            let mut k = 0.0;
            for b in 0..ss {
                for a in 0..ss {
                    let n = rays.normalised[(j * ss + b) * sw + i * ss + a];
                    if n[0].is_finite() {
                        m[0] += n[0];
                        m[1] += n[1];
                        k += 1.0;
                    }
                }
            }
            let centre = (k > 0.0)
                .then(|| [m[0] / k, m[1] / k])
                .and_then(|n| hit(&n));
            let Some(p_c) = centre else {
                return (
                    0.0,
                    blur_sigma_px(
                        &rig.optics,
                        rig.optics.focus_distance_m,
                        params.extra_blur_px,
                    ),
                );
            };
            let p_rig = camera.rig_from_camera.transform_point(&p_c);
            let mut irradiance = ambient;
            if let Some(px) = projector.project_rig(&p_rig) {
                let to_light = projector.centre_rig() - p_rig;
                let r = to_light.norm();
                let cos = face_rig.dot(&(to_light / r));
                if projector.contains(px) && cos > 0.0 {
                    irradiance += peak * cos * (params.reference_distance_m / r).powi(2);
                }
            }
            (
                irradiance as f32,
                blur_sigma_px(&rig.optics, p_c.z, params.extra_blur_px),
            )
        })
        .collect();
    let sigma_px: Vec<f64> = per_pixel.iter().map(|p| p.1).collect();
    let max_sigma = sigma_px.iter().copied().fold(0.0, f64::max);
    let radius = ((3.0 * max_sigma + 0.5).ceil() as usize).clamp(1, 8);
    let taps = (2 * radius + 1) * ss;
    let levels = (max_sigma / SIGMA_STEP_PX).ceil() as usize + 1;
    // weights[level][tap]: the Gaussian of that level integrated over the receiving
    // pixel, for a sample `tap` supersamples from the start of the window.
    let weights: Vec<Vec<f32>> = (0..levels)
        .map(|l| {
            let sigma = (l as f64 * SIGMA_STEP_PX).max(1e-3);
            (0..taps)
                .map(|t| {
                    let d = radius as f64 - (t as f64 + 0.5) / ss as f64 + 0.5;
                    let v = normal_cdf((d + 0.5) / sigma) - normal_cdf((d - 0.5) / sigma);
                    (v / ss as f64) as f32
                })
                .collect()
        })
        .collect();
    let level_of = |i: usize, j: usize| {
        ((sigma_px[j * w + i] / SIGMA_STEP_PX).round() as usize).min(levels - 1)
    };
    // Horizontal pass per super-row, with the blur of the pixel row it lies in
    // (the blur changes over tens of pixels, the kernel spans a few).
    let sh = h * ss;
    let mut horizontal = vec![0f32; sh * w];
    horizontal
        .par_chunks_mut(w)
        .enumerate()
        .for_each(|(sy, out_row)| {
            let base = sy * sw;
            for (i, o) in out_row.iter_mut().enumerate() {
                let wt = &weights[level_of(i, sy / ss)];
                let x0 = (i as isize - radius as isize) * ss as isize;
                let mut acc = 0f32;
                for (ta, wx) in wt.iter().enumerate() {
                    let sx = x0 + ta as isize;
                    if sx >= 0 && sx < sw as isize {
                        acc += wx
                            * albedo[base + sx as usize]
                            * per_pixel[(sy / ss) * w + sx as usize / ss].0;
                    }
                }
                *o = acc;
            }
        });
    let noise = SensorNoise::new(params.electrons_per_dn(), params.read_noise_e, params.noise);
    let mut out = vec![0u8; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(j, row_out)| {
        let row: Vec<f32> = (0..w)
            .map(|i| {
                let wt = &weights[level_of(i, j)];
                let y0 = (j as isize - radius as isize) * ss as isize;
                let mut acc = 0f32;
                for (tb, wy) in wt.iter().enumerate() {
                    let sy = y0 + tb as isize;
                    if sy >= 0 && sy < sh as isize {
                        acc += wy * horizontal[sy as usize * w + i];
                    }
                }
                acc
            })
            .collect();
        noise.quantise_row(row.into_iter(), mix64(key ^ mix64(j as u64)), row_out);
    });
    GrayImage::from_raw(w as u32, h as u32, out).unwrap_or_default()
}
