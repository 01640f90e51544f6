//! A picture of the colour-mapped deviation for the report: the reference
//! (light grey) and the scan mesh (deviation colours, as `deviation.ply`)
//! rendered orthographically along the scanner's viewing axis, z-buffered and
//! Lambert-shaded, with a ring around each defect.

use image::{Rgb, RgbImage};
use nalgebra::{Point3, Vector3};
use scan::scene::Mesh;

use crate::defects::Defect;
use crate::output::deviation_colour;

/// Longest side of the picture, pixels.
pub const MAX_SIDE_PX: u32 = 720;

/// Scan triangles win against the reference this much behind it (metres): the
/// scan lies on the reference surface up to its deviation (a dent is behind
/// it), while the part's hidden faces are tens of millimetres farther back.
pub const SCAN_DEPTH_BIAS_M: f64 = 0.003;

/// The rendered picture and where each defect's ring is, in pixels.
pub struct DeviationMap {
    pub image: RgbImage,
    /// Centre (x, y) and radius of each defect's ring, pixels.
    pub rings_px: Vec<([f64; 2], f64)>,
}

struct View {
    right: Vector3<f64>,
    down: Vector3<f64>,
    forward: Vector3<f64>,
    u0: f64,
    v0: f64,
    px_per_m: f64,
}

impl View {
    fn project(&self, p: &Point3<f64>) -> (f64, f64, f64) {
        let c = p.coords;
        (
            (c.dot(&self.right) - self.u0) * self.px_per_m,
            (c.dot(&self.down) - self.v0) * self.px_per_m,
            c.dot(&self.forward),
        )
    }
}

struct Canvas {
    img: RgbImage,
    depth: Vec<f64>,
}

impl Canvas {
    /// Fills a triangle with per-vertex colours, z-tested.
    fn triangle(&mut self, v: [(f64, f64, f64); 3], col: [[f64; 3]; 3], bias: f64) {
        let (w, h) = (self.img.width() as i64, self.img.height() as i64);
        let area = (v[1].0 - v[0].0) * (v[2].1 - v[0].1) - (v[2].0 - v[0].0) * (v[1].1 - v[0].1);
        if area.abs() < 1e-12 || v.iter().any(|p| !(p.0.is_finite() && p.1.is_finite())) {
            return;
        }
        let x0 = (v.iter().map(|p| p.0).fold(f64::INFINITY, f64::min).floor() as i64).max(0);
        let x1 = (v
            .iter()
            .map(|p| p.0)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as i64)
            .min(w - 1);
        let y0 = (v.iter().map(|p| p.1).fold(f64::INFINITY, f64::min).floor() as i64).max(0);
        let y1 = (v
            .iter()
            .map(|p| p.1)
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil() as i64)
            .min(h - 1);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let e = |a: usize, b: usize| {
                    (v[b].0 - v[a].0) * (py - v[a].1) - (px - v[a].0) * (v[b].1 - v[a].1)
                };
                let b0 = e(1, 2) / area;
                let b1 = e(2, 0) / area;
                let b2 = 1.0 - b0 - b1;
                if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                    continue;
                }
                let z = b0 * v[0].2 + b1 * v[1].2 + b2 * v[2].2 - bias;
                let k = (y * w + x) as usize;
                if z >= self.depth[k] {
                    continue;
                }
                self.depth[k] = z;
                let c: [u8; 3] = std::array::from_fn(|i| {
                    (b0 * col[0][i] + b1 * col[1][i] + b2 * col[2][i]).clamp(0.0, 255.0) as u8
                });
                self.img.put_pixel(x as u32, y as u32, Rgb(c));
            }
        }
    }

    fn ring(&mut self, c: [f64; 2], r: f64) {
        let steps = (8.0 * r).max(64.0) as usize;
        for k in 0..steps {
            let a = k as f64 / steps as f64 * std::f64::consts::TAU;
            for dr in [-1.0, 0.0, 1.0] {
                let (x, y) = (c[0] + (r + dr) * a.cos(), c[1] + (r + dr) * a.sin());
                if x >= 0.0
                    && y >= 0.0
                    && x < self.img.width() as f64
                    && y < self.img.height() as f64
                {
                    self.img.put_pixel(x as u32, y as u32, Rgb([0, 0, 0]));
                }
            }
        }
    }
}

fn shade(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, forward: &Vector3<f64>) -> f64 {
    let n = (b - a).cross(&(c - a));
    let norm = n.norm();
    if norm <= 0.0 {
        return 0.6;
    }
    0.35 + 0.65 * (n.dot(forward) / norm).abs()
}

/// Renders the deviation map. `points_reference_m` and `deviation_mm` are the
/// scan's vertices in the reference frame (NaN: not measured), `scan` gives the
/// triangles, `view_forward` the scanner's viewing axis and `view_down` the
/// image's down direction, both in the reference frame. `None` when nothing
/// finite is there to draw.
#[allow(clippy::too_many_arguments)]
pub fn render(
    reference: &Mesh,
    scan: &Mesh,
    points_reference_m: &[Point3<f64>],
    deviation_mm: &[f64],
    half_band_mm: f64,
    defects: &[Defect],
    view_forward: Vector3<f64>,
    view_down: Vector3<f64>,
) -> Option<DeviationMap> {
    let forward = view_forward.try_normalize(1e-12)?;
    let down = (view_down - forward * view_down.dot(&forward)).try_normalize(1e-12)?;
    let right = down.cross(&forward);
    let finite = |p: &&Point3<f64>| p.coords.iter().all(|c| c.is_finite());
    let all: Vec<&Point3<f64>> = reference
        .vertices_m
        .iter()
        .chain(points_reference_m.iter())
        .filter(finite)
        .collect();
    if all.is_empty() {
        return None;
    }
    let (mut u_lo, mut u_hi, mut v_lo, mut v_hi) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in &all {
        let (u, v) = (p.coords.dot(&right), p.coords.dot(&down));
        (u_lo, u_hi, v_lo, v_hi) = (u_lo.min(u), u_hi.max(u), v_lo.min(v), v_hi.max(v));
    }
    let pad = 0.04 * (u_hi - u_lo).max(v_hi - v_lo).max(1e-6);
    let (u0, v0) = (u_lo - pad, v_lo - pad);
    let (du, dv) = (u_hi - u_lo + 2.0 * pad, v_hi - v_lo + 2.0 * pad);
    let px_per_m = MAX_SIDE_PX as f64 / du.max(dv);
    let (w, h) = (
        ((du * px_per_m).ceil() as u32).clamp(16, MAX_SIDE_PX),
        ((dv * px_per_m).ceil() as u32).clamp(16, MAX_SIDE_PX),
    );
    let view = View {
        right,
        down,
        forward,
        u0,
        v0,
        px_per_m,
    };
    let mut cv = Canvas {
        img: RgbImage::from_pixel(w, h, Rgb([255, 255, 255])),
        depth: vec![f64::INFINITY; (w * h) as usize],
    };
    for t in &reference.triangles {
        let p = t.map(|i| reference.vertices_m[i as usize]);
        let s = 215.0 * shade(&p[0], &p[1], &p[2], &forward);
        cv.triangle(p.map(|q| view.project(&q)), [[s; 3]; 3], 0.0);
    }
    for t in &scan.triangles {
        let idx = t.map(|i| i as usize);
        if idx.iter().any(|&i| i >= points_reference_m.len()) {
            continue;
        }
        let p = idx.map(|i| points_reference_m[i]);
        if p.iter().any(|q| !q.coords.iter().all(|c| c.is_finite())) {
            continue;
        }
        let s = shade(&p[0], &p[1], &p[2], &forward);
        let col = idx.map(|i| {
            let c = deviation_colour(
                deviation_mm.get(i).copied().unwrap_or(f64::NAN),
                half_band_mm,
            );
            c.map(|x| x as f64 * s)
        });
        cv.triangle(p.map(|q| view.project(&q)), col, SCAN_DEPTH_BIAS_M);
    }
    let mut rings_px = Vec::new();
    for d in defects {
        let c = Point3::from(d.centre_reference_m);
        let (x, y, _) = view.project(&c);
        let r = ((d.area_mm2 * 1e-6 / std::f64::consts::PI).sqrt() * px_per_m).max(8.0) + 4.0;
        cv.ring([x, y], r);
        rings_px.push(([x, y], r));
    }
    Some(DeviationMap {
        image: cv.img,
        rings_px,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synthetic::box_mesh;

    #[test]
    fn the_scan_is_coloured_over_the_grey_reference() {
        // A 60 × 40 × 20 mm box seen from +z (forward −z); the "scan" is its
        // own mesh 0.5 mm above nominal everywhere: red at a ±0.1 mm band.
        let reference = box_mesh([0.06, 0.04, 0.02]);
        let dev = vec![0.5; reference.vertices_m.len()];
        let m = render(
            &reference,
            &reference,
            &reference.vertices_m,
            &dev,
            0.1,
            &[],
            Vector3::new(0.0, 0.0, -1.0),
            Vector3::new(0.0, -1.0, 0.0),
        )
        .unwrap_or_else(|| panic!("something to draw"));
        let (w, h) = m.image.dimensions();
        assert_eq!(w, MAX_SIDE_PX);
        // Aspect of the box padded by 4 % of its 60 mm side on each side:
        // (40 + 4.8) / (60 + 4.8) of the width.
        assert!((h as f64 - 720.0 * 44.8 / 64.8).abs() <= 1.0, "{h}");
        assert_eq!(*m.image.get_pixel(w / 2, h / 2), Rgb([255, 0, 0]));
        assert_eq!(*m.image.get_pixel(2, 2), Rgb([255, 255, 255]));
    }
}
