//! Line matching: frame sequences → rough flow A (left pixel → right pixel).
//!
//! Two methods share one streaming interface ([`Matcher`]): push frame pairs one
//! at a time (bounded memory), then `finish` into a [`MatchResult`].
//! - [`Method::Paper`]: the paper's Algorithm 1 — per-frame sub-pixel line centres,
//!   epipolar intersection, interpolation between consecutive line positions.
//! - [`Method::Spacetime`]: temporal peak per pixel (Curless & Levoy 1995), then
//!   equal times matched along the epipolar line; albedo cancels per pixel.

mod epipolar;
mod paper;
mod spacetime;

pub use epipolar::{CachedUndistortMap, EpipolarGeometry, UndistortMap};
pub use paper::PaperMatcher;
pub use spacetime::SpacetimeMatcher;

use serde::{Deserialize, Serialize};

use crate::io::FlowImage;
use crate::rig::Rig;
use crate::stripe::DetectParams;
use crate::{Error, Result};

/// A matching method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    Paper,
    Spacetime,
}

impl Method {
    pub const ALL: [Method; 2] = [Method::Paper, Method::Spacetime];

    pub fn name(self) -> &'static str {
        match self {
            Method::Paper => "paper",
            Method::Spacetime => "spacetime",
        }
    }

    pub fn from_name(s: &str) -> Option<Method> {
        Method::ALL.into_iter().find(|m| m.name() == s)
    }
}

/// How the spacetime matcher locates a pixel's temporal peak.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TemporalPeak {
    /// Gaussian (log-parabola) fit through the peak frame and its two neighbours.
    Gaussian,
    /// Centre of gravity over the temporal window, background removed.
    Centroid,
}

/// Matching parameters shared by both methods.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MatchParams {
    pub detect: DetectParams,
    /// Paper method: largest gap between consecutive line centres that is
    /// interpolated across, left pixels.
    pub max_gap_px: f64,
    /// Spacetime method: half width of the temporal window, frames, 1–6.
    pub temporal_half_window: usize,
    /// Spacetime method: temporal peak estimator.
    pub temporal_peak: TemporalPeak,
    /// Spacetime method: search range along the epipolar line, right pixels each side
    /// of the neighbour's match (a full search runs where no neighbour matched).
    pub search_px: usize,
}

impl Default for MatchParams {
    fn default() -> Self {
        MatchParams {
            detect: DetectParams::default(),
            max_gap_px: 4.0,
            temporal_half_window: 2,
            temporal_peak: TemporalPeak::Gaussian,
            search_px: 8,
        }
    }
}

/// Rough flow with its confidence (peak contrast, DN; 0 where unmatched).
#[derive(Clone, Debug)]
pub struct MatchResult {
    pub method: Method,
    pub flow: FlowImage,
    pub confidence: Vec<f32>,
}

impl MatchResult {
    pub fn valid_count(&self) -> usize {
        self.flow.data.iter().filter(|f| f[0].is_finite()).count()
    }
}

/// Black (line off) and white (projector fully on) reference frames of one camera,
/// for reflectance normalisation.
#[derive(Clone, Debug)]
pub struct Reference {
    pub black: Vec<u8>,
    pub white: Vec<u8>,
}

/// Reflectance-normalises a frame: `255 (v − black) / (white − black)`, clamped to
/// 254 so that normalised values never read as saturated (255 rejects a row).
/// Pixels with less than 4 DN between black and white use 4 DN.
pub fn normalise_frame(frame: &[u8], r: &Reference, out: &mut [u8]) {
    for (((o, &v), &b), &w) in out.iter_mut().zip(frame).zip(&r.black).zip(&r.white) {
        let range = f32::from(w.saturating_sub(b)).max(4.0);
        *o = ((f32::from(v.saturating_sub(b)) / range) * 255.0).clamp(0.0, 254.0) as u8;
    }
}

/// A streaming matcher: frames in, rough flow out.
pub struct Matcher {
    inner: Inner,
    width: usize,
    height: usize,
    expected_frames: usize,
    received: usize,
    references: Option<[Reference; 2]>,
    scratch: [Vec<u8>; 2],
}

enum Inner {
    Paper(Box<PaperMatcher>),
    Spacetime(Box<SpacetimeMatcher>),
}

impl Matcher {
    /// A matcher for `frames` line positions of `rig`'s cameras.
    pub fn new(method: Method, rig: &Rig, frames: usize, params: &MatchParams) -> Result<Matcher> {
        if rig.left.width_px != rig.right.width_px || rig.left.height_px != rig.right.height_px {
            return Err(Error::invalid(
                "rig",
                "left and right cameras must have the same image size",
            ));
        }
        if frames == 0 {
            return Err(Error::invalid(
                "frame count",
                "a scan needs at least one line position",
            ));
        }
        let geo = EpipolarGeometry::new(rig);
        let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
        let inner = match method {
            Method::Paper => Inner::Paper(Box::new(PaperMatcher::new(geo, params.clone()))),
            Method::Spacetime => {
                Inner::Spacetime(Box::new(SpacetimeMatcher::new(geo, frames, params.clone())))
            }
        };
        Ok(Matcher {
            inner,
            width: w,
            height: h,
            expected_frames: frames,
            received: 0,
            references: None,
            scratch: [vec![0; w * h], vec![0; w * h]],
        })
    }

    /// Matches a whole in-memory sequence of `(left, right)` frame pairs.
    pub fn match_sequence<F: AsRef<[u8]>>(
        method: Method,
        rig: &Rig,
        frames: &[(F, F)],
        params: &MatchParams,
    ) -> Result<MatchResult> {
        let mut m = Matcher::new(method, rig, frames.len(), params)?;
        for (l, r) in frames {
            m.push(l.as_ref(), r.as_ref())?;
        }
        m.finish()
    }

    /// Enables reflectance normalisation by black/white reference frames.
    pub fn with_references(mut self, left: Reference, right: Reference) -> Result<Matcher> {
        let n = self.width * self.height;
        for (name, r) in [("left", &left), ("right", &right)] {
            if r.black.len() != n || r.white.len() != n {
                return Err(Error::invalid(
                    "reference frames",
                    format!(
                        "{name} black/white frames must be {}x{} mono8",
                        self.width, self.height
                    ),
                ));
            }
        }
        self.references = Some([left, right]);
        Ok(self)
    }

    pub fn method(&self) -> Method {
        match self.inner {
            Inner::Paper(_) => Method::Paper,
            Inner::Spacetime(_) => Method::Spacetime,
        }
    }

    /// Pushes the next frame pair (mono8, row-major). Frames arrive in line-position order.
    pub fn push(&mut self, left: &[u8], right: &[u8]) -> Result<()> {
        let n = self.width * self.height;
        for (name, f) in [("left", left), ("right", right)] {
            if f.len() != n {
                return Err(Error::invalid(
                    "frame",
                    format!(
                        "{name} frame {} has {} bytes, expected {}x{} mono8 = {n}",
                        self.received,
                        f.len(),
                        self.width,
                        self.height
                    ),
                ));
            }
        }
        if self.received >= self.expected_frames {
            return Err(Error::invalid(
                "frame",
                format!(
                    "more frames than the {} line positions",
                    self.expected_frames
                ),
            ));
        }
        let k = self.received;
        let (l, r): (&[u8], &[u8]) = match &self.references {
            Some([rl, rr]) => {
                let [sl, sr] = &mut self.scratch;
                normalise_frame(left, rl, sl);
                normalise_frame(right, rr, sr);
                (sl, sr)
            }
            None => (left, right),
        };
        match &mut self.inner {
            Inner::Paper(m) => m.push(k, l, r),
            Inner::Spacetime(m) => m.push(k, l, r),
        }
        self.received += 1;
        Ok(())
    }

    /// Number of frame pairs pushed so far.
    pub fn received(&self) -> usize {
        self.received
    }

    /// Finishes the scan. Fails if fewer frames arrived than line positions.
    pub fn finish(self) -> Result<MatchResult> {
        if self.received != self.expected_frames {
            return Err(Error::invalid(
                "frame sequence",
                format!(
                    "got {} frame pairs, expected {} (one per line position)",
                    self.received, self.expected_frames
                ),
            ));
        }
        Ok(match self.inner {
            Inner::Paper(m) => m.finish(),
            Inner::Spacetime(m) => m.finish(),
        })
    }
}
