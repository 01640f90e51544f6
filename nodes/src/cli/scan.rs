//! `linematch scan`: simulator → matching → reconstruction → metrics, one object.

use anyhow::Context;
use clap::Args;
use scan::dataset::{write_meta, write_sample};
use scan::io::{AtomicDir, FlowImage};
use scan::matching::MatchParams;
use scan::pipeline::{
    match_scan_methods, reconstruct_and_measure, table2_markdown, write_flow_with_mask,
    write_method_results, write_refined_results, Evaluation,
};
use scan::recon::MeshParams;
use scan::refine::Refiner;
use scan::scene::Tracer;
use scan::sim::Scan;

use super::calibrated_rig::CalibratedRigArgs;
use super::common::{progress, MatchOptions, RefineOptions, UncertaintyOptions};
use super::sim::{scene_from_args, SimArgs};

#[derive(Args, Debug)]
pub struct ScanArgs {
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub matching: MatchOptions,
    #[command(flatten)]
    pub refine: RefineOptions,
    #[command(flatten)]
    pub calibration: CalibratedRigArgs,
    #[command(flatten)]
    pub uncertainty: UncertaintyOptions,
}

/// Where and against what a flow derived from a rough one (refined, fitted) is
/// measured and written.
struct Derived<'a> {
    results: std::path::PathBuf,
    rig: &'a scan::rig::Rig,
    truth: &'a FlowImage,
    reference: &'a Tracer,
    formats: Vec<scan::io::MeshFormat>,
}

/// Reconstructs and measures output `name`, writes results/<name>/, and returns
/// its evaluation.
fn write_derived(d: &Derived<'_>, name: &str, flow: &FlowImage) -> anyhow::Result<Evaluation> {
    let rec = reconstruct_and_measure(
        d.rig,
        name,
        flow,
        d.truth,
        d.reference,
        &MeshParams::default(),
    )?;
    write_refined_results(&d.results.join(name), flow, d.truth, &rec, &d.formats)?;
    Ok(rec.evaluation)
}

pub fn run(a: ScanArgs) -> anyhow::Result<()> {
    let rig = a.sim.rig.load()?;
    let calibrated = a.calibration.load_given(&rig)?;
    // Load the model first: a bad model fails before minutes of rendering.
    let mut model = a.refine.load()?;
    let (scene, split) = scene_from_args(&a.sim)?;
    let params = a.sim.render.params(a.sim.seed);
    let out = AtomicDir::new(&a.sim.out, a.sim.force)?;
    let calibrated = a.calibration.resolve(
        calibrated,
        &rig,
        a.sim.seed,
        &out.path().join("calibration"),
    )?;
    eprintln!(
        "rendering {} at {}x{} px…",
        scene.name, rig.left.width_px, rig.left.height_px
    );
    let mut sim = Scan::render(&rig, &scene, &params).context("rendering the scan")?;
    if sim.ground_truth.valid_count() == 0 {
        return Err(scan::Error::Invalid {
            what: "scene".into(),
            reason: format!(
                "no pixel of `{}` is seen by both cameras and lit by the projector: the object is outside \
                 the working volume (~300 mm around 0.7 m in front of the rig); check --pose",
                scene.name
            ),
        }
        .into());
    }
    let mut meta = write_sample(out.path(), &sim, split, a.sim.frames, &mut || {})?;
    // From here on (matching, triangulation, surface distance) the rig is the calibrated
    // one; the frames, textures and ground truth were made with the true rig above.
    if let Some(est) = calibrated {
        eprintln!("matching and triangulating with the calibrated rig");
        sim.rig = est;
    }
    let rig = sim.rig.clone();
    let truth = FlowImage {
        width: sim.ground_truth.width,
        height: sim.ground_truth.height,
        data: sim.ground_truth.flow_px.clone(),
    };
    let reference = Tracer::new(&sim.mesh_left)?;
    let match_params = MatchParams::default();
    let mut evaluations: Vec<Evaluation> = Vec::new();
    let methods = a.matching.method.methods();
    if let Some(m) = &model {
        let want = m.contract().rough_method.clone();
        if !methods.iter().any(|x| x.name() == want) {
            return Err(scan::Error::Invalid {
                what: "--refine".into(),
                reason: format!(
                    "the model expects `{want}` rough flow, but --method runs {:?}",
                    methods.iter().map(|x| x.name()).collect::<Vec<_>>()
                ),
            }
            .into());
        }
    }
    let pb = progress(sim.num_frames() as u64, "matching");
    let results = match_scan_methods(
        &sim,
        &methods,
        &match_params,
        a.matching.normalise,
        &mut || pb.inc(1),
    )
    .context("matching the frames")?;
    pb.finish_and_clear();
    let textures = (
        sim.texture(scan::sim::Side::Left),
        sim.texture(scan::sim::Side::Right),
    );
    // Every method's flow, for the pixel-set table: (name, masked, unmasked, index of the rough flow refined).
    let mut flows: Vec<(String, FlowImage, Option<FlowImage>, Option<usize>)> = Vec::new();
    let derived = Derived {
        results: out.path().join("results"),
        rig: &rig,
        truth: &truth,
        reference: &reference,
        formats: a.matching.mesh_formats(),
    };
    for (i, mut result) in results.into_iter().enumerate() {
        let method = result.method;
        // The refiner gets the matcher's whole flow; what is published and measured
        // is bounded by --max-uncertainty-mm when given.
        let raw_rough = result.flow.clone();
        result.flow = a
            .uncertainty
            .apply(&rig, method.name(), result.flow, &raw_rough)?;
        let rec = reconstruct_and_measure(
            &rig,
            method.name(),
            &result.flow,
            &truth,
            &reference,
            &MeshParams::default(),
        )?;
        write_method_results(
            &out.path().join("results").join(method.name()),
            &result,
            &truth,
            &rec,
            &a.matching.mesh_formats(),
        )?;
        if i == 0 {
            write_flow_with_mask(out.path(), "A", &result.flow)?;
            meta.rough_flow_method = Some(method.name().to_string());
        }
        evaluations.push(rec.evaluation);
        let rough_index = flows.len();
        flows.push((method.name().to_string(), result.flow.clone(), None, None));
        if a.refine.quadric {
            let started = std::time::Instant::now();
            let fitted = Refiner::QuadricFit(a.refine.quadric_params.get())
                .apply(&raw_rough, &textures.0, &textures.1)
                .context("quadric fit of the rough flow")?;
            let name = format!("{}-quadfit", method.name());
            eprintln!(
                "quadric fit of the {} flow in {:.2} s",
                method.name(),
                started.elapsed().as_secs_f64()
            );
            let flow = a.uncertainty.apply(&rig, &name, fitted.flow, &raw_rough)?;
            evaluations.push(write_derived(&derived, &name, &flow)?);
            flows.push((name, flow, None, Some(rough_index)));
        }
        if let Some(m) = model
            .as_mut()
            .filter(|m| m.contract().rough_method == method.name())
        {
            let started = std::time::Instant::now();
            let refined = m
                .refine(&raw_rough, &textures.0, &textures.1)
                .with_context(|| format!("refining with {}", m.path().display()))?;
            // Published on the rough flow's pixels unless --complete-holes, bounded
            // by --max-correction-px when given.
            let refined = a.refine.publish(
                scan::refine::RefinerOutput {
                    flow: refined.flow,
                    unmasked: Some(refined.unmasked),
                },
                &raw_rough,
            )?;
            eprintln!(
                "refined {} flow in {:.2} s",
                method.name(),
                started.elapsed().as_secs_f64()
            );
            let name = format!("{}-refined", method.name());
            let refined = scan::refine::RefinerOutput {
                flow: a.uncertainty.apply(&rig, &name, refined.flow, &raw_rough)?,
                unmasked: refined.unmasked,
            };
            evaluations.push(write_derived(&derived, &name, &refined.flow)?);
            flows.push((name, refined.flow, refined.unmasked, Some(rough_index)));
        }
    }
    write_meta(out.path(), &meta)?;
    let band: Option<Vec<bool>> = scan::io::read_gray_png(&out.path().join("edge_band.png"))
        .ok()
        .map(|b| b.as_raw().iter().map(|&v| v > 127).collect());
    let method_flows: Vec<scan::metrics::MethodFlow<'_>> = flows
        .iter()
        .map(|(m, f, u, a)| scan::metrics::MethodFlow {
            method: m.clone(),
            flow: f,
            unmasked: u.as_ref(),
            input: a.map(|k| &flows[k].1),
        })
        .collect();
    let scores = scan::metrics::score_methods(&method_flows, &truth, band.as_deref(), |f| {
        super::eval::sd_of(&rig, &reference, f)
    });
    let sets = super::eval::tables_markdown(&[(scene.name.clone(), scores.clone())]);
    let table = table2_markdown(&[(scene.name.clone(), evaluations.clone())]);
    let rig_note = if a.calibration.is_calibrated() {
        format!(" {}", a.calibration.note())
    } else {
        String::new()
    };
    let report = format!(
        "# Scan report: {}\n\n{}x{} px, {} line positions, seed {}.{rig_note}\n\n## Pixel sets\n\n`common` = valid in the \
         ground truth and in every method below; `own` = valid in the ground truth and in this method (coverage = own \
         / ground-truth pixels); `all` = every ground-truth pixel from a refiner's unmasked output; edge band = \
         `common` within 0.5 mm of an albedo edge. SD common / own: mean distance to the ground-truth mesh (mm) of the triangulated points on common pixels / of every point the method publishes (its whole masked flow, pixels outside the ground truth included).\n\n{sets}\n\
         ## Per method (each on its own pixels)\n\n{table}",
        scene.name, meta.width, meta.height, meta.line_positions, a.sim.seed
    );
    std::fs::write(out.path().join("report.md"), &report).context("writing report.md")?;
    let metrics = serde_json::json!({
        "object": scene.name, "split": split, "methods": evaluations, "pixel_sets": scores,
        "model": model.as_ref().map(|m| m.path().display().to_string()),
        "calibrated_rig": a.calibration.calibrated_rig.as_ref().map(|p| p.display().to_string()),
        "calibrate_first_views": a.calibration.calibrate_first,
        "calibration_board": a.calibration.calibration_board.as_ref().map(|p| p.display().to_string()),
    });
    std::fs::write(
        out.path().join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?,
    )
    .context("writing metrics.json")?;
    let dir = out.commit()?;
    println!("{sets}\nwrote {}", dir.display());
    Ok(())
}
