//! The inspection cell over DDS: `linematch launch config/launch/inspect.yaml`
//! (scanner_container with the inspector: scan → match → refine → mesh →
//! verdict) at scale 0.25, and an independent reader, Cyclone DDS's Python
//! binding (tests/interop/subscriber.py), that receives the verdict on
//! /scanner/inspection/verdict as a cell controller on rmw_cyclonedds would.
//!
//! The part is the stepped block with its 0.5 mm deep, 10 mm radius dent, as in
//! nodes/tests/inspector.rs, with that test's tolerance ±0.198 mm and position
//! bound 3.8 mm (derived in nodes/tests/inspect_cli.rs from the measured noise of
//! a calibration scan at this scale and the rig's pixel footprint); the refiner
//! passes the rough flow (no model), as there.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/cyclone.rs"]
mod cyclone;

use std::process::Command;

use serde_json::Value;

const DENT_CENTRE_M: [f64; 3] = [0.015, 0.020, 0.030];
const POSITION_BOUND_M: f64 = 0.0038;

#[test]
fn a_cyclone_reader_receives_the_fail_verdict_of_a_dented_part() {
    let Some(python) = cyclone::interop_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let root = cyclone::root();
    let text = std::fs::read_to_string(root.join("config/launch/inspect.yaml"))
        .unwrap()
        .replace("out/inspect", dir.path().join("out").to_str().unwrap())
        .replace("config/", root.join("config/").to_str().unwrap());
    let file = dir.path().join("inspect.yaml");
    std::fs::write(&file, text).unwrap();
    let record = dir.path().join("received.json");
    let domain = 140 + std::process::id() % 40;
    let peer = cyclone::start_peer(
        &python,
        "subscriber.py",
        &[
            "--out",
            record.to_str().unwrap(),
            "--timeout",
            "300",
            "--until",
            "inspection/verdict",
        ],
        domain,
    );
    let o = testenv::output_within(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .args(["launch", file.to_str().unwrap()])
            .args(["-p", "stereo_capture.scale:=0.25"])
            .args(["-p", "gan_refiner.model:="])
            .args(["-p", "inspector.tolerance_mm:=0.198"])
            .env("ROS_DOMAIN_ID", domain.to_string()),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    let log = String::from_utf8_lossy(&o.stderr);
    cyclone::finish_peer(peer, 30);
    assert!(o.status.success(), "launch failed: {:?}\n{log}", o.status);
    let r: Value = serde_json::from_slice(&std::fs::read(&record).unwrap()).unwrap();
    assert_eq!(r["errors"].as_array().unwrap().len(), 0, "{}", r["errors"]);
    let items = r["topics"]["/scanner/inspection/verdict"]["items"]
        .as_array()
        .unwrap_or_else(|| panic!("no verdict received over DDS: {r}\n{log}"));
    assert_eq!(items.len(), 1, "{items:?}");
    let v = &items[0];
    // InspectionVerdict.FAIL = 1 (msgs/msg/InspectionVerdict.msg).
    assert_eq!(v["verdict"], 1, "{v}");
    assert_eq!(v["pass"], false, "{v}");
    assert!(!v["summary"].as_str().unwrap().is_empty(), "{v}");
    let near = v["defect_centres"].as_array().unwrap().iter().any(|c| {
        let c: Vec<f64> = c
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let d2: f64 = (0..3).map(|i| (c[i] - DENT_CENTRE_M[i]).powi(2)).sum();
        d2.sqrt() < POSITION_BOUND_M
    });
    assert!(near, "no defect within 3.8 mm of the dent: {v}");
    // The same verdict the cell's own report holds.
    let report = std::path::PathBuf::from(v["report_path"].as_str().unwrap());
    assert!(report.exists(), "report {} missing", report.display());
    assert!(log.contains("0 scans short of a product"), "{log}");
}
