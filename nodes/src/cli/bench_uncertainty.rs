//! `linematch bench uncertainty`: fits the flow uncertainty model on the
//! validation object and prints its reliability table, predicted against actual
//! error by decile, on the test objects, for the rough flow and the refiner's
//! output.
//!
//! Data split: the model is fitted on the val split (the relief) and checked on
//! the test split (gnome, test field, bust); the rig is perfect (the simulator
//! renders and the matcher triangulates with the same rig).

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use scan::io::{AtomicDir, FlowImage};
use scan::matching::{MatchParams, Method};
use scan::pipeline::match_scan_methods;
use scan::refine::RefinerOutput;
use scan::scene::Scene;
use scan::sim::{Scan, Side};
use scan::uncertainty::{
    local_scatter_px, point_sigma_m, LocalScatterParams, Reliability, UncertaintyModel,
};
use scan::viz::epe_per_pixel;
use serde_json::json;

use super::common::{builtin_object, RenderArgs, RigArgs};

#[derive(Args, Debug)]
pub struct BenchUncertaintyArgs {
    /// Objects the model is fitted on (default: the val split).
    #[arg(long, value_delimiter = ',', default_value = "relief")]
    pub fit_on: Vec<String>,
    /// Objects its reliability is checked on (default: the test split).
    #[arg(long, value_delimiter = ',', default_value = "gnome,test-field,bust")]
    pub check_on: Vec<String>,
    /// The refiner whose output is also modelled.
    #[arg(long, default_value = super::common::SHIPPED_MODEL)]
    pub model: PathBuf,
    /// ONNX Runtime threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Seed of the sensor noise (the same for every object).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Output folder: uncertainty.json and uncertainty.md.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

/// One object's scatter and the errors of the rough and refined flow, px.
struct Observed {
    name: String,
    scatter_px: Vec<f32>,
    refined_scatter_px: Vec<f32>,
    rough_error_px: Vec<f32>,
    refined_error_px: Vec<f32>,
    rough: FlowImage,
    refined: FlowImage,
}

fn observe(
    a: &BenchUncertaintyArgs,
    rig: &scan::rig::Rig,
    model: &mut scan::refine::RefineModel,
    name: &str,
) -> anyhow::Result<Observed> {
    let obj = builtin_object(name)?;
    let started = std::time::Instant::now();
    let sim = Scan::render(rig, &Scene::builtin(obj, a.seed), &a.render.params(a.seed))
        .with_context(|| format!("rendering {name}"))?;
    let rough = match_scan_methods(
        &sim,
        &[Method::Spacetime],
        &MatchParams::default(),
        false,
        &mut || {},
    )?
    .into_iter()
    .next()
    .map(|r| r.flow)
    .context("no spacetime result")?;
    let out = model.refine(&rough, &sim.texture(Side::Left), &sim.texture(Side::Right))?;
    let refined = RefinerOutput {
        flow: out.flow,
        unmasked: Some(out.unmasked),
    }
    .restricted_to(&rough)?
    .flow;
    let truth = FlowImage {
        width: sim.ground_truth.width,
        height: sim.ground_truth.height,
        data: sim.ground_truth.flow_px.clone(),
    };
    let to32 = |v: Vec<f64>| v.into_iter().map(|e| e as f32).collect::<Vec<f32>>();
    let o = Observed {
        name: name.to_string(),
        scatter_px: local_scatter_px(&rough, &LocalScatterParams::default()),
        refined_scatter_px: local_scatter_px(&refined, &LocalScatterParams::default()),
        rough_error_px: to32(epe_per_pixel(&rough, &truth)),
        refined_error_px: to32(epe_per_pixel(&refined, &truth)),
        rough,
        refined,
    };
    eprintln!(
        "{name}: rendered, matched and refined in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    Ok(o)
}

pub fn run(a: BenchUncertaintyArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let mut model = scan::refine::RefineModel::load(&a.model, a.threads)?;
    let out = AtomicDir::new(&a.out, a.force)?;
    let fit: Vec<Observed> = a
        .fit_on
        .iter()
        .map(|n| observe(&a, &rig, &mut model, n))
        .collect::<anyhow::Result<_>>()?;
    let pooled = |f: fn(&Observed) -> &Vec<f32>| -> Vec<f32> {
        fit.iter().flat_map(|o| f(o).iter().copied()).collect()
    };
    let fit_model = |feature: fn(&Observed) -> &Vec<f32>, error: fn(&Observed) -> &Vec<f32>| {
        UncertaintyModel::fit(&pooled(feature), &pooled(error), 10)
            .context("too few pixels with a scatter and an error to fit the model")
    };
    let fitted_rough = fit_model(|o| &o.scatter_px, |o| &o.rough_error_px)?;
    let fitted_refined = fit_model(|o| &o.refined_scatter_px, |o| &o.refined_error_px)?;
    let fitted_cross = fit_model(|o| &o.scatter_px, |o| &o.refined_error_px)?;
    // (output, its feature: the scatter of the flow itself or of the rough flow, the code's model, the fitted one)
    let shipped = [
        (
            "rough",
            "rough",
            UncertaintyModel::SPACETIME_ROUGH,
            fitted_rough,
        ),
        (
            "refined",
            "rough",
            UncertaintyModel::SHIPPED_REFINED,
            fitted_cross,
        ),
        (
            "refined",
            "refined",
            UncertaintyModel::SHIPPED_REFINED_FROM_OWN_SCATTER,
            fitted_refined,
        ),
    ];
    let mut md = format!(
        "# Flow uncertainty: reliability by decile\n\nFitted on {} (val split), checked on {} (test split); \
         {}x{} px, perfect rig, seed {}. Pixel set: pixels with a rough flow, a local scatter \
         (≥ 12 of the 5 × 5 neighbours with flow), an estimate and a true flow.\n\n\
         | output | scatter of | fitted here: scale | floor (px) | in the code: scale | floor (px) |\n|---|---|---|---|---|---|\n",
        a.fit_on.join(", "),
        a.check_on.join(", "),
        rig.left.width_px,
        rig.left.height_px,
        a.seed
    );
    for (name, feature, code, fitted) in &shipped {
        md.push_str(&format!(
            "| {name} | {feature} | {:.3} | {:.4} | {:.3} | {:.4} |\n",
            fitted.scale, fitted.floor_px, code.scale, code.floor_px
        ));
    }
    let mut checks = Vec::new();
    for n in &a.check_on {
        let o = observe(&a, &rig, &mut model, n)?;
        for (kind, feature, code, fitted) in &shipped {
            let (flow, err) = match *kind {
                "rough" => (&o.rough, &o.rough_error_px),
                _ => (&o.refined, &o.refined_error_px),
            };
            let scatter = if *feature == "rough" {
                &o.scatter_px
            } else {
                &o.refined_scatter_px
            };
            let sigma = code.sigma_image_px(scatter);
            let r = Reliability::build(&sigma, err, 10)
                .context("too few pixels for a reliability table")?;
            let r_fitted = Reliability::build(&fitted.sigma_image_px(scatter), err, 10)
                .context("too few pixels for a reliability table")?;
            let sigma_m = point_sigma_m(&rig, flow, &sigma, None)?;
            let mut mm: Vec<f64> = sigma_m
                .iter()
                .filter(|s| s.is_finite())
                .map(|s| f64::from(*s) * 1e3)
                .collect();
            mm.sort_by(f64::total_cmp);
            let q = |p: f64| {
                mm.get(((mm.len() as f64 - 1.0) * p).round() as usize)
                    .copied()
                    .unwrap_or(f64::NAN)
            };
            md.push_str(&format!(
                "\n## {} — {kind}, from the scatter of the {feature} flow\n\nworst bin |actual/predicted − 1|: {:.2} with the code's model (deciles 1–9: {:.2}; decile 10: {:.2}), {:.2} with the model fitted here; \
                 {} pixels with an estimate and no prediction (no scatter); point σ median {:.4} mm, p90 {:.4} mm, p99 {:.4} mm.\n\n{}",
                o.name,
                r.worst_miscalibration(),
                r.bins[..r.bins.len() - 1].iter().map(|b| (b.ratio() - 1.0).abs()).fold(0.0, f64::max),
                r.bins.last().map_or(f64::NAN, |b| b.ratio() - 1.0),
                r_fitted.worst_miscalibration(),
                r.unpredicted_pixels,
                q(0.5),
                q(0.9),
                q(0.99),
                r.markdown()
            ));
            checks.push(json!({
                "object": o.name, "output": kind, "scatter_of": feature, "reliability": r, "reliability_fitted_here": r_fitted,
                "point_sigma_mm": {"median": q(0.5), "p90": q(0.9), "p99": q(0.99)},
            }));
        }
    }
    let j = json!({
        "fit_on": a.fit_on, "check_on": a.check_on, "seed": a.seed,
        "size_px": [rig.left.width_px, rig.left.height_px],
        "fitted": {"rough": fitted_rough, "refined": fitted_cross, "refined_from_own_scatter": fitted_refined},
        "in_code": {"rough": UncertaintyModel::SPACETIME_ROUGH, "refined": UncertaintyModel::SHIPPED_REFINED,
                    "refined_from_own_scatter": UncertaintyModel::SHIPPED_REFINED_FROM_OWN_SCATTER},
        "checks": checks,
    });
    std::fs::write(
        out.path().join("uncertainty.json"),
        serde_json::to_string_pretty(&j)?,
    )?;
    std::fs::write(out.path().join("uncertainty.md"), &md)?;
    let dir = out.commit()?;
    print!("{md}");
    eprintln!("wrote {}", dir.display());
    Ok(())
}
