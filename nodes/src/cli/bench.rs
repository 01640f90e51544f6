//! `linematch bench`: print speed and memory figures beside a physical reference
//! measured in the same run.

use std::time::Instant;

use clap::{Args, Subcommand};
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, Side};

use super::common::{RenderArgs, RigArgs};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Full scan synthesis: ray casting + all frame pairs streamed, and peak memory.
    Sim(BenchSimArgs),
}

#[derive(Args, Debug)]
pub struct BenchSimArgs {
    /// Built-in object to scan.
    #[arg(long, default_value = "gnome")]
    pub object: String,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
}

pub fn run(cmd: BenchCommand) -> anyhow::Result<()> {
    match cmd {
        BenchCommand::Sim(a) => bench_sim(a),
    }
}

/// Peak resident memory of this process (VmHWM), MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Frames per second of a plain copy of `bytes`-sized frames (the memory ceiling).
pub fn memcpy_fps(bytes: usize, frames: usize) -> f64 {
    let src = vec![7u8; bytes];
    let mut dst = vec![0u8; bytes];
    let t = Instant::now();
    for i in 0..frames {
        dst.copy_from_slice(&src);
        dst[i % bytes] ^= 1;
        std::hint::black_box(&dst);
    }
    frames as f64 / t.elapsed().as_secs_f64()
}

fn bench_sim(a: BenchSimArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let obj = BuiltinObject::from_name(&a.object).ok_or_else(|| scan::Error::Invalid {
        what: "--object".into(),
        reason: format!("unknown object `{}`", a.object),
    })?;
    let scene = Scene::builtin(obj, 1);
    let params = a.render.params(1);
    let t0 = Instant::now();
    let scan = Scan::render(&rig, &scene, &params)?;
    let t_cast = t0.elapsed().as_secs_f64();
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let mut scratch = [scan.scratch(Side::Left), scan.scratch(Side::Right)];
    let mut out = [vec![0u8; w * h], vec![0u8; w * h]];
    let t1 = Instant::now();
    for k in 0..scan.num_frames() {
        scan.frame_pair(k, &mut scratch, &mut out);
        std::hint::black_box(&out);
    }
    let t_frames = t1.elapsed().as_secs_f64();
    let n = scan.num_frames();
    let copy = memcpy_fps(w * h, 2000);
    let synth_fps = (2 * n) as f64 / t_frames;
    println!("bench sim: object {}, {w}x{h} px, {} rays/px, {n} line positions, {} threads",
        a.object, params.supersample.pow(2), rayon::current_num_threads());
    println!("  ray casting + ground truth : {t_cast:.2} s");
    println!("  {} frames synthesised      : {t_frames:.2} s ({synth_fps:.0} frames/s)", 2 * n);
    println!("  total scan synthesis       : {:.2} s (target <= 10 s)", t_cast + t_frames);
    println!("  memcpy of the same frames  : {copy:.0} frames/s on one core; synthesis is {:.1}x slower", copy / synth_fps);
    if let Some(m) = peak_rss_mib() {
        println!("  peak memory (VmHWM)        : {m:.0} MiB (target <= 2048 MiB)");
    }
    Ok(())
}
