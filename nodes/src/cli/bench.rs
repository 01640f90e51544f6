//! `linematch bench`: print speed and memory figures beside a physical reference
//! measured in the same run.

use std::time::Instant;

use clap::{Args, Subcommand};
use scan::io::FlowImage;
use scan::matching::{MatchParams, Matcher, Method};
use scan::recon::{grid_mesh, triangulate_flow, MeshParams};
use scan::scene::Tracer;
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, Side};

use super::common::{builtin_object, RenderArgs, RigArgs};

#[derive(Subcommand, Debug)]
pub enum BenchCommand {
    /// Full scan synthesis: ray casting + all frame pairs streamed, and peak memory.
    Sim(BenchSimArgs),
    /// Line detection + matching throughput per core, reconstruction and surface-distance times.
    Match(BenchSimArgs),
    /// LineMatchGAN inference (ONNX Runtime) at 1024×768 beside PyTorch eager of the
    /// same architecture (same run), and peak memory at 1328×1048.
    Refine(BenchRefineArgs),
    /// Recording full-size mono8 stereo frames into an MCAP bag (each compression)
    /// beside the disk's raw sequential write speed (same run).
    Record(super::bench_record::BenchRecordArgs),
    /// Full-size stereo frames over DDS (the suite's QoS) at several rates: delivered,
    /// dropped, latency, beside memcpy (same run).
    Transport(super::bench_transport::BenchTransportArgs),
    /// The four nodes over DDS scanning continuously: last/first frame → mesh latency
    /// per scan beside the capture's duration, and each node's memory per scan.
    Suite(super::bench_suite::BenchSuiteArgs),
    /// Large scan products (a full-size flow, 11 MB) between two participants while
    /// frames stream into the sender, beside the same with no frames (same run).
    Products(super::bench_products::BenchProductsArgs),
    /// Alignment and signed deviation of a ≈ 250 k-point scan against a ≈ 100 k-triangle CAD,
    /// beside brute-force closest points (same run).
    Inspect(super::bench_inspect::BenchInspectArgs),
    /// The inspection's detection table: a CAD part scanned nominal and with dents and
    /// bumps (depths × radii × poses × seeds), rough and refined flow inspected side by side.
    Detection(super::bench_detection::BenchDetectionArgs),
    /// The flow uncertainty model: fitted on the val object, its reliability by decile
    /// (predicted against actual error) on the test objects, rough and refined.
    Uncertainty(super::bench_uncertainty::BenchUncertaintyArgs),
}

#[derive(Args, Debug)]
pub struct BenchRefineArgs {
    /// Model to time.
    #[arg(long, default_value = super::common::SHIPPED_MODEL)]
    pub model: std::path::PathBuf,
    /// ONNX Runtime (and PyTorch) threads.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Timed runs (after one warm-up); the minimum is reported beside the median.
    #[arg(long, default_value_t = 5)]
    pub runs: usize,
    /// Python with the training package's requirements for the PyTorch peer
    /// (default: $LINEMATCH_PYTHON, else the cached venv of scripts/python-env.sh).
    #[arg(long)]
    pub python: Option<std::path::PathBuf>,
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
        BenchCommand::Match(a) => bench_match(a),
        BenchCommand::Refine(a) => bench_refine(a),
        BenchCommand::Record(a) => super::bench_record::run(a),
        BenchCommand::Transport(a) => super::bench_transport::run(a),
        BenchCommand::Suite(a) => super::bench_suite::run(a),
        BenchCommand::Products(a) => super::bench_products::run(a),
        BenchCommand::Inspect(a) => super::bench_inspect::run(a),
        BenchCommand::Detection(a) => super::bench_detection::run(a),
        BenchCommand::Uncertainty(a) => super::bench_uncertainty::run(a),
    }
}

/// A smooth synthetic rough flow with holes, and textures, of `w`×`h` px.
fn synthetic_refine_input(w: usize, h: usize) -> (FlowImage, image::RgbImage, image::RgbImage) {
    let flow = FlowImage {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|k| {
                let (x, y) = ((k % w) as f32, (k / w) as f32);
                if ((x / 37.0).sin() * (y / 23.0).cos()) > 0.8 {
                    [f32::NAN; 2]
                } else {
                    [-150.0 + 0.05 * x + 3.0 * (y / 90.0).sin(), 0.2]
                }
            })
            .collect(),
    };
    let tex = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        image::Rgb([
            ((x * 7) % 251) as u8,
            ((y * 5) % 241) as u8,
            (((x + y) * 3) % 239) as u8,
        ])
    });
    (flow, tex.clone(), tex)
}

fn bench_refine(a: BenchRefineArgs) -> anyhow::Result<()> {
    use anyhow::Context;
    let mut model = scan::refine::RefineModel::load(&a.model, a.threads)?;
    let (w, h) = (1024usize, 768usize);
    let (flow, l, r) = synthetic_refine_input(w, h);
    model.refine(&flow, &l, &r)?; // warm-up
    let mut times = Vec::new();
    for _ in 0..a.runs.max(1) {
        let t = Instant::now();
        std::hint::black_box(model.refine(&flow, &l, &r)?);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let (min, med) = (times[0], times[times.len() / 2]);
    println!(
        "refinement at {w}x{h}, {} threads, model {}",
        a.threads,
        a.model.display()
    );
    println!("  ONNX Runtime via ort (input build + run + blend): min {min:.3} s, median {med:.3} s (target <= 0.5 s)");
    let python = a
        .python
        .clone()
        .or_else(|| std::env::var_os("LINEMATCH_PYTHON").map(Into::into))
        .or_else(|| {
            scan::refine::runtime_library_path().and_then(|p| {
                // …/venv-X/lib/python3.N/site-packages/onnxruntime/capi/lib… → …/venv-X/bin/python
                p.ancestors().nth(6).map(|v| v.join("bin/python"))
            })
        });
    match python {
        Some(py) => {
            let training = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../training");
            let out = std::process::Command::new(&py)
                .current_dir(&training)
                .env("OMP_WAIT_POLICY", "PASSIVE")
                .args(["-m", "linematch_train.bench", "--eager-of"])
                .arg(
                    std::fs::canonicalize(&a.model)
                        .with_context(|| a.model.display().to_string())?,
                )
                .args([
                    "--onnx-size",
                    &format!("{w}x{h}"),
                    "--threads",
                    &a.threads.to_string(),
                    "--runs",
                    &a.runs.to_string(),
                ])
                .output()
                .with_context(|| format!("running {}", py.display()))?;
            let text = String::from_utf8_lossy(&out.stdout);
            let eager = text
                .lines()
                .find_map(|l| l.strip_prefix("eager_seconds_min "))
                .and_then(|v| v.trim().parse::<f64>().ok());
            match eager {
                Some(e) => println!(
                    "  PyTorch eager, same architecture, same run: min {e:.3} s → ort takes {:.2}× PyTorch's time",
                    min / e
                ),
                None => println!(
                    "  PyTorch eager peer failed: {}",
                    String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
                ),
            }
        }
        None => println!("  PyTorch eager peer skipped: no Python found (set LINEMATCH_PYTHON)"),
    }
    let (fw, fh) = (1328usize, 1048usize);
    let (flow, l, r) = synthetic_refine_input(fw, fh);
    let before = peak_rss_mib();
    let t = Instant::now();
    model.refine(&flow, &l, &r)?;
    let full = t.elapsed().as_secs_f64();
    if let (Some(b), Some(p)) = (before, peak_rss_mib()) {
        println!(
            "  full size {fw}x{fh}: {full:.3} s; peak memory of the process (VmHWM) {p:.0} MiB (before this run {b:.0} MiB; target <= 1024 MiB)"
        );
    }
    Ok(())
}

/// Peak resident memory of this process (VmHWM), MiB.
pub fn peak_rss_mib() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

/// Frames per second of a plain copy of `frames`, cycled `count` times in order.
pub fn memcpy_fps_of(frames: &[&[u8]], count: usize) -> f64 {
    let mut dst = vec![0u8; frames.first().map_or(0, |f| f.len())];
    let t = Instant::now();
    for i in 0..count {
        dst.copy_from_slice(frames[i % frames.len()]);
        std::hint::black_box(&dst);
    }
    count as f64 / t.elapsed().as_secs_f64()
}

fn bench_sim(a: BenchSimArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let obj = builtin_object(&a.object)?;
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
    let copy = memcpy_fps_of(&[out[0].as_slice(), out[1].as_slice()], 2000);
    let synth_fps = (2 * n) as f64 / t_frames;
    println!(
        "bench sim: object {}, {w}x{h} px, {} rays/px, {n} line positions, {} threads",
        a.object,
        params.supersample.pow(2),
        rayon::current_num_threads()
    );
    println!("  ray casting + ground truth : {t_cast:.2} s");
    println!(
        "  {} frames synthesised      : {t_frames:.2} s ({synth_fps:.0} frames/s)",
        2 * n
    );
    println!(
        "  total scan synthesis       : {:.2} s (target <= 10 s)",
        t_cast + t_frames
    );
    println!(
        "  memcpy of the same frames  : {copy:.0} frames/s (hot cache) on one core; synthesis is {:.1}x slower",
        copy / synth_fps
    );
    if let Some(m) = peak_rss_mib() {
        println!("  peak memory (VmHWM)        : {m:.0} MiB (target <= 2048 MiB)");
    }
    Ok(())
}

fn bench_match(a: BenchSimArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let obj = builtin_object(&a.object)?;
    let scan = Scan::render(&rig, &Scene::builtin(obj, 1), &a.render.params(1))?;
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let n = scan.num_frames();
    // Keep a slice of the sequence in memory so rendering is not timed.
    let held = 64.min(n);
    let first = n / 2 - held / 2;
    let frames: Vec<[Vec<u8>; 2]> = (first..first + held)
        .map(|k| {
            [
                scan.frame(Side::Left, k).into_raw(),
                scan.frame(Side::Right, k).into_raw(),
            ]
        })
        .collect();
    let one_core = rayon::ThreadPoolBuilder::new().num_threads(1).build()?;
    let views: Vec<&[u8]> = frames
        .iter()
        .flat_map(|p| [p[0].as_slice(), p[1].as_slice()])
        .collect();
    let copy = memcpy_fps_of(&views, 2 * n);
    println!("bench match: object {}, {w}x{h} px, {n} line positions ({held} distinct pairs cycled), one core", a.object);
    println!("  memcpy of the same frames      : {copy:.0} frames/s (physical ceiling for reading every frame once)");
    for method in Method::ALL {
        let pairs = if method == Method::Paper {
            n
        } else {
            n.min(160)
        };
        let mut m = Matcher::new(method, &rig, pairs, &MatchParams::default())?;
        let t = Instant::now();
        one_core.install(|| -> anyhow::Result<()> {
            for k in 0..pairs {
                let [l, r] = &frames[k % held];
                m.push(l, r)?;
            }
            Ok(())
        })?;
        let t_push = t.elapsed().as_secs_f64();
        let t2 = Instant::now();
        let res = one_core.install(|| m.finish())?;
        let t_finish = t2.elapsed().as_secs_f64();
        let fps = (2 * pairs) as f64 / (t_push + t_finish);
        println!(
            "  {:9} detection + matching : {fps:.0} frames/s per core ({:.2}x memcpy time; {} pairs in {:.3} s + finish {:.3} s, {} px matched)",
            method.name(), copy / fps, pairs, t_push, t_finish, res.valid_count()
        );
        if method == Method::Paper {
            println!("  paper method target            : >= 2000 frames/s per core, within 2.5x of memcpy; a {n}-position scan matches in {:.2} s", (2 * n) as f64 / fps);
        }
    }
    let truth = FlowImage {
        width: w,
        height: h,
        data: scan.ground_truth.flow_px.clone(),
    };
    let t = Instant::now();
    let cloud = triangulate_flow(&rig, &truth, None)?;
    let mesh = grid_mesh(&cloud, rig.left.fx_px, &MeshParams::default());
    let t_rec = t.elapsed().as_secs_f64();
    println!("  reconstruction + meshing       : {:.0} ms for {} points, {} triangles ({} threads; target <= 200 ms)",
        t_rec * 1e3, cloud.valid_count(), mesh.triangles.len(), rayon::current_num_threads());
    // Surface distance: 1.4 M points against a ~100 k-triangle mesh.
    let vase = BuiltinObject::Vase.mesh(0);
    let tracer = Tracer::new(&vase)?;
    let verts = &vase.vertices_m;
    let pts: Vec<[f32; 3]> = (0..1_390_000usize)
        .map(|i| {
            let v = verts[(i * 7919) % verts.len()];
            let o = ((i % 97) as f64 - 48.0) * 2e-6;
            [(v.x + o) as f32, (v.y - o) as f32, (v.z + o) as f32]
        })
        .collect();
    let t = Instant::now();
    let (sd, _) = scan::metrics::surface_distance(&pts, &tracer);
    let t_sd = t.elapsed().as_secs_f64();
    println!("  surface distance               : {:.2} s for {} points vs {} triangles ({} threads; target <= 2 s)",
        t_sd, sd.count, vase.triangles.len(), rayon::current_num_threads());
    Ok(())
}
