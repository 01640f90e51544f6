//! The composed suite (`scanner_container`, config/launch/container.yaml) against
//! the same nodes as separate processes (config/launch/demo.yaml): the same step
//! functions give bit-identical meshes; the in-process recorder holds every
//! message of the scan; an outside reader still gets the products over DDS.
//! Managed (`--managed`, a `lifecycle_node` entry), each hosted node is a
//! lifecycle node of its own.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/lifecycle_client.rs"]
mod lifecycle_client;

use std::path::{Path, PathBuf};
use std::process::Command;

const SMALL: [&str; 6] = [
    "-p",
    "stereo_capture.scale:=0.25",
    "-p",
    "stereo_capture.line_positions:=80",
    "-p",
    "stereo_capture.rate_hz:=60",
];

/// A launch file of the repository with its output and parameter paths moved
/// into `dir`.
fn launch_file(dir: &Path, name: &str) -> (PathBuf, PathBuf) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = dir.join(name);
    let text = std::fs::read_to_string(root.join("config/launch").join(format!("{name}.yaml")))
        .unwrap()
        .replace("out/demo", out.to_str().unwrap())
        .replace(
            "config/params",
            root.join("config/params").to_str().unwrap(),
        )
        .replace("models/", root.join("models/").to_str().unwrap());
    let file = dir.join(format!("{name}.yaml"));
    std::fs::write(&file, text).unwrap();
    (file, out)
}

fn launch(file: &Path, domain: u32, extra: &[&str]) -> String {
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .args(["launch", file.to_str().unwrap()])
            .args(SMALL)
            // Pass-through refiner in both (the model's parity is tested elsewhere).
            .args([
                "-p",
                "gan_refiner.model:=",
                "-p",
                "line_matcher.method:=spacetime",
            ])
            .args(extra)
            .env("ROS_DOMAIN_ID", domain.to_string()),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        o.status.success(),
        "launch {} failed: {:?}\n{log}",
        file.display(),
        o.status
    );
    log
}

#[test]
fn the_container_gives_the_separate_processes_mesh_bit_for_bit_and_records_everything() {
    let dir = tempfile::tempdir().unwrap();
    let base = 20 + std::process::id() % 60;
    let (container, out_c) = launch_file(dir.path(), "container");
    let log_c = launch(&container, base, &[]);
    let (demo, out_p) = launch_file(dir.path(), "demo");
    let log_p = launch(&demo, base + 1, &[]);
    let mesh_c = std::fs::read(out_c.join("scan_0000/mesh.ply")).unwrap();
    let mesh_p = std::fs::read(out_p.join("scan_0000/mesh.ply")).unwrap();
    assert!(mesh_c.len() > 10_000, "a mesh of {} bytes", mesh_c.len());
    assert!(
        mesh_c == mesh_p,
        "container and separate processes gave different meshes\n--- container\n{log_c}\n--- processes\n{log_p}"
    );
    assert!(log_c.contains("80 frame pairs, 0 lost"), "{log_c}");
    // The in-process recorder: every message, products included.
    let bag = out_c.join("scan.mcap");
    let info = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["bag", "info", bag.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let count = |topic: &str| -> u64 {
        v["topics"]
            .as_array()
            .unwrap()
            .iter()
            .find(|t| t["topic"] == topic)
            .and_then(|t| t["count"].as_u64())
            .unwrap_or(0)
    };
    for (topic, n) in [
        ("/scanner/left/image_raw", 80),
        ("/scanner/right/image_raw", 80),
        ("/scanner/frame_info", 80),
        ("/scanner/flow/rough", 1),
        ("/scanner/flow/refined", 1),
        ("/scanner/points", 1),
        ("/scanner/mesh", 1),
        ("/scanner/mesh_marker", 1),
    ] {
        assert_eq!(count(topic), n, "{topic} in the container's bag\n{v}");
    }
    assert!(log_c.contains("0 scans short of a product"), "{log_c}");
}

/// Regression: with a slow camera the chain (matcher, refiner, mesh publisher)
/// had finished its scan before the capture's COMPLETE, one frame period after
/// the last pair, was even sent: the chain thread ended, the COMPLETE never
/// reached the in-process recorder, and the capture's hand-off of it failed
/// ("the in-process nodes stopped").
#[test]
fn a_complete_sent_after_the_chain_finished_is_still_recorded() {
    let dir = tempfile::tempdir().unwrap();
    let domain = 80 + std::process::id() % 20;
    let (container, out_c) = launch_file(dir.path(), "container");
    // 2 Hz: the COMPLETE follows the last of 6 pairs by 0.5 s, longer than a
    // quarter-size pass-through refinement and mesh take (tens of ms).
    let log = launch(
        &container,
        domain,
        &[
            "-p",
            "stereo_capture.line_positions:=6",
            "-p",
            "stereo_capture.rate_hz:=2",
        ],
    );
    let info = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args([
            "bag",
            "info",
            out_c.join("scan.mcap").to_str().unwrap(),
            "--json",
        ])
        .output()
        .unwrap();
    assert!(
        info.status.success(),
        "{}",
        String::from_utf8_lossy(&info.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&info.stdout).unwrap();
    let events = v["topics"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["topic"] == "/scanner/scan_events")
        .and_then(|t| t["count"].as_u64())
        .unwrap_or(0);
    // The capture's START and COMPLETE (the matcher announces only early ends).
    assert_eq!(events, 2, "scan events in the bag\n{v}\n{log}");
    assert!(log.contains("0 scans short of a product"), "{log}");
    // The recorder counts a scan at its COMPLETE.
    assert!(log.contains("(1 scans)"), "{log}");
}

/// Issue 16 ("scanner_container hosts its nodes unmanaged"): `scanner_container
/// --managed` hosts lifecycle nodes as rclcpp_components hosts rclcpp_lifecycle
/// nodes. Each hosted node answers its own lifecycle services, starts
/// unconfigured and does nothing until it is configured and activated: no scan
/// runs while the capture is not active, and once all four are active the scan
/// goes through to a mesh and the container ends (every node's `scans` done).
#[test]
fn the_managed_container_s_nodes_start_unconfigured_and_scan_once_active() {
    use lifecycle_client::{exit_within, start, wait_for, LcClient};
    let out = tempfile::tempdir().unwrap();
    let dom = (101 + std::process::id() % 30) as u16;
    let mut args: Vec<String> = vec![
        "--managed".into(),
        "-p".into(),
        format!("mesh_publisher.output_dir:={}", out.path().display()),
    ];
    args.extend(SMALL.map(String::from));
    for p in [
        "gan_refiner.model:=",
        "line_matcher.method:=spacetime",
        "stereo_capture.wait_for_subscribers:=2",
    ] {
        args.extend(["-p".into(), p.into()]);
    }
    for node in [
        "stereo_capture",
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
    ] {
        args.extend(["-p".into(), format!("{node}.scans:=1")]);
        args.extend(["-p".into(), format!("{node}.linger_s:=0.5")]);
    }
    let argv: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut container = start("scanner_container", &argv, dom);
    let lc = |node: &str| LcClient::new(dom, &format!("/scanner/{node}"));
    let (capture, matcher, refiner, mesh) = (
        lc("stereo_capture"),
        lc("line_matcher"),
        lc("gan_refiner"),
        lc("mesh_publisher"),
    );
    for (name, node) in [
        ("stereo_capture", &capture),
        ("line_matcher", &matcher),
        ("gan_refiner", &refiner),
        ("mesh_publisher", &mesh),
    ] {
        assert_eq!(node.state(), "unconfigured", "{name}");
    }
    // `ros2 param get /scanner/line_matcher managed`.
    assert_eq!(matcher.param_bool("managed"), Some(true));
    matcher.bring_up();
    refiner.bring_up();
    mesh.bring_up();
    // The capture is not configured: no scan, so no mesh, however long.
    std::thread::sleep(std::time::Duration::from_secs(2));
    assert!(
        std::fs::read_dir(out.path()).unwrap().next().is_none(),
        "the mesh publisher wrote something before the capture was active"
    );
    capture.bring_up();
    // The scan's folder is named by its id (a run id, unique across restarts).
    let meshed = || {
        std::fs::read_dir(out.path())
            .unwrap()
            .filter_map(Result::ok)
            .any(|e| e.path().join("mesh.ply").is_file())
    };
    assert!(
        wait_for(120, meshed),
        "no mesh once every hosted node was active"
    );
    let st = exit_within(&mut container.0, 60).expect("the container ends after its scan");
    assert!(st.success(), "exit status {st:?}");
}

/// A `lifecycle_node` entry of the container with `autostart: true`: the
/// launcher drives each hosted node to active (launch_ros's LifecycleNode does
/// one node; here one per hosted node), and the scan goes through.
#[test]
fn an_autostarted_container_entry_puts_each_hosted_node_up() {
    let dir = tempfile::tempdir().unwrap();
    let dom = 131 + std::process::id() % 30;
    let (container, out_c) = launch_file(dir.path(), "container");
    let text = std::fs::read_to_string(&container).unwrap();
    let managed = text.replacen(
        "  - node:\n      pkg: linematch\n      exec: scanner_container\n",
        "  - lifecycle_node:\n      pkg: linematch\n      exec: scanner_container\n      autostart: true\n",
        1,
    );
    assert_ne!(
        managed, text,
        "the container entry of config/launch/container.yaml"
    );
    std::fs::write(&container, managed).unwrap();
    let log = launch(&container, dom, &[]);
    for node in [
        "stereo_capture",
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
    ] {
        assert!(
            log.contains(&format!(
                "[{node}] lifecycle: activate from inactive [2]: success -> active [3]"
            )),
            "{node} was not activated\n{log}"
        );
    }
    assert!(log.contains("80 frame pairs, 0 lost"), "{log}");
    assert!(out_c.join("scan_0000/mesh.ply").is_file(), "{log}");
    assert!(log.contains("0 scans short of a product"), "{log}");
}
