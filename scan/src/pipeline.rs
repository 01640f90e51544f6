//! The offline pipeline the CLI runs: simulator → matching → reconstruction →
//! metrics, and the files it writes. Nodes will call the same pieces one message
//! at a time.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::io::{
    save_png, write_flow_exr, write_mask_png, write_mesh_with_uncertainty, write_scalar_exr,
    FlowImage, MeshFormat,
};
use crate::matching::{MatchParams, MatchResult, Matcher, Method, Reference};
use crate::metrics::{epe, surface_distance, EpeStats, SurfaceStats};
use crate::recon::{grid_mesh, triangulate_flow, MeshParams, PointCloud};
use crate::rig::Rig;
use crate::scene::{Mesh, Tracer};
use crate::sim::{Scan, Side};
use crate::viz::{epe_per_pixel, flow_picture, heat_map};
use crate::{Error, Result};

/// Runs a matcher over the simulator's frames, streamed one pair at a time.
/// `normalise` uses the scan's black/white reference frames.
pub fn match_scan(
    scan: &Scan,
    method: Method,
    params: &MatchParams,
    normalise: bool,
    on_frame: &mut dyn FnMut(),
) -> Result<MatchResult> {
    let mut v = match_scan_methods(scan, &[method], params, normalise, on_frame)?;
    v.pop()
        .ok_or_else(|| Error::invalid("methods", "none given"))
}

/// Runs several matchers over one pass of the simulator's frames (each frame pair
/// is synthesised once and pushed to every matcher).
pub fn match_scan_methods(
    scan: &Scan,
    methods: &[Method],
    params: &MatchParams,
    normalise: bool,
    on_frame: &mut dyn FnMut(),
) -> Result<Vec<MatchResult>> {
    let reference = |s: Side| {
        let (b, w) = scan.reference_frames(s);
        Reference {
            black: b.into_raw(),
            white: w.into_raw(),
        }
    };
    let references = normalise.then(|| (reference(Side::Left), reference(Side::Right)));
    let mut matchers = Vec::new();
    for &method in methods {
        let mut m = Matcher::new(method, &scan.rig, scan.num_frames(), params)?;
        if let Some((l, r)) = &references {
            m = m.with_references(l.clone(), r.clone())?;
        }
        matchers.push(m);
    }
    let n = scan.cameras[0].width * scan.cameras[0].height;
    let mut scratch = [scan.scratch(Side::Left), scan.scratch(Side::Right)];
    let mut frames = [vec![0u8; n], vec![0u8; n]];
    for k in 0..scan.num_frames() {
        scan.frame_pair(k, &mut scratch, &mut frames);
        for m in &mut matchers {
            m.push(&frames[0], &frames[1])?;
        }
        on_frame();
    }
    matchers.into_iter().map(Matcher::finish).collect()
}

/// Accuracy of one flow field, in the terms of the paper's Table 2.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Evaluation {
    pub method: String,
    pub epe: EpeStats,
    pub surface: SurfaceStats,
    pub points: usize,
    pub triangles: usize,
}

/// Reconstruction and metrics of a flow field.
pub struct Reconstruction {
    pub cloud: PointCloud,
    pub mesh: Mesh,
    pub evaluation: Evaluation,
    /// Per-pixel surface distance, mm (NaN where no point).
    pub sd_mm: Vec<f64>,
}

/// Triangulates `flow`, meshes it and measures it against ground truth.
pub fn reconstruct_and_measure(
    rig: &Rig,
    method: &str,
    flow: &FlowImage,
    truth: &FlowImage,
    reference: &Tracer,
    mesh_params: &MeshParams,
) -> Result<Reconstruction> {
    let cloud = triangulate_flow(rig, flow, None)?;
    let mesh = grid_mesh(&cloud, rig.left.fx_px, mesh_params);
    let (evaluation, sd_mm) = measure(method, flow, truth, &cloud, &mesh, reference)?;
    Ok(Reconstruction {
        evaluation,
        cloud,
        mesh,
        sd_mm,
    })
}

/// Measures a reconstruction already made (`cloud` triangulated from `flow`,
/// `mesh` meshed from `cloud`) against ground truth: the same figures as
/// [`reconstruct_and_measure`] without triangulating again. Returns the
/// evaluation and the per-pixel surface distance (mm, NaN where no point).
pub fn measure(
    method: &str,
    flow: &FlowImage,
    truth: &FlowImage,
    cloud: &PointCloud,
    mesh: &Mesh,
    reference: &Tracer,
) -> Result<(Evaluation, Vec<f64>)> {
    let e = epe(flow, truth)?;
    let (surface, sd_mm) = surface_distance(&cloud.points_m, reference);
    Ok((
        Evaluation {
            method: method.to_string(),
            epe: e,
            surface,
            points: cloud.valid_count(),
            triangles: mesh.triangles.len(),
        },
        sd_mm,
    ))
}

/// Writes a flow field as `A.exr`-style EXR plus its validity mask.
pub fn write_flow_with_mask(dir: &Path, stem: &str, flow: &FlowImage) -> Result<()> {
    write_flow_exr(&dir.join(format!("{stem}.exr")), flow)?;
    write_mask_png(
        &dir.join(format!("{stem}_valid.png")),
        flow.width,
        flow.height,
        |i| flow.data[i][0].is_finite(),
    )
}

/// Writes a matcher's output into `dir`: `A.exr`, `A_valid.png`,
/// `A_confidence.exr` (peak contrast, DN) and the colour-coded `flow.png`.
pub fn write_match_outputs(dir: &Path, result: &MatchResult) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let flow = &result.flow;
    write_flow_with_mask(dir, "A", flow)?;
    write_scalar_exr(
        &dir.join("A_confidence.exr"),
        "confidence",
        flow.width,
        flow.height,
        &result.confidence,
    )?;
    save_png(&dir.join("flow.png"), &flow_picture(flow))
}

/// Writes `mesh` in every format of `formats` as `dir/mesh.EXT` (`mesh_ascii.ply` for ASCII PLY).
pub fn write_mesh_formats(dir: &Path, mesh: &Mesh, formats: &[MeshFormat]) -> Result<()> {
    write_mesh_formats_with_uncertainty(dir, mesh, formats, None)
}

/// [`write_mesh_formats`], the PLY files with each vertex's standard
/// uncertainty (m, k = 1) as the vertex property `uncertainty` when given
/// ([`crate::io::write_mesh_with_uncertainty`]).
pub fn write_mesh_formats_with_uncertainty(
    dir: &Path,
    mesh: &Mesh,
    formats: &[MeshFormat],
    vertex_sigma_m: Option<&[f32]>,
) -> Result<()> {
    for f in formats {
        let name = match f {
            MeshFormat::PlyBinary => "mesh.ply",
            MeshFormat::PlyAscii => "mesh_ascii.ply",
            MeshFormat::Stl => "mesh.stl",
            MeshFormat::Obj => "mesh.obj",
        };
        write_mesh_with_uncertainty(&dir.join(name), mesh, *f, vertex_sigma_m)?;
    }
    Ok(())
}

/// Writes one method's results into `dir`: match outputs, meshes, metrics, heat maps.
pub fn write_method_results(
    dir: &Path,
    result: &MatchResult,
    truth: &FlowImage,
    rec: &Reconstruction,
    formats: &[MeshFormat],
) -> Result<()> {
    write_match_outputs(dir, result)?;
    write_reconstruction_outputs(dir, &result.flow, truth, rec, formats)
}

/// Writes a refiner's output into `dir`: `B_hat.exr` + `B_hat_valid.png` (refined
/// flow, NaN invalid), `flow.png`, meshes, metrics and heat maps.
pub fn write_refined_results(
    dir: &Path,
    flow: &FlowImage,
    truth: &FlowImage,
    rec: &Reconstruction,
    formats: &[MeshFormat],
) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    write_flow_with_mask(dir, "B_hat", flow)?;
    save_png(&dir.join("flow.png"), &flow_picture(flow))?;
    write_reconstruction_outputs(dir, flow, truth, rec, formats)
}

/// Meshes, `metrics.json`, `epe.png` and `sd.png` of one flow's reconstruction.
fn write_reconstruction_outputs(
    dir: &Path,
    flow: &FlowImage,
    truth: &FlowImage,
    rec: &Reconstruction,
    formats: &[MeshFormat],
) -> Result<()> {
    write_mesh_formats(dir, &rec.mesh, formats)?;
    let metrics = serde_json::to_string_pretty(&rec.evaluation)
        .map_err(|e| Error::invalid("metrics", e.to_string()))?;
    std::fs::write(dir.join("metrics.json"), metrics)
        .map_err(|e| Error::io(dir.join("metrics.json"), e))?;
    let (w, h) = (flow.width, flow.height);
    // Heat maps saturate at fixed, documented scales so pictures compare across runs.
    save_png(
        &dir.join("epe.png"),
        &heat_map(w, h, &epe_per_pixel(flow, truth), 0.2),
    )?;
    save_png(&dir.join("sd.png"), &heat_map(w, h, &rec.sd_mm, 0.1))?;
    Ok(())
}

/// A Markdown table in the shape of the paper's Table 2.
pub fn table2_markdown(rows: &[(String, Vec<Evaluation>)]) -> String {
    let methods: Vec<String> = rows
        .first()
        .map(|r| r.1.iter().map(|e| e.method.clone()).collect())
        .unwrap_or_default();
    let mut s = String::from("| object |");
    for m in &methods {
        s += &format!(" EPE {m} (px) |");
    }
    for m in &methods {
        s += &format!(" SD {m} (mm) |");
    }
    for m in &methods {
        s += &format!(" coverage {m} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(3 * methods.len());
    s += "\n";
    for (obj, evals) in rows {
        s += &format!("| {obj} |");
        for e in evals {
            s += &format!(" {:.3} |", e.epe.mean_px);
        }
        for e in evals {
            s += &format!(" {:.4} |", e.surface.mean_mm);
        }
        for e in evals {
            s += &format!(" {:.1} % |", 100.0 * e.epe.coverage);
        }
        s += "\n";
    }
    s
}
