//! Sub-pixel corner refinement by gradient orthogonality (the principle of
//! OpenCV's `cornerSubPix`): at the true corner `q`, the image gradient at every
//! point `p` near it is either zero (inside a square) or orthogonal to `p − q`
//! (on an edge through `q`). `q` solves `Σ w g gᵀ q = Σ w g gᵀ p` over the pixels
//! `p` of a Gaussian window centred on `q`, iterated as the window follows `q`.
//! Gradients are taken on pixels, not resampled at `q + d` (resampling the gradient,
//! bilinear or bicubic, biased the unit test's X-junctions by 0.02–0.06 px), from
//! the image smoothed by σ 2 px ([`GRADIENT_SIGMA_PX`]) so that `g²` is smooth
//! enough for its unit-spaced samples to have a nearly unbiased centroid (a
//! symmetric blur does not move an X-junction's centre); what is left is up to
//! 0.02 px, varying with the corner's sub-pixel phase.
//!
//! The ChArUco-like board ([`crate::charuco`]) smooths by σ 1 px
//! ([`NARROW_GRADIENT_SIGMA_PX`]) with half-windows of 3–5 px: a marker's edges lie
//! a white gap (a fifth of a square) from the corner, and σ 2 px spreads their
//! gradient into the window (corners of a 45° view pulled by up to 1.1 px). The
//! price is a larger phase bias, up to 0.065 px on the synthetic junctions below.

use nalgebra::{Matrix2, Point2, Vector2};

use crate::fimage::FImage;

/// Smoothing of the image before its gradient is taken, pixels.
pub const GRADIENT_SIGMA_PX: f64 = 2.0;
/// The smoothing where other edges lie a few pixels from the corner (markers).
pub const NARROW_GRADIENT_SIGMA_PX: f64 = 1.0;
/// Iterations before giving up.
const MAX_ITERATIONS: usize = 40;
/// Convergence: the last step, pixels.
const EPSILON_PX: f64 = 1e-4;

/// Refines `start` with a window of half-size `half_window_px` over the gradient
/// images `(gx, gy)`; `None` if it leaves the image, moves further than the window
/// or the normal matrix is singular.
pub fn refine_corner(
    gx: &FImage,
    gy: &FImage,
    start: Point2<f64>,
    half_window_px: usize,
) -> Option<Point2<f64>> {
    let hw = half_window_px as isize;
    let sigma = 0.6 * half_window_px as f64;
    let mut q = start;
    for _ in 0..MAX_ITERATIONS {
        let mut a = Matrix2::zeros();
        let mut b = Vector2::zeros();
        let (i0, j0) = (q.x.round() as isize, q.y.round() as isize);
        let reach = hw + (1.5 * sigma).ceil() as isize;
        for j in j0 - reach..=j0 + reach {
            for i in i0 - reach..=i0 + reach {
                if i < 1 || j < 1 || i + 1 >= gx.width as isize || j + 1 >= gx.height as isize {
                    return None;
                }
                let p = Vector2::new(i as f64, j as f64);
                let d2 = (p - q.coords).norm_squared();
                let wgt = (-d2 / (2.0 * sigma * sigma)).exp();
                let g = Vector2::new(
                    f64::from(gx.at(i as usize, j as usize)),
                    f64::from(gy.at(i as usize, j as usize)),
                );
                let ggt = g * g.transpose() * wgt;
                a += ggt;
                b += ggt * p;
            }
        }
        let next = Point2::from(a.try_inverse()? * b);
        let step = (next - q).norm();
        q = next;
        if (q - start).norm() > half_window_px as f64 {
            return None;
        }
        if step < EPSILON_PX {
            return Some(q);
        }
    }
    Some(q)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blurred X-junction rendered analytically (pixel-integrated by 64×64
    /// supersampling, Gaussian blur by sampling) at a known sub-pixel position.
    fn x_junction(cx: f64, cy: f64, angle: f64) -> FImage {
        let (w, h) = (41usize, 41usize);
        let (c, s) = (angle.cos(), angle.sin());
        let mut data = vec![0f32; w * h];
        for j in 0..h {
            for i in 0..w {
                let mut acc = 0.0;
                for b in 0..64 {
                    for a in 0..64 {
                        let x = i as f64 + (a as f64 + 0.5) / 64.0 - 0.5 - cx;
                        let y = j as f64 + (b as f64 + 0.5) / 64.0 - 0.5 - cy;
                        let (u, v) = (c * x + s * y, -s * x + c * y);
                        acc += if u * v > 0.0 { 200.0 } else { 20.0 };
                    }
                }
                data[j * w + i] = (acc / 4096.0) as f32;
            }
        }
        FImage {
            width: w,
            height: h,
            data,
        }
        .gaussian(0.7)
    }

    #[test]
    fn finds_a_sub_pixel_x_junction() {
        for (cx, cy, ang) in [
            (20.3, 20.0, 0.0),
            (20.3, 19.8, 0.0),
            (20.3, 19.8, 0.2),
            (20.77, 20.41, -0.5),
            (19.5, 20.5, 0.0),
        ] {
            let img = x_junction(cx, cy, ang);
            let (gx, gy) = img.gaussian(GRADIENT_SIGMA_PX).gradient();
            let q = refine_corner(&gx, &gy, Point2::new(20.0, 20.0), 6).unwrap();
            // The 64×64 supersampling puts an axis-aligned edge up to 1/128 px off;
            // the estimator's own pull, measured on these junctions, is up to
            // 0.019 px (0.03–0.06 px without the smoothing): the bound is 0.025 px.
            assert!(
                (q.x - cx).abs() < 0.025 && (q.y - cy).abs() < 0.025,
                "{q} vs {cx} {cy}"
            );
            // The narrow smoothing with a 3 px half-window (the charuco board's
            // smallest): measured up to 0.062 px; the bound is 0.065 px.
            let (gx, gy) = img.gaussian(NARROW_GRADIENT_SIGMA_PX).gradient();
            let q = refine_corner(&gx, &gy, Point2::new(20.0, 20.0), 3).unwrap();
            assert!(
                (q.x - cx).abs() < 0.065 && (q.y - cy).abs() < 0.065,
                "narrow: {q} vs {cx} {cy}"
            );
        }
    }
}
