//! The physically based scan simulator.
//!
//! Geometry is ray-cast once per scan ([`CameraCache`]); each of the N line frames
//! is then synthesised from the cached projector coordinates, so frames stream one
//! pair at a time. Errors in later matching come only from physics: the finite
//! line width, projector and lens blur, albedo varying across the line, shadows,
//! and sensor noise; and, when asked for ([`Effect`]), subsurface scattering,
//! interreflection, speckle, the sensor's fixed pattern and black level, and motion
//! of the part during the sweep.

mod albedo_edges;
mod blur;
mod cache;
mod effects;
mod fixed_pattern;
mod frames;
mod ground_truth;
mod interreflection;
mod noise;
mod params;
mod speckle;

pub use albedo_edges::{albedo_edge_band, EDGE_RELATIVE_CHANGE};
pub use blur::blur_sigma_px;
pub use cache::CameraCache;
pub use effects::Effect;
pub use fixed_pattern::FixedPattern;
pub use frames::{line_profile, FrameEffects, FrameScratch};
pub use ground_truth::GroundTruth;
pub use interreflection::IndirectSample;
pub use noise::{normal_cdf, normal_quantile, SensorNoise};
pub use params::SimParams;
pub use speckle::Speckle;

use image::{GrayImage, RgbImage};

use crate::rig::Rig;
use crate::scene::{Mesh, Scene, Tracer};
use crate::Result;

/// Which camera.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Side {
    Left = 0,
    Right = 1,
}

/// A rendered scan: cached geometry of both cameras plus ground truth. Frames are
/// produced on demand by [`Scan::frame`].
pub struct Scan {
    pub rig: Rig,
    pub params: SimParams,
    pub scene: Scene,
    /// Projector column of each line position, in capture order.
    pub line_columns: Vec<f64>,
    pub cameras: [CameraCache; 2],
    pub ground_truth: GroundTruth,
    /// The object mesh in the left-camera frame, metres.
    pub mesh_left: Mesh,
    noise: SensorNoise,
    /// Each camera's sensor pattern, when simulated.
    patterns: [Option<FixedPattern>; 2],
}

impl Scan {
    /// Ray-casts the scene for both cameras and computes ground truth.
    pub fn render(rig: &Rig, scene: &Scene, params: &SimParams) -> Result<Scan> {
        params.validate()?;
        if (rig.left.width_px, rig.left.height_px) != (rig.right.width_px, rig.right.height_px) {
            return Err(crate::Error::invalid(
                "rig",
                "left and right cameras must have the same image size",
            ));
        }
        let mesh_rig = scene.mesh_object.transformed(&scene.rig_from_object());
        let tracer = Tracer::new(&mesh_rig)?;
        let n = if params.line_positions == 0 {
            (rig.projector.width_px / 2).max(1)
        } else {
            params.line_positions
        };
        let step = params.line_step_proj_px;
        let first = rig.projector.cx_px - (f64::from(n) - 1.0) / 2.0 * step;
        let line_columns: Vec<f64> = (0..n).map(|k| first + f64::from(k) * step).collect();
        params.validate_sweep(line_columns.len())?;
        // Bound of the blur over the working volume (0.4–1.2 m).
        let max_sigma = [0.4, 0.7, 1.2]
            .iter()
            .map(|d| blur_sigma_px(&rig.optics, *d, params.extra_blur_px))
            .fold(0.0, f64::max);
        let (left, right) = rayon::join(
            || CameraCache::build(rig, &rig.left, scene, &tracer, params, max_sigma),
            || CameraCache::build(rig, &rig.right, scene, &tracer, params, max_sigma),
        );
        let last = line_columns.last().copied().unwrap_or(first);
        let ground_truth =
            ground_truth::ground_truth(rig, &tracer, (first, last), params.reference_distance_m);
        let mesh_left = mesh_rig.transformed(&rig.left_from_rig());
        let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
        let patterns = [Side::Left, Side::Right].map(|s| FixedPattern::new(w, h, s, params));
        Ok(Scan {
            patterns,
            rig: rig.clone(),
            params: params.clone(),
            scene: scene.clone(),
            line_columns,
            cameras: [left, right],
            ground_truth,
            mesh_left,
            noise: SensorNoise::new(params.electrons_per_dn(), params.read_noise_e, params.noise),
        })
    }

    /// Number of line positions (frame pairs).
    pub fn num_frames(&self) -> usize {
        self.line_columns.len()
    }

    /// New scratch memory for [`Scan::frame_into`] on one side.
    pub fn scratch(&self, side: Side) -> FrameScratch {
        FrameScratch::new(&self.cameras[side as usize])
    }

    /// Renders frame `k` of one camera into `out` (mono8, row-major).
    pub fn frame_into(&self, side: Side, k: usize, scratch: &mut FrameScratch, out: &mut [u8]) {
        let cache = &self.cameras[side as usize];
        // Past the sweep, the last line position (with frame k's own noise).
        let position = k.min(self.line_columns.len() - 1);
        let column = self.line_columns[position];
        let p = &self.params;
        let effects = FrameEffects {
            subsurface_m: p.subsurface_mm * 1e-3,
            single_fraction: p.subsurface_single_fraction,
            motion_m: self.motion_m(position),
            speckle: (p.speckle_contrast > 0.0).then(|| Speckle {
                contrast: p.speckle_contrast,
                decorrelation_proj_px: p.speckle_decorrelation_proj_px,
                key: noise::row_key(p.seed ^ 0x05ec_c1e5, side as u64, 0, 0),
            }),
            pattern: self.patterns[side as usize].as_ref(),
        };
        frames::render_line_frame(
            cache,
            scratch,
            &self.noise,
            column,
            p.stripe_width_proj_px,
            (p.seed, side as u64, k as u64),
            &effects,
            out,
        );
    }

    /// The displacement of the part along the motion direction at frame `k`, metres
    /// (0 for a still part).
    pub fn motion_m(&self, k: usize) -> f64 {
        self.params.motion_m(k, self.line_columns.len())
    }

    /// Gain and offset of row `j` of `side`'s sensor pattern, if simulated.
    fn pattern_row(&self, side: Side, j: usize) -> Option<(&[f32], &[f32])> {
        let w = self.cameras[side as usize].width;
        self.patterns[side as usize].as_ref().map(|p| p.row(j, w))
    }

    /// Renders frame `k` of one camera (allocates; see [`Scan::frame_into`]).
    pub fn frame(&self, side: Side, k: usize) -> GrayImage {
        let cache = &self.cameras[side as usize];
        let mut out = vec![0u8; cache.width * cache.height];
        let mut scratch = self.scratch(side);
        self.frame_into(side, k, &mut scratch, &mut out);
        to_gray(cache, out)
    }

    /// Renders the left and right frame `k` in parallel.
    pub fn frame_pair(&self, k: usize, scratch: &mut [FrameScratch; 2], out: &mut [Vec<u8>; 2]) {
        let [sl, sr] = scratch;
        let [ol, or] = out;
        rayon::join(
            || self.frame_into(Side::Left, k, sl, ol),
            || self.frame_into(Side::Right, k, sr, or),
        );
    }

    /// Texture image S (rgb8) under uniform projector light.
    pub fn texture(&self, side: Side) -> RgbImage {
        let cache = &self.cameras[side as usize];
        let (w, h) = (cache.width, cache.height);
        let mut out = vec![0u8; w * h * 3];
        let mut row = vec![0u8; w];
        for c in 0..3 {
            for j in 0..h {
                let src = &cache.texture_dn[j * w..(j + 1) * w];
                let key =
                    noise::row_key(self.params.seed ^ 0x7e47, side as u64, c as u64, j as u64);
                self.noise.quantise_row_with(
                    src.iter().map(|p| p[c]),
                    key,
                    self.pattern_row(side, j),
                    &mut row,
                );
                for (i, v) in row.iter().enumerate() {
                    out[(j * w + i) * 3 + c] = *v;
                }
            }
        }
        RgbImage::from_raw(w as u32, h as u32, out).unwrap_or_default()
    }

    /// Reference frames for reflectance normalisation: `(black, white)` = line off,
    /// projector fully on (mono8).
    pub fn reference_frames(&self, side: Side) -> (GrayImage, GrayImage) {
        let cache = &self.cameras[side as usize];
        let n = self.num_frames() as u64;
        let render = |src: &[f32], frame: u64| {
            let w = cache.width;
            let mut out = vec![0u8; w * cache.height];
            for (j, row) in out.chunks_mut(w).enumerate() {
                let key = noise::row_key(self.params.seed, side as u64, frame, j as u64);
                self.noise.quantise_row_with(
                    src[j * w..(j + 1) * w].iter().copied(),
                    key,
                    self.pattern_row(side, j),
                    row,
                );
            }
            to_gray(cache, out)
        };
        (render(&cache.ambient_dn, n), render(&cache.white_dn, n + 1))
    }
}

fn to_gray(cache: &CameraCache, data: Vec<u8>) -> GrayImage {
    GrayImage::from_raw(cache.width as u32, cache.height as u32, data).unwrap_or_default()
}
