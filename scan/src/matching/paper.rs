//! The paper's Algorithm 1: for every frame pair, find the line's sub-pixel centre
//! in every row of both images; for each left point intersect its epipolar line
//! with the right line (a polyline through the right centres); the difference is
//! the flow. Flow is accumulated on the left pixel grid by interpolating between
//! consecutive line positions in each row.

use nalgebra::Vector2;

use crate::io::FlowImage;
use crate::stripe::{detect_rows, RowCentre};

use super::{EpipolarGeometry, MatchParams, MatchResult, Method};

/// A point of the right line.
#[derive(Clone, Copy, Debug)]
struct RightPoint {
    row: usize,
    x_px: f64,
    n: Vector2<f64>,
}

/// One left line point matched in one frame.
#[derive(Clone, Copy, Debug)]
struct LinePoint {
    x_px: f64,
    flow: [f64; 2],
    conf: f32,
}

pub struct PaperMatcher {
    geo: EpipolarGeometry,
    params: MatchParams,
    left_rows: Vec<Option<RowCentre>>,
    right_rows: Vec<Option<RowCentre>>,
    right_pts: Vec<RightPoint>,
    /// The previous frame's match per left row.
    previous: Vec<Option<LinePoint>>,
    flow: FlowImage,
    confidence: Vec<f32>,
}

impl PaperMatcher {
    pub fn new(geo: EpipolarGeometry, params: MatchParams) -> PaperMatcher {
        let (w, h) = (geo.left_map.width, geo.left_map.height);
        PaperMatcher {
            left_rows: vec![None; h],
            right_rows: vec![None; h],
            right_pts: Vec::with_capacity(h),
            previous: vec![None; h],
            flow: FlowImage::new_invalid(w, h),
            confidence: vec![0.0; w * h],
            geo,
            params,
        }
    }

    /// Matches one frame pair and accumulates it into the flow.
    pub fn push(&mut self, _k: usize, left: &[u8], right: &[u8]) {
        let w = self.geo.left_map.width;
        detect_rows(left, w, &self.params.detect, &mut self.left_rows);
        detect_rows(right, w, &self.params.detect, &mut self.right_rows);
        self.right_pts.clear();
        for (row, c) in self.right_rows.iter().enumerate() {
            if let Some(c) = c {
                let x = f64::from(c.x_px);
                if let Some(n) = self.geo.right_map.at_row(x, row) {
                    self.right_pts.push(RightPoint { row, x_px: x, n });
                }
            }
        }
        for y in 0..self.left_rows.len() {
            let current = self.left_rows[y].and_then(|c| self.match_point(y, c));
            if let (Some(a), Some(b)) = (self.previous[y], current) {
                self.fill_between(y, &a, &b);
            } else if let Some(b) = current {
                self.fill_between(y, &b, &b);
            }
            self.previous[y] = current;
        }
    }

    /// Intersects the epipolar line of the left line point in row `y` with the right polyline.
    fn match_point(&self, y: usize, c: RowCentre) -> Option<LinePoint> {
        let x = f64::from(c.x_px);
        let n_left = self.geo.left_map.at_row(x, y)?;
        let l = self.geo.line(n_left);
        let pts = &self.right_pts;
        if pts.len() < 2 {
            return None;
        }
        let d = |p: &RightPoint| l.x * p.n.x + l.y * p.n.y + l.z;
        // Signed distance grows with the row (the line is near-horizontal): binary
        // search for the sign change, then check the bracket is a real segment.
        let (d0, dn) = (d(&pts[0]), d(&pts[pts.len() - 1]));
        if d0.signum() == dn.signum() {
            return None;
        }
        let (mut lo, mut hi) = (0usize, pts.len() - 1);
        while hi - lo > 1 {
            let mid = (lo + hi) / 2;
            if d(&pts[mid]).signum() == d0.signum() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (a, b) = (&pts[lo], &pts[hi]);
        if b.row - a.row > 1 {
            return None; // the epipolar line passes through a gap in the right line
        }
        let (da, db) = (d(a), d(b));
        let t = da / (da - db);
        let xr = a.x_px + (b.x_px - a.x_px) * t;
        let yr = a.row as f64 + (b.row as f64 - a.row as f64) * t;
        let conf = c.peak_dn.min(
            self.right_rows[a.row]
                .map_or(0.0, |r| r.peak_dn)
                .min(self.right_rows[b.row].map_or(0.0, |r| r.peak_dn)),
        );
        Some(LinePoint {
            x_px: x,
            flow: [xr - x, yr - y as f64],
            conf,
        })
    }

    fn fill_between(&mut self, y: usize, a: &LinePoint, b: &LinePoint) {
        let (lo, hi) = if a.x_px <= b.x_px { (a, b) } else { (b, a) };
        let span = hi.x_px - lo.x_px;
        if span > self.params.max_gap_px {
            return;
        }
        let w = self.flow.width;
        let x0 = lo.x_px.ceil().max(0.0) as usize;
        let x1 = (hi.x_px.floor() as usize).min(w - 1);
        for x in x0..=x1 {
            if (x as f64) < lo.x_px || (x as f64) > hi.x_px {
                continue;
            }
            let t = if span > 0.0 {
                (x as f64 - lo.x_px) / span
            } else {
                0.0
            };
            let f = [
                lo.flow[0] + (hi.flow[0] - lo.flow[0]) * t,
                lo.flow[1] + (hi.flow[1] - lo.flow[1]) * t,
            ];
            let i = y * w + x;
            self.flow.data[i] = [f[0] as f32, f[1] as f32];
            self.confidence[i] = lo.conf.min(hi.conf);
        }
    }

    pub fn finish(self) -> MatchResult {
        MatchResult {
            method: Method::Paper,
            flow: self.flow,
            confidence: self.confidence,
        }
    }
}
