//! Interoperability with an independent DDS implementation: Eclipse Cyclone DDS
//! (its Python binding, `tests/interop/`), as a ROS 2 peer on rmw_cyclonedds
//! would see our nodes. `linematch launch` runs the demo profile small (scale
//! 0.25, 40 line positions, 20 Hz) while `tests/interop/subscriber.py` subscribes with
//! the standard ROS 2 DDS names and QoS and records what it received; this test
//! checks that record against the rig and the scan.
//!
//! Needs the Python of the interop venv in `LINEMATCH_INTEROP_PYTHON` (set by
//! `scripts/test.sh`, made by `scripts/python-env.sh tests/interop/requirements.txt`);
//! without it the test says so and passes, so `cargo test` alone still works,
//! except under `CI`, where a missing peer fails the test.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Instant;

#[path = "common/cyclone.rs"]
mod cyclone;
#[path = "common/logs.rs"]
mod logs;
use cyclone::{finish_peer, interop_python, root, start_peer, wait_at_most};

use serde_json::Value;

const SCALE: f64 = 0.25;
const LINE_POSITIONS: u64 = 40;
/// Frame rate of the capture: the cameras' 120 Hz. Before the fourth RustDDS
/// change (patches/rustdds/PATCH.md) Cyclone's reliable readers lost the first
/// frames of the scan there (19 and 22 of 40 left frames in two runs), so this
/// test ran at 20 Hz, where they lost 1-3.
const RATE_HZ: f64 = 120.0;

/// The two tests run one after the other: each runs a Cyclone peer beside our
/// nodes, and on 2 cores two such pairs at once starve the Python peers (the CI
/// failure `cyclonedds_receives_the_demo_scan` with no mesh received was one).
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// The demo launch file with its output under `dir`.
fn demo_launch(dir: &Path) -> (PathBuf, PathBuf) {
    let out = dir.join("demo");
    let demo = std::fs::read_to_string(root().join("config/launch/demo.yaml")).unwrap();
    let params_dir = root().join("config/params");
    let launch = demo
        .replace("out/demo", out.to_str().unwrap())
        .replace("config/params", params_dir.to_str().unwrap());
    let file = dir.join("demo.yaml");
    std::fs::write(&file, launch).unwrap();
    (file, out)
}

fn f64s(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn assert_close(a: &[f64], b: &[f64], what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: {a:?} vs {b:?}");
    for (x, y) in a.iter().zip(b) {
        assert!(
            (x - y).abs() <= 1e-9 * (1.0 + y.abs()),
            "{what}: {a:?} vs {b:?}"
        );
    }
}

#[test]
fn cyclonedds_receives_the_demo_scan() {
    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let (file, _out) = demo_launch(dir.path());
    let record = dir.path().join("received.json");
    // A domain of its own (launch_e2e uses 100–229).
    let domain = 30 + std::process::id() % 60;
    // The scan's products are published last, just before the nodes exit: the
    // peer keeps reading after the launch until it has each of them (at most 15 s).
    let peer = start_peer(
        &python,
        "subscriber.py",
        &[
            "--out",
            record.to_str().unwrap(),
            "--timeout",
            "300",
            "--until",
            "flow/rough,flow/refined,points,mesh",
            // The products are published once, volatile: Cyclone's readers must be
            // matched with their writers before the scan (a mesh writer matched late,
            // its discovery repaired under load, lost the mesh in 2 of about 9 runs).
            "--gate-on",
            "flow/rough,flow/refined,points,mesh",
        ],
        domain,
    );
    let started = Instant::now();
    // The capture waits for 3 scan_events subscribers: line_matcher, mesh_publisher, Cyclone.
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["launch", file.to_str().unwrap()])
        .args(["-p", &format!("stereo_capture.scale:={SCALE}")])
        .args([
            "-p",
            &format!("stereo_capture.line_positions:={LINE_POSITIONS}"),
        ])
        .args(["-p", &format!("stereo_capture.rate_hz:={RATE_HZ}")])
        .args(["-p", "stereo_capture.wait_for_subscribers:=3"])
        // Time for RustDDS to repair fragments of the last products that a busy
        // Cyclone reader lost (repair heartbeats come every 100 ms while a reader is behind).
        .args(["-p", "mesh_publisher.linger_s:=3"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    eprintln!("{log}");
    finish_peer(peer, 30);
    assert!(o.status.success(), "launch failed: {:?}", o.status);
    assert!(
        log.contains("(3 subscriber(s) of scan_events)"),
        "the capture did not see Cyclone's scan_events reader"
    );

    let r: Value = serde_json::from_slice(&std::fs::read(&record).unwrap()).unwrap();
    assert_eq!(
        r["errors"].as_array().unwrap().len(),
        0,
        "decode errors: {}",
        r["errors"]
    );
    let t = &r["topics"];
    let rig = scan::rig::Rig::table1().scaled(SCALE);
    let (w, h) = (rig.left.width_px as u64, rig.left.height_px as u64);
    assert_eq!((w, h), (332, 262));

    // Frame pairs: every one, mono8, right size, identical stamps left and right.
    for side in ["left", "right"] {
        let img = &t[format!("/scanner/{side}/image_raw")];
        // Every frame (issue 19): Cyclone's volatile reader of a non-Cyclone writer
        // dropped the scan's first frames still incomplete at the first HEARTBEAT it
        // saw, since an empty RustDDS writer never answered its preemptive ACKNACK
        // (patches/rustdds/PATCH.md, "Fourth change"). Before that fix this allowed
        // 10 % missing at 20 Hz.
        let count = img["count"].as_u64().unwrap();
        assert_eq!(count, LINE_POSITIONS, "{side} frames: {img}");
        let shapes = img["shapes"].as_object().unwrap();
        assert_eq!(
            shapes.len(),
            1,
            "{side}: frames of several shapes {shapes:?}"
        );
        let f = &img["first"];
        assert_eq!(f["encoding"], "mono8");
        assert_eq!(
            (f["width"].as_u64().unwrap(), f["height"].as_u64().unwrap()),
            (w, h)
        );
        assert_eq!(f["is_bigendian"].as_u64(), Some(0));
        assert_eq!(
            f["step"].as_u64().unwrap() * h,
            f["data_len"].as_u64().unwrap()
        );
        assert_eq!(f["step"].as_u64(), Some(w));
        assert_eq!(f["frame_id"], format!("scanner_{side}_optical"));
        assert_eq!(f["sha256"].as_str().unwrap().len(), 64);
        assert!(
            img["sum_of_means"].as_f64().unwrap() > 0.0,
            "{side} frames are all black"
        );
    }
    let stamps = |k: &str| t[k]["stamps"].as_array().unwrap().clone();
    let (left, right) = (
        stamps("/scanner/left/image_raw"),
        stamps("/scanner/right/image_raw"),
    );
    let infos = t["/scanner/frame_info"]["items"].as_array().unwrap();
    assert!(
        infos.len() as u64 * 10 >= LINE_POSITIONS * 9,
        "frame_info: {} of {LINE_POSITIONS}",
        infos.len()
    );
    // Each frame_info has a distinct index in range, and every image that arrived is
    // stamped like the frame_info of its index (the pair shares one stamp).
    let mut seen = std::collections::BTreeSet::new();
    for fi in infos {
        let k = fi["index"].as_u64().unwrap();
        assert!(k < LINE_POSITIONS && seen.insert(k), "frame_info index {k}");
    }
    let info_stamps: Vec<&Value> = infos.iter().map(|fi| &fi["stamp"]).collect();
    let matched = |v: &[Value]| v.iter().filter(|s| info_stamps.contains(s)).count();
    assert!(
        matched(&left) * 10 >= left.len() * 9 && matched(&right) * 10 >= right.len() * 9,
        "frames not stamped like their frame_info"
    );
    let common = left.iter().filter(|s| right.contains(s)).count() as u64;
    assert!(
        common * 10 >= LINE_POSITIONS * 8,
        "left and right stamps differ: {common} in common"
    );

    // The scan's bookkeeping.
    let events = t["/scanner/scan_events"]["items"].as_array().unwrap();
    assert_eq!(events.len(), 2, "{events:?}");
    assert_eq!(
        (events[0]["event"].as_u64(), events[1]["event"].as_u64()),
        (Some(0), Some(1))
    );
    assert_eq!(events[1]["frame_count"].as_u64(), Some(LINE_POSITIONS));
    let scan_stamp = &events[0]["stamp"];

    // camera_info (transient local, arrives although published before the scan): K of the rig.
    for (topic, cam, frame) in [
        (
            "/scanner/left/camera_info",
            &rig.left,
            "scanner_left_optical",
        ),
        (
            "/scanner/right/camera_info",
            &rig.right,
            "scanner_right_optical",
        ),
        (
            "/scanner/projector/camera_info",
            &rig.projector,
            "scanner_projector_optical",
        ),
    ] {
        let ci = &t[topic];
        // The projector's once; left and right also with every frame (issue 16:
        // camera_info under each frame's stamp), on a keep-last-1 writer: at
        // least the latched one, at most that and one per frame pair.
        let n = ci["count"].as_u64().unwrap_or(0);
        if topic.contains("projector") {
            assert_eq!(n, 1, "{topic}: {ci}");
        } else {
            assert!((1..=LINE_POSITIONS + 1).contains(&n), "{topic}: {ci}");
        }
        let l = &ci["last"];
        assert_eq!(l["frame_id"], frame);
        assert_eq!(l["distortion_model"], "plumb_bob");
        assert_eq!(
            (l["width"].as_u64().unwrap(), l["height"].as_u64().unwrap()),
            (cam.width_px as u64, cam.height_px as u64)
        );
        let k = [
            cam.fx_px, 0.0, cam.cx_px, 0.0, cam.fy_px, cam.cy_px, 0.0, 0.0, 1.0,
        ];
        assert_close(&f64s(&l["k"]), &k, &format!("{topic} K"));
        assert_close(
            &f64s(&l["d"]),
            &cam.distortion.to_opencv(),
            &format!("{topic} D"),
        );
    }

    // /tf_static: scanner_rig → the three optical frames, at the rig's poses.
    let tf = &t["/tf_static"];
    assert_eq!(tf["count"].as_u64(), Some(1), "{tf}");
    let tfs = tf["last"].as_array().unwrap();
    assert_eq!(tfs.len(), 3);
    for (child, cam) in [
        ("scanner_left_optical", &rig.left),
        ("scanner_right_optical", &rig.right),
        ("scanner_projector_optical", &rig.projector),
    ] {
        let x = tfs
            .iter()
            .find(|x| x["child"] == child)
            .unwrap_or_else(|| panic!("no transform to {child}: {tfs:?}"));
        assert_eq!(x["parent"], "scanner_rig");
        let tr = cam.rig_from_camera.translation.vector;
        assert_close(
            &f64s(&x["translation"]),
            &[tr.x, tr.y, tr.z],
            &format!("{child} translation"),
        );
        let q = cam.rig_from_camera.rotation;
        let got = f64s(&x["rotation"]);
        let dot = got[0] * q.i + got[1] * q.j + got[2] * q.k + got[3] * q.w;
        assert!(
            (dot.abs() - 1.0).abs() < 1e-9,
            "{child} rotation {got:?} vs {q:?}"
        );
    }

    // Flow (32FC2) and the organised point cloud on the image grid, stamped with the scan.
    for topic in ["/scanner/flow/rough", "/scanner/flow/refined"] {
        let f = &t[topic]["first"];
        assert_eq!(f["encoding"], "32FC2", "{topic}");
        assert_eq!(
            (f["width"].as_u64().unwrap(), f["height"].as_u64().unwrap()),
            (w, h)
        );
        assert_eq!(f["data_len"].as_u64(), Some(w * h * 8));
        assert_eq!(
            &f["stamp"], scan_stamp,
            "{topic} is not stamped with the scan"
        );
    }
    let pc = &t["/scanner/points"];
    assert_eq!(pc["count"].as_u64(), Some(1), "{pc}");
    let p = &pc["last"];
    assert_eq!(
        (p["width"].as_u64().unwrap(), p["height"].as_u64().unwrap()),
        (w, h),
        "cloud not on the image grid"
    );
    let names: Vec<&str> = p["fields"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["x", "y", "z", "rgb"]);
    assert!(
        p["fields"]
            .as_array()
            .unwrap()
            .iter()
            .all(|f| f["datatype"].as_u64() == Some(7)),
        "fields not float32"
    );
    let step = p["point_step"].as_u64().unwrap();
    assert_eq!(step, 16);
    assert_eq!(p["row_step"].as_u64(), Some(step * w));
    assert_eq!(p["data_len"].as_u64(), Some(step * w * h));
    assert_eq!(&p["stamp"], scan_stamp, "points not stamped with the scan");
    assert_eq!(p["frame_id"], "scanner_left_optical");
    let valid = p["valid_points"].as_u64().unwrap();
    assert!(valid > 1000, "{valid} points");
    assert!(
        log.contains(&format!("{valid} points")),
        "Cyclone counted {valid} points, mesh_publisher another number"
    );
    assert_eq!(
        t["/scanner/mesh"]["count"].as_u64(),
        Some(1),
        "mesh: {} (peer stopped by: {})",
        t["/scanner/mesh"],
        r["stopped_by"]
    );
    let mesh = &t["/scanner/mesh"]["last"];
    assert!(mesh["triangles"].as_u64().unwrap() > 1000, "{mesh}");
    assert_eq!(mesh["vertices"].as_u64(), Some(valid));
    eprintln!(
        "Cyclone DDS received {} + {} frames {w}x{h} mono8, 3 camera_info, /tf_static, cloud {w}x{h} with {valid} points, mesh {} triangles ({:.1} s)",
        left.len(),
        left.len(),
        mesh["triangles"],
        started.elapsed().as_secs_f64()
    );
}

/// The reverse direction: Cyclone publishes a scan (the frames of a sample folder
/// made by `linematch sim --frames`, camera_info, /tf_static, ScanEvent and
/// FrameInfo as `linematch_msgs`), our line_matcher consumes it, and the flow it
/// publishes equals the library's on the same frames.
#[test]
fn line_matcher_matches_a_scan_published_by_cyclonedds() {
    use msgs::builtin_interfaces::Time;
    use msgs::convert::{camera_info_from_camera, rig_to_tf, RigFrames};
    use msgs::std_msgs::Header;
    use scan::matching::{MatchParams, Matcher, Method};

    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    let dir = tempfile::tempdir().unwrap();
    let sample = dir.path().join("sample");
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args([
            "sim",
            "--object",
            "gnome",
            "--frames",
            "--scale",
            &SCALE.to_string(),
        ])
        .args([
            "--line-positions",
            &LINE_POSITIONS.to_string(),
            "--out",
            sample.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "linematch sim: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rig = scan::rig::load_rig(&sample.join("rig.yaml")).unwrap();
    let n = LINE_POSITIONS as usize;
    let raw = dir.path().join("raw");
    std::fs::create_dir_all(&raw).unwrap();
    let mut frames = Vec::new();
    for k in 0..n {
        let mut pair = Vec::new();
        for side in ["left", "right"] {
            let img = scan::io::read_gray_png(&sample.join(format!("frames/{side}_{k:04}.png")))
                .unwrap()
                .into_raw();
            std::fs::write(raw.join(format!("{side}_{k:04}.gray")), &img).unwrap();
            pair.push(img);
        }
        let r = pair.pop().unwrap();
        frames.push((pair.pop().unwrap(), r));
    }
    // Projector columns as stereo_capture's dataset source computes them.
    let meta: Value =
        serde_json::from_slice(&std::fs::read(sample.join("meta.json")).unwrap()).unwrap();
    let step = meta
        .pointer("/params/line_step_proj_px")
        .and_then(Value::as_f64)
        .unwrap_or(1.0);
    let first = rig.projector.cx_px - (n as f64 - 1.0) / 2.0 * step;
    let columns: Vec<f64> = (0..n).map(|k| first + k as f64 * step).collect();
    let f = RigFrames::default();
    let info = |cam, frame: &str| {
        serde_json::to_value(camera_info_from_camera(
            cam,
            Header::new(Time::default(), frame.to_string()),
        ))
        .unwrap()
    };
    let spec = serde_json::json!({
        "width": rig.left.width_px,
        "height": rig.left.height_px,
        "frames": n,
        "columns": columns,
        "left_info": info(&rig.left, &f.left),
        "right_info": info(&rig.right, &f.right),
        "projector_info": info(&rig.projector, &f.projector),
        "tf": serde_json::to_value(rig_to_tf(&rig, &f, Time::default())).unwrap(),
    });
    let spec_file = dir.path().join("spec.json");
    std::fs::write(&spec_file, serde_json::to_vec(&spec).unwrap()).unwrap();
    let flow_file = dir.path().join("flow.bin");

    // A domain of its own (the other test uses 30–89, launch_e2e 100–229).
    let domain = 10 + std::process::id() % 20;
    let peer = start_peer(
        &python,
        "publisher.py",
        &[
            "--spec",
            spec_file.to_str().unwrap(),
            "--raw-dir",
            raw.to_str().unwrap(),
            "--flow-out",
            flow_file.to_str().unwrap(),
            "--timeout",
            "240",
        ],
        domain,
    );
    let o = Command::new(env!("CARGO_BIN_EXE_line_matcher"))
        .args(["-p", "scans:=1"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let log = String::from_utf8_lossy(&o.stderr);
    eprintln!("{log}");
    finish_peer(peer, 60);
    assert!(o.status.success(), "line_matcher failed: {:?}", o.status);
    assert!(
        log.contains(&format!("scan cyclone_0000: {n} frame pairs, 0 lost")),
        "line_matcher did not match the whole Cyclone scan"
    );

    let summary: Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("flow.bin.json")).unwrap()).unwrap();
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    assert_eq!(summary["encoding"], "32FC2");
    assert_eq!(
        (summary["width"].as_u64(), summary["height"].as_u64()),
        (Some(w as u64), Some(h as u64))
    );
    assert_eq!(
        summary["stamped_with_scan"], true,
        "flow not stamped with the scan's START"
    );
    let bytes = std::fs::read(&flow_file).unwrap();
    assert_eq!(bytes.len(), w * h * 8);
    let got: Vec<[f32; 2]> = bytes
        .chunks_exact(8)
        .map(|c| {
            [
                f32::from_le_bytes([c[0], c[1], c[2], c[3]]),
                f32::from_le_bytes([c[4], c[5], c[6], c[7]]),
            ]
        })
        .collect();
    let lib =
        Matcher::match_sequence(Method::Paper, &rig, &frames, &MatchParams::default()).unwrap();
    let (mut both, mut only_one, mut max_diff) = (0usize, 0usize, 0f32);
    for (a, b) in got.iter().zip(&lib.flow.data) {
        match (a[0].is_finite(), b[0].is_finite()) {
            (true, true) => {
                both += 1;
                max_diff = max_diff.max((a[0] - b[0]).abs()).max((a[1] - b[1]).abs());
            }
            (false, false) => {}
            _ => only_one += 1,
        }
    }
    let lib_valid = lib.valid_count();
    eprintln!("flow over Cyclone → line_matcher: {both} pixels valid in both, {only_one} in one only (library {lib_valid}), max |Δ| {max_diff:e} px");
    assert!(
        lib_valid > 1000,
        "library flow has {lib_valid} valid pixels"
    );
    assert!(
        only_one * 100 <= lib_valid,
        "{only_one} pixels valid in only one of the flows (library {lib_valid})"
    );
    assert!(max_diff < 1e-3, "flows differ by up to {max_diff} px");
}

/// `ros2 param list / get / describe` on rmw_cyclonedds_cpp: with
/// `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp` the node serves its parameter services
/// in rmw_cyclonedds's request/reply mapping, and a Cyclone DDS client that calls
/// them as rmw_cyclonedds does (`tests/interop/rmw_cyclonedds_client.py`) gets every
/// parameter, the values given with -p, and the spec's description, unit and range.
#[test]
fn ros2_param_on_rmw_cyclonedds_lists_gets_and_describes_the_parameters() {
    use linematch_nodes::node::line_matcher::MatcherParams;
    use linematch_nodes::node::params::{NodeParams, Range};

    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    // A domain of its own (the other tests here use 10–89 and 100–109, 230–232).
    let domain = 90 + std::process::id() % 10;
    let logs = logs::Logs::new();
    let mut node = Command::new(env!("CARGO_BIN_EXE_line_matcher"))
        .args(["-p", "max_pending:=20", "-p", "method:=spacetime"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
        .stderr(logs.to("line_matcher"))
        .spawn()
        .unwrap();
    let o = Command::new(&python)
        .arg(root().join("tests/interop/rmw_cyclonedds_client.py"))
        .args([
            "params",
            "--node",
            "/scanner/line_matcher",
            "--get",
            "max_pending,method",
            "--describe",
            "max_pending,complete_wait_s,method",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    node.kill().ok();
    node.wait().ok();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "rmw_cyclonedds_client: {stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: Value = serde_json::from_str(stdout.trim()).unwrap();

    let listed: Vec<&str> = r["list"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    for s in MatcherParams::specs() {
        assert!(
            listed.contains(&s.name),
            "`{}` not listed: {listed:?}",
            s.name
        );
    }
    assert_eq!(r["get"]["max_pending"].as_i64(), Some(20));
    assert_eq!(r["get"]["method"].as_str(), Some("spacetime"));

    let d = r["describe"].as_array().unwrap();
    assert_eq!(d.len(), 3);
    let spec = |n: &str| *MatcherParams::specs().iter().find(|s| s.name == n).unwrap();
    assert_eq!(d[0]["name"], "max_pending");
    assert_eq!(d[0]["type"].as_u64(), Some(2), "INTEGER");
    assert!(
        d[0]["description"]
            .as_str()
            .unwrap()
            .starts_with(spec("max_pending").description),
        "{}",
        d[0]
    );
    assert_eq!(d[0]["read_only"], true);
    let Range::Num(lo, hi) = spec("max_pending").range else {
        panic!("numeric range")
    };
    assert_eq!(
        d[0]["integer_range"],
        serde_json::json!([[lo as i64, hi as i64, 0]])
    );
    assert_eq!(d[1]["type"].as_u64(), Some(3), "DOUBLE");
    assert!(
        d[1]["description"].as_str().unwrap().ends_with("[unit: s]"),
        "{}",
        d[1]
    );
    assert_eq!(d[1]["floating_point_range"].as_array().unwrap().len(), 1);
    assert!(
        d[2]["additional_constraints"]
            .as_str()
            .unwrap()
            .contains("one of: paper, spacetime"),
        "{}",
        d[2]
    );
}

/// `ros2 param set` on rmw_cyclonedds_cpp (issue 16: every parameter was read
/// only): the Cyclone client sets a parameter safe to change between scans
/// (`method`, writable) and one that is not (`max_pending`): the first
/// succeeds, changes the value `get` reports and is announced on
/// `/parameter_events` (rcl_interfaces/msg/ParameterEvent, the node's fully
/// qualified name, the new value); the second is refused with the reason and
/// keeps its value; `describe` says which is which (`read_only`).
#[test]
fn ros2_param_set_on_rmw_cyclonedds_changes_a_writable_parameter_and_announces_it() {
    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    let domain = 120 + std::process::id() % 10;
    let logs = logs::Logs::new();
    let mut node = Command::new(env!("CARGO_BIN_EXE_line_matcher"))
        .args(["-p", "max_pending:=20", "-p", "method:=paper"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
        .stderr(logs.to("line_matcher"))
        .spawn()
        .unwrap();
    let o = Command::new(&python)
        .arg(root().join("tests/interop/rmw_cyclonedds_client.py"))
        .args([
            "params",
            "--node",
            "/scanner/line_matcher",
            "--get",
            "method,max_pending",
            "--set",
            "method=spacetime,max_pending=99",
            "--describe",
            "method,max_pending",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    node.kill().ok();
    node.wait().ok();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "rmw_cyclonedds_client: {stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(r["get"]["method"], "paper");
    let set = r["set"].as_array().unwrap();
    assert_eq!(set.len(), 2);
    assert_eq!(set[0]["name"], "method");
    assert_eq!(set[0]["successful"], true, "{}", set[0]);
    assert_eq!(set[1]["successful"], false, "{}", set[1]);
    assert!(
        set[1]["reason"]
            .as_str()
            .unwrap()
            .contains("read when the node starts"),
        "{}",
        set[1]
    );
    assert_eq!(r["get_after_set"]["method"], "spacetime");
    assert_eq!(r["get_after_set"]["max_pending"].as_i64(), Some(20));
    let events = r["events"].as_array().unwrap();
    assert_eq!(events.len(), 1, "one change, one event: {events:?}");
    assert_eq!(events[0]["node"], "/scanner/line_matcher");
    assert_eq!(events[0]["changed"]["method"], "spacetime");
    assert!(events[0]["changed"].get("max_pending").is_none());
    let d = r["describe"].as_array().unwrap();
    assert_eq!(
        (d[0]["name"].as_str(), d[0]["read_only"].as_bool()),
        (Some("method"), Some(false))
    );
    assert_eq!(
        (d[1]["name"].as_str(), d[1]["read_only"].as_bool()),
        (Some("max_pending"), Some(true))
    );
}

/// Runs `stereo_capture` (trigger mode, one scan of `frames` pairs at `rate_hz`,
/// scale 0.1) on `domain` with `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`, and the
/// Cyclone client with `client_args`; the client's JSON, and the capture's exit
/// status and log once it has finished its scan (at most 60 s).
fn capture_called_from_cyclone(
    python: &Path,
    domain: u32,
    frames: u32,
    rate_hz: u32,
    client_args: &[&str],
) -> (Value, Option<std::process::ExitStatus>, String) {
    let mut capture = Command::new(env!("CARGO_BIN_EXE_stereo_capture"))
        .args([
            "-p",
            "start:=trigger",
            "-p",
            "scans:=1",
            "-p",
            "scale:=0.1",
            "-p",
            "supersample:=1",
        ])
        .args([
            "-p",
            &format!("line_positions:={frames}"),
            "-p",
            &format!("rate_hz:={rate_hz}"),
        ])
        .args(["-p", "start_delay_s:=0.2", "-p", "linger_s:=2"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let o = Command::new(python)
        .arg(root().join("tests/interop/rmw_cyclonedds_client.py"))
        .args(client_args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let status = wait_at_most(&mut capture, 60);
    let mut log = String::new();
    std::io::Read::read_to_string(capture.stderr.as_mut().unwrap(), &mut log).ok();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "client: {stdout} {}\ncapture: {log}",
        String::from_utf8_lossy(&o.stderr)
    );
    (serde_json::from_str(stdout.trim()).unwrap(), status, log)
}

/// `ros2 service call /scanner/stereo_capture/capture std_srvs/srv/Trigger` on
/// rmw_cyclonedds_cpp: the capture (`start: trigger`, in Cyclone's mapping by
/// `RMW_IMPLEMENTATION`) starts a scan on a Cyclone DDS client's call and answers it.
#[test]
fn capture_service_on_rmw_cyclonedds_starts_a_scan() {
    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    // A domain of its own (the other tests here use 10–109).
    let domain = 230 + std::process::id() % 3;
    let (r, status, log) = capture_called_from_cyclone(
        &python,
        domain,
        8,
        100,
        &["trigger", "--service", "/scanner/stereo_capture/capture"],
    );
    assert_eq!(r["success"], true, "{r}");
    assert!(
        r["message"]
            .as_str()
            .unwrap()
            .contains("Z_0000 starts (8 frame pairs)"),
        "{r}"
    );
    assert!(
        status.is_some_and(|s| s.success()),
        "the capture did not finish its one scan: {status:?}\n{log}"
    );
    assert!(log.contains("scan 1 done: 8 frame pairs"), "{log}");
}

/// `ros2 action send_goal /scanner/stereo_capture/scan linematch_msgs/action/Scan
/// "{}" --feedback` on rmw_cyclonedds_cpp: the goal is accepted, feedback counts
/// the frame pairs up to all of them, and the result names the scan.
#[test]
fn scan_action_on_rmw_cyclonedds_runs_a_goal_with_feedback_and_result() {
    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    // A domain of its own (the other tests here use 10–99 and 230–232).
    let domain = 100 + std::process::id() % 10;
    // 40 pairs at 40 Hz: a 1 s scan, long enough for several feedbacks (every 50 ms).
    let (r, status, log) = capture_called_from_cyclone(
        &python,
        domain,
        40,
        40,
        &["action", "--action", "/scanner/stereo_capture/scan"],
    );
    assert_eq!(r["accepted"], true, "{r}");
    // action_msgs/GoalStatus: 4 = SUCCEEDED.
    assert_eq!(r["status"].as_i64(), Some(4), "{r}");
    let id = r["scan_id"].as_str().unwrap_or_default();
    // Without output_dir the id carries the capture's run: scan_<UTC start>Z_0000.
    assert!(id.starts_with("scan_") && id.ends_with("Z_0000"), "{r}");
    assert_eq!(
        (r["frame_count"].as_u64(), r["dropped_frames"].as_u64()),
        (Some(40), Some(0)),
        "{r}"
    );
    let fb = r["feedback"].as_array().unwrap();
    assert!(!fb.is_empty(), "no feedback: {r}");
    assert!(
        fb.iter()
            .all(|f| f[1].as_u64() == Some(40) && f[0].as_u64().unwrap() <= 40),
        "{r}"
    );
    assert_eq!(
        fb.last().unwrap()[0].as_u64(),
        Some(40),
        "the last feedback counts every pair: {r}"
    );
    assert!(
        status.is_some_and(|s| s.success()),
        "the capture did not finish its one scan: {status:?}\n{log}"
    );
}

/// What broke: the capture lingered after its last scan without serving, so a
/// client that asked for a goal's result after the goal had ended (a slow or
/// reconnecting `ros2 action` client) got no reply. Now the linger serves: the
/// result of the ended goal is answered at once.
#[test]
fn regression_a_result_asked_for_after_the_goal_ended_is_answered_while_lingering() {
    let Some(python) = interop_python() else {
        return;
    };
    let _serial = serial();
    // A domain of its own (the other tests here use 10–109 and 230–232).
    let domain = 110 + std::process::id() % 10;
    // 8 pairs at 40 Hz: a 0.2 s scan; the result is asked for 1 s after the
    // acceptance, inside the capture's 2 s linger.
    let (r, status, log) = capture_called_from_cyclone(
        &python,
        domain,
        8,
        40,
        &[
            "action",
            "--action",
            "/scanner/stereo_capture/scan",
            "--result-delay-s",
            "1.0",
        ],
    );
    assert_eq!(r["accepted"], true, "{r}");
    assert_eq!(r["status"].as_i64(), Some(4), "{r}");
    assert_eq!(r["frame_count"].as_u64(), Some(8), "{r}");
    assert!(log.contains("scan 1 done: 8 frame pairs"), "{log}");
    assert!(
        status.is_some_and(|s| s.success()),
        "the capture did not finish: {status:?}\n{log}"
    );
}

/// `type name -> (rosbags on our schema, rosbags' own Jazzy definition or "-")`:
/// tests/peers/type_hashes.py (rosbags' `hash_rihs01`) on `types` (name, schema).
fn rosbags_hashes(
    peers: &Path,
    types: &[(&str, String)],
) -> std::collections::BTreeMap<String, (String, String)> {
    use std::io::Write;
    let mut child = Command::new(peers)
        .arg(root().join("tests/peers/type_hashes.py"))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = String::new();
    for (name, schema) in types {
        input.push_str(&format!("%%%% {name}\n{schema}"));
    }
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(
        o.status.success(),
        "type_hashes.py: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(|l| {
            let c: Vec<&str> = l.split('\t').collect();
            assert_eq!(c.len(), 3, "`{l}`");
            (c[0].to_string(), (c[1].to_string(), c[2].to_string()))
        })
        .collect()
}

/// Issue 16: ROS 2 Jazzy's RMWs put each DataWriter's and DataReader's type hash in
/// its USER_DATA QoS, `typehash=RIHS01_<64 hex>;` (rmw_dds_common), which
/// `ros2 topic info -v` shows; ours do too (patches/rustdds sends PID_USER_DATA).
/// Cyclone DDS reads, from its builtin DCPSPublication and DCPSSubscription topics
/// (`tests/interop/endpoint_user_data.py`), stereo_capture's writers of
/// left/image_raw (sensor_msgs/msg/Image) and scan_events
/// (linematch_msgs/msg/ScanEvent) and its reader of scan_ends; their USER_DATA
/// carries the hashes rosbags computes (tests/peers/type_hashes.py): from its own
/// Jazzy definition of Image, and from our schema of ScanEvent. The endpoints
/// ros2-client makes itself carry theirs too (patches/ros2-client,
/// `endpoint_user_data`): the `~/capture` service's request reader and reply
/// writer (std_srvs/srv/Trigger_Request, _Response: as rmw_cyclonedds_cpp and
/// rmw_fastrtps_cpp give a service's endpoints the hash of their own message),
/// and the `~/scan` action's goal, result and cancel services and its feedback
/// and status writers (Scan_SendGoal_Request …, action_msgs' CancelGoal_Request
/// and GoalStatusArray), the six parameter services' endpoints, and the
/// `/parameter_events` and `/rosout` writers (rcl_interfaces), each against
/// rosbags' hash of our schema of it.
#[test]
fn cyclonedds_reads_the_type_hash_in_our_endpoints_user_data() {
    use msgs::action_msgs::{
        CANCEL_GOAL_REQUEST, CANCEL_GOAL_RESPONSE, GOAL_STATUS_ARRAY, SCAN_PARTS,
    };
    use msgs::linematch_msgs::ScanEvent;
    use msgs::rcl_interfaces as rcl;
    use msgs::sensor_msgs::Image;
    use msgs::std_srvs::{TriggerRequest, TriggerResponse};
    use msgs::{ros2msg_schema, MessageDefinition, RosMessage};

    let Some(python) = interop_python() else {
        return;
    };
    let Some(peers) = testenv::peer_python(
        testenv::PEERS,
        "the type hashes in USER_DATA are not compared with rosbags",
    ) else {
        return;
    };
    // (kind, DDS topic, DDS type, definition) of every endpoint checked.
    let cap = "scanner/stereo_capture/capture";
    let act = "scanner/stereo_capture/scan/_action";
    let mut checked: Vec<(&str, String, &MessageDefinition)> = vec![
        (
            "writer",
            "rt/scanner/left/image_raw".into(),
            Image::DEFINITION,
        ),
        (
            "writer",
            "rt/scanner/scan_events".into(),
            ScanEvent::DEFINITION,
        ),
        (
            "reader",
            "rt/scanner/scan_ends".into(),
            ScanEvent::DEFINITION,
        ),
        (
            "reader",
            format!("rq/{cap}Request"),
            TriggerRequest::DEFINITION,
        ),
        (
            "writer",
            format!("rr/{cap}Reply"),
            TriggerResponse::DEFINITION,
        ),
        (
            "reader",
            format!("rq/{act}/send_goalRequest"),
            &SCAN_PARTS.send_goal_request,
        ),
        (
            "writer",
            format!("rr/{act}/send_goalReply"),
            &SCAN_PARTS.send_goal_response,
        ),
        (
            "reader",
            format!("rq/{act}/get_resultRequest"),
            &SCAN_PARTS.get_result_request,
        ),
        (
            "writer",
            format!("rr/{act}/get_resultReply"),
            &SCAN_PARTS.get_result_response,
        ),
        (
            "reader",
            format!("rq/{act}/cancel_goalRequest"),
            &CANCEL_GOAL_REQUEST,
        ),
        (
            "writer",
            format!("rr/{act}/cancel_goalReply"),
            &CANCEL_GOAL_RESPONSE,
        ),
        (
            "writer",
            format!("rt/{act}/feedback"),
            &SCAN_PARTS.feedback_message,
        ),
        ("writer", format!("rt/{act}/status"), &GOAL_STATUS_ARRAY),
        (
            "writer",
            "rt/parameter_events".into(),
            &rcl::PARAMETER_EVENT,
        ),
        ("writer", "rt/rosout".into(), &rcl::LOG),
    ];
    let node = "scanner/stereo_capture";
    for (service, request, response) in [
        (
            "list_parameters",
            &rcl::LIST_PARAMETERS_REQUEST,
            &rcl::LIST_PARAMETERS_RESPONSE,
        ),
        (
            "get_parameters",
            &rcl::GET_PARAMETERS_REQUEST,
            &rcl::GET_PARAMETERS_RESPONSE,
        ),
        (
            "get_parameter_types",
            &rcl::GET_PARAMETER_TYPES_REQUEST,
            &rcl::GET_PARAMETER_TYPES_RESPONSE,
        ),
        (
            "describe_parameters",
            &rcl::DESCRIBE_PARAMETERS_REQUEST,
            &rcl::DESCRIBE_PARAMETERS_RESPONSE,
        ),
        (
            "set_parameters",
            &rcl::SET_PARAMETERS_REQUEST,
            &rcl::SET_PARAMETERS_RESPONSE,
        ),
        (
            "set_parameters_atomically",
            &rcl::SET_PARAMETERS_ATOMICALLY_REQUEST,
            &rcl::SET_PARAMETERS_ATOMICALLY_RESPONSE,
        ),
    ] {
        checked.push(("reader", format!("rq/{node}/{service}Request"), request));
        checked.push(("writer", format!("rr/{node}/{service}Reply"), response));
    }
    let mut schemas: Vec<(&str, String)> = checked
        .iter()
        .map(|(_, _, d)| (d.type_name, ros2msg_schema(d)))
        .collect();
    schemas.sort();
    schemas.dedup();
    let theirs = rosbags_hashes(&peers, &schemas);
    // Image: rosbags' own Jazzy definition; every other: rosbags on our schema.
    let hash_of = |d: &MessageDefinition| -> String {
        let (ours, store) = &theirs[d.type_name];
        let h = if d.type_name == Image::TYPE_NAME {
            store
        } else {
            ours
        };
        assert!(h.starts_with("RIHS01_"), "rosbags on {}: {h}", d.type_name);
        h.clone()
    };

    let _serial = serial();
    // A domain of its own (the other tests here use 10–129 and 230–232).
    let domain = 130 + std::process::id() % 10;
    let logs = logs::Logs::new();
    // Trigger mode: the capture advertises its topics and waits for a call.
    let mut capture = Command::new(env!("CARGO_BIN_EXE_stereo_capture"))
        .args(["-p", "start:=trigger", "-p", "scale:=0.1"])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .stderr(logs.to("stereo_capture"))
        .spawn()
        .unwrap();
    let list = |kind: &str| -> String {
        checked
            .iter()
            .filter(|(k, _, _)| *k == kind)
            .map(|(_, t, _)| t.as_str())
            .collect::<Vec<_>>()
            .join(",")
    };
    let o = Command::new(&python)
        .arg(root().join("tests/interop/endpoint_user_data.py"))
        .args([
            "--writers",
            &list("writer"),
            "--readers",
            &list("reader"),
            "--timeout",
            "60",
        ])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    capture.kill().ok();
    capture.wait().ok();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "endpoint_user_data.py: {stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(r["missing"], serde_json::json!([]), "not discovered: {r}");
    let endpoints = r["endpoints"].as_array().unwrap();
    for (kind, topic, def) in &checked {
        let type_name = linematch_nodes::node::dds::dds_type_name(def);
        let hash = hash_of(def);
        let mine: Vec<&Value> = endpoints
            .iter()
            .filter(|e| e["kind"] == *kind && e["topic"] == topic.as_str())
            .collect();
        assert!(!mine.is_empty(), "no {kind} of {topic}: {r}");
        for e in mine {
            assert_eq!(e["type"], type_name.as_str(), "{e}");
            assert_eq!(
                e["user_data"].as_str(),
                Some(format!("typehash={hash};").as_str()),
                "the USER_DATA of the {kind} of {topic}"
            );
        }
    }
}
