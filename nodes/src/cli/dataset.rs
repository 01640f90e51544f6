//! `linematch dataset generate`.

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::{Args, Subcommand};
use scan::dataset::{
    plan_samples, write_meta, write_sample, Physics, PlanOptions, SampleObject, SamplePlan,
    ShapeGenerator,
};
use scan::matching::{MatchParams, Method};
use scan::pipeline::{match_scan_methods, write_flow_with_mask};
use scan::rig::rig_to_yaml;
use scan::scene::Scene;
use scan::sim::Scan;

use super::calibrated_rig::CalibratedRigArgs;
use super::common::{progress, RenderArgs, RigArgs};

#[derive(Subcommand, Debug)]
pub enum DatasetCommand {
    /// Generate a dataset of simulated samples, split train/val/test by object.
    Generate(GenerateArgs),
}

/// Physics of the samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PhysicsArg {
    /// Default physics for every sample (with the render options below).
    Default,
    /// Each sample draws line width, projector blur, ambient, gloss, noise gain and
    /// exposure from the documented ranges (docs/simulator.md).
    Randomised,
    /// As randomised, and each sample also draws the effects of a real scanner
    /// (subsurface scattering, speckle, fixed pattern, black level, vibration, and
    /// interreflection for half of them) from docs/simulator.md's ranges.
    RandomisedField,
}

/// Procedural shape generator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ShapesArg {
    Parts,
    Sdf,
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Number of samples (80 % train, 10 % val, 10 % test).
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub samples: usize,
    /// Seed of the sample plan (objects, poses, textures, noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Physics per sample: the same plan (objects, poses, textures) either way.
    #[arg(long, value_enum, default_value_t = PhysicsArg::Default)]
    pub physics: PhysicsArg,
    /// Share of train samples that show a seeded procedural shape instead of a
    /// built-in training object, 0–1.
    #[arg(long, default_value_t = 0.5, value_name = "FRACTION")]
    pub procedural_fraction: f64,
    /// Procedural shape generator: `parts` (unions of displaced superquadrics and
    /// tori; the shipped model's data) or `sdf` (implicit solids with terraces, step
    /// blocks, through-holes and pockets, dual contouring).
    #[arg(long, value_enum, default_value_t = ShapesArg::Parts)]
    pub shapes: ShapesArg,
    /// Folder of the user's own meshes (.stl, .obj, .ply) to train on: they replace
    /// the built-in train/val objects (the last 10 % of the sorted files form val);
    /// the test split keeps the built-in test objects.
    #[arg(long, value_name = "DIR")]
    pub mesh_dir: Option<PathBuf>,
    /// Scale from the mesh files' units to metres (0.001 for millimetres).
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub mesh_scale: f64,
    #[command(flatten)]
    pub rig: RigArgs,
    /// A rig other than --rig to match with; each sample's rig.yaml is then the
    /// calibrated rig (what a cell knows) and true_rig.yaml the one it was rendered with.
    #[command(flatten)]
    pub calibration: CalibratedRigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Generate only the samples of this split (train, val or test) of the plan,
    /// e.g. a default-physics copy of a randomised dataset's test split.
    #[arg(long, value_name = "SPLIT", value_parser = parse_split)]
    pub only_split: Option<scan::dataset::Split>,
    /// Also write frame sequences (large: 2 × N PNG per sample).
    #[arg(long)]
    pub frames: bool,
    /// Output dataset folder. It is written as OUT.partial/ and renamed when complete.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder (and any unfinished OUT.partial/) if it exists.
    #[arg(long)]
    pub force: bool,
    /// Continue an interrupted run in OUT.partial/ (same arguments): finished samples
    /// are kept, the rest are generated.
    #[arg(long)]
    pub resume: bool,
}

pub fn run(cmd: DatasetCommand) -> anyhow::Result<()> {
    match cmd {
        DatasetCommand::Generate(a) => generate(a),
    }
}

fn parse_split(s: &str) -> Result<scan::dataset::Split, String> {
    scan::dataset::Split::from_name(s)
        .ok_or_else(|| format!("unknown split `{s}` (train, val, test)"))
}

fn invalid(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.into(),
        reason,
    }
    .into()
}

/// The mesh files of `--mesh-dir`, sorted.
fn mesh_files(dir: &Path, scale: f64) -> anyhow::Result<Vec<(PathBuf, f64)>> {
    if !(scale.is_finite() && scale > 0.0) {
        return Err(invalid("--mesh-scale", format!("must be > 0, got {scale}")));
    }
    let rd = std::fs::read_dir(dir).map_err(|e| scan::Error::io(dir, e))?;
    let mut files = Vec::new();
    for entry in rd {
        let p = entry.map_err(|e| scan::Error::io(dir, e))?.path();
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_lowercase())
            .unwrap_or_default();
        if matches!(ext.as_str(), "stl" | "obj" | "ply") {
            files.push((p, scale));
        }
    }
    if files.is_empty() {
        return Err(invalid(
            "--mesh-dir",
            format!("{} holds no .stl, .obj or .ply file", dir.display()),
        ));
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    Ok(files)
}

fn scene_of(plan: &SamplePlan) -> anyhow::Result<Scene> {
    let material = scan::scene::Material {
        specular: plan.specular,
        ..scan::scene::Material::matte(plan.pattern, plan.material_seed)
    };
    let mut scene = match &plan.object {
        SampleObject::Builtin(o) => Scene::builtin(*o, plan.material_seed),
        SampleObject::Procedural { seed, generator } => {
            Scene::from_mesh(&plan.object.name(), generator.mesh(*seed), material.clone())
        }
        SampleObject::MeshFile { path, scale } => {
            let mesh = scan::scene::load_mesh(path, *scale)
                .with_context(|| format!("loading mesh {}", path.display()))?;
            Scene::from_mesh(&plan.object.name(), mesh, material.clone())
        }
    };
    scene.pose = plan.pose;
    scene.material = material;
    Ok(scene)
}

fn generate(a: GenerateArgs) -> anyhow::Result<()> {
    if a.samples == 0 {
        return Err(invalid("--samples", "must be at least 1".into()));
    }
    if !(0.0..=1.0).contains(&a.procedural_fraction) {
        return Err(invalid(
            "--procedural-fraction",
            format!("must be in 0–1, got {}", a.procedural_fraction),
        ));
    }
    let rig = a.rig.load()?;
    let given = a.calibration.load_given(&rig)?;
    let meshes = match &a.mesh_dir {
        Some(d) => mesh_files(d, a.mesh_scale)?,
        None => Vec::new(),
    };
    let options = PlanOptions {
        physics: match a.physics {
            PhysicsArg::Default => Physics::Default,
            PhysicsArg::Randomised => Physics::Randomised,
            PhysicsArg::RandomisedField => Physics::RandomisedField,
        },
        procedural_fraction: a.procedural_fraction,
        shape_generator: match a.shapes {
            ShapesArg::Parts => ShapeGenerator::Parts,
            ShapesArg::Sdf => ShapeGenerator::Sdf,
        },
        meshes,
    };
    // What makes a run resumable: the same plan and renderer.
    let fingerprint = serde_json::json!({
        "samples": a.samples, "seed": a.seed, "physics": format!("{:?}", a.physics),
        "procedural_fraction": a.procedural_fraction,
        "shapes": format!("{:?}", a.shapes),
        "meshes": options.meshes.iter().map(|(p, s)| format!("{}@{s}", p.display())).collect::<Vec<_>>(),
        "rig": rig_to_yaml(&rig), "render": a.render.params(0), "frames": a.frames,
        "only_split": a.only_split.map(|s| s.name()),
        "calibrated_rig": given.rig.as_ref().map(rig_to_yaml),
        "calibrate_first": a.calibration.calibrate_first,
        "calibration_board": given.board.to_yaml(),
    });
    if a.out.exists() && !a.force {
        return Err(invalid(
            "output folder",
            format!(
                "{} already exists (pass --force to replace it)",
                a.out.display()
            ),
        ));
    }
    let partial = PathBuf::from(format!("{}.partial", a.out.display()));
    let plan_file = partial.join("plan.json");
    if partial.exists() {
        if a.force && !a.resume {
            std::fs::remove_dir_all(&partial).map_err(|e| scan::Error::io(&partial, e))?;
        } else if a.resume {
            let old: serde_json::Value = std::fs::read_to_string(&plan_file)
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .ok_or_else(|| {
                    invalid(
                        "--resume",
                        format!("{} is missing or unreadable", plan_file.display()),
                    )
                })?;
            if old != fingerprint {
                return Err(invalid(
                    "--resume",
                    format!(
                        "{} was started with other arguments (see {}); pass the same ones, or --force to start over",
                        partial.display(),
                        plan_file.display()
                    ),
                ));
            }
        } else {
            return Err(invalid(
                "output folder",
                format!(
                    "an unfinished run is in {} (pass --resume to continue it, or --force to start over)",
                    partial.display()
                ),
            ));
        }
    }
    std::fs::create_dir_all(&partial).map_err(|e| scan::Error::io(&partial, e))?;
    std::fs::write(&plan_file, serde_json::to_string_pretty(&fingerprint)?)
        .map_err(|e| scan::Error::io(&plan_file, e))?;
    // The rig that matches: given, or calibrated now (once: a resumed run reuses it).
    let est = match (&given.rig, a.calibration.calibrate_first) {
        (None, Some(_)) if partial.join("calibration/est.yaml").is_file() => Some(
            scan::rig::load_rig(&partial.join("calibration/est.yaml"))
                .context("loading the calibration of the run being resumed")?,
        ),
        _ => a
            .calibration
            .resolve(given, &rig, a.seed, &partial.join("calibration"))?,
    };
    let plans: Vec<SamplePlan> = plan_samples(a.samples, a.seed, &options)
        .into_iter()
        .filter(|p| a.only_split.is_none_or(|s| p.split == s))
        .collect();
    let pb = progress(plans.len() as u64, "samples");
    let started = std::time::Instant::now();
    let mut index = Vec::new();
    let mut generated = 0usize;
    for plan in &plans {
        let rel = format!("{}/{:06}", plan.split.name(), plan.index);
        let dir = partial.join(&rel);
        let meta_path = dir.join("meta.json");
        if !(dir.is_dir() && meta_path.is_file()) {
            render_sample(&rig, est.as_ref(), &a, plan, &partial, &dir)?;
            generated += 1;
        }
        let meta: scan::dataset::SampleMeta = serde_json::from_str(
            &std::fs::read_to_string(&meta_path).map_err(|e| scan::Error::io(&meta_path, e))?,
        )
        .map_err(|e| invalid(&meta_path.display().to_string(), e.to_string()))?;
        index.push(serde_json::json!({
            "path": rel, "split": plan.split.name(), "object": meta.object,
            "pattern": meta.pattern, "valid_fraction": meta.valid_fraction,
            "physics": plan.physics,
        }));
        pb.inc(1);
    }
    pb.finish_and_clear();
    std::fs::write(
        partial.join("rig.yaml"),
        rig_to_yaml(est.as_ref().unwrap_or(&rig)),
    )
    .context("writing rig.yaml")?;
    if est.is_some() {
        std::fs::write(partial.join("true_rig.yaml"), rig_to_yaml(&rig))
            .context("writing true_rig.yaml")?;
    }
    let splits: serde_json::Map<String, serde_json::Value> = scan::dataset::Split::ALL
        .iter()
        .map(|s| {
            (
                s.name().to_string(),
                serde_json::json!(s.objects().iter().map(|o| o.name()).collect::<Vec<_>>()),
            )
        })
        .collect();
    let secs = started.elapsed().as_secs_f64();
    let manifest = serde_json::json!({
        "format_version": scan::dataset::FORMAT_VERSION,
        "seed": a.seed, "samples": index, "split_objects": splits,
        "physics": options.physics,
        "procedural_fraction": a.procedural_fraction,
        "mesh_dir": a.mesh_dir,
        "width": rig.left.width_px, "height": rig.left.height_px,
        "rig": a.calibration.note(),
    });
    std::fs::write(
        partial.join("dataset.json"),
        serde_json::to_string_pretty(&manifest)?,
    )
    .context("writing dataset.json")?;

    scan::io::replace_dir(&partial, &a.out)?;
    println!(
        "wrote {} samples to {} ({} generated now) in {:.1} s ({:.2} s per sample)",
        plans.len(),
        a.out.display(),
        generated,
        secs,
        secs / generated.max(1) as f64,
    );
    Ok(())
}

/// Renders, matches and writes one sample: into a hidden sibling first, renamed to
/// `dir` when complete, so an interrupted run never leaves a half sample.
fn render_sample(
    rig: &scan::rig::Rig,
    est: Option<&scan::rig::Rig>,
    a: &GenerateArgs,
    plan: &SamplePlan,
    partial: &Path,
    dir: &Path,
) -> anyhow::Result<()> {
    let scene = scene_of(plan)?;
    let mut params = a.render.params(plan.noise_seed);
    if let Some(p) = &plan.physics {
        p.apply(&mut params);
    }
    let mut scan = Scan::render(rig, &scene, &params)
        .with_context(|| format!("rendering sample {}", plan.index))?;
    let parent = dir.parent().unwrap_or(partial);
    let tmp = parent.join(format!(".{:06}.tmp", plan.index));
    if tmp.exists() {
        std::fs::remove_dir_all(&tmp).map_err(|e| scan::Error::io(&tmp, e))?;
    }
    std::fs::create_dir_all(&tmp).with_context(|| format!("creating {}", tmp.display()))?;
    let mut meta = write_sample(&tmp, &scan, Some(plan.split), a.frames, &mut || {})?;
    // Calibrated: the frames and ground truth are the true rig's (above); matching,
    // and the rig.yaml that evaluation triangulates with, are the calibrated one's.
    if let Some(est) = est {
        std::fs::rename(tmp.join("rig.yaml"), tmp.join("true_rig.yaml"))
            .map_err(|e| scan::Error::io(tmp.join("true_rig.yaml"), e))?;
        std::fs::write(tmp.join("rig.yaml"), rig_to_yaml(est))
            .map_err(|e| scan::Error::io(tmp.join("rig.yaml"), e))?;
        scan.rig = est.clone();
    }
    // Rough flow: A.exr from the paper's method (the network's input), and the
    // spacetime matcher's beside it for comparison.
    let results = match_scan_methods(
        &scan,
        &Method::ALL,
        &MatchParams::default(),
        false,
        &mut || {},
    )
    .with_context(|| format!("matching sample {}", plan.index))?;
    for r in &results {
        let stem = if r.method == Method::Paper {
            "A".to_string()
        } else {
            format!("A_{}", r.method.name())
        };
        write_flow_with_mask(&tmp, &stem, &r.flow)?;
    }
    meta.rough_flow_method = Some(Method::Paper.name().to_string());
    write_meta(&tmp, &meta)?;
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| scan::Error::io(dir, e))?;
    }
    std::fs::rename(&tmp, dir).map_err(|e| scan::Error::io(dir, e))?;
    Ok(())
}
