//! `linematch scan`: simulator → matching → reconstruction → metrics, one object.

use anyhow::Context;
use clap::Args;
use scan::dataset::{write_meta, write_sample};
use scan::io::{AtomicDir, FlowImage};
use scan::matching::MatchParams;
use scan::pipeline::{
    match_scan_methods, reconstruct_and_measure, table2_markdown, write_flow_with_mask,
    write_method_results, Evaluation,
};
use scan::recon::MeshParams;
use scan::scene::Tracer;
use scan::sim::Scan;

use super::common::{progress, MatchOptions};
use super::sim::{scene_from_args, SimArgs};

#[derive(Args, Debug)]
pub struct ScanArgs {
    #[command(flatten)]
    pub sim: SimArgs,
    #[command(flatten)]
    pub matching: MatchOptions,
}

pub fn run(a: ScanArgs) -> anyhow::Result<()> {
    let rig = a.sim.rig.load()?;
    let (scene, split) = scene_from_args(&a.sim)?;
    let params = a.sim.render.params(a.sim.seed);
    let out = AtomicDir::new(&a.sim.out, a.sim.force)?;
    eprintln!(
        "rendering {} at {}x{} px…",
        scene.name, rig.left.width_px, rig.left.height_px
    );
    let sim = Scan::render(&rig, &scene, &params).context("rendering the scan")?;
    let mut meta = write_sample(out.path(), &sim, split, a.sim.frames, &mut || {})?;
    let truth = FlowImage {
        width: sim.ground_truth.width,
        height: sim.ground_truth.height,
        data: sim.ground_truth.flow_px.clone(),
    };
    let reference = Tracer::new(&sim.mesh_left)?;
    let match_params = MatchParams::default();
    let mut evaluations: Vec<Evaluation> = Vec::new();
    let methods = a.matching.method.methods();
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
    for (i, result) in results.into_iter().enumerate() {
        let method = result.method;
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
    }
    write_meta(out.path(), &meta)?;
    let table = table2_markdown(&[(scene.name.clone(), evaluations.clone())]);
    let report = format!(
        "# Scan report: {}\n\n{}x{} px, {} line positions, seed {}. EPE over pixels valid in the ground truth; \
         SD from reconstructed points to the ground-truth mesh.\n\n{table}",
        scene.name, meta.width, meta.height, meta.line_positions, a.sim.seed
    );
    std::fs::write(out.path().join("report.md"), &report).context("writing report.md")?;
    let metrics =
        serde_json::json!({ "object": scene.name, "split": split, "methods": evaluations });
    std::fs::write(
        out.path().join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?,
    )
    .context("writing metrics.json")?;
    let dir = out.commit()?;
    println!("{table}\nwrote {}", dir.display());
    Ok(())
}
