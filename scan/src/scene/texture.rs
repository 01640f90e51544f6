//! Surface reflectance: albedo from procedural functions or a UV image, and an
//! optional glossy (Blinn–Phong) lobe.
//!
//! Procedural textures are evaluated in the object frame (metres) so they stick to
//! the object whatever its pose. They carry the severe brightness changes the paper
//! blames for ridge errors: printed strokes, checkers, paint patches, noise.

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

/// A procedural albedo pattern.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Pattern {
    /// Uniform albedo (no texture).
    Uniform,
    /// Text-like dark strokes on a light background (≈1 mm strokes in 8 mm cells).
    Strokes,
    /// 3D checkerboard of 10 mm cells.
    Checkers,
    /// Paint patches: Voronoi cells of ~25 mm with random colours and sharp borders.
    Patches,
    /// Smooth dark/bright value noise at ~4 mm scale.
    Noise,
    /// Black circular targets (5 mm radius, 25 mm pitch) on white, as on a test field.
    Targets,
    /// One sharp vertical edge at object x = 0: bright for x < 0, dark for x ≥ 0.
    Edge,
    /// Strokes over paint patches: the hardest case.
    Mixed,
}

impl Pattern {
    pub const ALL: [Pattern; 8] = [
        Pattern::Uniform,
        Pattern::Strokes,
        Pattern::Checkers,
        Pattern::Patches,
        Pattern::Noise,
        Pattern::Targets,
        Pattern::Edge,
        Pattern::Mixed,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Pattern::Uniform => "uniform",
            Pattern::Strokes => "strokes",
            Pattern::Checkers => "checkers",
            Pattern::Patches => "patches",
            Pattern::Noise => "noise",
            Pattern::Targets => "targets",
            Pattern::Edge => "edge",
            Pattern::Mixed => "mixed",
        }
    }

    pub fn from_name(s: &str) -> Option<Pattern> {
        Pattern::ALL.into_iter().find(|p| p.name() == s)
    }
}

/// An RGB image texture addressed by the mesh UVs (linear reflectance in [0, 1]).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTexture {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<[f32; 3]>,
}

/// Where the albedo comes from.
#[derive(Clone, Debug, PartialEq)]
pub enum Albedo {
    Procedural(Pattern),
    Image(ImageTexture),
}

/// Reflectance of an object's surface.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    pub albedo: Albedo,
    /// Seed of the procedural pattern's random layout.
    pub seed: u64,
    /// Albedo of the light parts, 0–1.
    pub bright: f64,
    /// Albedo of the dark parts (ink), 0–1.
    pub dark: f64,
    /// Weight of the glossy lobe (0 = matte Lambertian).
    pub specular: f64,
    /// Blinn–Phong exponent of the glossy lobe.
    pub shininess: f64,
}

impl Material {
    pub fn matte(pattern: Pattern, seed: u64) -> Material {
        Material {
            albedo: Albedo::Procedural(pattern),
            seed,
            bright: 0.85,
            dark: 0.08,
            specular: 0.0,
            shininess: 40.0,
        }
    }

    /// Linear RGB albedo at an object-frame point (with its UV where the mesh has one).
    pub fn albedo_rgb(&self, p: &Point3<f64>, uv: Option<[f64; 2]>) -> [f64; 3] {
        match &self.albedo {
            Albedo::Image(img) => match uv {
                Some(uv) => sample_image(img, uv),
                None => [self.bright; 3],
            },
            Albedo::Procedural(pat) => self.procedural(*pat, p),
        }
    }

    fn mix(&self, t_bright: f64) -> [f64; 3] {
        let v = self.dark + (self.bright - self.dark) * t_bright.clamp(0.0, 1.0);
        [v; 3]
    }

    fn procedural(&self, pat: Pattern, p: &Point3<f64>) -> [f64; 3] {
        let s = self.seed;
        match pat {
            Pattern::Uniform => [self.bright; 3],
            Pattern::Edge => self.mix(if p.x < 0.0 { 1.0 } else { 0.0 }),
            Pattern::Checkers => {
                let c = 0.010;
                let k =
                    (p.x / c).floor() as i64 + (p.y / c).floor() as i64 + (p.z / c).floor() as i64;
                self.mix(if k.rem_euclid(2) == 0 { 1.0 } else { 0.0 })
            }
            Pattern::Targets => {
                let pitch = 0.025;
                let (fx, fy) = ((p.x / pitch).round() * pitch, (p.y / pitch).round() * pitch);
                let r = ((p.x - fx).powi(2) + (p.y - fy).powi(2)).sqrt();
                self.mix(if r < 0.005 { 0.0 } else { 1.0 })
            }
            Pattern::Noise => self.mix(smoothstep(0.3, 0.7, value_noise(p / 0.004, s))),
            Pattern::Strokes => self.mix(if in_stroke(p, s) { 0.0 } else { 1.0 }),
            Pattern::Patches => patch_colour(p, s, self.dark, self.bright),
            Pattern::Mixed => {
                if in_stroke(p, s ^ 0x5eed) {
                    [self.dark; 3]
                } else {
                    patch_colour(p, s, self.dark, self.bright)
                }
            }
        }
    }

    /// Gloss factor (added to the Lambertian 1) for light arriving along `to_light`
    /// and leaving along `to_viewer`, both unit, with unit `normal`.
    pub fn gloss(
        &self,
        normal: &Vector3<f64>,
        to_light: &Vector3<f64>,
        to_viewer: &Vector3<f64>,
    ) -> f64 {
        if self.specular <= 0.0 {
            return 0.0;
        }
        let h = (to_light + to_viewer).normalize();
        self.specular * normal.dot(&h).max(0.0).powf(self.shininess)
    }
}

/// Rec. 709 luminance of a linear RGB triple.
pub fn luminance(rgb: [f64; 3]) -> f64 {
    0.2126 * rgb[0] + 0.7152 * rgb[1] + 0.0722 * rgb[2]
}

fn sample_image(img: &ImageTexture, uv: [f64; 2]) -> [f64; 3] {
    let x = (uv[0].rem_euclid(1.0) * img.width as f64).floor() as u32;
    let y = ((1.0 - uv[1].rem_euclid(1.0)) * img.height as f64).floor() as u32;
    let i = (y.min(img.height - 1) * img.width + x.min(img.width - 1)) as usize;
    img.rgb.get(i).map_or([0.5; 3], |c| c.map(f64::from))
}

/// A 64-bit mix (SplitMix64 finaliser).
pub(crate) fn hash64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn hash3(i: i64, j: i64, k: i64, seed: u64) -> u64 {
    hash64(
        seed ^ hash64((i as u64).wrapping_mul(0x1f1f_1f1f) ^ hash64((j as u64) ^ hash64(k as u64))),
    )
}

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

fn smoothstep(a: f64, b: f64, x: f64) -> f64 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

fn value_noise(p: Point3<f64>, seed: u64) -> f64 {
    let (i, j, k) = (p.x.floor(), p.y.floor(), p.z.floor());
    let (fx, fy, fz) = (p.x - i, p.y - j, p.z - k);
    let (ux, uy, uz) = (
        smoothstep(0.0, 1.0, fx),
        smoothstep(0.0, 1.0, fy),
        smoothstep(0.0, 1.0, fz),
    );
    let mut acc = 0.0;
    for dk in 0..2 {
        for dj in 0..2 {
            for di in 0..2 {
                let w = (if di == 1 { ux } else { 1.0 - ux })
                    * (if dj == 1 { uy } else { 1.0 - uy })
                    * (if dk == 1 { uz } else { 1.0 - uz });
                acc += w * unit(hash3(i as i64 + di, j as i64 + dj, k as i64 + dk, seed));
            }
        }
    }
    acc
}

/// Text-like strokes: each 8 mm cell (in object x–y) holds a random glyph of 2–4
/// segments, 0.9 mm wide, with 1.5 mm margins.
fn in_stroke(p: &Point3<f64>, seed: u64) -> bool {
    let cell = 0.008;
    let (ci, cj) = ((p.x / cell).floor() as i64, (p.y / cell).floor() as i64);
    let h = hash3(ci, cj, 7, seed);
    if h.is_multiple_of(7) {
        return false; // word gaps
    }
    let (ox, oy) = (ci as f64 * cell, cj as f64 * cell);
    let (lx, ly) = (p.x - ox, p.y - oy);
    let margin = 0.0015;
    let span = cell - 2.0 * margin;
    let n = 2 + (h >> 8) % 3;
    let half_w = 0.00045;
    for s in 0..n {
        let hs = hash64(h ^ (s + 1));
        let pt = |b: u64| {
            let gx = ((hs >> b) & 3) as f64 / 3.0;
            let gy = ((hs >> (b + 2)) & 3) as f64 / 3.0;
            (margin + gx * span, margin + gy * span)
        };
        let (a, b) = (pt(0), pt(4));
        if segment_distance((lx, ly), a, b) < half_w {
            return true;
        }
    }
    false
}

fn segment_distance(p: (f64, f64), a: (f64, f64), b: (f64, f64)) -> f64 {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let l2 = dx * dx + dy * dy;
    let t = if l2 > 0.0 {
        (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
}

/// Voronoi paint patches in 3D, 25 mm cells, colours between `dark` and `bright`.
fn patch_colour(p: &Point3<f64>, seed: u64, dark: f64, bright: f64) -> [f64; 3] {
    let cell = 0.025;
    let q = p / cell;
    let (i, j, k) = (q.x.floor() as i64, q.y.floor() as i64, q.z.floor() as i64);
    let mut best = (f64::MAX, 0u64);
    for dk in -1..=1 {
        for dj in -1..=1 {
            for di in -1..=1 {
                let h = hash3(i + di, j + dj, k + dk, seed);
                let c = Point3::new(
                    (i + di) as f64 + unit(hash64(h ^ 1)),
                    (j + dj) as f64 + unit(hash64(h ^ 2)),
                    (k + dk) as f64 + unit(hash64(h ^ 3)),
                );
                let d = (q - c).norm_squared();
                if d < best.0 {
                    best = (d, h);
                }
            }
        }
    }
    let h = best.1;
    [4u64, 5, 6].map(|c| dark + (bright - dark) * unit(hash64(h ^ c)))
}
