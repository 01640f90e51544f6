//! `linematch eval`: the paper's Table 2 over a dataset split.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use scan::dataset::{SampleMeta, Split};
use scan::io::read_flow_exr;
use scan::pipeline::{reconstruct_and_measure, table2_markdown, Evaluation};
use scan::recon::MeshParams;
use scan::rig::load_rig;
use scan::scene::{load_mesh, Tracer};

use super::common::progress;

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Dataset folder (from `linematch dataset generate`).
    #[arg(long, value_name = "DIR")]
    pub dataset: PathBuf,
    /// Split to evaluate: train, val or test.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Output stem: writes STEM.md and STEM.json (default: DIR/eval_SPLIT).
    #[arg(long, value_name = "STEM")]
    pub out: Option<PathBuf>,
}

/// Flow files of a sample and the method each holds.
fn flow_files(dir: &Path, meta: &SampleMeta) -> Vec<(String, PathBuf)> {
    let mut v = Vec::new();
    if let Some(m) = &meta.rough_flow_method {
        v.push((m.clone(), dir.join("A.exr")));
    }
    for m in scan::matching::Method::ALL {
        let p = dir.join(format!("A_{}.exr", m.name()));
        if p.is_file() && meta.rough_flow_method.as_deref() != Some(m.name()) {
            v.push((m.name().to_string(), p));
        }
    }
    v
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let split = Split::from_name(&a.split).ok_or_else(|| scan::Error::Invalid {
        what: "--split".into(),
        reason: format!("unknown split `{}` (train, val, test)", a.split),
    })?;
    let manifest_path = a.dataset.join("dataset.json");
    let manifest: serde_json::Value = serde_json::from_slice(
        &std::fs::read(&manifest_path)
            .with_context(|| format!("reading {}", manifest_path.display()))?,
    )
    .with_context(|| format!("parsing {}", manifest_path.display()))?;
    let samples: Vec<String> = manifest["samples"]
        .as_array()
        .map(|s| {
            s.iter()
                .filter(|x| x["split"] == split.name())
                .filter_map(|x| x["path"].as_str().map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    if samples.is_empty() {
        bail!(scan::Error::Invalid {
            what: "dataset".into(),
            reason: format!("no {} samples in {}", split.name(), manifest_path.display())
        });
    }
    // object → method → evaluations
    let mut per_object: BTreeMap<String, BTreeMap<String, Vec<Evaluation>>> = BTreeMap::new();
    let pb = progress(samples.len() as u64, "samples");
    for rel in &samples {
        let dir = a.dataset.join(rel);
        let meta: SampleMeta = serde_json::from_slice(
            &std::fs::read(dir.join("meta.json"))
                .with_context(|| format!("reading {rel}/meta.json"))?,
        )
        .with_context(|| format!("parsing {rel}/meta.json"))?;
        let rig = load_rig(&dir.join("rig.yaml"))?;
        let truth = read_flow_exr(&dir.join("B.exr"))?;
        let reference = Tracer::new(&load_mesh(&dir.join("mesh.ply"), 1.0)?)?;
        let files = flow_files(&dir, &meta);
        if files.is_empty() {
            bail!(scan::Error::Invalid {
                what: "sample".into(),
                reason: format!("{rel} has no rough flow (A.exr)")
            });
        }
        for (method, path) in files {
            let flow = read_flow_exr(&path)?;
            let rec = reconstruct_and_measure(
                &rig,
                &method,
                &flow,
                &truth,
                &reference,
                &MeshParams::default(),
            )
            .with_context(|| format!("evaluating {}", path.display()))?;
            per_object
                .entry(meta.object.clone())
                .or_default()
                .entry(method)
                .or_default()
                .push(rec.evaluation);
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    // Average per object (mean over samples of each sample's mean).
    let rows: Vec<(String, Vec<Evaluation>)> = per_object
        .iter()
        .map(|(obj, methods)| {
            let evals = methods
                .iter()
                .map(|(m, list)| {
                    let mut e = list[0].clone();
                    e.method = m.clone();
                    e.epe.mean_px = mean(&list.iter().map(|x| x.epe.mean_px).collect::<Vec<_>>());
                    e.epe.median_px =
                        mean(&list.iter().map(|x| x.epe.median_px).collect::<Vec<_>>());
                    e.epe.p95_px = mean(&list.iter().map(|x| x.epe.p95_px).collect::<Vec<_>>());
                    e.epe.coverage = mean(&list.iter().map(|x| x.epe.coverage).collect::<Vec<_>>());
                    e.surface.mean_mm =
                        mean(&list.iter().map(|x| x.surface.mean_mm).collect::<Vec<_>>());
                    e.surface.rms_mm =
                        mean(&list.iter().map(|x| x.surface.rms_mm).collect::<Vec<_>>());
                    e.surface.p95_mm =
                        mean(&list.iter().map(|x| x.surface.p95_mm).collect::<Vec<_>>());
                    e
                })
                .collect();
            (
                format!(
                    "{obj} (n = {})",
                    methods.values().next().map_or(0, Vec::len)
                ),
                evals,
            )
        })
        .collect();
    let table = table2_markdown(&rows);
    let stem = a
        .out
        .unwrap_or_else(|| a.dataset.join(format!("eval_{}", split.name())));
    let md = format!(
        "# Evaluation: split `{}` of {}\n\nMean over samples; EPE over pixels valid in the ground truth (px); \
         SD from triangulated points to the ground-truth mesh (mm).\n\n{table}",
        split.name(),
        a.dataset.display()
    );
    std::fs::write(stem.with_extension("md"), &md)
        .with_context(|| format!("writing {}.md", stem.display()))?;
    let json = serde_json::json!({ "split": split.name(), "rows": rows.iter().map(|(o, e)| serde_json::json!({"object": o, "methods": e})).collect::<Vec<_>>() });
    std::fs::write(
        stem.with_extension("json"),
        serde_json::to_string_pretty(&json)?,
    )
    .with_context(|| format!("writing {}.json", stem.display()))?;
    println!("{table}");
    Ok(())
}
