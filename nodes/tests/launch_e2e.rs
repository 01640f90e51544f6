//! End to end over DDS on loopback: `linematch launch` runs the demo profile,
//! small (scale 0.25, 80 line positions), through the four node processes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;
use std::process::Command;
use std::time::Instant;

#[test]
fn demo_profile_runs_one_scan_through_four_processes() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let demo = std::fs::read_to_string(root.join("config/launch/demo.yaml")).unwrap();
    let params_dir = root.join("config/params");
    let launch = demo
        .replace("out/demo", out.to_str().unwrap())
        .replace("config/params", params_dir.to_str().unwrap());
    let file = dir.path().join("demo.yaml");
    std::fs::write(&file, launch).unwrap();
    // A domain of its own (tests and other sessions run in parallel).
    let domain = 100 + std::process::id() % 100;
    let started = Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["launch", file.to_str().unwrap()])
        .args([
            "-p",
            "stereo_capture.scale:=0.25",
            "-p",
            "stereo_capture.line_positions:=80",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    eprintln!("{log}");
    assert!(o.status.success(), "launch failed: {:?}", o.status);
    let scan = out.join("scan_0000");
    for f in ["mesh.ply", "mesh.stl", "metrics.json", "report.md"] {
        assert!(scan.join(f).is_file(), "{f} missing");
    }
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(scan.join("metrics.json")).unwrap()).unwrap();
    let epe = m
        .pointer("/evaluation/epe/mean_px")
        .and_then(serde_json::Value::as_f64)
        .unwrap();
    let tris = m["triangles"].as_u64().unwrap();
    assert!(epe > 0.0 && epe < 0.2, "EPE {epe}");
    assert!(tris > 1000, "{tris} triangles");
    // The matcher's line "scan ID: N frame pairs, L lost, …": parse L (a
    // `contains("0 lost")` also matched "10 lost").
    let lost: Vec<u64> = log
        .lines()
        .filter_map(|l| l.split(" frame pairs, ").nth(1))
        .filter_map(|rest| rest.split(" lost").next()?.trim().parse().ok())
        .collect();
    assert_eq!(
        lost,
        vec![0],
        "frame pairs lost over DDS (per scan): {lost:?}"
    );
    for n in [
        "stereo_capture",
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
    ] {
        assert!(
            log.contains(&format!("[launch] {n} finished")),
            "{n} did not finish"
        );
    }
    eprintln!(
        "end to end: EPE {epe:.4} px, {tris} triangles, {:.1} s",
        started.elapsed().as_secs_f64()
    );
}

#[test]
fn a_failing_node_stops_the_launch_and_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("bad.yaml");
    std::fs::write(
        &file,
        "launch:\n  - node: {pkg: linematch, exec: mesh_publisher, name: mesh_publisher, param: [{name: linger_s, value: 0}]}\n  - node: {pkg: linematch, exec: line_matcher, name: broken, param: [{name: method, value: nonsense}]}\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["launch", file.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", (200 + std::process::id() % 30).to_string())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        log.contains("[launch] broken exited with status 2"),
        "{log}"
    );
}
