//! `use_sim_time` over DDS (issue 16), as `ros2 bag play --clock` with nodes
//! launched `use_sim_time:=true`: `bag_player -p clock_hz:=40` replays
//! bags/gnome through line_matcher → gan_refiner (pass-through) →
//! mesh_publisher (config/launch/replay.yaml), every node given
//! `use_sim_time: true` by a parameter file's `/**` entry, and a subscriber in
//! this test reads `/clock`, the products and `/diagnostics` meanwhile.
//!
//! The check that the nodes stamp with the bag's time, not the wall clock:
//! the bag was recorded before this test started (checked), so a stamp inside
//! the bag's recorded span `[first, last]` log time is not a wall-clock stamp
//! taken during the test. Every `/clock` value lies in the span; the products'
//! headers (flow/rough, flow/refined, points, mesh_marker) carry the bag's scan
//! START stamp; the pipeline nodes' `/diagnostics` headers (stamped by each
//! node with its clock, wall time without `use_sim_time`) lie in the span,
//! except those sent before a node's first `/clock`, which carry 0 as rclcpp's
//! ROS time does then.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/kill_on_drop.rs"]
mod kill_on_drop;
use kill_on_drop::KillOnDrop;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use linematch_nodes::node::dds::qos_for;
use linematch_nodes::node::topics;
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::DiagnosticArray;
use msgs::linematch_msgs::ScanEvent;
use msgs::rosgraph_msgs::Clock;
use msgs::sensor_msgs::{Image, PointCloud2};
use msgs::visualization_msgs::Marker;
use msgs::RosMessage;
use ros2_client::{Context, ContextOptions, Name, Node, NodeName, NodeOptions, Subscription};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A subscription to the absolute `topic`, with the QoS the suite publishes it with.
fn sub<M: RosMessage + serde::de::DeserializeOwned + 'static>(
    node: &mut Node,
    topic: &str,
    qos_of: &str,
) -> Subscription<M> {
    let (ns, base) = topic.rsplit_once('/').unwrap();
    let name = Name::new(if ns.is_empty() { "/" } else { ns }, base).unwrap();
    let t = node
        .create_topic(&name, M::message_type_name(), &qos_for(qos_of))
        .unwrap();
    node.create_subscription(&t, None).unwrap()
}

fn take<M: 'static + serde::de::DeserializeOwned>(s: &Subscription<M>) -> Vec<M> {
    let mut v = Vec::new();
    while let Ok(Some((m, _))) = s.take() {
        v.push(m);
    }
    v
}

#[test]
fn a_replay_with_use_sim_time_stamps_with_the_bags_time() {
    let test_start = Time::now().to_nanos();
    let bag_path = root().join("bags/gnome/scan.mcap");
    let b = bag::Bag::open(&bag_path).unwrap();
    let first = b.messages.iter().map(|m| m.log_time_ns).min().unwrap() as i64;
    let last = b.messages.iter().map(|m| m.log_time_ns).max().unwrap() as i64;
    assert!(
        last < test_start - 1_000_000_000,
        "the bag must be older than this test for its time to differ from the wall clock"
    );
    let in_span = |t: &Time| (first..=last).contains(&t.to_nanos());
    let starts: Vec<i64> = b
        .messages
        .iter()
        .filter(|m| b.topic_of(m).name == "/scanner/scan_events")
        .map(|m| b.decode::<ScanEvent>(m).unwrap())
        .filter(|e| e.event == ScanEvent::START)
        .map(|e| e.header.stamp.to_nanos())
        .collect();
    assert_eq!(starts.len(), 1, "bags/gnome holds one scan");

    let dir = tempfile::tempdir().unwrap();
    let sim = dir.path().join("sim_time.yaml");
    std::fs::write(&sim, "/**:\n  ros__parameters:\n    use_sim_time: true\n").unwrap();
    // replay.yaml with the `/**` file after each node's own parameter file.
    let replay = std::fs::read_to_string(root().join("config/launch/replay.yaml")).unwrap();
    let mut launch = String::new();
    for line in replay.lines() {
        launch.push_str(line);
        launch.push('\n');
        if let Some(indent) = line.find("- from: config/params/") {
            launch.push_str(&format!(
                "{}- from: {}\n",
                " ".repeat(indent),
                sim.display()
            ));
        }
    }
    assert_eq!(launch.matches("sim_time.yaml").count(), 4, "{launch}");
    let file = dir.path().join("replay_sim.yaml");
    std::fs::write(&file, launch).unwrap();
    let out = dir.path().join("out");

    let domain = (10 + (std::process::id() * 13) % 200) as u16;
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "sim_time_listener").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let clock = sub::<Clock>(&mut node, "/clock", topics::CLOCK);
    let diag = sub::<DiagnosticArray>(&mut node, "/diagnostics", topics::DIAGNOSTICS);
    let rough = sub::<Image>(&mut node, "/scanner/flow/rough", topics::FLOW_ROUGH);
    let refined = sub::<Image>(&mut node, "/scanner/flow/refined", topics::FLOW_REFINED);
    let points = sub::<PointCloud2>(&mut node, "/scanner/points", topics::POINTS);
    let marker = sub::<Marker>(&mut node, "/scanner/mesh_marker", topics::MESH_MARKER);

    let mut launcher = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .current_dir(root())
            .args(["launch", file.to_str().unwrap()])
            .args([
                "-p",
                &format!("bag_player.bag:={}", bag_path.display()),
                "-p",
                "bag_player.clock_hz:=40",
                "-p",
                "gan_refiner.model:=",
                "-p",
                &format!("mesh_publisher.output_dir:={}", out.display()),
            ])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    let mut clocks = Vec::new();
    let mut diags: BTreeMap<String, Vec<Time>> = BTreeMap::new();
    let mut products: Vec<(&str, Time)> = Vec::new();
    // The replay takes ~3 s of bag time plus start-up and linger; 180 s is the
    // longest this test waits for the launch to end.
    let limit = Duration::from_secs(180);
    let t0 = Instant::now();
    let status = loop {
        clocks.extend(take(&clock).into_iter().map(|c| c.clock));
        for d in take(&diag) {
            for s in d.status {
                diags.entry(s.name).or_default().push(d.header.stamp);
            }
        }
        products.extend(
            take(&rough)
                .into_iter()
                .map(|m| ("flow/rough", m.header.stamp)),
        );
        products.extend(
            take(&refined)
                .into_iter()
                .map(|m| ("flow/refined", m.header.stamp)),
        );
        products.extend(
            take(&points)
                .into_iter()
                .map(|m| ("points", m.header.stamp)),
        );
        products.extend(
            take(&marker)
                .into_iter()
                .map(|m| ("mesh_marker", m.header.stamp)),
        );
        if let Some(s) = launcher.0.try_wait().unwrap() {
            break s;
        }
        assert!(
            t0.elapsed() < limit,
            "the replay did not end within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let mut log = String::new();
    std::io::Read::read_to_string(&mut launcher.0.stderr.take().unwrap(), &mut log).unwrap();
    assert!(status.success(), "launch failed ({status:?}):\n{log}");
    for n in [
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
        "bag_player",
    ] {
        assert!(
            log.lines()
                .any(|l| l.contains(&format!("[{n}] up:")) && l.contains("clock sim (/clock)")),
            "{n} did not start on the /clock time:\n{log}"
        );
    }

    eprintln!(
        "{} /clock samples, {} products, diagnostics per status: {:?}; bag span [{first}, {last}] ns, test start {test_start} ns",
        clocks.len(),
        products.len(),
        diags.iter().map(|(k, v)| (k.as_str(), v.len())).collect::<Vec<_>>()
    );
    // /clock: the bag's time, at 40 Hz over ~3 s of replay (at least 40 samples
    // is a floor with a factor 3 of slack, best effort on loopback).
    assert!(clocks.len() >= 40, "{} /clock samples", clocks.len());
    let outside: Vec<_> = clocks.iter().filter(|t| !in_span(t)).collect();
    assert!(
        outside.is_empty(),
        "/clock outside the bag's span [{first}, {last}]: {outside:?}"
    );

    // The products carry the bag's START stamp.
    for what in ["flow/rough", "flow/refined", "points", "mesh_marker"] {
        let got: Vec<i64> = products
            .iter()
            .filter(|(w, _)| *w == what)
            .map(|(_, t)| t.to_nanos())
            .collect();
        assert!(!got.is_empty(), "no {what} received");
        assert!(
            got.iter().all(|t| starts.contains(t)),
            "{what}: {got:?} vs START {starts:?}"
        );
    }

    // Each pipeline node's diagnostics: 0 before its first /clock, else in the span.
    for n in ["line_matcher", "gan_refiner", "mesh_publisher"] {
        let stamps: Vec<&Time> = diags
            .iter()
            .filter(|(k, _)| k.starts_with(&format!("{n}: ")))
            .flat_map(|(_, v)| v)
            .collect();
        assert!(
            !stamps.is_empty(),
            "no /diagnostics from {n}: {:?}",
            diags.keys()
        );
        let bad: Vec<_> = stamps
            .iter()
            .filter(|t| t.to_nanos() != 0 && !in_span(t))
            .collect();
        assert!(
            bad.is_empty(),
            "{n}: diagnostics stamped outside the bag's span: {bad:?}"
        );
        assert!(
            stamps.iter().any(|t| in_span(t)),
            "{n}: no diagnostics stamped with the bag's time: {stamps:?}"
        );
    }
}
