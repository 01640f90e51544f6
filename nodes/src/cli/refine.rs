//! `linematch refine`: LineMatchGAN refinement of a sample folder's rough flow.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use scan::io::{read_flow_exr, read_rgb_png, AtomicDir, FlowImage, MeshFormat};
use scan::pipeline::{reconstruct_and_measure, write_refined_results};
use scan::recon::MeshParams;
use scan::refine::RefineModel;
use scan::rig::load_rig;
use scan::scene::{load_mesh, Tracer};

use super::common::{CompleteHoles, ValidThreshold, SHIPPED_MODEL};

#[derive(Args, Debug)]
pub struct RefineArgs {
    /// Sample folder (S_l.png, S_r.png, rig.yaml and the rough flow the model expects:
    /// A.exr for `paper`, A_spacetime.exr for `spacetime`; in a `linematch scan` folder
    /// results/<method>/A.exr).
    #[arg(long, value_name = "DIR")]
    pub sample: PathBuf,
    /// LineMatchGAN ONNX model.
    #[arg(long, value_name = "MODEL", default_value = SHIPPED_MODEL)]
    pub model: PathBuf,
    /// ONNX Runtime intra-op threads, 0 = its default.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    #[command(flatten)]
    pub valid_threshold: ValidThreshold,
    #[command(flatten)]
    pub complete_holes: CompleteHoles,
    /// Output folder (default: SAMPLE/results/<method>-refined), written atomically.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

/// The rough flow of `method` in a sample folder: a dataset sample's `A_<method>.exr`
/// (`A.exr` for `paper`), else a `linematch scan` folder's `results/<method>/A.exr`.
/// When none exists, the first name, so the error names the file a dataset has.
fn rough_file(sample: &std::path::Path, method: &str) -> PathBuf {
    let mut names = vec![sample.join(format!("A_{method}.exr"))];
    if method == "paper" {
        names.push(sample.join("A.exr"));
    }
    names.push(sample.join("results").join(method).join("A.exr"));
    names
        .iter()
        .find(|p| p.is_file())
        .unwrap_or(&names[0])
        .clone()
}

pub fn run(a: RefineArgs) -> anyhow::Result<()> {
    let mut model = RefineModel::load(&a.model, a.threads)?;
    a.valid_threshold.apply(&mut model)?;
    let method = model.contract().rough_method.clone();
    let a_file = rough_file(&a.sample, &method);
    let rough = read_flow_exr(&a_file)?;
    let left = read_rgb_png(&a.sample.join("S_l.png"))?;
    let right = read_rgb_png(&a.sample.join("S_r.png"))?;
    let rig = load_rig(&a.sample.join("rig.yaml"))?;
    if (rig.left.width_px as usize, rig.left.height_px as usize) != (rough.width, rough.height) {
        return Err(scan::Error::Image {
            path: a_file.clone(),
            reason: format!(
                "{}×{} px disagrees with the rig's {}×{} px",
                rough.width, rough.height, rig.left.width_px, rig.left.height_px
            ),
        }
        .into());
    }
    let started = std::time::Instant::now();
    let refined = model
        .refine(&rough, &left, &right)
        .with_context(|| format!("refining {}", a_file.display()))?;
    // Written on the rough flow's pixels unless --complete-holes.
    let refined = a.complete_holes.apply(
        scan::refine::RefinerOutput {
            flow: refined.flow,
            unmasked: Some(refined.unmasked),
        },
        &rough,
    )?;
    let secs = started.elapsed().as_secs_f64();
    let out_path = a
        .out
        .clone()
        .unwrap_or_else(|| a.sample.join("results").join(format!("{method}-refined")));
    let out = AtomicDir::new(&out_path, a.force)?;
    // Metrics where the sample has ground truth.
    let truth_path = a.sample.join("B.exr");
    let truth = if truth_path.is_file() {
        read_flow_exr(&truth_path)?
    } else {
        FlowImage::new_invalid(rough.width, rough.height)
    };
    let mesh_path = a.sample.join("mesh.ply");
    if mesh_path.is_file() && truth_path.is_file() {
        let reference = Tracer::new(&load_mesh(&mesh_path, 1.0)?)?;
        let rec = reconstruct_and_measure(
            &rig,
            &format!("{method}-refined"),
            &refined.flow,
            &truth,
            &reference,
            &MeshParams::default(),
        )?;
        write_refined_results(
            out.path(),
            &refined.flow,
            &truth,
            &rec,
            &[MeshFormat::PlyBinary, MeshFormat::Stl],
        )?;
        println!(
            "{method}-refined: EPE {:.4} px over {} own pixels (coverage {:.1} %), SD {:.4} mm",
            rec.evaluation.epe.mean_px,
            rec.evaluation.epe.count,
            100.0 * rec.evaluation.epe.coverage,
            rec.evaluation.surface.mean_mm
        );
    } else {
        scan::pipeline::write_flow_with_mask(out.path(), "B_hat", &refined.flow)?;
    }
    let dir = out.commit()?;
    println!("refined in {secs:.2} s; wrote {}", dir.display());
    Ok(())
}
