//! `linematch bench inspect`: alignment and deviation of a full-size scan
//! (≈ 250 k points) against a ≈ 100 k-triangle CAD, beside brute-force closest
//! points (every triangle per query) and Open3D (point-to-plane ICP and its
//! RaycastingScene's closest points, `tests/peers/inspect_open3d.py`), the class
//! of algorithm CloudCompare and scripted inspection use, measured in the same run.

use std::time::Instant;

use clap::Args;
use inspect::align::{align, AlignParams};
use inspect::deviation::signed_deviations_mm;
use inspect::reference::{brute_force_distance_m, Reference};
use inspect::spec::Spec;
use inspect::synthetic::{ortho_scan, stepped_block, subdivide};
use inspect::InspectOptions;
use nalgebra::{Isometry3, Point3, Vector3};

#[derive(Args, Debug)]
pub struct BenchInspectArgs {
    /// Reference triangles (about; the 20-triangle stepped block split regularly).
    #[arg(long, default_value_t = 100_000)]
    pub triangles: usize,
    /// Scan points (about; an orthographic grid scan of the block).
    #[arg(long, default_value_t = 250_000)]
    pub points: usize,
    /// Timed runs; the minimum is reported beside the median.
    #[arg(long, default_value_t = 3)]
    pub runs: usize,
    /// Queries for the brute-force peer.
    #[arg(long, default_value_t = 200)]
    pub brute_queries: usize,
    /// Python with Open3D for the Open3D peer (default: $LINEMATCH_PEERS_PYTHON;
    /// `bash scripts/python-env.sh tests/peers/requirements.txt` makes one).
    #[arg(long, value_name = "PYTHON")]
    pub peer_python: Option<std::path::PathBuf>,
}

/// What the Open3D peer measured (`tests/peers/inspect_open3d.py`).
#[derive(serde::Deserialize, Debug)]
struct Open3dRun {
    open3d: String,
    target_s: [f64; 2],
    icp_s: [f64; 2],
    icp_points: usize,
    icp_rmse_mm: f64,
    icp_max_point_error_mm: f64,
    scene_build_s: [f64; 2],
    distance_s: [f64; 2],
}

struct PeerJob<'a> {
    cad: &'a scan::scene::Mesh,
    scan: &'a scan::scene::Mesh,
    guess: Isometry3<f64>,
    truth: Isometry3<f64>,
    aligned: Isometry3<f64>,
    runs: usize,
    max_points: usize,
}

/// Runs the Open3D peer on the same CAD and scan; its figures and the unsigned
/// distance of every scan point after `aligned`.
fn open3d_peer(py: &std::path::Path, job: &PeerJob) -> anyhow::Result<(Open3dRun, Vec<f64>)> {
    use anyhow::Context;
    let dir = tempfile::tempdir()?;
    let (cad_path, scan_path) = (dir.path().join("cad.ply"), dir.path().join("scan.ply"));
    scan::io::write_mesh(&cad_path, job.cad, scan::io::MeshFormat::PlyBinary)?;
    scan::io::write_mesh(&scan_path, job.scan, scan::io::MeshFormat::PlyBinary)?;
    let job_path = dir.path().join("job.json");
    std::fs::write(
        &job_path,
        serde_json::to_string(&serde_json::json!({
            "runs": job.runs,
            "guess": inspect::align::matrix_rows(&job.guess),
            "truth": inspect::align::matrix_rows(&job.truth),
            "aligned": inspect::align::matrix_rows(&job.aligned),
            "max_points": job.max_points,
            // Our first iterations reach as far (the CAD's diagonal); 10 mm holds
            // the 5 mm / 5° start's points.
            "gate_m": 0.01,
        }))?,
    )?;
    let dist_path = dir.path().join("dist.f64");
    let script =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/inspect_open3d.py");
    let out = std::process::Command::new(py)
        .env("OMP_NUM_THREADS", rayon::current_num_threads().to_string())
        .arg(&script)
        .args([&cad_path, &scan_path, &job_path, &dist_path])
        .output()
        .with_context(|| format!("running {} {}", py.display(), script.display()))?;
    if !out.status.success() {
        anyhow::bail!(
            "the Open3D peer failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
    }
    let text = String::from_utf8_lossy(&out.stdout);
    let run: Open3dRun = serde_json::from_str(text.lines().last().unwrap_or(""))
        .with_context(|| format!("the Open3D peer's output: {text}"))?;
    let bytes = std::fs::read(&dist_path)?;
    let dist = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
        .collect();
    Ok((run, dist))
}

fn timed<T>(runs: usize, mut f: impl FnMut() -> T) -> (T, f64, f64) {
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..runs.max(1) {
        let t = Instant::now();
        last = Some(f());
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let out = last.unwrap_or_else(f);
    (out, times[0], times[times.len() / 2])
}

/// Deterministic Gaussian noise (xorshift + Box-Muller).
fn noisy(points: &mut [Point3<f64>], sigma_m: f64) {
    let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut u = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    for p in points {
        let (a, b) = (u(), u());
        let g = (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos();
        p.z += sigma_m * g;
    }
}

pub fn run(a: BenchInspectArgs) -> anyhow::Result<()> {
    let block = stepped_block(0.06, 0.04, 0.03, 0.015);
    let n = ((a.triangles as f64 / 20.0).sqrt().round() as usize).max(1);
    let cad = subdivide(&block, n);
    // The block seen along (0.3, 0.4, -1) shows ≈ 2.8e-3 m² (projected, measured).
    let spacing = (2.8e-3 / a.points.max(1) as f64).sqrt();
    let local = ortho_scan(&block, Vector3::new(0.3, 0.4, -1.0), spacing);
    let scan_from_reference =
        Isometry3::new(Vector3::new(0.01, -0.02, 0.7), Vector3::new(0.3, 2.6, -0.2));
    let mut scan = local.transformed(&scan_from_reference);
    noisy(&mut scan.vertices_m, 30e-6);
    let truth = scan_from_reference.inverse();
    let threads = rayon::current_num_threads();
    println!(
        "reference: stepped block 60×40×30 mm, {} triangles; scan: {} points ({:.3} mm grid, 0.03 mm noise); {threads} threads\n",
        cad.triangles.len(),
        scan.vertices_m.len(),
        spacing * 1e3
    );
    let (reference, r_min, r_med) = timed(a.runs, || Reference::from_mesh(cad.clone()));
    let reference = reference?;
    let off = Isometry3::new(
        Vector3::new(0.005, -0.005, 0.005),
        Vector3::new(0.0873, 0.0, 0.0),
    ) * truth;
    let p = AlignParams::default();
    let (guided, g_min, g_med) = timed(a.runs, || {
        align(&reference, &scan.vertices_m, Some(off), &p)
    });
    let guided = guided?;
    let (global, s_min, s_med) = timed(a.runs, || align(&reference, &scan.vertices_m, None, &p));
    let global = global?;
    let (dev, d_min, d_med) = timed(a.runs, || {
        signed_deviations_mm(&reference, &scan.vertices_m, &guided.reference_from_scan)
    });
    let spec = Spec::symmetric(0.1)?;
    let opt = InspectOptions {
        reference_from_scan_guess: Some(off),
        ..Default::default()
    };
    let (full, f_min, f_med) = timed(a.runs, || inspect::inspect(&scan, &reference, &spec, &opt));
    let (full, _) = full?;
    // Brute force: every triangle per query, on a few points.
    let q: Vec<Point3<f64>> = scan
        .vertices_m
        .iter()
        .step_by((scan.vertices_m.len() / a.brute_queries.max(1)).max(1))
        .map(|s| guided.reference_from_scan.transform_point(s))
        .collect();
    let t = Instant::now();
    let brute: Vec<f64> = q.iter().map(|p| brute_force_distance_m(&cad, p)).collect();
    let brute_per_query = t.elapsed().as_secs_f64() / q.len().max(1) as f64;
    let t = Instant::now();
    let bvh: Vec<f64> = q
        .iter()
        .filter_map(|p| reference.closest(p, 1.0).map(|c| c.signed_m.abs()))
        .collect();
    let bvh_per_query = t.elapsed().as_secs_f64() / q.len().max(1) as f64;
    let agree = brute
        .iter()
        .zip(&bvh)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let err = |iso: &Isometry3<f64>| {
        scan.vertices_m
            .iter()
            .step_by(97)
            .map(|s| (iso.transform_point(s) - truth.transform_point(s)).norm())
            .fold(0.0, f64::max)
            * 1e3
    };
    println!("| step | min (s) | median (s) | result |\n|---|---|---|---|");
    println!("| reference BVH build | {r_min:.3} | {r_med:.3} | |");
    println!(
        "| align from a 5 mm / 5° guess | {g_min:.3} | {g_med:.3} | rms {:.4} mm, {} iterations, converged {}, max point error {:.4} mm |",
        guided.rms_mm, guided.iterations, guided.converged, err(&guided.reference_from_scan)
    );
    println!(
        "| align without a guess ({} starts) | {s_min:.3} | {s_med:.3} | rms {:.4} mm, max point error {:.4} mm |",
        global.starts,
        global.rms_mm,
        err(&global.reference_from_scan)
    );
    println!(
        "| signed deviation of every point | {d_min:.3} | {d_med:.3} | {} points, {:.0} ns/point |",
        dev.len(),
        1e9 * d_min / dev.len().max(1) as f64
    );
    println!(
        "| whole inspection (guess; filter, defects, coverage) | {f_min:.3} | {f_med:.3} | {}, {} defects |",
        full.verdict,
        full.defects.len()
    );
    println!(
        "\nclosest point per query: BVH {:.2} µs, brute force over {} triangles {:.0} µs ({:.0}× slower; max difference {:.1e} m over {} queries, one thread)",
        bvh_per_query * 1e6,
        cad.triangles.len(),
        brute_per_query * 1e6,
        brute_per_query / bvh_per_query.max(1e-12),
        agree,
        q.len()
    );
    println!(
        "alignment + deviation (guess): {:.3} s (minimum runs)",
        g_min + d_min
    );
    let python = a
        .peer_python
        .clone()
        .or_else(|| std::env::var_os("LINEMATCH_PEERS_PYTHON").map(Into::into));
    let Some(py) = python else {
        println!(
            "\nOpen3D peer not run: no Python given (--peer-python, or LINEMATCH_PEERS_PYTHON=$(bash scripts/python-env.sh tests/peers/requirements.txt)/bin/python)"
        );
        return Ok(());
    };
    let job = PeerJob {
        cad: &cad,
        scan: &scan,
        guess: off,
        truth,
        aligned: guided.reference_from_scan,
        runs: a.runs,
        max_points: p.max_points,
    };
    match open3d_peer(&py, &job) {
        Ok((o, dist)) => {
            let diff = dist
                .iter()
                .zip(&dev)
                .filter(|(_, d)| d.is_finite())
                .map(|(o, d)| (o * 1e3 - d.abs()).abs())
                .fold(0.0, f64::max);
            println!(
                "\nOpen3D {} in the same run ({} threads; point-to-plane ICP on the same {} points from the same guess, target the CAD sampled at one point per scan point with its faces' normals; RaycastingScene closest points, float32):",
                o.open3d, threads, o.icp_points
            );
            println!("| step | ours min (s) | Open3D min (s) | Open3D median (s) | ours / Open3D | Open3D result |\n|---|---|---|---|---|---|");
            println!(
                "| target: BVH build / CAD sampling | {r_min:.3} | {:.3} | {:.3} | {:.2} | |",
                o.target_s[0],
                o.target_s[1],
                r_min / o.target_s[0].max(1e-12)
            );
            println!(
                "| align from the 5 mm / 5° guess | {g_min:.3} | {:.3} | {:.3} | {:.2} | inlier rmse {:.4} mm, max point error {:.4} mm (ours {:.4}) |",
                o.icp_s[0], o.icp_s[1], g_min / o.icp_s[0].max(1e-12), o.icp_rmse_mm, o.icp_max_point_error_mm,
                err(&guided.reference_from_scan)
            );
            println!(
                "| closest-point structure (parry BVH / Embree scene) | {r_min:.3} | {:.3} | {:.3} | {:.2} | |",
                o.scene_build_s[0], o.scene_build_s[1], r_min / o.scene_build_s[0].max(1e-12)
            );
            println!(
                "| distance of every point | {d_min:.3} | {:.3} | {:.3} | {:.2} | max difference to ours {diff:.2e} mm (unsigned) |",
                o.distance_s[0], o.distance_s[1], d_min / o.distance_s[0].max(1e-12)
            );
            println!(
                "alignment + deviation (guess): ours {:.3} s, Open3D {:.3} s (ICP + distances, its target and scene builds apart): {:.2}×",
                g_min + d_min,
                o.icp_s[0] + o.distance_s[0],
                (g_min + d_min) / (o.icp_s[0] + o.distance_s[0]).max(1e-12)
            );
        }
        Err(e) => println!("\nOpen3D peer failed: {e:#}"),
    }
    Ok(())
}
