//! `linematch match`: rough flow from frame sequences on disk (a sample folder
//! written by `linematch sim --frames`, or one laid out the same way).

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use scan::dataset::SampleMeta;
use scan::io::{read_flow_exr, read_gray_png, AtomicDir};
use scan::matching::{MatchParams, Matcher, Reference};
use scan::pipeline::{
    reconstruct_and_measure, table2_markdown, write_match_outputs, write_mesh_formats,
    write_method_results,
};
use scan::recon::{grid_mesh, triangulate_flow, MeshParams};
use scan::rig::{load_rig, Rig};
use scan::scene::{load_mesh, Tracer};

use super::common::{progress, read_json, MatchOptions};

#[derive(Args, Debug)]
pub struct MatchArgs {
    /// Sample folder holding frames/left_NNNN.png, frames/right_NNNN.png (mono8) and rig.yaml.
    #[arg(long, value_name = "DIR")]
    pub sample: PathBuf,
    /// Rig calibration (default: SAMPLE/rig.yaml).
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Number of line positions (default: meta.json's line_positions, else the frames found).
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    #[command(flatten)]
    pub matching: MatchOptions,
    /// Output folder, written atomically (default: SAMPLE/matched).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

/// Refuses an output folder that is the sample folder or contains it: replacing it
/// would delete the input.
fn refuse_output_over_input(out: &Path, sample: &Path) -> anyhow::Result<()> {
    let abs = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let (o, s) = (abs(out), abs(sample));
    let (o, s) = (o.canonicalize().unwrap_or(o), s.canonicalize().unwrap_or(s));
    if s.starts_with(&o) {
        return Err(bad(
            "--out",
            format!(
                "{} is or contains the input sample {}; choose another folder",
                out.display(),
                sample.display()
            ),
        ));
    }
    Ok(())
}

fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.to_string(),
        reason,
    }
    .into()
}

/// Reads one mono8 frame and checks its size against the rig.
fn read_frame(path: &Path, rig: &Rig) -> anyhow::Result<Vec<u8>> {
    let img = read_gray_png(path)?;
    let (w, h) = (rig.left.width_px, rig.left.height_px);
    if img.width() != w || img.height() != h {
        return Err(bad(
            "frame",
            format!(
                "{} is {}x{}, the rig's cameras are {w}x{h}",
                path.display(),
                img.width(),
                img.height()
            ),
        ));
    }
    Ok(img.into_raw())
}

pub fn run(a: MatchArgs) -> anyhow::Result<()> {
    let rig_path = a.rig.clone().unwrap_or_else(|| a.sample.join("rig.yaml"));
    let rig = load_rig(&rig_path).context("loading the rig")?;
    let meta_path = a.sample.join("meta.json");
    let meta: Option<SampleMeta> = if meta_path.is_file() {
        Some(read_json(&meta_path)?)
    } else {
        None
    };
    let fdir = a.sample.join("frames");
    let frame_path = |side: &str, k: usize| fdir.join(format!("{side}_{k:04}.png"));
    let found = (0..)
        .take_while(|&k| frame_path("left", k).is_file() && frame_path("right", k).is_file())
        .count();
    let expected = a
        .frames
        .or(meta.as_ref().map(|m| m.line_positions))
        .unwrap_or(found);
    if expected == 0 || found < expected {
        return Err(bad(
            "frame sequence",
            format!(
                "{} holds {found} complete frame pairs, expected {expected} (one per line position); first missing: {}",
                fdir.display(),
                frame_path(if frame_path("left", found).is_file() { "right" } else { "left" }, found).display()
            ),
        ));
    }
    let methods = a.matching.method.methods();
    let params = MatchParams::default();
    let mut matchers = Vec::new();
    for &m in &methods {
        let mut matcher = Matcher::new(m, &rig, expected, &params)?;
        if a.matching.normalise {
            let r = |side: &str| -> anyhow::Result<Reference> {
                Ok(Reference {
                    black: read_frame(&fdir.join(format!("{side}_black.png")), &rig)?,
                    white: read_frame(&fdir.join(format!("{side}_white.png")), &rig)?,
                })
            };
            matcher = matcher.with_references(r("left")?, r("right")?)?;
        }
        matchers.push(matcher);
    }
    let out_path = a.out.clone().unwrap_or_else(|| a.sample.join("matched"));
    refuse_output_over_input(&out_path, &a.sample)?;
    let out = AtomicDir::new(&out_path, a.force)?;
    let pb = progress(expected as u64, "frames");
    for k in 0..expected {
        let l = read_frame(&frame_path("left", k), &rig)?;
        let r = read_frame(&frame_path("right", k), &rig)?;
        for m in &mut matchers {
            m.push(&l, &r)?;
        }
        pb.inc(1);
    }
    pb.finish_and_clear();
    // Ground truth, when the sample has it, gives metrics.
    let truth = a.sample.join("B.exr");
    let gt_mesh = a.sample.join("mesh.ply");
    let ground_truth = if truth.is_file() && gt_mesh.is_file() {
        Some((
            read_flow_exr(&truth)?,
            Tracer::new(&load_mesh(&gt_mesh, 1.0)?)?,
        ))
    } else {
        None
    };
    let formats = a.matching.mesh_formats();
    let mut evaluations = Vec::new();
    for m in matchers {
        let result = m.finish()?;
        let dir = out.path().join(result.method.name());
        match &ground_truth {
            Some((b, reference)) => {
                let rec = reconstruct_and_measure(
                    &rig,
                    result.method.name(),
                    &result.flow,
                    b,
                    reference,
                    &MeshParams::default(),
                )?;
                write_method_results(&dir, &result, b, &rec, &formats)?;
                evaluations.push(rec.evaluation);
            }
            None => {
                write_match_outputs(&dir, &result)?;
                let cloud = triangulate_flow(&rig, &result.flow, None)?;
                write_mesh_formats(
                    &dir,
                    &grid_mesh(&cloud, rig.left.fx_px, &MeshParams::default()),
                    &formats,
                )?;
            }
        }
    }
    let name = meta.map_or_else(|| a.sample.display().to_string(), |m| m.object);
    if !evaluations.is_empty() {
        let table = table2_markdown(&[(name, evaluations)]);
        std::fs::write(out.path().join("report.md"), &table).context("writing report.md")?;
        println!("{table}");
    }
    let dir = out.commit()?;
    println!("wrote {}", dir.display());
    Ok(())
}
