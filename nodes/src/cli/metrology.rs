//! `linematch metrology`: the VDI/VDE 2634-2 acceptance test on virtual artefacts
//! (sphere: PF, PS; ball bar: SD; plane: F), for the rough spacetime flow, the
//! refined flow as published (on the rough flow's pixels) and the refined flow with
//! completion; or, with `--scan-dir`, the figure of a mesh made elsewhere.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, ValueEnum};
use nalgebra::Point3;
use scan::io::{write_mask_png, AtomicDir, FlowImage};
use scan::matching::{MatchParams, Method};
use scan::metrics::artefact::{measure_artefact, ArtefactMeasurement, SEGMENT_BAND_M};
use scan::metrics::MAX_REJECTED_FRACTION;
use scan::pipeline::match_scan;
use scan::recon::triangulate_flow;
use scan::refine::restrict::PublishRule;
use scan::refine::{quadric_fit, PlaneFitParams, RefineModel, Refiner};
use scan::scene::artefacts::{
    Artefact, BALL_BAR_LENGTH_M, BALL_BAR_SPHERE_DIAMETER_M, PLANE_SIZE_M, SPHERE_DIAMETER_M,
};
use scan::sim::{Scan, Side};

use super::calibrated_rig::CalibratedRigArgs;
use super::common::{RenderArgs, RigArgs, UncertaintyOptions, ValidThreshold, SHIPPED_MODEL};
use super::metrology_dir;

#[derive(Args, Debug)]
pub struct MetrologyArgs {
    /// Output folder: metrology.json, metrology.md and per scan the valid-pixel masks
    /// of each variant (scans/<artefact>_<NN>/<variant>_valid.png); written atomically.
    #[arg(long, value_name = "DIR", required_unless_present = "scan_dir")]
    pub out: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
    /// LineMatchGAN model refining the rough flow (default: the shipped
    /// models/linematchgan.onnx); gives the variants <method>-refined (on the rough
    /// flow's pixels, as published by default) and <method>-refined-complete.
    #[arg(long, value_name = "MODEL", num_args = 0..=1, default_value = SHIPPED_MODEL,
          default_missing_value = SHIPPED_MODEL)]
    pub refine: PathBuf,
    /// Measure the rough flow only.
    #[arg(long)]
    pub no_refine: bool,
    /// ONNX Runtime intra-op threads, 0 = its default.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    #[command(flatten)]
    pub valid_threshold: ValidThreshold,
    /// Also measure the refinement bounded to this correction of each rough pixel (px;
    /// farther: the rough value): the variant <method>-refined-bounded.
    #[arg(long, value_name = "PX")]
    pub max_correction_px: Option<f32>,
    /// Also measure the rough flow and the refinement with the points above this
    /// standard uncertainty (mm, k = 1, scan::uncertainty) or of unknown uncertainty
    /// removed: the variants <method>-ubound and <method>-refined-ubound.
    #[arg(long, value_name = "MM")]
    pub max_uncertainty_mm: Option<f64>,
    /// Also measure the classical refiner, the edge-aware local plane fit with its
    /// default (validation-tuned) parameters, on the rough flow's pixels as the
    /// learned refinement is published: the variant <method>-planefit, the learned
    /// model's own classical base.
    #[arg(long)]
    pub classical: bool,
    /// Also measure the robust local quadric fit (scan::refine::quadric, with
    /// --quadric-params or its defaults) of the rough flow and of the published
    /// refinement, on their own pixels: the variants <method>-quadfit and
    /// <method>-refined-quadfit.
    #[arg(long)]
    pub quadric: bool,
    #[command(flatten)]
    pub quadric_params: super::common::QuadricParamsArg,
    /// Artefact positions: full = the guideline's (sphere 10, ball bar 7, plane 6),
    /// small = 2 of each (a quick check).
    #[arg(long, value_enum, default_value_t = PositionsArg::Full)]
    pub positions: PositionsArg,
    /// Artefacts to measure (comma separated).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [ArtefactArg::Sphere, ArtefactArg::Ballbar, ArtefactArg::Plane])]
    pub artefacts: Vec<ArtefactArg>,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub calibration: CalibratedRigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Seed of the sensor noise (scan k uses seed + k).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Fit a mesh made elsewhere instead of simulating: every DIR/results/*/mesh.ply
    /// (a `linematch scan` folder; its own mesh.ply is the ground truth), else
    /// DIR/mesh.ply (mesh_publisher's scan_NNNN/), else every DIR/*/mesh.ply (a
    /// folder of scan_NNNN/), or a .ply/.stl/.obj file.
    /// Every vertex is the artefact's (no segmentation: crop the mesh first).
    #[arg(long, value_name = "DIR", conflicts_with = "out")]
    pub scan_dir: Option<PathBuf>,
    /// The artefact the --scan-dir mesh shows.
    #[arg(long, value_enum, requires = "scan_dir")]
    pub artefact: Option<ArtefactArg>,
    /// Nominal sphere diameter of --scan-dir, mm (for PS; a ball bar's spheres).
    #[arg(long, value_name = "MM", requires = "scan_dir")]
    pub diameter_mm: Option<f64>,
    /// Nominal ball-bar centre distance of --scan-dir, mm (for SD).
    #[arg(long, value_name = "MM", requires = "scan_dir")]
    pub length_mm: Option<f64>,
    /// Units of the --scan-dir mesh in metres per unit (0.001 for millimetres).
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "M_PER_UNIT",
        requires = "scan_dir"
    )]
    pub mesh_scale: f64,
    /// With --scan-dir: print JSON instead of the Markdown table.
    #[arg(long, requires = "scan_dir")]
    pub json: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PositionsArg {
    /// The guideline's counts: sphere 10, ball bar 7, plane 6.
    Full,
    /// Two positions of each artefact.
    Small,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum ArtefactArg {
    /// Ø 60 mm sphere: PF, PS.
    Sphere,
    /// Two Ø 30 mm spheres 200 mm apart: SD.
    Ballbar,
    /// 200 × 150 mm plane: F.
    Plane,
}

impl ArtefactArg {
    pub fn artefact(self) -> Artefact {
        match self {
            ArtefactArg::Sphere => Artefact::Sphere,
            ArtefactArg::Ballbar => Artefact::BallBar,
            ArtefactArg::Plane => Artefact::Plane,
        }
    }
}

/// One variant's result on one scan.
#[derive(serde::Serialize)]
struct VariantResult {
    variant: String,
    /// Pixels with flow (before segmentation).
    valid_pixels: usize,
    #[serde(flatten)]
    measurement: ArtefactMeasurement,
}

#[derive(serde::Serialize)]
struct ScanResult {
    artefact: &'static str,
    position: usize,
    pose: scan::scene::Pose,
    seed: u64,
    seconds: f64,
    variants: Vec<VariantResult>,
}

fn finite_points(flow: &FlowImage, rig: &scan::rig::Rig) -> anyhow::Result<Vec<Point3<f64>>> {
    let cloud = triangulate_flow(rig, flow, None)?;
    Ok(cloud
        .valid_points()
        .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
        .collect())
}

fn valid_count(flow: &FlowImage) -> usize {
    flow.data
        .iter()
        .filter(|f| f[0].is_finite() && f[1].is_finite())
        .count()
}

pub fn run(a: MetrologyArgs) -> anyhow::Result<()> {
    if let Some(dir) = &a.scan_dir {
        if a.calibration.is_calibrated() {
            return Err(bad(
                "--scan-dir",
                "a mesh made elsewhere is measured as it is: --calibrated-rig and --calibrate-first apply to simulated scans".into(),
            ));
        }
        return metrology_dir::run(dir, &a);
    }
    let Some(out_path) = a.out.clone() else {
        return Err(bad("--out", "give --out DIR (or --scan-dir DIR)".into()));
    };
    let rig = a.rig.load()?;
    let given = a.calibration.load_given(&rig)?;
    let mut model = if a.no_refine {
        None
    } else {
        let mut m = RefineModel::load(&a.refine, a.threads)?;
        a.valid_threshold.apply(&mut m)?;
        Some(m)
    };
    let rough_name = model
        .as_ref()
        .map_or("spacetime", |m| m.contract().rough_method.as_str())
        .to_string();
    let method = Method::from_name(&rough_name).ok_or_else(|| {
        bad(
            "--refine",
            format!("the model expects `{rough_name}` rough flow, which no matcher gives"),
        )
    })?;
    let mut variants = vec![rough_name.clone()];
    if model.is_some() {
        variants.push(format!("{rough_name}-refined"));
        variants.push(format!("{rough_name}-refined-complete"));
        if a.max_correction_px.is_some() {
            variants.push(format!("{rough_name}-refined-bounded"));
        }
    }
    let uncertainty = UncertaintyOptions {
        max_uncertainty_mm: a.max_uncertainty_mm,
    };
    if a.max_uncertainty_mm.is_some() {
        variants.push(format!("{rough_name}-ubound"));
        if model.is_some() {
            variants.push(format!("{rough_name}-refined-ubound"));
        }
    }
    if a.classical {
        variants.push(format!("{rough_name}-planefit"));
    }
    if a.quadric {
        variants.push(format!("{rough_name}-quadfit"));
        if model.is_some() {
            variants.push(format!("{rough_name}-refined-quadfit"));
        }
    }
    let mut artefacts: Vec<Artefact> = Vec::new();
    for x in &a.artefacts {
        if !artefacts.contains(&x.artefact()) {
            artefacts.push(x.artefact());
        }
    }
    let full = a.positions == PositionsArg::Full;
    let plan: Vec<(Artefact, usize, scan::scene::Pose)> = artefacts
        .iter()
        .flat_map(|&art| {
            art.positions(full)
                .into_iter()
                .enumerate()
                .map(move |(i, p)| (art, i, p))
        })
        .collect();
    let out = AtomicDir::new(&out_path, a.force)?;
    let started = std::time::Instant::now();
    // Rendering uses `rig`, the true one; matching, triangulation and the points'
    // frame use `est` (the true rig without a calibration).
    let est = a
        .calibration
        .resolve(given, &rig, a.seed, &out.path().join("calibration"))?
        .unwrap_or_else(|| rig.clone());
    let mut scans: Vec<ScanResult> = Vec::new();
    for (k, (art, position, pose)) in plan.iter().enumerate() {
        let t0 = std::time::Instant::now();
        let seed = a.seed.wrapping_add(k as u64);
        let label = format!("{}_{position:02}", art.name());
        eprintln!(
            "[{}/{}] {label}: rendering at {}x{} px…",
            k + 1,
            plan.len(),
            rig.left.width_px,
            rig.left.height_px
        );
        let scene = art.scene(*pose, seed);
        let mut sim = Scan::render(&rig, &scene, &a.render.params(seed))
            .with_context(|| format!("rendering {label}"))?;
        sim.rig = est.clone();
        let rough = match_scan(&sim, method, &MatchParams::default(), false, &mut || {})
            .with_context(|| format!("matching {label}"))?
            .flow;
        let mut flows: Vec<FlowImage> = vec![rough.clone()];
        // The refiners' inputs, rendered once for both.
        let textures = (model.is_some() || a.classical)
            .then(|| (sim.texture(Side::Left), sim.texture(Side::Right)));
        // A refiner's output as it is published by default: on the rough flow's
        // pixels, bounded to `max_correction_px` when given.
        let publish = |output: scan::refine::RefinerOutput, max_correction_px| {
            let rule = PublishRule {
                complete_holes: false,
                max_correction_px,
            };
            output.published(&rough, rule).map(|o| o.flow)
        };
        if let (Some(m), Some((left, right))) = (model.as_mut(), &textures) {
            let refined = m
                .refine(&rough, left, right)
                .with_context(|| format!("refining {label} with {}", m.path().display()))?;
            let output = scan::refine::RefinerOutput {
                flow: refined.flow.clone(),
                unmasked: None,
            };
            let restricted = publish(output.clone(), None)?;
            let bounded = a
                .max_correction_px
                .map(|b| publish(output.clone(), Some(b)))
                .transpose()?;
            flows.push(restricted);
            flows.push(refined.flow);
            flows.extend(bounded);
        }
        if a.max_uncertainty_mm.is_some() {
            flows.push(uncertainty.apply(&est, &rough_name, rough.clone(), &rough)?);
            if model.is_some() {
                let refined_name = format!("{rough_name}-refined");
                flows.push(uncertainty.apply(&est, &refined_name, flows[1].clone(), &rough)?);
            }
        }
        if let (true, Some((left, right))) = (a.classical, &textures) {
            let fitted = Refiner::PlaneFit(PlaneFitParams::default())
                .apply(&rough, left, right)
                .with_context(|| format!("plane fit of {label}"))?;
            flows.push(publish(fitted, None)?);
        }
        if a.quadric {
            // Texture-blind (the CLI's parameters have no texture weight): the fit
            // needs no textures, so none are rendered for it.
            let p = a.quadric_params.get();
            let of_rough = quadric_fit(&rough, None, &p);
            let of_refined = model.is_some().then(|| quadric_fit(&flows[1], None, &p));
            flows.push(of_rough);
            flows.extend(of_refined);
        }
        // The true geometry in the left-camera frame as the rig that triangulates
        // knows it, the points' frame (segmentation only: the figures are fits).
        let truth = art
            .truth()
            .transformed(&(est.left_from_rig() * pose.rig_from_object()));
        let dir = out.path().join("scans").join(&label);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut results = Vec::new();
        for (name, flow) in variants.iter().zip(&flows) {
            write_mask_png(
                &dir.join(format!("{name}_valid.png")),
                flow.width,
                flow.height,
                |i| flow.data[i][0].is_finite() && flow.data[i][1].is_finite(),
            )?;
            let points = finite_points(flow, &est)?;
            let measurement = measure_artefact(&truth, &points, SEGMENT_BAND_M)
                .with_context(|| format!("measuring {label}, {name}"))?;
            let figures: Vec<String> = measurement
                .figures
                .iter()
                .map(|(n, v)| format!("{n} {v:.4}"))
                .collect();
            eprintln!(
                "    {name:>28}: {} ({} points, {} rejected, {} outside the segment)",
                figures.join(", "),
                measurement.points,
                measurement.rejected,
                measurement.outside_segment
            );
            results.push(VariantResult {
                variant: name.clone(),
                valid_pixels: valid_count(flow),
                measurement,
            });
        }
        scans.push(ScanResult {
            artefact: art.name(),
            position: *position,
            pose: *pose,
            seed,
            seconds: t0.elapsed().as_secs_f64(),
            variants: results,
        });
    }
    let worst = worst_cases(&scans, &variants);
    let positions: BTreeMap<&str, usize> = artefacts
        .iter()
        .map(|art| (art.name(), art.positions(full).len()))
        .collect();
    let md = table_markdown(&worst, &variants, &positions, &a, &rig);
    let json = serde_json::json!({
        "guideline": "VDI/VDE 2634 Part 2 on virtual artefacts (simulator ground truth)",
        "rig": a.calibration.note(),
        "calibrated_rig": a.calibration.calibrated_rig.as_ref().map(|p| p.display().to_string()),
        "calibrate_first_views": a.calibration.calibrate_first,
        "calibration_board": a.calibration.calibration_board.as_ref().map(|p| p.display().to_string()),
        "image_px": [rig.left.width_px, rig.left.height_px],
        "scale": a.rig.scale,
        "sim_params": a.render.params(a.seed),
        "model": model.as_ref().map(|m| m.path().display().to_string()),
        "valid_threshold_logit": a.valid_threshold.valid_threshold,
        "quadric_params": a.quadric.then(|| a.quadric_params.get()),
        "variants": variants,
        "max_rejected_fraction": MAX_REJECTED_FRACTION,
        "segment_band_mm": SEGMENT_BAND_M * 1e3,
        "artefacts": {
            "sphere": {"diameter_mm": SPHERE_DIAMETER_M * 1e3},
            "ballbar": {"sphere_diameter_mm": BALL_BAR_SPHERE_DIAMETER_M * 1e3, "length_mm": BALL_BAR_LENGTH_M * 1e3},
            "plane": {"width_mm": PLANE_SIZE_M.0 * 1e3, "height_mm": PLANE_SIZE_M.1 * 1e3},
        },
        "positions": positions,
        "scans": scans,
        "worst": worst,
        "seconds": started.elapsed().as_secs_f64(),
    });
    std::fs::write(
        out.path().join("metrology.json"),
        serde_json::to_string_pretty(&json)?,
    )
    .context("writing metrology.json")?;
    std::fs::write(out.path().join("metrology.md"), &md).context("writing metrology.md")?;
    let dir = out.commit()?;
    println!("{md}\nwrote {}", dir.display());
    Ok(())
}

pub(super) fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.to_string(),
        reason,
    }
    .into()
}

/// The figures in table order: name, key, artefact.
const FIGURES: [(&str, &str, &str); 4] = [
    ("PF, probing error form", "PF_mm", "sphere"),
    ("PS, probing error size", "PS_mm", "sphere"),
    ("SD, sphere-spacing error", "SD_mm", "ballbar"),
    ("F, flatness error", "F_mm", "plane"),
];

/// Worst case over positions of each figure and variant: the largest value (PF, F)
/// or the largest magnitude, sign kept (PS, SD), with where it was.
type Worst = BTreeMap<String, BTreeMap<String, serde_json::Value>>;

fn worst_cases(scans: &[ScanResult], variants: &[String]) -> Worst {
    let mut worst: Worst = BTreeMap::new();
    for (_, key, artefact) in FIGURES {
        for v in variants {
            let mut best: Option<(f64, usize, usize)> = None;
            for s in scans.iter().filter(|s| s.artefact == artefact) {
                let Some(r) = s.variants.iter().find(|r| &r.variant == v) else {
                    continue;
                };
                let Some(x) = r.measurement.figure(key) else {
                    continue;
                };
                if best.is_none_or(|(b, _, _)| x.abs() > b.abs()) {
                    best = Some((x, s.position, r.measurement.points));
                }
            }
            if let Some((x, position, points)) = best {
                worst.entry(key.to_string()).or_default().insert(
                    v.clone(),
                    serde_json::json!({"value_mm": x, "position": position, "points": points}),
                );
            }
        }
    }
    worst
}

fn table_markdown(
    worst: &Worst,
    variants: &[String],
    positions: &BTreeMap<&str, usize>,
    a: &MetrologyArgs,
    rig: &scan::rig::Rig,
) -> String {
    let mut s = format!(
        "# VDI/VDE 2634-2 on virtual artefacts\n\n{}x{} px (scale {}), default physics with {}, \
         seed {}. {} Worst case over positions (mm; PS and SD signed: the largest \
         magnitude). Least-squares fits after rejecting up to 0.3 % of the points; each sphere's and the plane's \
         points segmented within {} mm of the true surface.\n\n| figure (mm) |",
        rig.left.width_px,
        rig.left.height_px,
        a.rig.scale,
        a.render.params(a.seed).effects_summary(),
        a.seed,
        a.calibration.note(),
        SEGMENT_BAND_M * 1e3
    );
    for v in variants {
        s += &format!(" {v} |");
    }
    s += "\n|---|";
    s += &"---|".repeat(variants.len());
    s += "\n";
    for (title, key, artefact) in FIGURES {
        let Some(row) = worst.get(key) else { continue };
        s += &format!(
            "| {title} (worst of {}) |",
            positions.get(artefact).copied().unwrap_or(0)
        );
        for v in variants {
            match row.get(v).and_then(|x| x["value_mm"].as_f64()) {
                Some(x) => s += &format!(" {x:.4} |"),
                None => s += " – |",
            }
        }
        s += "\n";
    }
    s
}

/// Reads the `mesh.ply` files a `--scan-dir` names (see [`MetrologyArgs::scan_dir`]).
pub(super) fn meshes_in(dir: &Path) -> anyhow::Result<Vec<(String, PathBuf)>> {
    if dir.is_file() {
        return Ok(vec![(dir.display().to_string(), dir.to_path_buf())]);
    }
    if !dir.is_dir() {
        return Err(bad(
            "--scan-dir",
            format!("{} is neither a folder nor a mesh file", dir.display()),
        ));
    }
    // A `linematch scan` folder's own mesh.ply is its ground truth: its results
    // come first.
    let results = dir.join("results");
    if !results.is_dir() && dir.join("mesh.ply").is_file() {
        return Ok(vec![(".".into(), dir.join("mesh.ply"))]);
    }
    let mut found = Vec::new();
    for sub in [results, dir.to_path_buf()] {
        if !found.is_empty() {
            break;
        }
        let Ok(entries) = std::fs::read_dir(&sub) else {
            continue;
        };
        for e in entries.flatten() {
            let p = e.path().join("mesh.ply");
            if p.is_file() {
                let rel = p
                    .parent()
                    .and_then(|d| d.strip_prefix(dir).ok())
                    .map(|d| d.display().to_string())
                    .unwrap_or_default();
                found.push((rel, p));
            }
        }
    }
    found.sort();
    if found.is_empty() {
        return Err(bad(
            "--scan-dir",
            format!(
                "no mesh.ply in {0}, {0}/results/*/ or {0}/*/ (give a folder from linematch scan or \
                 mesh_publisher, or a mesh file)",
                dir.display()
            ),
        ));
    }
    Ok(found)
}
