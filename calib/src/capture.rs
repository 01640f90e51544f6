//! `capture`: renders the board at many poses and writes a calibration directory.
//!
//! Layout of `DIR`:
//! - `capture.yaml`: the manifest ([`Manifest`]): views, image size, the simulator
//!   parameters, the nominal optics and projector (not calibrated by the board);
//! - `board.yaml`: the board geometry;
//! - `left_NNN.png`, `right_NNN.png`: mono8 image pairs;
//! - `truth/true_rig.yaml`, `truth/true_poses.yaml`: the rig that rendered the
//!   images and each view's `rig_from_board` / `left_from_board`, for checking only
//!   (the solver never reads `truth/`).

use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion};
use scan::rig::{rig_to_yaml, Camera, Distortion, Optics, Rig};
use scan::sim::SimParams;
use serde::{Deserialize, Serialize};

use crate::board::Board;
use crate::poses::mix64;
use crate::rays::RayTable;
use crate::render::render_board;
use crate::{Error, Result};

/// A rigid transform in files: row-major rotation and translation in metres.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoseFile {
    pub rotation: [f64; 9],
    pub translation_m: [f64; 3],
}

impl PoseFile {
    pub fn from_isometry(p: &Isometry3<f64>) -> PoseFile {
        let r = p.rotation.to_rotation_matrix().into_inner();
        let t = p.translation.vector;
        PoseFile {
            rotation: std::array::from_fn(|i| r[(i / 3, i % 3)]),
            translation_m: [t.x, t.y, t.z],
        }
    }

    pub fn to_isometry(&self) -> Isometry3<f64> {
        let r = Rotation3::from_matrix_unchecked(Matrix3::from_row_slice(&self.rotation));
        let t = self.translation_m;
        Isometry3::from_parts(
            Translation3::new(t[0], t[1], t[2]),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// The projector as the manifest records it: nominal, not calibrated by the board,
/// copied into the solved rig file so that the suite can read it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProjectorSpec {
    pub width_px: u32,
    pub height_px: u32,
    pub fx_px: f64,
    pub fy_px: f64,
    pub cx_px: f64,
    pub cy_px: f64,
    pub distortion: [f64; 5],
    pub rig_from_projector: PoseFile,
}

impl ProjectorSpec {
    pub fn from_camera(c: &Camera) -> ProjectorSpec {
        ProjectorSpec {
            width_px: c.width_px,
            height_px: c.height_px,
            fx_px: c.fx_px,
            fy_px: c.fy_px,
            cx_px: c.cx_px,
            cy_px: c.cy_px,
            distortion: c.distortion.to_opencv(),
            rig_from_projector: PoseFile::from_isometry(&c.rig_from_camera),
        }
    }

    pub fn to_camera(&self) -> Camera {
        Camera {
            name: "projector".into(),
            width_px: self.width_px,
            height_px: self.height_px,
            fx_px: self.fx_px,
            fy_px: self.fy_px,
            cx_px: self.cx_px,
            cy_px: self.cy_px,
            distortion: Distortion::from_opencv(self.distortion),
            rig_from_camera: self.rig_from_projector.to_isometry(),
        }
    }
}

/// `capture.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub views: usize,
    pub image_width_px: u32,
    pub image_height_px: u32,
    pub seed: u64,
    pub sim: SimParams,
    /// Nominal lens and sensor data (spec sheet), kept in the solved rig file.
    pub optics: Optics,
    pub projector: ProjectorSpec,
}

/// `truth/true_poses.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TruePoses {
    pub rig_from_board: Vec<PoseFile>,
    pub left_from_board: Vec<PoseFile>,
}

/// Image file names of view `v`.
pub fn image_names(v: usize) -> (String, String) {
    (format!("left_{v:03}.png"), format!("right_{v:03}.png"))
}

fn write(path: &Path, text: &str) -> Result<()> {
    std::fs::write(path, text).map_err(|e| Error::io(path, e))
}

/// Renders `rig_from_board` views of `board` with `rig_true` and writes `out_dir`.
/// `params.seed` is replaced by `seed`. `progress(done, total)` is called after each view.
pub fn capture(
    rig_true: &Rig,
    board: &Board,
    rig_from_board: &[Isometry3<f64>],
    seed: u64,
    params: &SimParams,
    out_dir: &Path,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<PathBuf> {
    board.validate()?;
    let params = SimParams {
        seed,
        ..params.clone()
    };
    params.validate()?;
    if rig_from_board.is_empty() {
        return Err(Error::invalid("capture", "no poses to render"));
    }
    let truth = out_dir.join("truth");
    std::fs::create_dir_all(&truth).map_err(|e| Error::io(&truth, e))?;
    let rays = [
        RayTable::new(&rig_true.left, params.supersample),
        RayTable::new(&rig_true.right, params.supersample),
    ];
    for (v, pose) in rig_from_board.iter().enumerate() {
        let (ln, rn) = image_names(v);
        for (c, (camera, name)) in [(&rig_true.left, ln), (&rig_true.right, rn)]
            .into_iter()
            .enumerate()
        {
            let key = mix64(seed ^ mix64(((v as u64) << 2) | c as u64));
            let img = render_board(rig_true, camera, &rays[c], board, pose, &params, key);
            let path = out_dir.join(name);
            img.save(&path).map_err(|e| Error::Image {
                path: path.clone(),
                reason: e.to_string(),
            })?;
        }
        progress(v + 1, rig_from_board.len());
    }
    let manifest = Manifest {
        views: rig_from_board.len(),
        image_width_px: rig_true.left.width_px,
        image_height_px: rig_true.left.height_px,
        seed,
        sim: params,
        optics: rig_true.optics,
        projector: ProjectorSpec::from_camera(&rig_true.projector),
    };
    write(&out_dir.join("capture.yaml"), &yaml(&manifest))?;
    write(&out_dir.join("board.yaml"), &board.to_yaml())?;
    write(&truth.join("true_rig.yaml"), &rig_to_yaml(rig_true))?;
    let left_from_rig = rig_true.left_from_rig();
    let poses = TruePoses {
        rig_from_board: rig_from_board.iter().map(PoseFile::from_isometry).collect(),
        left_from_board: rig_from_board
            .iter()
            .map(|p| PoseFile::from_isometry(&(left_from_rig * p)))
            .collect(),
    };
    write(&truth.join("true_poses.yaml"), &yaml(&poses))?;
    Ok(out_dir.to_path_buf())
}

/// Serialises to YAML (serde_yaml_ng cannot fail on these plain structs).
fn yaml<T: Serialize>(v: &T) -> String {
    serde_yaml_ng::to_string(v).unwrap_or_default()
}

/// Writes `capture.yaml` and `board.yaml` of a calibration directory whose
/// images come from elsewhere (the `calibrator` node's views of real cameras).
pub fn write_manifest(dir: &Path, manifest: &Manifest, board: &Board) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write(&dir.join("capture.yaml"), &yaml(manifest))?;
    write(&dir.join("board.yaml"), &board.to_yaml())
}

/// Reads `capture.yaml` of a calibration directory.
pub fn load_manifest(dir: &Path) -> Result<Manifest> {
    let path = dir.join("capture.yaml");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    let m: Manifest = serde_yaml_ng::from_str(&text).map_err(|e| Error::Parse {
        path: path.clone(),
        reason: e.to_string(),
    })?;
    if m.views == 0 || m.image_width_px == 0 || m.image_height_px == 0 {
        return Err(Error::Parse {
            path,
            reason: "views and image size must be positive".into(),
        });
    }
    Ok(m)
}

/// Reads `truth/true_poses.yaml` (for checks only).
pub fn load_true_poses(dir: &Path) -> Result<TruePoses> {
    let path = dir.join("truth/true_poses.yaml");
    let text = std::fs::read_to_string(&path).map_err(|e| Error::io(&path, e))?;
    serde_yaml_ng::from_str(&text).map_err(|e| Error::Parse {
        path,
        reason: e.to_string(),
    })
}
