//! `/diagnostics` from every node of a launch at 1 Hz while it runs (issue 16:
//! `stereo_capture` published only while it scanned), in diagnostic_updater's
//! style: each status named `node_name: task`, with a hardware_id and the
//! node's key values.
//!
//! The demo launch (config/launch/demo.yaml, plus the recorder of `--record`)
//! runs with the capture waiting for a trigger that never comes and every node
//! told to run until stopped: nobody scans, so what is counted is the idle
//! nodes' diagnostics. Once every node has been heard from, the test counts
//! each node's statuses over a window of [`WINDOW_S`] seconds of its own clock.
//! At 1 Hz that is `WINDOW_S` statuses; the floor is `WINDOW_S - 2`: one for the
//! phase of the node's period against the window's edges, one for a period
//! stretched by a loaded machine (2 cores shared with builds). A count, not a
//! timing: a node that publishes only while it scans (0 here) or stops after
//! its first status fails it by far.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/kill_on_drop.rs"]
mod kill_on_drop;
use kill_on_drop::KillOnDrop;

#[path = "common/logs.rs"]
mod logs;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use linematch_nodes::node::dds::qos_for;
use linematch_nodes::node::topics;
use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use msgs::RosMessage;
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};

/// The counting window, seconds.
const WINDOW_S: u64 = 6;

/// The nodes of the launch.
const NODES: [&str; 5] = [
    "stereo_capture",
    "line_matcher",
    "gan_refiner",
    "mesh_publisher",
    "bag_recorder",
];

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn every_node_of_a_launch_publishes_diagnostics_at_1_hz_while_idle() {
    let dir = tempfile::tempdir().unwrap();
    let domain = (12 + (std::process::id() * 17) % 200) as u16;
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "diagnostics_listener").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let t = node
        .create_topic(
            &Name::new("/", "diagnostics").unwrap(),
            DiagnosticArray::message_type_name(),
            &qos_for(topics::DIAGNOSTICS),
        )
        .unwrap();
    let diag = node
        .create_subscription::<DiagnosticArray>(&t, None)
        .unwrap();

    let p = |s: String| ["-p".to_string(), s];
    let mut args: Vec<String> = vec![
        "launch".into(),
        "config/launch/demo.yaml".into(),
        format!("--record={}", dir.path().join("rec.mcap").display()),
    ];
    args.extend(p("stereo_capture.start:=trigger".into()));
    args.extend(p("stereo_capture.scale:=0.1".into()));
    args.extend(p(format!(
        "stereo_capture.output_dir:={}",
        dir.path().join("gt").display()
    )));
    args.extend(p(format!(
        "mesh_publisher.output_dir:={}",
        dir.path().join("out").display()
    )));
    args.extend(p("gan_refiner.model:=".into()));
    for n in [
        "stereo_capture",
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
    ] {
        args.extend(p(format!("{n}.scans:=0")));
    }
    let logs = logs::Logs::new();
    let _launch = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .current_dir(root())
            .args(&args)
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stderr(logs.to("launch"))
            .spawn()
            .unwrap(),
    );

    let node_of = |s: &DiagnosticStatus| {
        NODES
            .iter()
            .find(|n| s.name.starts_with(&format!("{n}: ")))
            .copied()
    };
    // Every node heard from (start-up: at most 60 s), then the window.
    let mut seen: BTreeMap<&str, DiagnosticStatus> = BTreeMap::new();
    let t0 = Instant::now();
    while seen.len() < NODES.len() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "no /diagnostics within 60 s from {:?}",
            NODES
                .iter()
                .filter(|n| !seen.contains_key(*n))
                .collect::<Vec<_>>()
        );
        while let Ok(Some((m, _))) = diag.take() {
            for s in m.status {
                if let Some(n) = node_of(&s) {
                    seen.insert(n, s);
                }
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    for (n, s) in &seen {
        assert!(!s.hardware_id.is_empty(), "{n}: no hardware_id: {s:?}");
        assert!(s.level <= DiagnosticStatus::STALE, "{n}: level {}", s.level);
        assert!(
            s.values.iter().any(|kv| kv.key == "node"),
            "{n}: no key values: {s:?}"
        );
    }
    let mut counts: BTreeMap<&str, u64> = NODES.iter().map(|n| (*n, 0)).collect();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(WINDOW_S) {
        while let Ok(Some((m, _))) = diag.take() {
            for s in m.status {
                if let Some(n) = node_of(&s) {
                    *counts.entry(n).or_default() += 1;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    eprintln!("statuses in {WINDOW_S} s: {counts:?}");
    for (n, c) in &counts {
        assert!(
            *c >= WINDOW_S - 2,
            "{n}: {c} /diagnostics in {WINDOW_S} s (1 Hz: {WINDOW_S}, floor {})",
            WINDOW_S - 2
        );
    }
}
