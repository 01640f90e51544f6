//! Writing one sample, and the deterministic plan of a whole dataset.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::io::{
    save_png, write_depth_exr, write_flow_exr, write_mask_png, write_mesh, FlowImage, MeshFormat,
};
use crate::rig::rig_to_yaml;
use crate::scene::{hash64, BuiltinObject, Pattern, Pose};
use crate::sim::{Scan, Side, SimParams};
use crate::{Error, Result};

use super::Split;

/// Radius of the albedo-edge band written as `edge_band.png`, metres: the paper's
/// ridges sit within about half a millimetre of a texture edge.
pub const EDGE_BAND_RADIUS_M: f64 = 0.0005;

/// Version of the sample layout.
pub const FORMAT_VERSION: u32 = 1;

/// `meta.json` of a sample.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleMeta {
    pub format_version: u32,
    pub object: String,
    pub split: Option<Split>,
    pub pose: Pose,
    /// Procedural pattern of the albedo (None for image textures).
    pub pattern: Option<Pattern>,
    pub material_seed: u64,
    pub specular: f64,
    pub params: SimParams,
    pub width: usize,
    pub height: usize,
    pub line_positions: usize,
    /// Share of left pixels with valid ground-truth flow.
    pub valid_fraction: f64,
    pub has_frames: bool,
    /// Line-matching method that produced `A.exr`, when present.
    pub rough_flow_method: Option<String>,
}

/// What a planned sample shows.
#[derive(Clone, Debug, PartialEq)]
pub enum SampleObject {
    /// A built-in object (its split is fixed by name: [`Split::objects`]).
    Builtin(BuiltinObject),
    /// A shape of a seeded procedural generator (train split only).
    Procedural {
        seed: u64,
        generator: ShapeGenerator,
    },
    /// A user's mesh file (`--mesh-dir`), in metres after `scale`.
    MeshFile {
        path: std::path::PathBuf,
        scale: f64,
    },
}

impl SampleObject {
    /// Name written to `meta.json` and `dataset.json`.
    pub fn name(&self) -> String {
        match self {
            SampleObject::Builtin(o) => o.name().to_string(),
            SampleObject::Procedural { seed, generator } => match generator {
                ShapeGenerator::Parts => format!("procedural-{seed:016x}"),
                ShapeGenerator::Sdf => format!("procedural-sdf-{seed:016x}"),
            },
            SampleObject::MeshFile { path, .. } => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "mesh".into()),
        }
    }
}

/// Which procedural shape generator train samples use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ShapeGenerator {
    /// Unions of displaced superquadrics and tori ([`crate::scene::shapes`]).
    Parts,
    /// Implicit solids with blends, terraces, step blocks, through-holes and
    /// pockets, meshed by dual contouring ([`crate::scene::procedural`]).
    Sdf,
}

impl ShapeGenerator {
    /// The shape of `seed`, in its object frame.
    pub fn mesh(self, seed: u64) -> crate::scene::Mesh {
        match self {
            ShapeGenerator::Parts => crate::scene::shapes::procedural_shape(seed),
            ShapeGenerator::Sdf => crate::scene::procedural::procedural_mesh(seed),
        }
    }
}

/// How the physics of each sample is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Physics {
    /// Every sample at the default parameters (`SimParams::default()` plus the
    /// command line's render options).
    Default,
    /// Each sample draws its physics from [`PhysicsRanges::SCANNERS`].
    Randomised,
    /// As `Randomised`, and each sample also draws the effects of a real scanner
    /// from [`EffectRanges::FIELD`].
    #[serde(rename = "randomised-field")]
    RandomisedField,
}

/// Ranges of the effects of a real scanner (`crate::sim::Effect`) drawn per sample
/// under [`Physics::RandomisedField`]: from none to a little past the `field`
/// preset's value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EffectRanges {
    pub subsurface_mm: (f64, f64),
    pub speckle_contrast: (f64, f64),
    pub prnu_fraction: (f64, f64),
    pub dsnu_dn: (f64, f64),
    pub black_level_dn: (f64, f64),
    pub vibration_mm: (f64, f64),
    /// Share of samples rendered with one bounce of interreflection.
    pub interreflection_share: f64,
}

impl EffectRanges {
    /// The documented ranges (`docs/simulator.md`, "Effects").
    pub const FIELD: EffectRanges = EffectRanges {
        subsurface_mm: (0.0, 0.6),
        speckle_contrast: (0.0, 0.15),
        prnu_fraction: (0.0, 0.015),
        dsnu_dn: (0.0, 1.0),
        black_level_dn: (0.0, 8.0),
        vibration_mm: (0.0, 0.06),
        interreflection_share: 0.5,
    };
}

/// The effects one sample draws under [`Physics::RandomisedField`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EffectDraw {
    pub subsurface_mm: f64,
    pub speckle_contrast: f64,
    pub prnu_fraction: f64,
    pub dsnu_dn: f64,
    pub black_level_dn: f64,
    pub vibration_mm: f64,
    pub interreflection_rays: u32,
}

/// Ranges that real line scanners span, drawn uniformly per sample under
/// [`Physics::Randomised`]. The defaults of [`crate::sim::SimParams`] lie inside each.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PhysicsRanges {
    /// Projected line width, projector pixels (1 = one DLP column; laser lines and
    /// defocused projectors are 2–3 columns wide).
    pub stripe_width_proj_px: (f64, f64),
    /// Residual projector blur at best focus, projector pixels (sigma).
    pub projector_blur_proj_px: (f64, f64),
    /// Ambient light as a fraction of the line peak (enclosed cell … open shop floor).
    pub ambient_fraction: (f64, f64),
    /// Specular (gloss) weight of the material (matte plaster … glossy paint).
    pub specular: (f64, f64),
    /// Read noise, electrons RMS (sensor gain settings).
    pub read_noise_e: (f64, f64),
    /// Full-well capacity mapped to 255 DN, electrons (conversion gain).
    pub full_well_e: (f64, f64),
    /// Signal of a white surface in the line at the reference distance, DN (exposure).
    pub line_peak_dn: (f64, f64),
}

impl PhysicsRanges {
    /// The documented ranges (`docs/simulator.md`, "Randomised physics").
    pub const SCANNERS: PhysicsRanges = PhysicsRanges {
        stripe_width_proj_px: (1.0, 3.0),
        projector_blur_proj_px: (0.4, 1.2),
        ambient_fraction: (0.0, 0.15),
        specular: (0.0, 0.5),
        read_noise_e: (4.0, 16.0),
        full_well_e: (5_000.0, 20_000.0),
        line_peak_dn: (120.0, 250.0),
    };
}

/// The physical parameters one sample draws (applied over the render options).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhysicsDraw {
    pub stripe_width_proj_px: f64,
    pub projector_blur_proj_px: f64,
    pub ambient_fraction: f64,
    pub read_noise_e: f64,
    pub full_well_e: f64,
    pub line_peak_dn: f64,
    /// The effects drawn under [`Physics::RandomisedField`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub effects: Option<EffectDraw>,
}

impl PhysicsDraw {
    /// Applies the draw to `params`.
    pub fn apply(&self, params: &mut crate::sim::SimParams) {
        if let Some(e) = &self.effects {
            params.subsurface_mm = e.subsurface_mm;
            params.speckle_contrast = e.speckle_contrast;
            params.prnu_fraction = e.prnu_fraction;
            params.dsnu_dn = e.dsnu_dn;
            params.black_level_dn = e.black_level_dn;
            params.vibration_mm = e.vibration_mm;
            params.interreflection_rays = e.interreflection_rays;
        }
        params.stripe_width_proj_px = self.stripe_width_proj_px;
        params.projector_blur_proj_px = self.projector_blur_proj_px;
        params.ambient_fraction = self.ambient_fraction;
        params.read_noise_e = self.read_noise_e;
        params.full_well_e = self.full_well_e;
        params.line_peak_dn = self.line_peak_dn;
    }
}

/// One planned sample of a dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplePlan {
    pub index: usize,
    pub split: Split,
    pub object: SampleObject,
    pub pose: Pose,
    pub pattern: Pattern,
    pub material_seed: u64,
    pub specular: f64,
    pub noise_seed: u64,
    /// Physics of this sample; `None` = the render options unchanged (default physics).
    pub physics: Option<PhysicsDraw>,
}

/// Options of [`plan_samples`].
#[derive(Clone, Debug, PartialEq)]
pub struct PlanOptions {
    pub physics: Physics,
    /// Share of train samples showing a procedural shape instead of a built-in one, 0–1.
    pub procedural_fraction: f64,
    /// Generator of the procedural shapes.
    pub shape_generator: ShapeGenerator,
    /// User meshes (`--mesh-dir`, with their scale to metres): when given, they
    /// replace the built-in train/val objects (the last ⌈10 %⌉ of the sorted files
    /// form the val split when there are at least two), and the test split keeps the
    /// built-in test objects.
    pub meshes: Vec<(std::path::PathBuf, f64)>,
}

impl Default for PlanOptions {
    fn default() -> Self {
        PlanOptions {
            physics: Physics::Default,
            procedural_fraction: 0.0,
            shape_generator: ShapeGenerator::Parts,
            meshes: Vec::new(),
        }
    }
}

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

fn lerp(r: (f64, f64), t: f64) -> f64 {
    r.0 + (r.1 - r.0) * t
}

/// Plans `count` samples from `seed`: 80 % train, 10 % val, 10 % test (at least one
/// each when `count ≥ 3`), objects drawn within their split, poses jittered within
/// the working volume, textures from the patterns that create ridge errors.
///
/// Objects, poses, textures and seeds depend only on `count` and `seed` (not on
/// `options.physics`), so a default-physics and a randomised-physics dataset of the
/// same seed show the same scenes.
pub fn plan_samples(count: usize, seed: u64, options: &PlanOptions) -> Vec<SamplePlan> {
    let n_test = if count >= 3 { (count / 10).max(1) } else { 0 };
    let n_val = if count >= 3 { (count / 10).max(1) } else { 0 };
    let patterns = [
        Pattern::Strokes,
        Pattern::Checkers,
        Pattern::Patches,
        Pattern::Noise,
        Pattern::Mixed,
        Pattern::Targets,
    ];
    let mut files: Vec<(std::path::PathBuf, f64)> = options.meshes.clone();
    files.sort_by(|a, b| a.0.cmp(&b.0));
    let n_val_files = if files.len() >= 2 {
        files.len().div_ceil(10)
    } else {
        0
    };
    let (train_files, val_files) = files.split_at(files.len() - n_val_files);
    (0..count)
        .map(|i| {
            let split = if i < count - n_test - n_val {
                Split::Train
            } else if i < count - n_test {
                Split::Val
            } else {
                Split::Test
            };
            let h = |k: u64| hash64(seed ^ hash64((i as u64) << 8 | k));
            let objects = split.objects();
            let builtin = objects[(h(1) % objects.len() as u64) as usize];
            let pick = |fs: &[(std::path::PathBuf, f64)]| {
                let (path, scale) = fs[(h(1) % fs.len() as u64) as usize].clone();
                SampleObject::MeshFile { path, scale }
            };
            let object = match split {
                Split::Test => SampleObject::Builtin(builtin),
                Split::Val if !val_files.is_empty() => pick(val_files),
                Split::Val if !train_files.is_empty() => pick(train_files),
                Split::Train if !train_files.is_empty() => pick(train_files),
                Split::Train if unit(h(12)) < options.procedural_fraction => {
                    SampleObject::Procedural {
                        seed: h(13),
                        generator: options.shape_generator,
                    }
                }
                _ => SampleObject::Builtin(builtin),
            };
            let mut pose = match &object {
                SampleObject::Builtin(o) => o.default_pose(),
                _ => BuiltinObject::Blob.default_pose(),
            };
            pose.x_m += (unit(h(2)) - 0.5) * 0.04;
            pose.y_m += (unit(h(3)) - 0.5) * 0.04;
            pose.z_m += (unit(h(4)) - 0.5) * 0.10;
            pose.yaw_deg += (unit(h(5)) - 0.5) * 40.0;
            pose.pitch_deg += (unit(h(6)) - 0.5) * 20.0;
            pose.roll_deg += (unit(h(7)) - 0.5) * 20.0;
            // Test samples vary their texture too (the object's own pattern half of
            // the time), so the test split covers poses and textures.
            let pattern = match &object {
                SampleObject::Builtin(o) if split == Split::Test && unit(h(14)) < 0.5 => {
                    o.default_pattern()
                }
                _ => patterns[(h(8) % patterns.len() as u64) as usize],
            };
            let r = PhysicsRanges::SCANNERS;
            let e = EffectRanges::FIELD;
            let effects = (options.physics == Physics::RandomisedField).then(|| EffectDraw {
                subsurface_mm: lerp(e.subsurface_mm, unit(h(27))),
                speckle_contrast: lerp(e.speckle_contrast, unit(h(28))),
                prnu_fraction: lerp(e.prnu_fraction, unit(h(29))),
                dsnu_dn: lerp(e.dsnu_dn, unit(h(30))),
                black_level_dn: lerp(e.black_level_dn, unit(h(31))),
                vibration_mm: lerp(e.vibration_mm, unit(h(32))),
                interreflection_rays: if unit(h(33)) < e.interreflection_share {
                    crate::sim::Effect::Interreflection.field_magnitude() as u32
                } else {
                    0
                },
            });
            let physics = match options.physics {
                Physics::Default => None,
                Physics::Randomised | Physics::RandomisedField => Some(PhysicsDraw {
                    stripe_width_proj_px: lerp(r.stripe_width_proj_px, unit(h(20))),
                    projector_blur_proj_px: lerp(r.projector_blur_proj_px, unit(h(21))),
                    ambient_fraction: lerp(r.ambient_fraction, unit(h(22))),
                    read_noise_e: lerp(r.read_noise_e, unit(h(23))),
                    full_well_e: lerp(r.full_well_e, unit(h(24))),
                    line_peak_dn: lerp(r.line_peak_dn, unit(h(25))),
                    effects,
                }),
            };
            let specular = match options.physics {
                Physics::Default => {
                    if unit(h(10)) < 0.25 {
                        0.3
                    } else {
                        0.0
                    }
                }
                Physics::Randomised | Physics::RandomisedField => lerp(r.specular, unit(h(26))),
            };
            SamplePlan {
                index: i,
                split,
                object,
                pose,
                pattern,
                material_seed: h(9),
                specular,
                noise_seed: h(11),
                physics,
            }
        })
        .collect()
}

/// Writes a rendered scan into `dir` (which must exist) in the sample layout.
/// `frames` also writes the frame sequences.
pub fn write_sample(
    dir: &Path,
    scan: &Scan,
    meta_split: Option<Split>,
    frames: bool,
    on_frame: &mut dyn FnMut(),
) -> Result<SampleMeta> {
    let gt = &scan.ground_truth;
    let (w, h) = (gt.width, gt.height);
    save_png(&dir.join("S_l.png"), &scan.texture(Side::Left))?;
    save_png(&dir.join("S_r.png"), &scan.texture(Side::Right))?;
    let flow = FlowImage {
        width: w,
        height: h,
        data: gt.flow_px.clone(),
    };
    write_flow_exr(&dir.join("B.exr"), &flow)?;
    write_mask_png(&dir.join("B_valid.png"), w, h, |i| gt.valid(i))?;
    write_depth_exr(&dir.join("depth.exr"), w, h, &gt.depth_m)?;
    let band = crate::sim::albedo_edge_band(scan, EDGE_BAND_RADIUS_M)?;
    write_mask_png(&dir.join("edge_band.png"), w, h, |i| band[i])?;
    write_mesh(
        &dir.join("mesh.ply"),
        &scan.mesh_left,
        MeshFormat::PlyBinary,
    )?;
    std::fs::write(dir.join("rig.yaml"), rig_to_yaml(&scan.rig))
        .map_err(|e| Error::io(dir.join("rig.yaml"), e))?;
    if frames {
        let fdir = dir.join("frames");
        std::fs::create_dir_all(&fdir).map_err(|e| Error::io(&fdir, e))?;
        let (w, h) = (scan.cameras[0].width, scan.cameras[0].height);
        let mut scratch = [scan.scratch(Side::Left), scan.scratch(Side::Right)];
        let mut pair = [vec![0u8; w * h], vec![0u8; w * h]];
        for k in 0..scan.num_frames() {
            scan.frame_pair(k, &mut scratch, &mut pair);
            for (data, name) in pair.iter().zip(["left", "right"]) {
                let img = image::ImageBuffer::<image::Luma<u8>, &[u8]>::from_raw(
                    w as u32,
                    h as u32,
                    data.as_slice(),
                )
                .ok_or_else(|| Error::invalid("frame", "size overflow"))?;
                save_png(&fdir.join(format!("{name}_{k:04}.png")), &img)?;
            }
            on_frame();
        }
        for (side, name) in [(Side::Left, "left"), (Side::Right, "right")] {
            let (black, white) = scan.reference_frames(side);
            save_png(&fdir.join(format!("{name}_black.png")), &black)?;
            save_png(&fdir.join(format!("{name}_white.png")), &white)?;
        }
    }
    let pattern = match &scan.scene.material.albedo {
        crate::scene::Albedo::Procedural(p) => Some(*p),
        crate::scene::Albedo::Image(_) => None,
    };
    let meta = SampleMeta {
        format_version: FORMAT_VERSION,
        object: scan.scene.name.clone(),
        split: meta_split,
        pose: scan.scene.pose,
        pattern,
        material_seed: scan.scene.material.seed,
        specular: scan.scene.material.specular,
        params: scan.params.clone(),
        width: w,
        height: h,
        line_positions: scan.num_frames(),
        valid_fraction: gt.valid_count() as f64 / (w * h).max(1) as f64,
        has_frames: frames,
        rough_flow_method: None,
    };
    write_meta(dir, &meta)?;
    Ok(meta)
}

/// Writes `meta.json`.
pub fn write_meta(dir: &Path, meta: &SampleMeta) -> Result<()> {
    let p = dir.join("meta.json");
    let text =
        serde_json::to_string_pretty(meta).map_err(|e| Error::invalid("meta", e.to_string()))?;
    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
}
