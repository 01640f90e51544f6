//! Spacetime matching (Curless & Levoy 1995): each pixel records when the line
//! passes it (sub-frame temporal peak); left and right pixels seeing the same
//! surface point see the line at the same time, so matching equal times along the
//! epipolar line gives the flow. Albedo scales a pixel's whole temporal profile and
//! cancels from its peak time.

use nalgebra::Point2;
use rayon::prelude::*;

use crate::io::FlowImage;

use super::{EpipolarGeometry, MatchParams, MatchResult, Method, TemporalPeak};

/// Streaming temporal peak finder for one camera: keeps only the last `2r+1` frames.
struct PeakTracker {
    r: usize,
    peak: TemporalPeak,
    ring: Vec<Vec<u8>>,
    best: Vec<u8>,
    time: Vec<f32>,
    contrast: Vec<f32>,
    frames: usize,
}

impl PeakTracker {
    fn new(n: usize, r: usize, peak: TemporalPeak) -> PeakTracker {
        PeakTracker {
            r,
            peak,
            ring: vec![vec![0; n]; 2 * r + 1],
            best: vec![0; n],
            time: vec![f32::NAN; n],
            contrast: vec![0.0; n],
            frames: 0,
        }
    }

    fn push(&mut self, frame: &[u8]) {
        let k = self.frames;
        let slot = k % self.ring.len();
        self.ring[slot].copy_from_slice(frame);
        self.frames += 1;
        if k >= self.r {
            self.evaluate(k - self.r, k);
        }
    }

    fn finish(&mut self) {
        let last = self.frames.saturating_sub(1);
        for c in self.frames.saturating_sub(self.r)..self.frames {
            self.evaluate(c, last);
        }
    }

    /// Evaluates centre frame `c` with window `[c − r, min(c + r, newest)]`.
    fn evaluate(&mut self, c: usize, newest: usize) {
        let w0 = c.saturating_sub(self.r);
        let w1 = (c + self.r).min(newest);
        let len = self.ring.len();
        let centre = &self.ring[c % len];
        let window: Vec<(f32, &Vec<u8>)> = (w0..=w1)
            .map(|i| (i as f32 - c as f32, &self.ring[i % len]))
            .collect();
        for p in 0..self.best.len() {
            let v = centre[p];
            if v <= self.best[p] {
                continue;
            }
            let mut bg = v;
            let mut is_max = true;
            for (_, f) in &window {
                let u = f[p];
                bg = bg.min(u);
                is_max &= u <= v;
            }
            if !is_max {
                continue;
            }
            self.best[p] = v;
            let (mut s, mut st) = (0f32, 0f32);
            for (dt, f) in &window {
                let wgt = f32::from(f[p] - bg);
                s += wgt;
                st += wgt * dt;
            }
            self.contrast[p] = f32::from(v - bg);
            if self.peak == TemporalPeak::Gaussian {
                // Gaussian (log-parabola) fit through the peak and its neighbours.
                let at = |d: isize| -> Option<f32> {
                    let i = c as isize + d;
                    if i < w0 as isize || i > w1 as isize {
                        return None;
                    }
                    Some(f32::from(self.ring[i as usize % len][p] - bg).max(0.5))
                };
                self.time[p] = match (at(-1), at(0), at(1)) {
                    (Some(a), Some(b), Some(cc)) if v < 255 => {
                        let (la, lb, lc) = (a.ln(), b.ln(), cc.ln());
                        let den = la - 2.0 * lb + lc;
                        if den < 0.0 {
                            c as f32 + 0.5 * (la - lc) / den
                        } else {
                            f32::NAN
                        }
                    }
                    _ => f32::NAN,
                };
                continue;
            }
            // Centre of gravity over the window.
            self.time[p] = if s > 0.0 && v < 255 {
                c as f32 + st / s
            } else {
                f32::NAN
            };
        }
    }
}

pub struct SpacetimeMatcher {
    geo: EpipolarGeometry,
    params: MatchParams,
    left: PeakTracker,
    right: PeakTracker,
}

impl SpacetimeMatcher {
    pub fn new(geo: EpipolarGeometry, _frames: usize, params: MatchParams) -> SpacetimeMatcher {
        let n = geo.left_map.width * geo.left_map.height;
        let r = params.temporal_half_window.clamp(1, 6);
        SpacetimeMatcher {
            left: PeakTracker::new(n, r, params.temporal_peak),
            right: PeakTracker::new(n, r, params.temporal_peak),
            geo,
            params,
        }
    }

    pub fn push(&mut self, _k: usize, left: &[u8], right: &[u8]) {
        let (l, r) = (&mut self.left, &mut self.right);
        rayon::join(|| l.push(left), || r.push(right));
    }

    pub fn finish(mut self) -> MatchResult {
        self.left.finish();
        self.right.finish();
        let min_c = f32::from(self.params.detect.min_contrast_dn);
        let mask = |t: &mut PeakTracker| {
            for (time, c) in t.time.iter_mut().zip(&t.contrast) {
                if *c < min_c {
                    *time = f32::NAN;
                }
            }
        };
        mask(&mut self.left);
        mask(&mut self.right);
        let (w, h) = (self.geo.left_map.width, self.geo.left_map.height);
        let rows: Vec<(Vec<[f32; 2]>, Vec<f32>)> =
            (0..h).into_par_iter().map(|y| self.match_row(y)).collect();
        let mut flow = FlowImage::new_invalid(w, h);
        let mut confidence = vec![0.0; w * h];
        for (y, (f, c)) in rows.into_iter().enumerate() {
            flow.data[y * w..(y + 1) * w].copy_from_slice(&f);
            confidence[y * w..(y + 1) * w].copy_from_slice(&c);
        }
        MatchResult {
            method: Method::Spacetime,
            flow,
            confidence,
        }
    }

    /// Right time at a sub-pixel position (bilinear; `None` across discontinuities).
    fn right_time(&self, p: Point2<f64>) -> Option<f64> {
        let (w, h) = (self.geo.right_map.width, self.geo.right_map.height);
        if !(p.x >= 0.0 && p.y >= 0.0) {
            return None;
        }
        let (i, j) = (p.x.floor() as usize, p.y.floor() as usize);
        if i + 1 >= w || j + 1 >= h {
            return None;
        }
        let t = &self.right.time;
        let q = [
            t[j * w + i],
            t[j * w + i + 1],
            t[(j + 1) * w + i],
            t[(j + 1) * w + i + 1],
        ];
        let (mn, mx) = q
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(*v), b.max(*v)));
        if !(mn.is_finite() && mx.is_finite()) || mx - mn > 3.0 {
            return None;
        }
        let (fx, fy) = (p.x - i as f64, p.y - j as f64);
        let top = f64::from(q[0]) * (1.0 - fx) + f64::from(q[1]) * fx;
        let bot = f64::from(q[2]) * (1.0 - fx) + f64::from(q[3]) * fx;
        Some(top * (1.0 - fy) + bot * fy)
    }

    fn match_row(&self, y: usize) -> (Vec<[f32; 2]>, Vec<f32>) {
        let w = self.geo.left_map.width;
        let fx = self.geo.right.fx_px;
        let step = 1.0 / fx;
        let mut flow = vec![[f32::NAN; 2]; w];
        let mut conf = vec![0f32; w];
        let mut seed: Option<f64> = None;
        // Right normalised x range of the image (a little beyond, for distortion).
        let xn_min = (-0.5 - self.geo.right.cx_px) / fx * 1.2;
        let xn_max = (w as f64 - 0.5 - self.geo.right.cx_px) / fx * 1.2;
        for x in 0..w {
            let t_l = self.left.time[y * w + x];
            if !t_l.is_finite() {
                seed = None;
                continue;
            }
            let t_l = f64::from(t_l);
            let l = self.geo.line(self.geo.left_map.at(x, y));
            if l.y.abs() < 1e-12 {
                continue;
            }
            let g = |xn: f64| -> Option<(f64, Point2<f64>)> {
                let p = self.geo.right_pixel_on_line(&l, xn);
                self.right_time(p).map(|t| (t - t_l, p))
            };
            let found = match seed {
                Some(s) => walk(&g, s, step, self.params.search_px),
                None => None,
            }
            .or_else(|| scan_full(&g, xn_min, xn_max, step));
            seed = found.map(|(xn, _)| xn);
            if let Some((_, p)) = found {
                flow[x] = [(p.x - x as f64) as f32, (p.y - y as f64) as f32];
                let ir = (p.y.round() as usize) * w + (p.x.round() as usize).min(w - 1);
                conf[x] = self.left.contrast[y * w + x]
                    .min(self.right.contrast.get(ir).copied().unwrap_or(0.0));
            }
        }
        (flow, conf)
    }
}

type Probe<'a> = dyn Fn(f64) -> Option<(f64, Point2<f64>)> + 'a;

/// Interpolates the zero crossing of `g` between two samples.
fn crossing(g: &Probe<'_>, a: (f64, f64), b: (f64, f64)) -> Option<(f64, Point2<f64>)> {
    let (xa, ga) = a;
    let (xb, gb) = b;
    if ga == gb {
        return None;
    }
    let xn = xa + (xb - xa) * ga / (ga - gb);
    g(xn).map(|(_, p)| (xn, p))
}

/// Walks from `seed` along the line in the direction that reduces |g| until the sign changes.
fn walk(g: &Probe<'_>, seed: f64, step: f64, max_steps: usize) -> Option<(f64, Point2<f64>)> {
    let (g0, _) = g(seed)?;
    let dir = if g0 < 0.0 { step } else { -step };
    let mut prev = (seed, g0);
    for i in 1..=max_steps {
        let xn = seed + dir * i as f64;
        let (gi, _) = g(xn)?;
        if gi == 0.0 || gi.signum() != prev.1.signum() {
            return crossing(g, prev, (xn, gi));
        }
        prev = (xn, gi);
    }
    None
}

/// Scans the whole epipolar line for the first rising zero crossing.
fn scan_full(g: &Probe<'_>, from: f64, to: f64, step: f64) -> Option<(f64, Point2<f64>)> {
    let mut prev: Option<(f64, f64)> = None;
    let mut xn = from;
    while xn <= to {
        match g(xn) {
            Some((gi, _)) => {
                if let Some(p) = prev {
                    if p.1 < 0.0 && gi >= 0.0 {
                        return crossing(g, p, (xn, gi));
                    }
                }
                prev = Some((xn, gi));
            }
            None => prev = None,
        }
        xn += step;
    }
    None
}
