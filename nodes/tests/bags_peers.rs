//! Our bags read by independent readers, and a bag written by one played by us:
//! `tests/peers/read_bags.py` decodes every message of every bag with `rosbags`
//! (its own ROS 2 Jazzy type store) and with Foxglove's `mcap-ros2-support`; a copy
//! of bags/gnome that rosbags deserialised and serialised again with its own
//! writer replays through our nodes to the bag's expected metrics.
//!
//! Needs the Python of the peers venv in `LINEMATCH_PEERS_PYTHON` (set by
//! scripts/test.sh, made by `scripts/python-env.sh tests/peers/requirements.txt`)
//! and, for the replay, `ORT_DYLIB_PATH`; without them the test says so and
//! passes, except under CI (`CI` set), where that is a failure.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn need(var: &str) -> Option<String> {
    testenv::peer_python(var, "the independent bag readers do not run")
        .map(|p| p.display().to_string())
}

fn python(py: &str, args: &[&str]) -> String {
    let o = Command::new(py)
        .arg(root().join("tests/peers/read_bags.py"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "read_bags.py {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

fn domain(offset: u32) -> String {
    (20 + (std::process::id() * 11 + offset) % 80).to_string()
}

#[test]
fn rosbags_and_mcap_ros2_decode_every_message_of_every_bag() {
    let Some(py) = need("LINEMATCH_PEERS_PYTHON") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    // A bag of everything the suite publishes (every message type it uses), small;
    // gan_refiner without a model passes the rough flow through.
    let full = tmp.path().join("full.mcap");
    let out_param = format!(
        "mesh_publisher.output_dir:={}",
        tmp.path().join("out").display()
    );
    let samples = format!(
        "stereo_capture.output_dir:={}",
        tmp.path().join("samples").display()
    );
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .current_dir(root())
            .args([
                "launch",
                "config/launch/demo.yaml",
                &format!("--record={}", full.display()),
            ])
            .args([
                "-p",
                "stereo_capture.scale:=0.25",
                "-p",
                "stereo_capture.line_positions:=40",
                "-p",
                "stereo_capture.rate_hz:=40",
                "-p",
                &out_param,
                "-p",
                &samples,
            ])
            .env("ROS_DOMAIN_ID", domain(0)),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut bags: Vec<PathBuf> = std::fs::read_dir(root().join("bags"))
        .unwrap()
        .map(|e| e.unwrap().path().join("scan.mcap"))
        .filter(|p| p.is_file())
        .collect();
    bags.sort();
    bags.push(full.clone());
    let args: Vec<String> = std::iter::once("read".to_string())
        .chain(bags.iter().map(|b| b.display().to_string()))
        .collect();
    let report: Value = serde_json::from_str(&python(
        &py,
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
    ))
    .unwrap();
    for b in &bags {
        let ours = bag::Bag::open(b).unwrap();
        assert!(ours.damage.is_none());
        let r = &report[b.display().to_string()];
        for reader in ["rosbags", "mcap_ros2"] {
            for t in &ours.topics {
                // A channel without messages (a topic of the suite nothing
                // published, e.g. the inspector's) is absent from the readers' counts.
                assert_eq!(
                    r[reader][&t.name].as_u64().unwrap_or(0),
                    t.count,
                    "{}: {reader} read a different number of {} messages",
                    b.display(),
                    t.name
                );
            }
            assert_eq!(
                r[reader].as_object().unwrap().len(),
                ours.topics.iter().filter(|t| t.count > 0).count(),
                "{}: {reader}: topics with messages",
                b.display()
            );
        }
    }
    let types: std::collections::BTreeSet<_> = bag::Bag::open(&full)
        .unwrap()
        .topics
        .into_iter()
        .map(|t| t.type_name)
        .collect();
    for t in [
        "sensor_msgs/msg/Image",
        "sensor_msgs/msg/CameraInfo",
        "sensor_msgs/msg/PointCloud2",
        "shape_msgs/msg/Mesh",
        "visualization_msgs/msg/Marker",
        "tf2_msgs/msg/TFMessage",
        "diagnostic_msgs/msg/DiagnosticArray",
        "linematch_msgs/msg/ScanEvent",
        "linematch_msgs/msg/FrameInfo",
    ] {
        assert!(types.contains(t), "the full bag lacks {t}: {types:?}");
    }
}

#[test]
fn a_bag_written_by_rosbags_plays_through_our_nodes() {
    let Some(py) = need("LINEMATCH_PEERS_PYTHON") else {
        return;
    };
    let Some(_) = need("ORT_DYLIB_PATH") else {
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("rosbags_copy");
    let src = root().join("bags/gnome/scan.mcap");
    let file = python(
        &py,
        &["rewrite", src.to_str().unwrap(), dir.to_str().unwrap()],
    );
    let file = PathBuf::from(file.trim());
    let theirs = bag::Bag::open(&file).unwrap();
    assert!(theirs.library.starts_with("rosbags"), "{}", theirs.library);
    for t in &theirs.topics {
        assert!(t.unusable.is_none(), "{}: {:?}", t.name, t.unusable);
    }
    let out = tmp.path().join("out");
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .current_dir(root())
            .args([
                "launch",
                "config/launch/replay.yaml",
                "-p",
                &format!("bag_player.bag:={}", file.display()),
                "-p",
                &format!("mesh_publisher.output_dir:={}", out.display()),
            ])
            .env("ROS_DOMAIN_ID", domain(1)),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    let log = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && log.contains(" 0 lost"), "{log}");
    let m: Value =
        serde_json::from_slice(&std::fs::read(out.join("scan_0000/metrics.json")).unwrap())
            .unwrap();
    let e: Value =
        serde_json::from_slice(&std::fs::read(root().join("bags/gnome/expected.json")).unwrap())
            .unwrap();
    // The same frames as bags/gnome, so the same tolerance as tests/bags.rs.
    assert_eq!(m["points"], e["points"]);
    let (epe, epe_e) = (
        m.pointer("/evaluation/epe/mean_px")
            .unwrap()
            .as_f64()
            .unwrap(),
        e["epe_own_mean_px"].as_f64().unwrap(),
    );
    assert!((epe - epe_e).abs() <= 1e-4, "EPE {epe} vs {epe_e}");
}
