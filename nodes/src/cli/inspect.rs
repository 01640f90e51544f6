//! `linematch inspect`: a scan against the part's CAD → pass / fail / uncertain.
//! Thin: parse, resolve the scan folder's mesh, call the inspect crate, write.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::InspectOptions;
use scan::io::AtomicDir;
use scan::scene::{load_mesh_with_vertex_scalar, Pose};

#[derive(Args, Debug)]
pub struct InspectArgs {
    /// The scan: a mesh file (metres), a mesh_publisher `scan_NNNN/` folder
    /// (its mesh.ply) or a `linematch scan` output folder (results/<method>/mesh.ply,
    /// the refined one when present).
    #[arg(long, value_name = "PATH")]
    pub scan: PathBuf,
    /// The reference CAD mesh (.stl, .ply, .obj).
    #[arg(long, value_name = "CAD")]
    pub reference: PathBuf,
    /// Global tolerance ±MM (simple decision rule, 4 mm² minimum defect area).
    #[arg(
        long,
        value_name = "MM",
        required_unless_present = "spec",
        conflicts_with = "spec",
        allow_negative_numbers = true
    )]
    pub tolerance: Option<f64>,
    /// Tolerance spec YAML (units, bands, regions, critical coverage, decision rule).
    #[arg(long, value_name = "SPEC.yaml")]
    pub spec: Option<PathBuf>,
    /// Reference units in metres per file unit (0.001 for millimetres); default:
    /// detected from its size, with a warning.
    #[arg(long, value_name = "S")]
    pub reference_scale: Option<f64>,
    /// Where the reference's origin sits in the scan frame, "x,y,z,yaw,pitch,roll"
    /// (metres, degrees; sim --pose's convention). Default: a global search.
    #[arg(long, value_name = "POSE", allow_hyphen_values = true)]
    pub pose_guess: Option<String>,
    /// Output folder (inspection.json, deviation.ply, report.md, report.html,
    /// deviation_map.png, histogram.svg; written atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
    /// Results database the part is recorded in: a SQLite file (`PATH` or
    /// `sqlite:PATH`, created when missing) or `postgres://user:pass@host:port/db`
    /// (also postgresql://). Default: `results.sqlite` beside the output folder
    /// (`DIR/../results.sqlite`), so the parts inspected into one folder share
    /// one database.
    #[arg(long, value_name = "URL", conflicts_with = "no_db")]
    pub db: Option<String>,
    /// Record nothing in a database.
    #[arg(long)]
    pub no_db: bool,
    /// The part's id in the database; default: the scan's file or folder name.
    #[arg(long, value_name = "ID")]
    pub part_id: Option<String>,
    /// The production run / batch the part belongs to (`linematch spc --run`).
    #[arg(long, value_name = "ID", default_value = "")]
    pub run: String,
}

/// The default database of an output folder: `results.sqlite` beside it.
pub fn default_db(out: &Path) -> PathBuf {
    let abs = std::path::absolute(out).unwrap_or_else(|_| out.to_path_buf());
    abs.parent()
        .map(|p| p.join("results.sqlite"))
        .unwrap_or_else(|| PathBuf::from("results.sqlite"))
}

/// Records the part; the error says what was written already.
fn record(
    a: &InspectArgs,
    report: &inspect::Inspection,
    scan_path: &Path,
    dir: &Path,
) -> anyhow::Result<Option<String>> {
    if a.no_db {
        return Ok(None);
    }
    let db =
        a.db.clone()
            .unwrap_or_else(|| default_db(&a.out).display().to_string());
    let part_id = a.part_id.clone().unwrap_or_else(|| {
        a.scan
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| a.scan.display().to_string())
    });
    let rec = results::PartRecord::from_inspection(
        report,
        &part_id,
        &a.run,
        chrono::Utc::now(),
        &scan_path.display().to_string(),
        &a.reference.display().to_string(),
        Some(dir),
    );
    let stored = results::Store::open(&db).and_then(|mut s| {
        let id = s.insert(&rec)?;
        Ok((s.location().display(), id))
    });
    match stored {
        Ok((loc, id)) => Ok(Some(format!("recorded part `{part_id}` as #{id} in {loc}"))),
        Err(e) => Err(anyhow::Error::new(e).context(format!(
            "the verdict and report were written to {}, but the part was not recorded in the results database",
            dir.display()
        ))),
    }
}

fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.into(),
        reason,
    }
    .into()
}

/// The mesh file of a scan path, and how it was chosen.
fn resolve_scan(path: &Path) -> anyhow::Result<(PathBuf, String)> {
    if path.is_file() {
        return Ok((path.to_path_buf(), "the given mesh".into()));
    }
    if !path.is_dir() {
        return Err(bad("--scan", format!("{} does not exist", path.display())));
    }
    let results = path.join("results");
    if results.is_dir() {
        // `linematch scan` output: mesh.ply at the top is the ground truth, not the scan.
        let mut dirs: Vec<PathBuf> = std::fs::read_dir(&results)
            .with_context(|| format!("reading {}", results.display()))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.join("mesh.ply").is_file())
            .collect();
        dirs.sort();
        let rough = std::fs::read_to_string(path.join("meta.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|v| v["rough_flow_method"].as_str().map(String::from));
        let name = |p: &PathBuf| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default()
        };
        let pick = dirs
            .iter()
            .find(|p| Some(name(p)) == rough.as_ref().map(|r| format!("{r}-refined")))
            .or_else(|| dirs.iter().find(|p| name(p).ends_with("-refined")))
            .or_else(|| dirs.iter().find(|p| Some(name(p)) == rough))
            .or_else(|| dirs.first());
        return match pick {
            Some(d) => {
                let n = name(d);
                let why = if n.ends_with("-refined") {
                    "the refined result".to_string()
                } else {
                    format!("the {n} result; no refined result in results/")
                };
                Ok((d.join("mesh.ply"), why))
            }
            None => Err(bad(
                "--scan",
                format!("{} has no results/<method>/mesh.ply", path.display()),
            )),
        };
    }
    let m = path.join("mesh.ply");
    if m.is_file() {
        return Ok((m, "the scan folder's mesh".into()));
    }
    Err(bad(
        "--scan",
        format!(
            "{} holds neither mesh.ply (mesh_publisher) nor results/<method>/mesh.ply (linematch scan)",
            path.display()
        ),
    ))
}

/// The scan's per-vertex standard uncertainty (mm, k = 1) from the values of a
/// PLY's `uncertainty` vertex property (metres; mesh_publisher writes it with
/// `max_uncertainty_mm`), `None` when the file has none. NaN means unknown; a
/// negative or infinite value is an error naming the vertex.
/// (The values come from the same parse as the mesh: one per vertex.)
fn vertex_sigma_mm(
    scan_path: &Path,
    sigma_m: Option<Vec<f64>>,
) -> anyhow::Result<Option<Vec<f64>>> {
    let Some(sigma_m) = sigma_m else {
        return Ok(None);
    };
    if let Some((i, v)) = sigma_m
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_nan() && !(v.is_finite() && **v >= 0.0))
    {
        return Err(bad(
            "--scan",
            format!(
                "{}: vertex {i}'s uncertainty is {v} m (must be at least 0, or NaN for unknown)",
                scan_path.display()
            ),
        ));
    }
    let known = sigma_m.iter().filter(|v| !v.is_nan()).count();
    eprintln!(
        "per-point uncertainty: the scan's `{}` property ({known} of {} vertices known); under decision_rule guard_banded each point's U is at least 2σ",
        scan::io::PLY_UNCERTAINTY,
        sigma_m.len()
    );
    Ok(Some(sigma_m.iter().map(|v| v * 1e3).collect()))
}

pub fn run(a: InspectArgs) -> anyhow::Result<()> {
    let spec = match (&a.tolerance, &a.spec) {
        (Some(t), None) => Spec::symmetric(*t)?,
        (None, Some(p)) => Spec::load(p)?,
        _ => {
            return Err(bad(
                "arguments",
                "give exactly one of --tolerance or --spec".into(),
            ))
        }
    };
    let guess = match &a.pose_guess {
        Some(p) => Some(
            Pose::parse(p)
                .ok_or_else(|| {
                    bad(
                        "--pose-guess",
                        format!("expected 6 numbers x,y,z,yaw,pitch,roll, got `{p}`"),
                    )
                })?
                .rig_from_object()
                .inverse(),
        ),
        None => None,
    };
    let (scan_path, why) = resolve_scan(&a.scan)?;
    let out = AtomicDir::new(&a.out, a.force)?;
    eprintln!("scan: {} ({why})", scan_path.display());
    let (scan_mesh, sigma_m) =
        load_mesh_with_vertex_scalar(&scan_path, 1.0, scan::io::PLY_UNCERTAINTY)
            .context("loading --scan")?;
    let reference = Reference::load(&a.reference, a.reference_scale)?;
    if let Some(w) = reference.warning() {
        eprintln!("warning: {w}");
    }
    let vertex_sigma_mm = vertex_sigma_mm(&scan_path, sigma_m)?;
    let opt = InspectOptions {
        reference_from_scan_guess: guess,
        vertex_sigma_mm,
        ..Default::default()
    };
    let started = std::time::Instant::now();
    let (report, points) = inspect::inspect(&scan_mesh, &reference, &spec, &opt)?;
    let secs = started.elapsed().as_secs_f64();
    inspect::output::write_outputs(
        out.path(),
        &report,
        &scan_mesh,
        &points,
        &reference.mesh,
        &scan_path.display().to_string(),
        &a.reference.display().to_string(),
    )?;
    let dir = out.commit()?;
    let recorded = record(&a, &report, &scan_path, &dir);
    println!(
        "{}: {}\nalignment rms {:.4} mm, overlap {:.1} %, {} defect(s), {:.2} s\nwrote {}",
        report.verdict,
        report.reason,
        report.alignment.rms_mm,
        100.0 * report.alignment.overlap,
        report.defects.len(),
        secs,
        dir.join("report.html").display()
    );
    if let Some(line) = recorded? {
        println!("{line}");
    }
    Ok(())
}
