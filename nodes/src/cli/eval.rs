//! `linematch eval`: the paper's Table 2 over a dataset split, for the rough flows,
//! the classical filters and LineMatchGAN models, every method scored on named
//! pixel sets (`scan::metrics::score_methods`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use anyhow::{bail, Context};
use clap::Args;
use scan::dataset::Split;
use scan::io::{read_flow_exr, read_gray_png, read_rgb_png, write_file_atomic, FlowImage};
use scan::metrics::{score_methods, surface_distance, FlowScores, HoleBin, MethodFlow, SetEpe};
use scan::recon::triangulate_flow;
use scan::refine::{PlaneFitParams, RefineModel, Refiner};
use scan::rig::{load_rig, Rig};
use scan::scene::{load_mesh, Tracer};

use super::common::{progress, read_json, CompleteHoles, ValidThreshold};

#[derive(Args, Debug)]
pub struct EvalArgs {
    /// Dataset folder (from `linematch dataset generate`).
    #[arg(long, value_name = "DIR")]
    pub dataset: PathBuf,
    /// Split to evaluate: train, val or test.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// LineMatchGAN model(s) to evaluate (repeatable; each is a row per rough
    /// method it expects, labelled by its file stem). Without a value: the shipped
    /// model (models/linematchgan.onnx).
    #[arg(long, value_name = "MODEL", num_args = 0..=1, default_missing_value = "models/linematchgan.onnx")]
    pub refine: Vec<PathBuf>,
    /// Leave out the classical filters (normalised convolution, plane fit, quadric fit).
    #[arg(long)]
    pub no_classical: bool,
    /// Plane-fit parameters `SIGMA_PX,RANGE_SIGMA_PX,TEXTURE_WEIGHT,FILL_MIN_SUPPORT`
    /// (default: the values chosen on the validation split).
    #[arg(long, value_name = "S,R,T,F", value_parser = parse_plane_fit)]
    pub plane_fit: Option<PlaneFitParams>,
    #[command(flatten)]
    pub quadric_params: super::common::QuadricParamsArg,
    /// Grid-search the plane fit's parameters on this split (use `--split val`) and
    /// print the table; the rows are also written to STEM_tune.json.
    #[arg(long)]
    pub tune_classical: bool,
    /// ONNX Runtime threads (0 = its default).
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    #[command(flatten)]
    pub valid_threshold: ValidThreshold,
    // Every refiner row (the plane fit's completion too); `all` is scored on the
    // unmasked output either way.
    #[command(flatten)]
    pub complete_holes: CompleteHoles,
    /// Evaluate at most this many samples of the split (0 = all).
    #[arg(long, default_value_t = 0)]
    pub limit: usize,
    /// Output stem: writes STEM.md and STEM.json (default: DIR/eval_SPLIT).
    #[arg(long, value_name = "STEM")]
    pub out: Option<PathBuf>,
}

fn parse_plane_fit(s: &str) -> Result<PlaneFitParams, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}")))
        .collect::<Result<_, _>>()?;
    let [sigma_px, range_sigma_px, texture_weight, fill_min_support] = v[..] else {
        return Err("expected four comma-separated numbers".into());
    };
    if !(0.3..=10.0).contains(&sigma_px)
        || range_sigma_px.is_nan()
        || range_sigma_px <= 0.0
        || texture_weight.is_nan()
        || texture_weight < 0.0
        || !(0.0..=1.0).contains(&fill_min_support)
    {
        return Err("sigma 0.3–10 px, range > 0 px, texture weight ≥ 0, support 0–1".into());
    }
    Ok(PlaneFitParams {
        sigma_px,
        range_sigma_px,
        texture_weight,
        fill_min_support,
    })
}

/// The inputs of one sample.
pub struct SampleData {
    pub rig: Rig,
    pub object: String,
    pub truth: FlowImage,
    pub left: image::RgbImage,
    pub right: image::RgbImage,
    pub edge_band: Option<Vec<bool>>,
    pub reference: Tracer,
    /// Rough flows by method name.
    pub rough: Vec<(String, FlowImage)>,
}

/// Reads a sample; every error names the file.
pub fn read_sample(dir: &Path) -> anyhow::Result<SampleData> {
    let meta: scan::dataset::SampleMeta = read_json(&dir.join("meta.json"))?;
    let rig = load_rig(&dir.join("rig.yaml"))?;
    let truth = read_flow_exr(&dir.join("B.exr"))?;
    let left = read_rgb_png(&dir.join("S_l.png"))?;
    let right = read_rgb_png(&dir.join("S_r.png"))?;
    for (img, name) in [(&left, "S_l.png"), (&right, "S_r.png")] {
        if (img.width() as usize, img.height() as usize) != (truth.width, truth.height) {
            bail!(scan::Error::Image {
                path: dir.join(name),
                reason: format!(
                    "{}×{} px disagrees with B.exr's {}×{} px",
                    img.width(),
                    img.height(),
                    truth.width,
                    truth.height
                ),
            });
        }
    }
    let band_path = dir.join("edge_band.png");
    let edge_band = if band_path.is_file() {
        let b = read_gray_png(&band_path)?;
        if (b.width() as usize, b.height() as usize) != (truth.width, truth.height) {
            bail!(scan::Error::Image {
                path: band_path,
                reason: "size disagrees with B.exr".into()
            });
        }
        Some(b.as_raw().iter().map(|&v| v > 127).collect())
    } else {
        None
    };
    let reference = Tracer::new(&load_mesh(&dir.join("mesh.ply"), 1.0)?)?;
    let mut rough = Vec::new();
    let a_method = meta
        .rough_flow_method
        .clone()
        .unwrap_or_else(|| "paper".into());
    for (method, file) in [
        (a_method.clone(), "A.exr".to_string()),
        ("spacetime".to_string(), "A_spacetime.exr".to_string()),
        ("paper".to_string(), "A_paper.exr".to_string()),
    ] {
        let p = dir.join(&file);
        if p.is_file()
            && !rough
                .iter()
                .any(|(m, _): &(String, FlowImage)| *m == method)
        {
            let f = read_flow_exr(&p)?;
            if (f.width, f.height) != (truth.width, truth.height) {
                bail!(scan::Error::Image {
                    path: p,
                    reason: "size disagrees with B.exr".into()
                });
            }
            rough.push((method, f));
        }
    }
    if rough.is_empty() {
        bail!(scan::Error::Invalid {
            what: "sample".into(),
            reason: format!("{} has no rough flow (A.exr)", dir.display())
        });
    }
    Ok(SampleData {
        rig,
        object: meta.object,
        truth,
        left,
        right,
        edge_band,
        reference,
        rough,
    })
}

/// (mean, rms) surface distance in mm of `flow`'s triangulated points.
pub fn sd_of(rig: &Rig, reference: &Tracer, flow: &FlowImage) -> (f64, f64) {
    match triangulate_flow(rig, flow, None) {
        Ok(cloud) => {
            let (s, _) = surface_distance(&cloud.points_m, reference);
            (s.mean_mm, s.rms_mm)
        }
        Err(_) => (f64::NAN, f64::NAN),
    }
}

/// A labelled refiner and the rough method it applies to (None = every rough flow).
struct Row {
    label: String,
    rough: Option<String>,
    refiner: Refiner,
}

/// Scores all methods on one sample.
fn score_sample(
    s: &SampleData,
    rows: &mut [Row],
    complete_holes: CompleteHoles,
) -> anyhow::Result<Vec<FlowScores>> {
    // (name, masked, unmasked, the rough flow it refined)
    let mut outputs: Vec<(String, FlowImage, Option<FlowImage>, Option<&FlowImage>)> = Vec::new();
    for (method, flow) in &s.rough {
        outputs.push((method.clone(), flow.clone(), None, None));
    }
    for row in rows.iter_mut() {
        for (method, flow) in &s.rough {
            if row.rough.as_ref().is_some_and(|r| r != method) {
                continue;
            }
            // Scored as published: on the rough flow's pixels unless --complete-holes.
            let out = complete_holes.apply(row.refiner.apply(flow, &s.left, &s.right)?, flow)?;
            outputs.push((
                format!("{method}+{}", row.label),
                out.flow,
                out.unmasked,
                Some(flow),
            ));
        }
    }
    let methods: Vec<MethodFlow<'_>> = outputs
        .iter()
        .map(|(m, f, u, a)| MethodFlow {
            method: m.clone(),
            flow: f,
            unmasked: u.as_ref(),
            input: *a,
        })
        .collect();
    Ok(score_methods(
        &methods,
        &s.truth,
        s.edge_band.as_deref(),
        |f| sd_of(&s.rig, &s.reference, f),
    ))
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

/// The mean over `list` of each statistic of the set `f` picks (counts summed).
fn mean_set<T>(list: &[&T], f: impl Fn(&T) -> SetEpe) -> SetEpe {
    SetEpe {
        mean_px: mean(list.iter().map(|s| f(s).mean_px)),
        median_px: mean(list.iter().map(|s| f(s).median_px)),
        p95_px: mean(list.iter().map(|s| f(s).p95_px)),
        count: list.iter().map(|s| f(s).count).sum(),
    }
}

/// Per bin: the mean over samples of the bin's statistics (counts summed); empty
/// unless every sample has the bins.
fn aggregate_hole_bins(list: &[&FlowScores]) -> Vec<HoleBin> {
    let Some(first) = list.first() else {
        return Vec::new();
    };
    if list
        .iter()
        .any(|s| s.epe_all_by_hole_distance.len() != first.epe_all_by_hole_distance.len())
    {
        return Vec::new();
    }
    (0..first.epe_all_by_hole_distance.len())
        .map(|k| {
            let bins: Vec<&HoleBin> = list
                .iter()
                .map(|s| &s.epe_all_by_hole_distance[k])
                .collect();
            HoleBin {
                from_px: bins[0].from_px,
                to_px: bins[0].to_px,
                share_of_gt: mean(bins.iter().map(|b| b.share_of_gt)),
                epe: mean_set(&bins, |b| b.epe),
            }
        })
        .collect()
}

/// Mean over samples of each sample's statistic (counts summed).
fn aggregate(method: &str, list: &[&FlowScores]) -> FlowScores {
    FlowScores {
        method: method.to_string(),
        epe_common: mean_set(list, |s| s.epe_common),
        epe_own: mean_set(list, |s| s.epe_own),
        coverage_own: mean(list.iter().map(|s| s.coverage_own)),
        epe_all: mean_set(list, |s| s.epe_all),
        coverage_all: mean(list.iter().map(|s| s.coverage_all)),
        epe_all_by_hole_distance: aggregate_hole_bins(list),
        epe_edge_band_common: mean_set(list, |s| s.epe_edge_band_common),
        epe_off_edge_common: mean_set(list, |s| s.epe_off_edge_common),
        validity_iou: mean(list.iter().map(|s| s.validity_iou)),
        sd_mean_mm: mean(list.iter().map(|s| s.sd_mean_mm)),
        sd_rms_mm: mean(list.iter().map(|s| s.sd_rms_mm)),
        sd_common_mean_mm: mean(list.iter().map(|s| s.sd_common_mean_mm)),
    }
}

fn split_samples(dataset: &Path, split: Split, limit: usize) -> anyhow::Result<Vec<String>> {
    let manifest_path = dataset.join("dataset.json");
    let manifest: serde_json::Value = read_json(&manifest_path)?;
    let mut samples: Vec<String> = manifest["samples"]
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
    if limit > 0 {
        samples.truncate(limit);
    }
    Ok(samples)
}

fn fmt(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{v:.digits$}")
    } else {
        "–".into()
    }
}

/// Markdown tables: the paper's Table 2 shape (EPE on `common`, SD), then the
/// completion and ridge columns.
pub fn tables_markdown(rows: &[(String, Vec<FlowScores>)]) -> String {
    let mut s = String::from(
        "| object | method | EPE common (px) | EPE own (px) | coverage own | EPE all (px) | coverage all | \
         EPE edge band (px) | EPE off edge (px) | validity IoU | SD common (mm) | SD own (mm) |\n|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for (obj, scores) in rows {
        for f in scores {
            s += &format!(
                "| {obj} | {} | {} | {} | {} % | {} | {} | {} | {} | {} | {} | {} |\n",
                f.method,
                fmt(f.epe_common.mean_px, 4),
                fmt(f.epe_own.mean_px, 4),
                fmt(100.0 * f.coverage_own, 1),
                fmt(f.epe_all.mean_px, 4),
                if f.coverage_all.is_finite() {
                    format!("{:.1} %", 100.0 * f.coverage_all)
                } else {
                    "–".into()
                },
                fmt(f.epe_edge_band_common.mean_px, 4),
                fmt(f.epe_off_edge_common.mean_px, 4),
                fmt(f.validity_iou, 3),
                fmt(f.sd_common_mean_mm, 4),
                fmt(f.sd_mean_mm, 4),
            );
        }
    }
    s + &hole_table_markdown(rows)
}

/// The completion error by distance into the holes of each refiner's input (the
/// pixel set `all`, binned); empty when no row has a refiner.
fn hole_table_markdown(rows: &[(String, Vec<FlowScores>)]) -> String {
    let Some(edges) = rows
        .iter()
        .flat_map(|(_, v)| v)
        .map(|f| &f.epe_all_by_hole_distance)
        .find(|b| !b.is_empty())
    else {
        return String::new();
    };
    let label = |b: &HoleBin| match b.to_px {
        Some(t) if t == b.from_px + 1 => format!("{} px", b.from_px),
        Some(t) => format!("{}–{} px", b.from_px, t - 1),
        None => format!("≥ {} px", b.from_px),
    };
    let mut s = String::from(
        "\nCompletion: EPE over `all` (px) by chessboard distance to the nearest pixel valid in the refiner's \
         rough input (0 px = its support), with each bin's share of the ground-truth pixels.\n\n| object | method |",
    );
    for b in edges {
        s += &format!(" {} |", label(b));
    }
    s += &format!("\n|---|---|{}\n", "---|".repeat(edges.len()));
    for (obj, scores) in rows {
        for f in scores
            .iter()
            .filter(|f| f.epe_all_by_hole_distance.len() == edges.len())
        {
            s += &format!("| {obj} | {} |", f.method);
            for b in &f.epe_all_by_hole_distance {
                s += &format!(
                    " {} ({} %) |",
                    fmt(b.epe.mean_px, 4),
                    fmt(100.0 * b.share_of_gt, 1)
                );
            }
            s += "\n";
        }
    }
    s
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let split = Split::from_name(&a.split).ok_or_else(|| scan::Error::Invalid {
        what: "--split".into(),
        reason: format!("unknown split `{}` (train, val, test)", a.split),
    })?;
    let samples = split_samples(&a.dataset, split, a.limit)?;
    let stem = a
        .out
        .clone()
        .unwrap_or_else(|| a.dataset.join(format!("eval_{}", split.name())));
    if a.tune_classical {
        return tune(&a, &samples, &stem);
    }
    let mut rows: Vec<Row> = Vec::new();
    if !a.no_classical {
        rows.push(Row {
            label: "nc".into(),
            rough: None,
            refiner: Refiner::NormalizedConvolution { sigma_px: 1.0 },
        });
        rows.push(Row {
            label: "planefit".into(),
            rough: None,
            refiner: Refiner::PlaneFit(a.plane_fit.unwrap_or_default()),
        });
        rows.push(Row {
            label: "quadfit".into(),
            rough: None,
            refiner: Refiner::QuadricFit(a.quadric_params.get()),
        });
    }
    for path in &a.refine {
        let mut model = RefineModel::load(path, a.threads)?;
        a.valid_threshold.apply(&mut model)?;
        let label = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "gan".into());
        rows.push(Row {
            label,
            rough: Some(model.contract().rough_method.clone()),
            refiner: Refiner::Model(Box::new(model)),
        });
    }
    // object → method → per-sample scores
    let mut per_object: BTreeMap<String, Vec<Vec<FlowScores>>> = BTreeMap::new();
    let pb = progress(samples.len() as u64, "samples");
    let started = std::time::Instant::now();
    for rel in &samples {
        let dir = a.dataset.join(rel);
        let s = read_sample(&dir).with_context(|| format!("reading sample {}", dir.display()))?;
        let scores = score_sample(&s, &mut rows, a.complete_holes)
            .with_context(|| format!("evaluating {}", dir.display()))?;
        per_object.entry(s.object.clone()).or_default().push(scores);
        pb.inc(1);
    }
    pb.finish_and_clear();
    let group = |name: String, lists: Vec<&Vec<FlowScores>>| -> (String, Vec<FlowScores>) {
        let n = lists.len();
        let methods: Vec<String> = lists
            .first()
            .map(|l| l.iter().map(|f| f.method.clone()).collect())
            .unwrap_or_default();
        let agg = methods
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let v: Vec<&FlowScores> = lists.iter().filter_map(|l| l.get(k)).collect();
                aggregate(m, &v)
            })
            .collect();
        (format!("{name} (n = {n})"), agg)
    };
    // Objects named by the procedural generator are grouped as one row.
    let mut grouped: BTreeMap<String, Vec<&Vec<FlowScores>>> = BTreeMap::new();
    for (obj, lists) in &per_object {
        let key = if obj.starts_with("procedural-") {
            "procedural".to_string()
        } else {
            obj.clone()
        };
        grouped.entry(key).or_default().extend(lists.iter());
    }
    let mut table_rows: Vec<(String, Vec<FlowScores>)> =
        grouped.into_iter().map(|(o, l)| group(o, l)).collect();
    let all: Vec<&Vec<FlowScores>> = per_object.values().flatten().collect();
    table_rows.push(group(format!("all {}", split.name()), all));
    let table = tables_markdown(&table_rows);
    let md = format!(
        "# Evaluation: split `{}` of {}\n\nMean over samples of each sample's mean. Pixel sets: `common` = valid in the \
         ground truth and in every method of this table; `own` = valid in the ground truth and in this method; `all` = \
         every ground-truth pixel, from a refiner's unmasked output; edge band = `common` within 0.5 mm of an albedo \
         edge (edge_band.png), off edge = the rest of `common`. SD common / own: mean distance to the ground-truth mesh (mm) of the triangulated points on common pixels / of every point the method publishes (its whole masked flow, pixels outside the ground truth included). {} {}\n\n{table}",
        split.name(),
        a.dataset.display(),
        rig_note(&a.dataset),
        if a.complete_holes.complete_holes {
            "Refiners' completion included (`--complete-holes`): `own` and coverage count the pixels the rough input lacks."
        } else {
            "Refiners scored as published by default: on their rough input's pixels (no completion; `--complete-holes` includes it)."
        }
    );
    let json = serde_json::json!({
        "split": split.name(), "dataset": a.dataset, "samples": samples.len(),
        "complete_holes": a.complete_holes.complete_holes,
        "pixel_sets": {
            "common": "valid in the ground truth and in every method of the table",
            "own": "valid in the ground truth and in this method's masked flow",
            "all": "every ground-truth-valid pixel, scored on the unmasked output (refiners only)",
            "edge_band_common": "common pixels within 0.5 mm of an albedo edge",
            "off_edge_common": "common pixels not in the edge band",
            "all_by_hole_distance": "all, binned by chessboard distance (px) to the nearest pixel valid in the \
                                     refiner's rough input (from_px inclusive, to_px exclusive, null = unbounded; \
                                     0 = its support); share_of_gt = the bin's ground-truth pixels / all of them"
        },
        "rows": table_rows.iter().map(|(o, e)| serde_json::json!({"object": o, "methods": e})).collect::<Vec<_>>(),
        "seconds": started.elapsed().as_secs_f64(),
    });
    write_file_atomic(
        &stem.with_extension("json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    write_file_atomic(&stem.with_extension("md"), md.as_bytes())?;
    println!("{table}");
    Ok(())
}

/// Grid search of the plane fit on a split: mean `own`-pixel EPE of each rough
/// method after the fit (lower is better), and its completion.
fn tune(a: &EvalArgs, samples: &[String], stem: &Path) -> anyhow::Result<()> {
    let mut grid = Vec::new();
    for sigma_px in [1.0, 1.5, 2.0, 3.0] {
        for range_sigma_px in [0.25, 0.5, 1.0, 1e6] {
            for texture_weight in [0.0, 4.0] {
                grid.push(PlaneFitParams {
                    sigma_px,
                    range_sigma_px,
                    texture_weight,
                    fill_min_support: PlaneFitParams::default().fill_min_support,
                });
            }
        }
    }
    let data: Vec<SampleData> = samples
        .iter()
        .map(|rel| {
            read_sample(&a.dataset.join(rel)).with_context(|| format!("reading sample {rel}"))
        })
        .collect::<anyhow::Result<_>>()?;
    let pb = progress(grid.len() as u64, "settings");
    let mut results = Vec::new();
    for p in &grid {
        let mut r = Refiner::PlaneFit(*p);
        let mut per_method: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        for s in &data {
            for (m, rough) in &s.rough {
                let out = r.apply(rough, &s.left, &s.right)?;
                // Score on the rough flow's own pixels, so every setting is judged on
                // the same pixels.
                let e =
                    scan::metrics::epe_over(&out.flow, &s.truth, |i| rough.data[i][0].is_finite());
                per_method.entry(m.clone()).or_default().push(e.mean_px);
            }
        }
        let scores: BTreeMap<String, f64> = per_method
            .into_iter()
            .map(|(m, v)| (m, mean(v.into_iter())))
            .collect();
        results.push((*p, scores));
        pb.inc(1);
    }
    pb.finish_and_clear();
    let total = |s: &BTreeMap<String, f64>| s.values().sum::<f64>();
    results.sort_by(|x, y| total(&x.1).total_cmp(&total(&y.1)));
    println!("| sigma (px) | range sigma (px) | texture weight | EPE on rough's own pixels, per rough method (px) |\n|---|---|---|---|");
    for (p, s) in &results {
        println!(
            "| {} | {} | {} | {} |",
            p.sigma_px,
            p.range_sigma_px,
            p.texture_weight,
            s.iter()
                .map(|(m, v)| format!("{m} {v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let json = serde_json::json!({
        "split": a.split, "samples": samples.len(),
        "score": "mean over samples of the EPE on the rough flow's own ground-truth-valid pixels",
        "rows": results.iter().map(|(p, s)| serde_json::json!({"params": p, "epe_px": s})).collect::<Vec<_>>(),
    });
    let path = PathBuf::from(format!("{}_tune.json", stem.display()));
    write_file_atomic(&path, serde_json::to_string_pretty(&json)?.as_bytes())?;
    Ok(())
}

/// Whether a dataset's figures are for a perfect or a calibrated rig, as every
/// accuracy claim must say: `dataset generate --calibrated-rig / --calibrate-first`
/// writes `true_rig.yaml` (the rig the scenes were rendered with) beside `rig.yaml`
/// (the calibration the flows were matched and triangulated with).
fn rig_note(dataset: &std::path::Path) -> &'static str {
    if dataset.join("true_rig.yaml").is_file() {
        "Rig: calibrated: rendered with the dataset's true_rig.yaml, matched and triangulated with its rig.yaml, a calibration."
    } else {
        "Rig: perfect: rendered, matched and triangulated with the same rig.yaml."
    }
}
