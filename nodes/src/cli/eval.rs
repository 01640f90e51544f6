//! `linematch eval`: the paper's Table 2 over a dataset split.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use scan::dataset::{SampleMeta, Split};
use scan::io::{read_flow_exr, write_file_atomic};
use scan::metrics::{EpeStats, SurfaceStats};
use scan::pipeline::{reconstruct_and_measure, table2_markdown, Evaluation};
use scan::recon::MeshParams;
use scan::rig::load_rig;
use scan::scene::{load_mesh, Tracer};

use super::common::{progress, read_json};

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

/// Mean of the finite values (NaN when there are none).
fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = v
        .filter(|x| x.is_finite())
        .fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    if n == 0 {
        f64::NAN
    } else {
        sum / n as f64
    }
}

/// One object's row for one method: statistics averaged over its samples (samples
/// with no matched pixel carry NaN and are left out of the means), counts summed.
fn aggregate(method: &str, list: &[Evaluation]) -> Evaluation {
    let m = |f: &dyn Fn(&Evaluation) -> f64| mean(list.iter().map(f));
    let sum = |f: &dyn Fn(&Evaluation) -> usize| list.iter().map(f).sum::<usize>();
    Evaluation {
        method: method.to_string(),
        epe: EpeStats {
            mean_px: m(&|e| e.epe.mean_px),
            median_px: m(&|e| e.epe.median_px),
            p95_px: m(&|e| e.epe.p95_px),
            coverage: m(&|e| e.epe.coverage),
            count: sum(&|e| e.epe.count),
            gt_count: sum(&|e| e.epe.gt_count),
        },
        surface: SurfaceStats {
            mean_mm: m(&|e| e.surface.mean_mm),
            rms_mm: m(&|e| e.surface.rms_mm),
            median_mm: m(&|e| e.surface.median_mm),
            p95_mm: m(&|e| e.surface.p95_mm),
            count: sum(&|e| e.surface.count),
        },
        points: sum(&|e| e.points),
        triangles: sum(&|e| e.triangles),
    }
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let split = Split::from_name(&a.split).ok_or_else(|| scan::Error::Invalid {
        what: "--split".into(),
        reason: format!("unknown split `{}` (train, val, test)", a.split),
    })?;
    let manifest_path = a.dataset.join("dataset.json");
    let manifest: serde_json::Value = read_json(&manifest_path)?;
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
        let meta: SampleMeta = read_json(&dir.join("meta.json"))?;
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
            let evals = methods.iter().map(|(m, list)| aggregate(m, list)).collect();
            let n = methods.values().next().map_or(0, Vec::len);
            (format!("{obj} (n = {n})"), evals)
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
    let json = serde_json::json!({ "split": split.name(), "rows": rows.iter().map(|(o, e)| serde_json::json!({"object": o, "methods": e})).collect::<Vec<_>>() });
    write_file_atomic(
        &stem.with_extension("json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    write_file_atomic(&stem.with_extension("md"), md.as_bytes())?;
    println!("{table}");
    Ok(())
}
