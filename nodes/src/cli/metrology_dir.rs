//! `linematch metrology --scan-dir DIR --artefact …`: the VDI/VDE 2634-2 figure of
//! meshes made elsewhere (mesh_publisher's scan_NNNN/mesh.ply, a `linematch scan`
//! folder's results/*/mesh.ply, any mesh file). Every vertex counts as the
//! artefact's: there is no ground truth to segment by, so crop the mesh first. A
//! ball bar's vertices are split into two clusters (two-means).

use std::path::Path;

use nalgebra::Point3;
use scan::metrics::{
    ball_bar_figures, plane_figures, sphere_figures, two_clusters, MAX_REJECTED_FRACTION,
};
use scan::scene::artefacts::Artefact;
use scan::scene::load_mesh;

use super::metrology::{bad, meshes_in, MetrologyArgs};

/// A positive, finite length in mm given on the command line, in metres.
fn nominal_m(what: &str, mm: Option<f64>) -> anyhow::Result<Option<f64>> {
    match mm {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(bad(
            what,
            format!("must be a positive length in mm, got {v}"),
        )),
        _ => Ok(mm.map(|v| v * 1e-3)),
    }
}

pub fn run(dir: &Path, a: &MetrologyArgs) -> anyhow::Result<()> {
    let Some(artefact) = a.artefact.map(|x| x.artefact()) else {
        return Err(bad(
            "--artefact",
            "--scan-dir needs --artefact sphere|ballbar|plane (what the mesh shows)".into(),
        ));
    };
    let diameter_m = nominal_m("--diameter-mm", a.diameter_mm)?;
    let length_m = nominal_m("--length-mm", a.length_mm)?;
    if !(a.mesh_scale.is_finite() && a.mesh_scale > 0.0) {
        return Err(bad(
            "--mesh-scale",
            format!("must be positive, got {}", a.mesh_scale),
        ));
    }
    let mut rows = Vec::new();
    for (label, path) in meshes_in(dir)? {
        let mesh = load_mesh(&path, a.mesh_scale)?;
        let points: Vec<Point3<f64>> = mesh.vertices_m.clone();
        let context = || format!("fitting a {} to {}", artefact.name(), path.display());
        let json = match artefact {
            Artefact::Sphere => serde_json::to_value(
                sphere_figures(&points, diameter_m, MAX_REJECTED_FRACTION)
                    .map_err(anyhow::Error::from)
                    .map_err(|e| e.context(context()))?,
            )?,
            Artefact::Plane => serde_json::to_value(
                plane_figures(&points, MAX_REJECTED_FRACTION)
                    .map_err(anyhow::Error::from)
                    .map_err(|e| e.context(context()))?,
            )?,
            Artefact::BallBar => {
                let [p, q] =
                    two_clusters(&points).map_err(|e| anyhow::Error::from(e).context(context()))?;
                serde_json::to_value(
                    ball_bar_figures([&p, &q], diameter_m, length_m, MAX_REJECTED_FRACTION)
                        .map_err(|e| anyhow::Error::from(e).context(context()))?,
                )?
            }
        };
        rows.push(serde_json::json!({
            "mesh": label, "path": path, "vertices": points.len(), "figures": json,
        }));
    }
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::json!({
                "artefact": artefact.name(),
                "max_rejected_fraction": MAX_REJECTED_FRACTION,
                "nominal_diameter_mm": a.diameter_mm,
                "nominal_length_mm": a.length_mm,
                "meshes": rows,
            }))?
        );
        return Ok(());
    }
    let cell = |v: &serde_json::Value, k: &str| {
        v[k].as_f64().map_or("–".to_string(), |x| format!("{x:.4}"))
    };
    let mut s = match artefact {
        Artefact::Sphere => String::from(
            "| mesh | PF (mm) | PS (mm) | diameter (mm) | points | rejected |\n|---|---|---|---|---|---|\n",
        ),
        Artefact::BallBar => String::from(
            "| mesh | SD (mm) | length (mm) | PF sphere 1 / 2 (mm) | points | rejected |\n|---|---|---|---|---|---|\n",
        ),
        Artefact::Plane => {
            String::from("| mesh | F (mm) | points | rejected |\n|---|---|---|---|\n")
        }
    };
    for r in &rows {
        let f = &r["figures"];
        let mesh = r["mesh"].as_str().unwrap_or("");
        s += &match artefact {
            Artefact::Sphere => format!(
                "| {mesh} | {} | {} | {} | {} | {} |\n",
                cell(f, "form_error_mm"),
                cell(f, "size_error_mm"),
                cell(f, "diameter_mm"),
                f["points"],
                f["rejected"]
            ),
            Artefact::BallBar => {
                let sp = &f["spheres"];
                format!(
                    "| {mesh} | {} | {} | {} / {} | {} | {} |\n",
                    cell(f, "spacing_error_mm"),
                    cell(f, "length_mm"),
                    cell(&sp[0], "form_error_mm"),
                    cell(&sp[1], "form_error_mm"),
                    sp[0]["points"].as_u64().unwrap_or(0) + sp[1]["points"].as_u64().unwrap_or(0),
                    sp[0]["rejected"].as_u64().unwrap_or(0)
                        + sp[1]["rejected"].as_u64().unwrap_or(0)
                )
            }
            Artefact::Plane => format!(
                "| {mesh} | {} | {} | {} |\n",
                cell(f, "flatness_error_mm"),
                f["points"],
                f["rejected"]
            ),
        };
    }
    print!("{s}");
    Ok(())
}
