//! `linematch bench suite`: the four nodes of a launch file (default the demo's)
//! as processes over DDS, scanning continuously, watched by an observer node:
//! per scan the latency from the last and from the first frame pair published
//! to the mesh published (DDS source timestamps on this machine's clock), beside
//! the capture's own duration (line positions / camera rate: the physical
//! floor of first frame → mesh); and each node's resident memory after every
//! scan, with its growth over the second half of the run.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context as _};
use clap::Args;
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::shape_msgs::Mesh;
use msgs::RosMessage;
use ros2_client::{Context, ContextOptions, NodeName, NodeOptions, Subscription};

use linematch_nodes::launch::{run_with, LaunchOptions};
use linematch_nodes::node::dds::{qos_for, topic_name};
use linematch_nodes::node::topics;
use linematch_nodes::node::wake::{Wake, IDLE_WAIT};

#[derive(Args, Debug)]
pub struct BenchSuiteArgs {
    /// Launch file of the four nodes (namespace /scanner).
    #[arg(long, default_value = "config/launch/demo.yaml")]
    pub launch: PathBuf,
    /// Scans to run (every node gets `scans` = this).
    #[arg(long, default_value_t = 3)]
    pub scans: u32,
    /// Image scale of the simulated rig (1 = 1328×1048).
    #[arg(long, default_value_t = 1.0)]
    pub scale: f64,
    /// Line positions per scan (0 = half the projector width: 640 at full size).
    #[arg(long, default_value_t = 0)]
    pub line_positions: u32,
    /// Camera frame rate, Hz.
    #[arg(long, default_value_t = 120.0)]
    pub rate_hz: f64,
    /// LineMatchGAN model the refiner runs (empty = pass-through, no refinement).
    #[arg(long, default_value = super::common::SHIPPED_MODEL)]
    pub model: String,
    /// Line matcher (paper or spacetime; the demo's is spacetime).
    #[arg(long, default_value = "spacetime")]
    pub method: String,
    /// More NODE.NAME:=VALUE overrides (after the benchmark's own).
    #[arg(short = 'p', long = "param", value_name = "NODE.NAME:=VALUE")]
    pub param: Vec<String>,
    /// DDS domain of the run (its own, so a running suite is not disturbed).
    #[arg(long, default_value_t = 44)]
    pub domain: u16,
    /// Forward every line the nodes log (default: only warnings and errors).
    #[arg(long)]
    pub verbose: bool,
    /// Stop the nodes when the observer has seen nothing for this long, s (a node
    /// that waits for a scan that will never come).
    #[arg(long, default_value_t = 120.0)]
    pub idle_timeout_s: f64,
    /// Longest wall time of the whole run, s.
    #[arg(long, default_value_t = 1800.0)]
    pub timeout_s: f64,
}

/// One scan as the observer saw it (ns since the epoch).
#[derive(Debug, Default, Clone)]
struct ScanSeen {
    id: String,
    expected: u32,
    frames: u32,
    first_frame_ns: Option<i64>,
    last_frame_ns: Option<i64>,
    complete: bool,
    mesh_ns: Option<i64>,
}

/// Resident and peak memory of a process, MiB (VmRSS, VmHWM).
fn proc_mem_mib(pid: u32) -> Option<(f64, f64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |k: &str| -> Option<f64> {
        let l = s.lines().find(|l| l.starts_with(k))?;
        Some(l.split_whitespace().nth(1)?.parse::<f64>().ok()? / 1024.0)
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// Least-squares slope of `y` over its index.
fn slope(y: &[f64]) -> f64 {
    let n = y.len() as f64;
    if y.len() < 2 {
        return 0.0;
    }
    let mx = (n - 1.0) / 2.0;
    let my = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, v) in y.iter().enumerate() {
        sxy += (i as f64 - mx) * (v - my);
        sxx += (i as f64 - mx).powi(2);
    }
    sxy / sxx
}

fn subscribe<M: RosMessage + serde::de::DeserializeOwned + 'static>(
    node: &mut ros2_client::Node,
    t: &str,
) -> anyhow::Result<Subscription<M>> {
    let name = topic_name(&format!("/scanner/{t}"))?;
    let topic = node
        .create_topic(&name, M::message_type_name(), &qos_for(t))
        .map_err(|e| anyhow!("topic {t}: {e:?}"))?;
    node.create_subscription::<M>(&topic, None)
        .map_err(|e| anyhow!("subscription {t}: {e:?}"))
}

fn stats(v: &[f64]) -> String {
    if v.is_empty() {
        return "–".into();
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    format!(
        "min {:.3} / median {:.3} / max {:.3}",
        s[0],
        s[s.len() / 2],
        s[s.len() - 1]
    )
}

pub fn run(a: BenchSuiteArgs) -> anyhow::Result<()> {
    if a.scans == 0 {
        bail!("--scans must be at least 1");
    }
    if !a.launch.is_file() {
        bail!(
            "launch file {} not found (run from the repository root or pass --launch)",
            a.launch.display()
        );
    }
    let n = a.scans.to_string();
    // Production settings: no ground truth written, publish only (metrics and files
    // would add work a cell without ground truth does not do).
    let mut overrides: Vec<String> = [
        format!("stereo_capture.scans:={n}"),
        format!("line_matcher.scans:={n}"),
        format!("gan_refiner.scans:={n}"),
        format!("mesh_publisher.scans:={n}"),
        format!("stereo_capture.scale:={}", a.scale),
        format!("stereo_capture.line_positions:={}", a.line_positions),
        format!("stereo_capture.rate_hz:={}", a.rate_hz),
        format!("gan_refiner.model:={}", a.model),
        format!("line_matcher.method:={}", a.method),
        "stereo_capture.output_dir:=".into(),
        "mesh_publisher.output_dir:=".into(),
        // line_matcher, mesh_publisher and this observer.
        "stereo_capture.wait_for_subscribers:=3".into(),
    ]
    .into();
    overrides.extend(a.param.iter().cloned());

    // The observer: frame_info (small, stamped when the pair is published),
    // scan_events, and the mesh (what a consumer of the suite waits for).
    let ctx = Context::with_options(ContextOptions::new().domain_id(a.domain))
        .map_err(|e| anyhow!("DDS context: {e:?}"))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/bench", "suite_observer").map_err(|e| anyhow!("{e:?}"))?,
            NodeOptions::new(),
        )
        .map_err(|e| anyhow!("observer node: {e:?}"))?;
    let mut frames: Subscription<FrameInfo> = subscribe(&mut node, topics::FRAME_INFO)?;
    let mut events: Subscription<ScanEvent> = subscribe(&mut node, topics::SCAN_EVENTS)?;
    let mut meshes: Subscription<Mesh> = subscribe(&mut node, topics::MESH)?;
    // Idle rounds wait for the next sample instead of polling.
    let mut wake = Wake::new("bench", vec![&mut frames, &mut events, &mut meshes]);

    let pids = Arc::new(Mutex::new(Vec::new()));
    let options = LaunchOptions {
        env: vec![("ROS_DOMAIN_ID".into(), a.domain.to_string())],
        quiet: !a.verbose,
        pids: Some(pids.clone()),
        ..LaunchOptions::default()
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    ctrlc::set_handler(move || s.store(true, Ordering::SeqCst))?;
    let (launch_path, ov, st) = (a.launch.clone(), overrides.clone(), stop.clone());
    let launcher = std::thread::spawn(move || run_with(&launch_path, &ov, &options, st));

    println!(
        "suite benchmark: {} scans, scale {} ({}), {} line positions at {} Hz, matcher {}, refiner model {}, four nodes as processes over DDS (domain {}), launch file {}",
        a.scans,
        a.scale,
        if a.scale == 1.0 { "1328x1048".to_string() } else { format!("{:.0}x{:.0}", 1328.0 * a.scale, 1048.0 * a.scale) },
        if a.line_positions == 0 { "half the projector width".to_string() } else { a.line_positions.to_string() },
        a.rate_hz,
        a.method,
        if a.model.is_empty() { "none (pass-through)" } else { &a.model },
        a.domain,
        a.launch.display()
    );
    println!("  {}", linematch_nodes::node::dds::socket_limit_line());
    let started = Instant::now();
    let mut scans: Vec<ScanSeen> = Vec::new();
    // COMPLETE seen, mesh not yet: the next mesh is the oldest of these.
    let mut awaiting_mesh: VecDeque<usize> = VecDeque::new();
    let mut mem: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut names: Vec<(String, u32)> = Vec::new();
    let mut finished_at: Option<Instant> = None;
    let mut last_seen = Instant::now();
    loop {
        let mut any = false;
        while let Ok(Some((ev, _))) = events.take() {
            any = true;
            match ev.event {
                ScanEvent::START => scans.push(ScanSeen {
                    id: ev.scan_id,
                    expected: ev.line_positions,
                    ..ScanSeen::default()
                }),
                ScanEvent::COMPLETE => {
                    if let Some(i) = scans.iter().position(|s| s.id == ev.scan_id) {
                        scans[i].complete = true;
                        awaiting_mesh.push_back(i);
                    }
                }
                _ => {}
            }
        }
        while let Ok(Some((fi, _))) = frames.take() {
            any = true;
            if let Some(s) = scans.iter_mut().find(|s| s.id == fi.scan_id) {
                let t = fi.header.stamp.to_nanos();
                s.frames += 1;
                s.first_frame_ns = Some(s.first_frame_ns.map_or(t, |v| v.min(t)));
                s.last_frame_ns = Some(s.last_frame_ns.map_or(t, |v| v.max(t)));
            }
        }
        while let Ok(Some((_mesh, info))) = meshes.take() {
            any = true;
            let published = info.source_timestamp().map(|t| t.to_nanos());
            if let Some(i) = awaiting_mesh.pop_front() {
                scans[i].mesh_ns = published;
            }
            if names.is_empty() {
                names = pids.lock().map(|v| v.clone()).unwrap_or_default();
            }
            mem.push(
                names
                    .iter()
                    .map(|(_, pid)| proc_mem_mib(*pid).unwrap_or((f64::NAN, f64::NAN)))
                    .collect(),
            );
        }
        if launcher.is_finished() {
            let t = *finished_at.get_or_insert_with(Instant::now);
            if !any && t.elapsed() > Duration::from_millis(500) {
                break;
            }
        }
        if any {
            last_seen = Instant::now();
        }
        let idle = last_seen.elapsed().as_secs_f64() > a.idle_timeout_s;
        if (idle || started.elapsed().as_secs_f64() > a.timeout_s) && !stop.load(Ordering::SeqCst) {
            eprintln!(
                "[bench] {}: stopping the nodes",
                if idle {
                    "nothing seen for --idle-timeout-s"
                } else {
                    "--timeout-s reached"
                }
            );
            stop.store(true, Ordering::SeqCst);
        }
        if !any {
            wake.wait(IDLE_WAIT);
        }
    }
    let code = launcher
        .join()
        .map_err(|_| anyhow!("the launcher thread panicked"))?
        .context("launch")?;

    let capture_s = |s: &ScanSeen| f64::from(s.expected) / a.rate_hz;
    println!(
        "  {:>10} {:>8} {:>14} {:>16} {:>17} {:>14}",
        "scan", "frames", "capture s", "last frame→mesh", "first frame→mesh", "÷ capture"
    );
    let (mut last_lat, mut first_lat) = (Vec::new(), Vec::new());
    for s in &scans {
        let l = s
            .mesh_ns
            .zip(s.last_frame_ns)
            .map(|(m, f)| (m - f) as f64 / 1e9);
        let f = s
            .mesh_ns
            .zip(s.first_frame_ns)
            .map(|(m, f)| (m - f) as f64 / 1e9);
        let fmt = |v: Option<f64>| v.map_or("no mesh".to_string(), |v| format!("{v:.3} s"));
        println!(
            "  {:>10} {:>8} {:>14.3} {:>16} {:>17} {:>14}",
            s.id,
            format!("{}/{}", s.frames, s.expected),
            capture_s(s),
            fmt(l),
            fmt(f),
            f.map_or("–".to_string(), |f| format!("{:.3}", f / capture_s(s)))
        );
        last_lat.extend(l);
        first_lat.extend(f);
    }
    println!(
        "  last frame published → mesh published : {} s (target <= 1 s)",
        stats(&last_lat)
    );
    println!(
        "  first frame published → mesh published: {} s (target <= 6.3 s at 640 positions, 120 Hz)",
        stats(&first_lat)
    );
    let lost: u32 = scans
        .iter()
        .map(|s| s.expected.saturating_sub(s.frames))
        .sum();
    let total: u32 = scans.iter().map(|s| s.expected).sum();
    println!("  frame_info seen by the observer: {} of {total} ({lost} not seen; the matcher reports its own losses in /diagnostics)", total - lost);
    if !mem.is_empty() {
        println!("  resident memory per node after each scan's mesh (VmRSS, MiB); growth = least-squares slope over the second half of the scans:");
        println!(
            "  {:>16} {:>10} {:>10} {:>10} {:>10} {:>16} {:>10}",
            "node", "scan 1", "middle", "last", "peak", "growth MiB/scan", "samples"
        );
        for (k, (name, _)) in names.iter().enumerate() {
            let rss: Vec<f64> = mem
                .iter()
                .map(|m| m[k].0)
                .filter(|v| v.is_finite())
                .collect();
            let hwm = mem
                .iter()
                .map(|m| m[k].1)
                .filter(|v| v.is_finite())
                .fold(f64::NAN, f64::max);
            if rss.is_empty() {
                println!("  {name:>16} (exited before the first sample)");
                continue;
            }
            let half = &rss[rss.len() / 2..];
            println!(
                "  {name:>16} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>16.4} {:>10}",
                rss[0],
                rss[rss.len() / 2],
                rss[rss.len() - 1],
                hwm,
                slope(half),
                rss.len()
            );
        }
        println!("  VmRSS (MiB) at every tenth of the run:");
        for (k, (name, _)) in names.iter().enumerate() {
            let rss: Vec<f64> = mem.iter().map(|m| m[k].0).collect();
            let marks: Vec<String> = (1..=10)
                .map(|d| rss[(rss.len() * d / 10).saturating_sub(1)])
                .map(|v| format!("{v:.1}"))
                .collect();
            println!("  {name:>16} {}", marks.join(" "));
        }
    }
    if code != 0 {
        bail!("a node failed (launcher exit {code}); see the warnings above");
    }
    if scans.len() < a.scans as usize || scans.iter().any(|s| s.mesh_ns.is_none()) {
        bail!(
            "{} scans started, {} with a mesh seen: the run is incomplete",
            scans.len(),
            scans.iter().filter(|s| s.mesh_ns.is_some()).count()
        );
    }
    Ok(())
}
