//! Bags over DDS: every bag in bags/ replayed through line_matcher → gan_refiner →
//! mesh_publisher (config/launch/replay.yaml) against its expected metrics, twice
//! (replay is deterministic); a bag as `stereo_capture`'s source; a recorder killed
//! with SIGKILL mid-scan leaves a bag whose finished chunks read and recover; the
//! `linematch bag` commands.
//!
//! The replays need the ONNX Runtime library (`ORT_DYLIB_PATH`, set by
//! scripts/test.sh) for the shipped model; without it they say so and pass, except
//! under CI (`CI` set), where that is a failure.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/logs.rs"]
mod logs;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .canonicalize()
        .unwrap()
}

fn linematch() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_linematch"));
    c.current_dir(root());
    c
}

/// The DDS replays of this file run one at a time: run side by side on 2 cores
/// (beside a build) their pipelines starved each other and a replay lost frames.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
}

fn have_ort() -> bool {
    if std::env::var_os("ORT_DYLIB_PATH").is_some_and(|p| !p.is_empty()) {
        return true;
    }
    assert!(
        std::env::var_os("CI").is_none(),
        "ORT_DYLIB_PATH is not set under CI: the bag replays cannot run (scripts/test.sh sets it)"
    );
    eprintln!("SKIPPED: ORT_DYLIB_PATH is not set, so the bag replays (shipped model) do not run; scripts/test.sh sets it");
    false
}

/// A ROS domain for one test (tests and other sessions run in parallel).
fn domain(offset: u32) -> String {
    (120 + (std::process::id() * 7 + offset) % 100).to_string()
}

fn bags() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(root().join("bags"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("scan.mcap").is_file())
        .collect();
    v.sort();
    v
}

/// The metrics of the one scan in `out` (`scan_0000` from a replayed bag; a
/// capture without an output folder puts its start time in the id).
fn metrics(out: &Path) -> Value {
    let scans: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join("metrics.json").is_file())
        .collect();
    assert_eq!(scans.len(), 1, "one scan in {}: {scans:?}", out.display());
    serde_json::from_slice(&std::fs::read(scans[0].join("metrics.json")).unwrap()).unwrap()
}

fn f(v: &Value, p: &str) -> f64 {
    v.pointer(p)
        .and_then(Value::as_f64)
        .unwrap_or_else(|| panic!("{p} missing in {v}"))
}

/// Runs `linematch launch ARGS` in the repository root; returns its log.
fn launch(args: &[&str], dom: &str) -> String {
    let o = testenv::output_within(
        linematch()
            .arg("launch")
            .args(args)
            .env("ROS_DOMAIN_ID", dom),
        testenv::LAUNCH_WATCHDOG,
        "linematch launch",
    );
    let log = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        o.status.success(),
        "launch {args:?} failed ({:?}):\n{log}",
        o.status
    );
    log
}

/// Tolerances against the expected metrics. The pipeline is deterministic for the
/// same frames, so a replay matches the live run that recorded the bag up to the
/// float differences ONNX Runtime may have across thread schedules and CPUs: the
/// parity tolerance of scan/tests/refine.rs, 1e-4 px (and, through triangulation at
/// ~0.3 mm per px at this scale, 1e-4 mm). One frame lost or matched differently
/// changes the point count, which must be equal.
const EPE_TOL_PX: f64 = 1e-4;
const SD_TOL_MM: f64 = 1e-4;

/// The expected metrics of bags/`name`, and a fresh output folder.
fn expected_and_out(name: &str) -> (Value, tempfile::TempDir, PathBuf) {
    let b = root().join("bags").join(name);
    let expected: Value =
        serde_json::from_slice(&std::fs::read(b.join("expected.json")).unwrap()).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    (expected, tmp, out)
}

fn check_against_expected(name: &str, m: &Value, e: &Value) {
    assert_eq!(m["points"], e["points"], "{name}: points");
    assert_eq!(m["triangles"], e["triangles"], "{name}: triangles");
    let (epe, epe_e) = (f(m, "/evaluation/epe/mean_px"), f(e, "/epe_own_mean_px"));
    let (sd, sd_e) = (f(m, "/evaluation/surface/mean_mm"), f(e, "/sd_own_mean_mm"));
    assert!(
        (epe - epe_e).abs() <= EPE_TOL_PX,
        "{name}: EPE {epe} vs expected {epe_e}"
    );
    assert!(
        (sd - sd_e).abs() <= SD_TOL_MM,
        "{name}: SD {sd} vs expected {sd_e}"
    );
    assert!(
        (f(m, "/evaluation/epe/coverage") - f(e, "/epe_own_coverage")).abs() < 1e-12,
        "{name}: coverage"
    );
}

#[test]
fn every_bag_replays_to_its_expected_metrics_deterministically() {
    let _serial = serial();
    if !have_ort() {
        return;
    }
    let bags = bags();
    assert!(bags.len() >= 3, "bags/ holds {} bags", bags.len());
    let tmp = tempfile::tempdir().unwrap();
    let mut times = Vec::new();
    for (i, b) in bags.iter().enumerate() {
        let name = b.file_name().unwrap().to_string_lossy().into_owned();
        let expected: Value =
            serde_json::from_slice(&std::fs::read(b.join("expected.json")).unwrap()).unwrap();
        let mut runs = Vec::new();
        for pass in 0..2 {
            let out = tmp.path().join(format!("{name}-{pass}"));
            let started = Instant::now();
            let bag_param = format!("bag_player.bag:={}", b.join("scan.mcap").display());
            let out_param = format!("mesh_publisher.output_dir:={}", out.display());
            let log = launch(
                &[
                    "config/launch/replay.yaml",
                    "-p",
                    &bag_param,
                    "-p",
                    &out_param,
                ],
                &domain(i as u32 * 2 + pass),
            );
            assert!(
                log.contains(" 0 lost"),
                "{name}: frames lost in the replay:\n{log}"
            );
            let m = metrics(&out);
            // Replay wall time, a benchmark figure (printed, never asserted): also
            // appended to target/tmp/bag-replay-times.txt, which scripts/test.sh prints.
            let line = format!(
                "replay {name} (pass {pass}): {:.2} s wall, EPE {:.5} px, SD {:.5} mm, {} points",
                started.elapsed().as_secs_f64(),
                f(&m, "/evaluation/epe/mean_px"),
                f(&m, "/evaluation/surface/mean_mm"),
                m["points"]
            );
            eprintln!("{line}");
            times.push(line);
            check_against_expected(&name, &m, &expected);
            runs.push((m, std::fs::read(out.join("scan_0000/mesh.ply")).unwrap()));
        }
        assert_eq!(
            runs[0].0["evaluation"], runs[1].0["evaluation"],
            "{name}: two replays of one bag differ"
        );
        assert!(
            runs[0].1 == runs[1].1,
            "{name}: two replays wrote different meshes"
        );
    }
    let file = Path::new(env!("CARGO_TARGET_TMPDIR")).join("bag-replay-times.txt");
    std::fs::write(&file, times.join("\n") + "\n").unwrap();
}

/// `rate: 0`: as fast as the subscribers keep up (each message acknowledged before
/// the next): nothing lost, the bag's expected metrics, in less than the recorded time.
#[test]
fn an_as_fast_as_possible_replay_loses_nothing() {
    let _serial = serial();
    if !have_ort() {
        return;
    }
    let (expected, _tmp, out) = expected_and_out("gnome");
    let bag_param = format!(
        "bag_player.bag:={}",
        root().join("bags/gnome/scan.mcap").display()
    );
    let out_param = format!("mesh_publisher.output_dir:={}", out.display());
    let log = launch(
        &[
            "config/launch/replay.yaml",
            "-p",
            &bag_param,
            "-p",
            "bag_player.rate:=0",
            "-p",
            &out_param,
        ],
        &domain(40),
    );
    assert!(log.contains("160 frame pairs, 0 lost"), "{log}");
    check_against_expected("gnome at rate 0", &metrics(&out), &expected);
    eprintln!(
        "{}",
        log.lines().find(|l| l.contains("published")).unwrap_or("")
    );
}

/// `stereo_capture` with source `bag` publishes the bag's scan with new stamps; the
/// demo profile on it gives the bag's expected metrics.
#[test]
fn a_bag_is_a_source_of_stereo_capture() {
    let _serial = serial();
    if !have_ort() {
        return;
    }
    let (expected, _tmp, out) = expected_and_out("gnome");
    let bag_param = format!(
        "stereo_capture.bag_file:={}",
        root().join("bags/gnome/scan.mcap").display()
    );
    let out_param = format!("mesh_publisher.output_dir:={}", out.display());
    let log = launch(
        &[
            "config/launch/demo.yaml",
            "-p",
            "stereo_capture.source:=bag",
            "-p",
            &bag_param,
            "-p",
            "stereo_capture.output_dir:=''",
            "-p",
            "stereo_capture.rate_hz:=60",
            "-p",
            "line_matcher.method:=spacetime",
            "-p",
            "gan_refiner.model:=models/linematchgan.onnx",
            "-p",
            &out_param,
        ],
        &domain(50),
    );
    assert!(log.contains("160 frame pairs, 0 lost"), "{log}");
    check_against_expected("gnome via stereo_capture", &metrics(&out), &expected);
}

/// The regression SIGKILL would cause: a recorder killed mid-scan. Its bag has no
/// summary, yet every chunk it finished reads, `bag info` says what happened and
/// `bag recover` writes a valid bag with the same messages.
#[test]
fn a_recorder_killed_mid_scan_leaves_a_readable_recoverable_bag() {
    let _serial = serial();
    let tmp = tempfile::tempdir().unwrap();
    let bagfile = tmp.path().join("killed.mcap");
    let dom = domain(60);
    let bin = |n: &str| Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(n);
    let output_param = format!("output:={}", bagfile.display());
    let logs = logs::Logs::new();
    let mut rec = Command::new(bin("bag_recorder"))
        .args([
            "-p",
            &output_param,
            "-p",
            "chunk_size_kib:=128",
            "-p",
            "compression:=lz4",
        ])
        .env("ROS_DOMAIN_ID", &dom)
        .stderr(logs.to("bag_recorder"))
        .spawn()
        .unwrap();
    let mut cap = Command::new(bin("stereo_capture"))
        .args([
            "-p",
            "scale:=0.25",
            "-p",
            "line_positions:=200",
            "-p",
            "rate_hz:=40",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "start_delay_s:=0.5",
        ])
        .env("ROS_DOMAIN_ID", &dom)
        .stderr(logs.to("stereo_capture"))
        .spawn()
        .unwrap();
    // Kill once the file has grown past a few chunks (frames arrive at 40 Hz, ~87 kB each).
    let started = Instant::now();
    while std::fs::metadata(&bagfile).map_or(0, |m| m.len()) < 600_000 {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "the recorder wrote nothing in 60 s"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    rec.kill().unwrap(); // SIGKILL
    rec.wait().unwrap();
    let _ = cap.kill();
    let _ = cap.wait();
    let bag = bag::Bag::open(&bagfile).unwrap();
    assert!(bag.damage.is_some(), "a killed recorder leaves no footer");
    let frames = bag.topic("/scanner/left/image_raw").map_or(0, |t| t.count);
    assert!(frames >= 3, "finished chunks hold frames: {frames}");
    for m in &bag.messages {
        if bag.topic_of(m).type_name == "sensor_msgs/msg/Image" {
            let img: msgs::sensor_msgs::Image = bag.decode(m).unwrap();
            assert_eq!(img.data.len(), (img.step * img.height) as usize);
        }
    }
    let info = linematch()
        .args(["bag", "info"])
        .arg(&bagfile)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(
        info.status.success() && text.contains("Damage:") && text.contains("no summary section"),
        "{text}"
    );
    let fixed = tmp.path().join("fixed.mcap");
    let r = linematch()
        .args(["bag", "recover"])
        .arg(&bagfile)
        .arg(&fixed)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let good = bag::Bag::open(&fixed).unwrap();
    assert!(good.damage.is_none());
    assert_eq!(good.messages, bag.messages);
    let info: Value = serde_json::from_slice(
        &linematch()
            .args(["bag", "info", "--json"])
            .arg(&fixed)
            .output()
            .unwrap()
            .stdout,
    )
    .unwrap();
    assert_eq!(info["complete"], true);
    assert_eq!(
        info["messages"].as_u64().unwrap(),
        bag.messages.len() as u64
    );
}

#[test]
fn bag_commands_name_bad_input() {
    let tmp = tempfile::tempdir().unwrap();
    let junk = tmp.path().join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    for args in [vec!["bag", "info"], vec!["play"]] {
        let o = linematch().args(&args).arg(&junk).output().unwrap();
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            !o.status.success() && e.contains("junk.mcap") && e.contains("MCAP magic"),
            "{args:?}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    let o = linematch()
        .args(["bag", "recover"])
        .arg(&junk)
        .arg(tmp.path().join("out.mcap"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    // An existing recording is never overwritten by the recorder.
    let o = Command::new(Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name("bag_recorder"))
        .args(["-p", &format!("output:={}", junk.display())])
        .env("ROS_DOMAIN_ID", domain(70))
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("refusing to overwrite"),
        "{e}"
    );
    assert_eq!(std::fs::read(&junk).unwrap(), b"not an mcap file");
}
