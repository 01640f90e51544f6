//! `solve`: a calibration directory (see [`crate::capture`]) → the calibrated rig.
//!
//! Detect corners in every image, initialise each camera by Zhang's method, drop
//! views seen too obliquely, estimate `right_from_left` from the views both cameras
//! saw, then run the bundle adjustment over everything. The rig frame of the
//! result is built from the two cameras alone: origin at the midpoint of the
//! camera centres, x along the baseline, z the mean optical axis made orthogonal to
//! x (the convention of `config/rig.yaml` for a symmetric rig). Optics and the
//! projector are the manifest's nominal values: a board does not calibrate them.

use std::path::{Path, PathBuf};

use image::GrayImage;
use nalgebra::{
    Isometry3, Matrix3, Point2, Point3, Quaternion, Rotation3, Translation3, UnitQuaternion,
    Vector3,
};
use rayon::prelude::*;
use scan::rig::{rig_to_yaml, Camera, Rig};

use crate::board::{load_board, Board};
use crate::bundle::Bundle;
use crate::capture::{image_names, load_manifest, Manifest};
use crate::detect::{detect, DetectOptions, Detection, Rejection};
use crate::model::{pack, Cam, Intrinsics, Observation, Params, GLOBAL_NAMES, GLOBAL_PARAMS};
use crate::report::{CornersFile, Epipolar, ImageResidual, Report, Rms, ValueStd, ViewCorners};
use crate::zhang::{homography, intrinsics, pose};
use crate::{Error, Result};

/// Solver settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveOptions {
    pub detect: DetectOptions,
    /// Views whose board normal is further than this from the line of sight are
    /// dropped: foreshortening squeezes the squares and the corners' windows.
    pub max_obliquity_deg: f64,
    /// Use only views that both cameras detected, and in them only the corners
    /// both identified (the problem OpenCV's `stereoCalibrate` solves).
    pub stereo_views_only: bool,
}

impl Default for SolveOptions {
    fn default() -> Self {
        SolveOptions {
            detect: DetectOptions::default(),
            max_obliquity_deg: 60.0,
            stereo_views_only: false,
        }
    }
}

/// The result of a solve.
#[derive(Clone, Debug)]
pub struct Calibration {
    pub rig: Rig,
    pub report: Report,
    pub corners: CornersFile,
    /// Each view's board pose in the left camera's frame as the bundle adjustment
    /// estimated it (index = view; `None`: the view was not used): the scanner's
    /// measurement of the board, which hand-eye calibration pairs with the
    /// robot's flange poses ([`crate::hand_eye_capture`]).
    pub left_from_board: Vec<Option<Isometry3<f64>>>,
}

impl Calibration {
    /// Writes the rig file at `rig_path` and, beside it, `<stem>.report.json` and
    /// `<stem>.corners.json`; returns their paths.
    pub fn write(&self, rig_path: &Path) -> Result<(PathBuf, PathBuf)> {
        let stem = rig_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "rig".into());
        let dir = rig_path.parent().unwrap_or(Path::new("."));
        if !dir.as_os_str().is_empty() {
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
        }
        let write = |p: &Path, s: String| std::fs::write(p, s).map_err(|e| Error::io(p, e));
        write(rig_path, rig_to_yaml(&self.rig))?;
        let report = dir.join(format!("{stem}.report.json"));
        let corners = dir.join(format!("{stem}.corners.json"));
        write(&report, json(&self.report))?;
        write(&corners, json(&self.corners))?;
        Ok((report, corners))
    }
}

/// Pretty JSON (serde_json cannot fail on these plain structs).
fn json<T: serde::Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).unwrap_or_default()
}

fn load_gray(path: &Path) -> Result<GrayImage> {
    let img = image::open(path).map_err(|e| Error::Image {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(img.to_luma8())
}

/// Mean of rotations (sign-aligned quaternion average) and translations.
fn mean_pose(poses: &[Isometry3<f64>]) -> Option<Isometry3<f64>> {
    let first = poses.first()?;
    let mut q = Quaternion::new(0.0, 0.0, 0.0, 0.0);
    let mut t = Vector3::zeros();
    for p in poses {
        let mut c = *p.rotation.quaternion();
        if c.dot(first.rotation.quaternion()) < 0.0 {
            c = -c;
        }
        q += c;
        t += p.translation.vector;
    }
    Some(Isometry3::from_parts(
        Translation3::from(t / poses.len() as f64),
        UnitQuaternion::from_quaternion(q),
    ))
}

/// `(left, right)` rig poses from `right_from_left` (see the module doc).
fn rig_frame(right_from_left: &Isometry3<f64>) -> (Isometry3<f64>, Isometry3<f64>) {
    let left_from_right = right_from_left.inverse();
    let c_r = left_from_right.translation.vector;
    let x = c_r.normalize();
    let m = Vector3::z() + left_from_right.rotation * Vector3::z();
    let z = (m - x * m.dot(&x)).normalize();
    let y = z.cross(&x);
    let rot = Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]));
    let left_from_rig = Isometry3::from_parts(
        Translation3::from(c_r * 0.5),
        UnitQuaternion::from_rotation_matrix(&rot),
    );
    let rig_from_left = left_from_rig.inverse();
    (rig_from_left, rig_from_left * left_from_right)
}

fn camera(name: &str, m: &Manifest, i: &Intrinsics, rig_from_camera: Isometry3<f64>) -> Camera {
    Camera {
        name: name.into(),
        width_px: m.image_width_px,
        height_px: m.image_height_px,
        fx_px: i.fx_px,
        fy_px: i.fy_px,
        cx_px: i.cx_px,
        cy_px: i.cy_px,
        distortion: i.distortion,
        rig_from_camera,
    }
}

/// Each view's detection in the left and the right image, or why there is none.
pub type ViewDetections = Vec<[std::result::Result<Detection, Rejection>; 2]>;

/// Solves the calibration of the directory `dir`. `progress` gets one line per
/// stage.
pub fn solve(
    dir: &Path,
    opts: &SolveOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Calibration> {
    let manifest = load_manifest(dir)?;
    let board = load_board(&dir.join("board.yaml"))?;
    let det = detect_views(dir, &manifest, &board, &opts.detect, progress)?;
    solve_detections(&manifest, &board, det, opts, progress)
}

/// Detects the board in every image of the directory `dir` (in parallel).
pub fn detect_views(
    dir: &Path,
    manifest: &Manifest,
    board: &Board,
    detect_opts: &DetectOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<ViewDetections> {
    let n = manifest.views;
    // Detection of every image, in parallel.
    let jobs: Vec<(usize, Cam)> = (0..n)
        .flat_map(|v| [(v, Cam::Left), (v, Cam::Right)])
        .collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let detections: Vec<std::result::Result<Detection, Rejection>> = jobs
        .par_iter()
        .map(|&(v, cam)| {
            let (ln, rn) = image_names(v);
            let path = dir.join(if cam == Cam::Left { ln } else { rn });
            let img = load_gray(&path)?;
            if (img.width(), img.height()) != (manifest.image_width_px, manifest.image_height_px) {
                return Err(Error::Image {
                    path,
                    reason: format!(
                        "{}x{} image, the manifest says {}x{}",
                        img.width(),
                        img.height(),
                        manifest.image_width_px,
                        manifest.image_height_px
                    ),
                });
            }
            let d = detect(&img, board, detect_opts);
            let k = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if k.is_multiple_of(10) || k == jobs.len() {
                progress(&format!("detected {k}/{} images", jobs.len()));
            }
            Ok(d)
        })
        .collect::<Result<_>>()?;
    Ok(detections
        .chunks(2)
        .map(|c| [c[0].clone(), c[1].clone()])
        .collect())
}

/// Solves the calibration from views already detected (`det[v]`: view `v`'s
/// left and right detections with `board`, in images of `manifest`'s size), as
/// [`solve`] does after its detection: a node that detected each view when it
/// took it need not detect it again.
pub fn solve_detections(
    manifest: &Manifest,
    board: &Board,
    mut det: ViewDetections,
    opts: &SolveOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Calibration> {
    let n = manifest.views;
    if det.len() != n {
        return Err(Error::invalid(
            "detections",
            format!("{} views detected, the manifest has {n}", det.len()),
        ));
    }
    if opts.stereo_views_only {
        for d in det.iter_mut() {
            if d[0].is_ok() != d[1].is_ok() {
                for side in d.iter_mut().filter(|s| s.is_ok()) {
                    *side = Err(Rejection::OtherCameraMissed);
                }
            }
            keep_common_corners(d, &board, opts.detect.min_corners);
        }
    }
    // Zhang per camera, obliquity check, again without the oblique views.
    let mut init: [Option<Intrinsics>; 2] = [None, None];
    let mut camera_from_board: Vec<[Option<Isometry3<f64>>; 2]> = vec![[None, None]; n];
    for cam in [Cam::Left, Cam::Right] {
        let c = cam as usize;
        for _round in 0..2 {
            let hs: Vec<(usize, Matrix3<f64>)> = (0..n)
                .filter_map(|v| {
                    let d = det[v][c].as_ref().ok()?;
                    let board_xy: Vec<Point2<f64>> = d
                        .corner_ids
                        .iter()
                        .map(|&k| board.corner_board_m(k).xy())
                        .collect();
                    let px: Vec<Point2<f64>> = d
                        .corners_px
                        .iter()
                        .map(|p| Point2::new(p[0], p[1]))
                        .collect();
                    Some((v, homography(&board_xy, &px)?))
                })
                .collect();
            let k = intrinsics(
                &hs.iter().map(|h| h.1).collect::<Vec<_>>(),
                manifest.image_width_px,
                manifest.image_height_px,
            )
            .ok_or_else(|| {
                Error::Solve(format!(
                    "{} camera: Zhang's initialisation failed with {} usable views (need ≥ 3 at different tilts)",
                    if c == 0 { "left" } else { "right" },
                    hs.len()
                ))
            })?;
            init[c] = Some(Intrinsics {
                fx_px: k.fx_px,
                fy_px: k.fy_px,
                cx_px: k.cx_px,
                cy_px: k.cy_px,
                distortion: Default::default(),
            });
            let mut dropped = false;
            for (v, h) in &hs {
                let Some(p) = pose(h, &k.k()) else { continue };
                let centre = p.transform_point(&board.centre_board_m());
                let normal = p.rotation * Vector3::z();
                let angle = normal
                    .dot(&centre.coords.normalize())
                    .abs()
                    .min(1.0)
                    .acos()
                    .to_degrees();
                if angle > opts.max_obliquity_deg {
                    det[*v][c] = Err(Rejection::TooOblique {
                        angle_deg: angle,
                        limit_deg: opts.max_obliquity_deg,
                    });
                    dropped = true;
                } else {
                    camera_from_board[*v][c] = Some(p);
                }
            }
            if !dropped {
                break;
            }
            for p in camera_from_board.iter_mut() {
                p[c] = None;
            }
        }
    }
    if opts.stereo_views_only {
        // A view one camera dropped as oblique goes from the other one too.
        for (p, d) in camera_from_board.iter_mut().zip(det.iter_mut()) {
            if p[0].is_some() != p[1].is_some() {
                for c in 0..2 {
                    if p[c].take().is_some() {
                        d[c] = Err(Rejection::OtherCameraMissed);
                    }
                }
            }
        }
    }
    let (Some(left0), Some(right0)) = (init[0], init[1]) else {
        return Err(Error::Solve("no initial intrinsics".into()));
    };
    let stereo: Vec<Isometry3<f64>> = camera_from_board
        .iter()
        .filter_map(|p| Some(p[1]? * p[0]?.inverse()))
        .collect();
    let right_from_left = mean_pose(&stereo).ok_or_else(|| {
        Error::Solve(
            "no view was detected by both cameras: the stereo extrinsics are unknown".into(),
        )
    })?;
    progress(&format!(
        "Zhang: left f {:.1} px, right f {:.1} px, baseline {:.1} mm from {} stereo views",
        left0.fx_px,
        right0.fx_px,
        right_from_left.translation.vector.norm() * 1e3,
        stereo.len()
    ));
    // Views in the bundle and their initial left_from_board.
    let used: Vec<usize> = (0..n)
        .filter(|&v| camera_from_board[v][0].is_some() || camera_from_board[v][1].is_some())
        .collect();
    let lfb: Vec<Isometry3<f64>> = used
        .iter()
        .map(|&v| match camera_from_board[v] {
            [Some(l), _] => l,
            [None, Some(r)] => right_from_left.inverse() * r,
            [None, None] => Isometry3::identity(),
        })
        .collect();
    let mut observations = Vec::new();
    for (slot, &v) in used.iter().enumerate() {
        for cam in [Cam::Left, Cam::Right] {
            if camera_from_board[v][cam as usize].is_none() {
                continue;
            }
            if let Ok(d) = &det[v][cam as usize] {
                for (&corner, p) in d.corner_ids.iter().zip(&d.corners_px) {
                    observations.push(Observation {
                        view: slot,
                        cam,
                        corner,
                        px: Point2::new(p[0], p[1]),
                    });
                }
            }
        }
    }
    let corners_board_m: Vec<Point3<f64>> = (0..board.num_corners())
        .map(|k| board.corner_board_m(k))
        .collect();
    progress(&format!(
        "bundle adjustment: {} corners in {} views, {} parameters",
        observations.len(),
        used.len(),
        GLOBAL_PARAMS + 6 * used.len()
    ));
    let params0 = pack(&left0, &right0, &right_from_left, &lfb);
    let bundle = Bundle::new(
        observations.clone(),
        corners_board_m.clone(),
        params0,
        used.len(),
    );
    let result = bundle.solve().map_err(Error::Solve)?;
    let p = Params(&result.params);
    let (li, ri, rfl) = (
        p.intrinsics(Cam::Left),
        p.intrinsics(Cam::Right),
        p.right_from_left(),
    );
    let (rig_from_left, rig_from_right) = rig_frame(&rfl);
    let rig = Rig {
        left: camera("left", &manifest, &li, rig_from_left),
        right: camera("right", &manifest, &ri, rig_from_right),
        projector: manifest.projector.to_camera(),
        optics: manifest.optics,
    };
    // Residual statistics.
    let mut sums = [(0.0, 0usize); 2];
    let mut per: std::collections::HashMap<(usize, usize), Vec<f64>> = Default::default();
    for (o, r) in observations.iter().zip(&result.residuals_px) {
        let e2 = r[0] * r[0] + r[1] * r[1];
        sums[o.cam as usize].0 += e2;
        sums[o.cam as usize].1 += 1;
        per.entry((used[o.view], o.cam as usize))
            .or_default()
            .push(e2);
    }
    let rms = |s: f64, c: usize| {
        if c > 0 {
            (s / c as f64).sqrt()
        } else {
            f64::NAN
        }
    };
    let stereo_rms = rms(sums[0].0 + sums[1].0, sums[0].1 + sums[1].1);
    let mut per_image = Vec::new();
    for (v, dv) in det.iter().enumerate() {
        for (c, dc) in dv.iter().enumerate() {
            let name = if c == 0 { "left" } else { "right" }.to_string();
            let e = per.get(&(v, c));
            per_image.push(ImageResidual {
                view: v,
                camera: name,
                used: e.is_some(),
                corners: e.map_or(0, |e| e.len()),
                rms_px: e.map(|e| (e.iter().sum::<f64>() / e.len() as f64).sqrt()),
                max_px: e.map(|e| e.iter().copied().fold(0.0, f64::max).sqrt()),
                edge_sigma_px: dc.as_ref().ok().map(|d| d.edge_sigma_px),
                rejected: dc.as_ref().err().map(|r| r.to_string()),
            });
        }
    }
    let cov = &result.covariance;
    let parameters: Vec<ValueStd> = (0..GLOBAL_PARAMS)
        .map(|i| ValueStd {
            name: GLOBAL_NAMES[i].into(),
            value: result.params[i],
            std: cov[(i, i)].sqrt(),
        })
        .collect();
    let t = rfl.translation.vector;
    let g = t.normalize();
    let o = GLOBAL_PARAMS - 3;
    let mut var_b = 0.0;
    for a in 0..3 {
        for b in 0..3 {
            var_b += g[a] * cov[(o + a, o + b)] * g[b];
        }
    }
    // Epipolar distances of the stereo views' corners.
    let st = rig.stereo();
    let mut epi = Vec::new();
    for &v in &used {
        if let (Ok(l), Ok(r), Some(_), Some(_)) = (
            &det[v][0],
            &det[v][1],
            camera_from_board[v][0],
            camera_from_board[v][1],
        ) {
            // Pairs of the same corner id (both lists ascending).
            for (a, id) in l.corners_px.iter().zip(&l.corner_ids) {
                let Ok(k) = r.corner_ids.binary_search(id) else {
                    continue;
                };
                let b = r.corners_px[k];
                if let Some(e) =
                    st.epipolar_residual(Point2::new(a[0], a[1]), Point2::new(b[0], b[1]))
                {
                    epi.push(e * ri.fy_px);
                }
            }
        }
    }
    let stereo_views_used = used
        .iter()
        .filter(|&&v| camera_from_board[v][0].is_some() && camera_from_board[v][1].is_some())
        .count();
    let report = Report {
        views: n,
        views_used: used.len(),
        stereo_views_used,
        observations: observations.len(),
        rms: Rms {
            left_px: rms(sums[0].0, sums[0].1),
            right_px: rms(sums[1].0, sums[1].1),
            stereo_px: stereo_rms,
        },
        sigma_px: result.sigma2_px2.sqrt(),
        parameters,
        baseline_mm: ValueStd {
            name: "baseline_mm".into(),
            value: t.norm() * 1e3,
            std: var_b.max(0.0).sqrt() * 1e3,
        },
        stereo_angle_deg: rfl.rotation.angle().to_degrees(),
        epipolar: Epipolar {
            pairs: epi.len(),
            rms_px: (epi.iter().map(|e| e * e).sum::<f64>() / epi.len().max(1) as f64).sqrt(),
            max_px: epi.iter().copied().fold(0.0, f64::max),
        },
        per_image,
        solver: result.termination.clone(),
        evaluations: result.evaluations,
    };
    let corners = CornersFile {
        image_width_px: manifest.image_width_px,
        image_height_px: manifest.image_height_px,
        corners_board_m: corners_board_m.iter().map(|p| [p.x, p.y, p.z]).collect(),
        views: (0..n)
            .map(|v| {
                let side = |c: usize| {
                    camera_from_board[v][c]?;
                    det[v][c].as_ref().ok()
                };
                ViewCorners {
                    view: v,
                    left_px: side(0).map(|d| d.corners_px.clone()),
                    right_px: side(1).map(|d| d.corners_px.clone()),
                    left_ids: side(0).map(|d| d.corner_ids.clone()),
                    right_ids: side(1).map(|d| d.corner_ids.clone()),
                }
            })
            .collect(),
    };
    progress(&format!(
        "solved: RMS left {:.4} px, right {:.4} px, stereo {:.4} px; baseline {:.3} ± {:.3} mm; epipolar RMS {:.4} px",
        report.rms.left_px,
        report.rms.right_px,
        report.rms.stereo_px,
        report.baseline_mm.value,
        report.baseline_mm.std,
        report.epipolar.rms_px
    ));
    let mut left_from_board = vec![None; n];
    for (slot, &v) in used.iter().enumerate() {
        left_from_board[v] = Some(p.left_from_board(slot));
    }
    Ok(Calibration {
        rig,
        report,
        corners,
        left_from_board,
    })
}

/// With `stereo_views_only`: in a view both cameras detected, only the corners
/// both identified (a partial charuco view differs between the cameras), which
/// is the problem OpenCV's `stereoCalibrate` solves, pairing points by position.
/// Fewer than `min` of them, or all in one row or column, rejects the view from
/// both cameras. A chessboard view has every corner in both: unchanged.
fn keep_common_corners(
    d: &mut [std::result::Result<Detection, Rejection>; 2],
    board: &Board,
    min: usize,
) {
    let [Ok(l), Ok(r)] = &*d else {
        return;
    };
    let common: Vec<usize> = l
        .corner_ids
        .iter()
        .copied()
        .filter(|k| r.corner_ids.binary_search(k).is_ok())
        .collect();
    let distinct = |coord: fn(&Point2<f64>) -> f64| {
        let mut v: Vec<f64> = common
            .iter()
            .map(|&k| coord(&board.corner_board_m(k).xy()))
            .collect();
        v.sort_by(f64::total_cmp);
        v.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        v.len()
    };
    if common.len() < min.max(4) || distinct(|p| p.x) < 2 || distinct(|p| p.y) < 2 {
        let why = Rejection::TooFewCommonCorners {
            common: common.len(),
            min,
        };
        *d = [Err(why.clone()), Err(why)];
        return;
    }
    for side in d.iter_mut().flatten() {
        let (ids, px): (Vec<usize>, Vec<[f64; 2]>) = side
            .corner_ids
            .iter()
            .zip(&side.corners_px)
            .filter(|(k, _)| common.binary_search(k).is_ok())
            .map(|(&k, &p)| (k, p))
            .unzip();
        side.corner_ids = ids;
        side.corners_px = px;
    }
}
