//! `linematch dataset generate`.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, Subcommand};
use scan::dataset::{plan_samples, write_meta, write_sample};
use scan::io::AtomicDir;
use scan::matching::{MatchParams, Method};
use scan::pipeline::{match_scan_methods, write_flow_with_mask};
use scan::rig::rig_to_yaml;
use scan::scene::Scene;
use scan::sim::Scan;

use super::common::{progress, RenderArgs, RigArgs};

#[derive(Subcommand, Debug)]
pub enum DatasetCommand {
    /// Generate a dataset of simulated samples, split train/val/test by object.
    Generate(GenerateArgs),
}

#[derive(Args, Debug)]
pub struct GenerateArgs {
    /// Number of samples (80 % train, 10 % val, 10 % test).
    #[arg(long, default_value_t = 20, value_name = "N")]
    pub samples: usize,
    /// Seed of the sample plan (objects, poses, textures, noise).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Also write frame sequences (large: 2 × N PNG per sample).
    #[arg(long)]
    pub frames: bool,
    /// Output dataset folder (written atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

pub fn run(cmd: DatasetCommand) -> anyhow::Result<()> {
    match cmd {
        DatasetCommand::Generate(a) => generate(a),
    }
}

fn generate(a: GenerateArgs) -> anyhow::Result<()> {
    if a.samples == 0 {
        return Err(scan::Error::Invalid {
            what: "--samples".into(),
            reason: "must be at least 1".into(),
        }
        .into());
    }
    let rig = a.rig.load()?;
    let out = AtomicDir::new(&a.out, a.force)?;
    let plans = plan_samples(a.samples, a.seed);
    let pb = progress(plans.len() as u64, "samples");
    let started = std::time::Instant::now();
    let mut index = Vec::new();
    for plan in &plans {
        let mut scene = Scene::builtin(plan.object, plan.material_seed);
        scene.pose = plan.pose;
        scene.material = scan::scene::Material {
            specular: plan.specular,
            ..scan::scene::Material::matte(plan.pattern, plan.material_seed)
        };
        let params = a.render.params(plan.noise_seed);
        let scan = Scan::render(&rig, &scene, &params)
            .with_context(|| format!("rendering sample {}", plan.index))?;
        let rel = format!("{}/{:06}", plan.split.name(), plan.index);
        let dir = out.path().join(&rel);
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut meta = write_sample(&dir, &scan, Some(plan.split), a.frames, &mut || {})?;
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
            write_flow_with_mask(&dir, &stem, &r.flow)?;
        }
        meta.rough_flow_method = Some(Method::Paper.name().to_string());
        write_meta(&dir, &meta)?;
        index.push(serde_json::json!({
            "path": rel, "split": plan.split.name(), "object": meta.object,
            "pattern": meta.pattern, "valid_fraction": meta.valid_fraction,
        }));
        pb.inc(1);
    }
    pb.finish_and_clear();
    std::fs::write(out.path().join("rig.yaml"), rig_to_yaml(&rig)).context("writing rig.yaml")?;
    let splits: serde_json::Map<String, serde_json::Value> = scan::dataset::Split::ALL
        .iter()
        .map(|s| {
            (
                s.name().to_string(),
                serde_json::json!(s.objects().iter().map(|o| o.name()).collect::<Vec<_>>()),
            )
        })
        .collect();
    let manifest = serde_json::json!({
        "format_version": scan::dataset::FORMAT_VERSION,
        "seed": a.seed, "samples": index, "split_objects": splits,
        "width": rig.left.width_px, "height": rig.left.height_px,
    });
    std::fs::write(
        out.path().join("dataset.json"),
        serde_json::to_string_pretty(&manifest)?,
    )
    .context("writing dataset.json")?;
    let dir = out.commit()?;
    let secs = started.elapsed().as_secs_f64();
    println!(
        "wrote {} samples to {} in {:.1} s ({:.1} samples/min)",
        plans.len(),
        dir.display(),
        secs,
        plans.len() as f64 / secs * 60.0
    );
    Ok(())
}
