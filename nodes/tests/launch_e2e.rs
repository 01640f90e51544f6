//! End to end over DDS on loopback: `linematch launch` runs the demo profile,
//! small (scale 0.25, 80 line positions), through the four node processes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/logs.rs"]
mod logs;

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
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .args(["launch", file.to_str().unwrap()])
            .args([
                "-p",
                "stereo_capture.scale:=0.25",
                "-p",
                "stereo_capture.line_positions:=80",
            ])
            .env("ROS_DOMAIN_ID", domain.to_string()),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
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
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .args(["launch", file.to_str().unwrap()])
            .env("ROS_DOMAIN_ID", (200 + std::process::id() % 30).to_string()),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(
        log.contains("[launch] broken exited with status 2"),
        "{log}"
    );
}

/// Issue 16: killing the launcher left its nodes running. Each node now gets
/// SIGTERM when the launcher dies, even by SIGKILL (parent-death signal).
#[test]
fn regression_a_killed_launcher_takes_its_nodes_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("one.yaml");
    // A mesh publisher with scans: 0 runs until it is stopped.
    std::fs::write(
        &file,
        "launch:\n  - node: {pkg: linematch, exec: mesh_publisher, name: mesh_publisher, param: [{name: linger_s, value: 0}]}\n",
    )
    .unwrap();
    let logs = logs::Logs::new();
    let mut launcher = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["launch", file.to_str().unwrap()])
        .env("ROS_DOMAIN_ID", (230 + std::process::id() % 2).to_string())
        .stderr(logs.to("launch"))
        .spawn()
        .unwrap();
    let parent = launcher.id();
    // The launcher's child, from /proc (field 4 of /proc/PID/stat is the parent).
    let child_of = |ppid: u32| -> Option<u32> {
        std::fs::read_dir("/proc").ok()?.flatten().find_map(|e| {
            let pid: u32 = e.file_name().to_str()?.parse().ok()?;
            let stat = std::fs::read_to_string(e.path().join("stat")).ok()?;
            let after = stat.rsplit_once(')')?.1;
            let ppid_of: u32 = after.split_whitespace().nth(1)?.parse().ok()?;
            (ppid_of == ppid).then_some(pid)
        })
    };
    let t0 = Instant::now();
    let child = loop {
        if let Some(c) = child_of(parent) {
            break c;
        }
        assert!(t0.elapsed().as_secs() < 20, "the launcher started no node");
        std::thread::sleep(std::time::Duration::from_millis(50));
    };
    // Let the node come up (its signal handler installed), then kill the launcher.
    std::thread::sleep(std::time::Duration::from_secs(2));
    launcher.kill().unwrap();
    launcher.wait().unwrap();
    let gone = |pid: u32| match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Err(_) => true,
        // A zombie (state Z) has exited, waiting for a reaper.
        Ok(stat) => stat
            .rsplit_once(')')
            .is_some_and(|(_, s)| s.trim_start().starts_with('Z')),
    };
    let t1 = Instant::now();
    while !gone(child) && t1.elapsed().as_secs() < 10 {
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let still = !gone(child);
    if still {
        unsafe {
            libc::kill(child as i32, libc::SIGKILL);
        }
    }
    assert!(
        !still,
        "node {child} still running 10 s after its launcher was killed"
    );
}
