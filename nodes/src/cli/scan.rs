//! `linematch scan`: simulator → matching → reconstruction → metrics, one object.

use anyhow::Context;
use clap::{Args, ValueEnum};
use scan::dataset::{write_meta, write_sample};
use scan::io::{AtomicDir, FlowImage, MeshFormat};
use scan::matching::{MatchParams, Method};
use scan::pipeline::{
    match_scan_methods, reconstruct_and_measure, table2_markdown, write_flow_with_mask,
    write_method_results, Evaluation,
};
use scan::recon::MeshParams;
use scan::scene::Tracer;
use scan::sim::Scan;

use super::common::progress;
use super::sim::{scene_from_args, SimArgs};

/// Which line matcher(s) to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// The paper's Algorithm 1 (per-frame line centres, epipolar intersection).
    Paper,
    /// Spacetime temporal-peak matching (Curless & Levoy 1995).
    Spacetime,
    /// Both, paper first.
    All,
}

impl MethodArg {
    pub fn methods(self) -> Vec<Method> {
        match self {
            MethodArg::Paper => vec![Method::Paper],
            MethodArg::Spacetime => vec![Method::Spacetime],
            MethodArg::All => Method::ALL.to_vec(),
        }
    }
}

#[derive(Args, Debug)]
pub struct ScanArgs {
    #[command(flatten)]
    pub sim: SimArgs,
    /// Line matching method.
    #[arg(long, value_enum, default_value_t = MethodArg::All)]
    pub method: MethodArg,
    /// Reflectance-normalise frames by black/white reference frames before matching.
    #[arg(long)]
    pub normalise: bool,
    /// Mesh files to write per method (comma separated): ply, ply-ascii, stl, obj.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [MeshFormatArg::Ply, MeshFormatArg::Stl])]
    pub mesh_format: Vec<MeshFormatArg>,
}

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeshFormatArg {
    /// Binary little-endian PLY (mesh.ply).
    Ply,
    /// ASCII PLY (mesh_ascii.ply).
    PlyAscii,
    /// Binary STL (mesh.stl).
    Stl,
    /// Wavefront OBJ (mesh.obj).
    Obj,
}

/// The library formats of a list of `--mesh-format` values.
pub fn mesh_formats(v: &[MeshFormatArg]) -> Vec<MeshFormat> {
    v.iter()
        .map(|f| match f {
            MeshFormatArg::Ply => MeshFormat::PlyBinary,
            MeshFormatArg::PlyAscii => MeshFormat::PlyAscii,
            MeshFormatArg::Stl => MeshFormat::Stl,
            MeshFormatArg::Obj => MeshFormat::Obj,
        })
        .collect()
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
    let methods = a.method.methods();
    let pb = progress(sim.num_frames() as u64, "matching");
    let results = match_scan_methods(&sim, &methods, &match_params, a.normalise, &mut || {
        pb.inc(1)
    })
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
            &mesh_formats(&a.mesh_format),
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
