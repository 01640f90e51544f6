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

/// One planned sample of a dataset.
#[derive(Clone, Debug, PartialEq)]
pub struct SamplePlan {
    pub index: usize,
    pub split: Split,
    pub object: BuiltinObject,
    pub pose: Pose,
    pub pattern: Pattern,
    pub material_seed: u64,
    pub specular: f64,
    pub noise_seed: u64,
}

fn unit(h: u64) -> f64 {
    (h >> 11) as f64 / (1u64 << 53) as f64
}

/// Plans `count` samples from `seed`: 80 % train, 10 % val, 10 % test (at least one
/// each when `count ≥ 3`), objects drawn within their split, poses jittered within
/// the working volume, textures from the patterns that create ridge errors.
pub fn plan_samples(count: usize, seed: u64) -> Vec<SamplePlan> {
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
            let object = objects[(h(1) % objects.len() as u64) as usize];
            let mut pose = object.default_pose();
            pose.x_m += (unit(h(2)) - 0.5) * 0.04;
            pose.y_m += (unit(h(3)) - 0.5) * 0.04;
            pose.z_m += (unit(h(4)) - 0.5) * 0.10;
            pose.yaw_deg += (unit(h(5)) - 0.5) * 40.0;
            pose.pitch_deg += (unit(h(6)) - 0.5) * 20.0;
            pose.roll_deg += (unit(h(7)) - 0.5) * 20.0;
            let pattern = if split == Split::Test {
                object.default_pattern()
            } else {
                patterns[(h(8) % patterns.len() as u64) as usize]
            };
            SamplePlan {
                index: i,
                split,
                object,
                pose,
                pattern,
                material_seed: h(9),
                specular: if unit(h(10)) < 0.25 { 0.3 } else { 0.0 },
                noise_seed: h(11),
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
