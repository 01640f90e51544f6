//! The bridge's step struct driven by a small simulated scan through the other
//! nodes' step functions (no DDS): what it logs, checked in Rust and then, in the
//! saved .rrd, by the rerun Python SDK of the same version (tests/check_rrd.py);
//! malformed messages; the parameter file.
//!
//! The Python check needs `LINEMATCH_PEERS_PYTHON` (the Python of
//! `bash scripts/python-env.sh tests/peers/requirements.txt`, which has
//! rerun-sdk==0.36.3). Without it the Rust part runs and the Python check is
//! skipped with a message, except under `CI`, where that is a failure.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use linematch_nodes::node::bag_recorder::{
    recorded_topics, RecordedTopic, Recorder, RecorderParams,
};
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::params::{self, NodeParams};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use linematch_rerun::{paths, BridgeParams, FlowKind, RerunBridge};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;
use serde_json::json;

const LINE_POSITIONS: u32 = 40;
const DECIMATION: u32 = 8;

fn t(ns: i64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + ns)
}

/// The four nodes and the bridge, routed as DDS would (the bridge gets everything).
struct Chain {
    nodes: linematch_nodes::node::chain::Chain,
    bridge: RerunBridge,
    now_s: f64,
    /// Every message also into a bag, as the in-process recorder writes it.
    bag: Option<(Recorder, Vec<RecordedTopic>)>,
}

impl Chain {
    fn route_to_bridge(&mut self, o: &Out) {
        let b = &mut self.bridge;
        let now = self.now_s;
        match (o.topic, o.msg.clone()) {
            (topics::LEFT_INFO, Msg::CameraInfo(ci)) => b.on_camera_info(0, ci),
            (topics::RIGHT_INFO, Msg::CameraInfo(ci)) => b.on_camera_info(1, ci),
            (topics::PROJECTOR_INFO, Msg::CameraInfo(ci)) => b.on_camera_info(2, ci),
            (_, Msg::Tf(tf)) => b.on_tf(tf),
            (topics::SCAN_EVENTS, Msg::ScanEvent(ev)) => b.on_scan_event(ev, now),
            (_, Msg::FrameInfo(fi)) => b.on_frame_info(fi),
            (topics::LEFT_IMAGE, Msg::Image(i)) => b.on_image_raw(0, i),
            (topics::RIGHT_IMAGE, Msg::Image(i)) => b.on_image_raw(1, i),
            (topics::LEFT_TEXTURE, Msg::Image(i)) => b.on_texture(0, i),
            (topics::RIGHT_TEXTURE, Msg::Image(i)) => b.on_texture(1, i),
            (topics::FLOW_ROUGH, Msg::Image(i)) => b.on_flow(FlowKind::Rough, i),
            (topics::FLOW_REFINED, Msg::Image(i)) => b.on_flow(FlowKind::Refined, i),
            (topics::POINTS, Msg::Cloud(c)) => b.on_points(c, now),
            (topics::MESH, Msg::Mesh(m)) => b.on_mesh(m, now),
            (topics::GT_FLOW, Msg::Image(i)) => b.on_ground_truth_flow(i),
            (topics::GT_MESH, Msg::Marker(m)) => b.on_ground_truth_mesh(m),
            _ => {}
        }
    }

    fn record(&mut self, o: &Out) {
        let Some((rec, list)) = &mut self.bag else {
            return;
        };
        let name = format!("/scanner/{}", o.topic.trim_start_matches('/'));
        let name = if o.topic.starts_with('/') {
            o.topic.to_string()
        } else {
            name
        };
        if let Some(i) = list.iter().position(|t| t.name == name) {
            let ns = 1_700_000_000_000_000_000 + (self.now_s * 1e9) as u64;
            rec.on_message(i, &o.msg.to_cdr().unwrap(), ns, ns).unwrap();
        }
    }

    /// The bridge sees every message, in the order a subscriber to every topic would.
    fn feed(&mut self, outs: Vec<Out>) {
        for o in &outs {
            self.record(o);
            self.route_to_bridge(o);
        }
        for o in &self.nodes.feed_and_flush(outs, std::time::Instant::now()) {
            self.record(o);
            self.route_to_bridge(o);
        }
    }
}

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(
        testenv::PEERS,
        "the .rrd is not checked with the rerun Python SDK (the Rust part ran)",
    )
}

/// A capture with no output folder: the ground truth comes on its topics only,
/// and the maps are logged all the same.
#[test]
fn the_ground_truth_topics_give_the_maps_without_a_folder() {
    let dir = tempfile::tempdir().unwrap();
    let params = BridgeParams {
        rrd_path: dir.path().join("scan.rrd").display().to_string(),
        frame_decimation: DECIMATION,
        scans: 1,
        ..BridgeParams::default()
    };
    let rec = linematch_rerun::open_recording(&params).unwrap();
    let mut cap = Capture::new(CaptureParams {
        scale: 0.2,
        line_positions: LINE_POSITIONS,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut matcher = LineMatcher::new(MatcherParams::default()).unwrap();
    matcher.drops.quiet = true;
    let mut chain = Chain {
        nodes: linematch_nodes::node::chain::Chain::new(
            matcher,
            GanRefiner::new(RefinerParams::default()).unwrap(),
            MeshPublisher::new(MeshParamsNode::default()).unwrap(),
        ),
        bridge: RerunBridge::new(params, rec).unwrap(),
        now_s: 0.0,
        bag: None,
    };
    chain.feed(cap.static_messages(t(0)));
    let start = cap.start_scan(t(1_000)).unwrap();
    assert!(start.iter().any(|o| o.topic == topics::GT_MESH));
    chain.feed(start);
    let mut k = 0i64;
    while cap.scanning() {
        chain.feed(cap.step(t(1_000_000 + k * 8_333_333)).unwrap());
        k += 1;
        chain.now_s += 0.01;
    }
    let b = &chain.bridge;
    assert_eq!(b.drops.total(), 0, "{:?}", b.drops.counts());
    assert_eq!(b.stats.epe_maps_logged, [1, 1]);
    assert_eq!(b.stats.sd_maps_logged, 1);
    assert!(chain.nodes.mesh.reports[0].evaluation.is_some());
}

#[test]
fn a_small_scan_is_logged_and_reads_back_in_the_rerun_python_sdk() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("scan.rrd");
    let params = BridgeParams {
        rrd_path: rrd.display().to_string(),
        frame_decimation: DECIMATION,
        scans: 1,
        ..BridgeParams::default()
    };
    let rec = linematch_rerun::open_recording(&params).unwrap();
    let started = std::time::Instant::now();
    let mut cap = Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: LINE_POSITIONS,
        output_dir: dir.path().join("samples").display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap();
    let mut matcher = LineMatcher::new(MatcherParams::default()).unwrap();
    matcher.drops.quiet = true;
    let mut chain = Chain {
        nodes: linematch_nodes::node::chain::Chain::new(
            matcher,
            GanRefiner::new(RefinerParams::default()).unwrap(),
            MeshPublisher::new(MeshParamsNode::default()).unwrap(),
        ),
        bridge: RerunBridge::new(params, rec).unwrap(),
        now_s: 0.0,
        bag: Some(recorder(&dir.path().join("scan.mcap"))),
    };
    chain.feed(cap.static_messages(t(0)));
    chain.feed(cap.start_scan(t(1_000)).unwrap());
    let mut k = 0i64;
    while cap.scanning() {
        let outs = cap.step(t(1_000_000 + k * 8_333_333)).unwrap();
        chain.feed(outs);
        k += 1;
        chain.now_s += 0.01;
    }
    let pairs = cap.num_frames();
    assert_eq!(pairs, LINE_POSITIONS as usize);
    let b = &chain.bridge;
    let st = b.stats.clone();
    let report = chain.nodes.mesh.reports[0].clone();
    let logged = pairs.div_ceil(DECIMATION as usize) as u64;
    eprintln!(
        "bridge stats: {st:?}; {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert_eq!(b.drops.total(), 0, "{:?}", b.drops.counts());
    assert_eq!(st.frames_seen, [pairs as u64; 2]);
    assert_eq!(st.frames_logged, [logged; 2]);
    assert_eq!(st.textures_logged, 2);
    assert_eq!(st.flows_logged, [1, 1]);
    assert_eq!(
        st.epe_maps_logged,
        [1, 1],
        "ground truth under samples/ was not used"
    );
    assert_eq!(st.clouds_logged, 1);
    assert_eq!(st.last_cloud_points, report.points);
    assert_eq!(st.sd_maps_logged, 1);
    assert_eq!(st.meshes_logged, 1);
    assert_eq!(st.last_mesh_triangles, report.triangles);
    assert_eq!(st.rigs_logged, 1);
    assert_eq!(st.events_logged, 2);
    assert_eq!(b.scans_done(), 1);
    assert!(b.finished());
    b.flush().unwrap();

    // The same scan from its bag (rerun_bridge -p bag:=FILE): the same logging.
    let (mut rec, _) = chain.bag.take().unwrap();
    let (recorded, missing) = rec.close("test").unwrap();
    assert!(missing.is_empty(), "{missing:?}");
    let bag = bag::Bag::open(&dir.path().join("scan.mcap")).unwrap();
    assert_eq!(bag.messages.len() as u64, recorded);
    // The recording has no preview stream (as the container's in-process
    // recorder's): the bridge falls back to the raw frames, decimated alike.
    assert!(bag
        .topic("/scanner/left/image_preview")
        .is_none_or(|t| t.count == 0));
    let mut from_bag = memory_bridge(BridgeParams {
        frames: "preview".into(),
        ..chain.bridge.params.clone()
    });
    let bag_logged = linematch_rerun::log_bag(&bag, &mut from_bag, |_, _| {}).unwrap();
    assert_eq!(bag_logged.undecodable, 0);
    assert_eq!(from_bag.drops.total(), 0, "{:?}", from_bag.drops.counts());
    assert_eq!(
        from_bag.stats, st,
        "the bag's logging differs from the live bridge's"
    );
    assert_eq!(from_bag.scans_done(), 1);
    drop(chain);
    assert!(std::fs::metadata(&rrd).unwrap().len() > 10_000);

    // What the Python SDK must find: entity → archetype, rows, and per-row sizes.
    let (w, h) = (cap.rig().left.width_px, cap.rig().left.height_px);
    let (pw, ph) = (cap.rig().projector.width_px, cap.rig().projector.height_px);
    let image = |rows: u64, timelines: &[&str]| json!({"component": "Image:buffer", "rows": rows, "width": w, "height": h, "timelines": timelines});
    let seq = ["scan", "frame", "ros_time"];
    let mut expected = json!({
        paths::LEFT_IMAGE: image(logged, &seq),
        paths::RIGHT_IMAGE: image(logged, &seq),
        paths::LEFT_TEXTURE: image(1, &seq),
        paths::RIGHT_TEXTURE: image(1, &seq),
        paths::POINTS_SD: image(1, &seq),
        paths::POINTS: {"component": "Points3D:positions", "rows": 1, "instances": report.points, "timelines": seq},
        paths::MESH: {"component": "Mesh3D:triangle_indices", "rows": 1, "instances": report.triangles, "timelines": seq},
        paths::SCAN_EVENTS: {"component": "TextLog:text", "rows": 2, "timelines": seq},
        paths::PROJECTOR_COLUMN: {"component": "Scalars:scalars", "rows": pairs, "timelines": seq},
        paths::SD_MEAN: {"component": "Scalars:scalars", "rows": 1, "timelines": seq},
        paths::WORLD: {"component": "ViewCoordinates:xyz", "rows": 1, "static": true},
        paths::LEFT_CAMERA: {"component": "Pinhole:image_from_camera", "rows": 1, "static": true, "resolution": [w, h]},
        paths::RIGHT_CAMERA: {"component": "Pinhole:image_from_camera", "rows": 1, "static": true, "resolution": [w, h]},
        paths::PROJECTOR: {"component": "Pinhole:image_from_camera", "rows": 1, "static": true, "resolution": [pw, ph]},
    });
    let m = expected.as_object_mut().unwrap();
    // The default blueprint (the viewer layout) travels in the file.
    m.insert("_blueprints".into(), json!(1));
    for cam in [
        paths::LEFT_CAMERA,
        paths::RIGHT_CAMERA,
        paths::PROJECTOR,
        paths::POINTS,
        paths::MESH,
        paths::DEVIATION,
    ] {
        m.insert(format!("{cam}#transform"), json!({"entity": cam, "component": "Transform3D:translation", "rows": 1, "static": true}));
    }
    for kind in ["rough", "refined"] {
        m.insert(paths::flow(kind, "color"), image(1, &seq));
        m.insert(paths::flow(kind, "epe"), image(1, &seq));
        m.insert(paths::flow(kind, "magnitude"), json!({"component": "DepthImage:buffer", "rows": 1, "width": w, "height": h, "timelines": seq}));
        m.insert(
            paths::metric("epe_mean_px", kind),
            json!({"component": "Scalars:scalars", "rows": 1, "timelines": seq}),
        );
        m.insert(
            paths::metric("coverage", kind),
            json!({"component": "Scalars:scalars", "rows": 1, "timelines": seq}),
        );
    }
    let expected_path = dir.path().join("expected.json");
    std::fs::write(
        &expected_path,
        serde_json::to_string_pretty(&expected).unwrap(),
    )
    .unwrap();

    // LINEMATCH_RERUN_KEEP=DIR keeps the recording and the expectations (to look at them).
    if let Some(keep) = std::env::var_os("LINEMATCH_RERUN_KEEP") {
        std::fs::create_dir_all(&keep).unwrap();
        std::fs::copy(&rrd, Path::new(&keep).join("scan.rrd")).unwrap();
        std::fs::copy(&expected_path, Path::new(&keep).join("expected.json")).unwrap();
    }
    let Some(python) = peers_python() else { return };
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/check_rrd.py");
    let out = std::process::Command::new(&python)
        .arg(&script)
        .arg(&rrd)
        .arg(&expected_path)
        .output()
        .unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{text}");
    assert!(
        out.status.success(),
        "the rerun Python SDK check failed:\n{text}"
    );
}

fn recorder(path: &Path) -> (Recorder, Vec<RecordedTopic>) {
    let params = RecorderParams {
        output: path.display().to_string(),
        ..RecorderParams::default()
    };
    let list = recorded_topics(&params, |t| {
        if t.starts_with('/') {
            t.to_string()
        } else {
            format!("/scanner/{t}")
        }
    })
    .unwrap();
    (Recorder::new(params, list.clone()).unwrap(), list)
}

fn memory_bridge(params: BridgeParams) -> RerunBridge {
    let rec = linematch_rerun::rr::RecordingStreamBuilder::new("linematch_test")
        .buffered()
        .unwrap();
    let mut b = RerunBridge::new(params, rec).unwrap();
    b.drops.quiet = true;
    b
}

#[test]
fn malformed_messages_are_dropped_and_counted() {
    let mut b = memory_bridge(BridgeParams::default());
    let header = msgs::std_msgs::Header {
        stamp: t(5),
        frame_id: "scanner_left_optical".into(),
    };
    let gray = msgs::convert::gray_to_image(image::GrayImage::new(8, 4), header.clone());
    let mut wrong = gray.clone();
    wrong.encoding = "rgb8".into();
    b.on_image_raw(0, wrong);
    let mut short = gray.clone();
    short.data.truncate(5);
    b.on_image_raw(1, short);
    let mut tall = gray.clone();
    tall.height = 1_000_000;
    b.on_image_raw(0, tall);
    assert_eq!(b.drops.count("malformed image"), 3);
    b.on_texture(0, gray.clone());
    assert_eq!(b.drops.count("malformed texture"), 1);
    // Flows: all NaN, wrong encoding, wrong step, infinite.
    let nan = scan::io::FlowImage::new_invalid(8, 4);
    let img = msgs::convert::flow_to_image(&nan, header.clone()).unwrap();
    b.on_flow(FlowKind::Rough, img.clone());
    assert_eq!(b.drops.count("empty flow"), 1);
    b.on_flow(FlowKind::Refined, gray.clone());
    let mut step = img.clone();
    step.step += 1;
    b.on_flow(FlowKind::Rough, step);
    let mut inf = nan.clone();
    inf.data[3] = [f32::INFINITY, 0.0];
    b.on_flow(
        FlowKind::Rough,
        msgs::convert::flow_to_image(&inf, header.clone()).unwrap(),
    );
    assert_eq!(b.drops.count("malformed flow"), 3);
    assert_eq!(b.stats.flows_logged, [0, 0]);
    // A cloud whose data disagrees with its header, a mesh indexing past its vertices.
    let cloud = scan::recon::PointCloud {
        width: 4,
        height: 2,
        points_m: vec![[f32::NAN, 0.0, 1.0]; 8],
    };
    let mut pc = msgs::convert::point_cloud_to_msg(&cloud, None, header.clone()).unwrap();
    b.on_points(pc.clone(), 0.0);
    assert_eq!(
        b.stats.clouds_logged, 1,
        "a cloud of only NaN points is logged empty, not dropped"
    );
    assert_eq!(b.stats.last_cloud_points, 0);
    pc.data.pop();
    b.on_points(pc, 0.0);
    assert_eq!(b.drops.count("malformed cloud"), 1);
    let mesh = msgs::shape_msgs::Mesh {
        triangles: vec![msgs::shape_msgs::MeshTriangle {
            vertex_indices: [0, 1, 7],
        }],
        vertices: vec![msgs::geometry_msgs::Point::default(); 3],
    };
    b.on_mesh(mesh, 0.0);
    let mut nan_vertex = msgs::shape_msgs::Mesh {
        triangles: vec![msgs::shape_msgs::MeshTriangle {
            vertex_indices: [0, 1, 2],
        }],
        vertices: vec![msgs::geometry_msgs::Point::default(); 3],
    };
    nan_vertex.vertices[1].y = f64::NAN;
    b.on_mesh(nan_vertex, 0.0);
    assert_eq!(b.drops.count("malformed mesh"), 2);
    assert_eq!(b.stats.meshes_logged, 0);
    // COMPLETE of a scan never started; a START naming a folder without ground truth.
    let ev = ScanEvent {
        scan_id: "ghost".into(),
        event: ScanEvent::COMPLETE,
        ..ScanEvent::default()
    };
    b.on_scan_event(ev, 0.0);
    assert_eq!(b.drops.count("unknown scan"), 1);
    let start = ScanEvent {
        header: header.clone(),
        scan_id: "s".into(),
        event: ScanEvent::START,
        message: "/nonexistent".into(),
        ..ScanEvent::default()
    };
    b.on_scan_event(start, 0.0);
    let bogus = ScanEvent {
        header,
        scan_id: "s".into(),
        event: 9,
        ..ScanEvent::default()
    };
    b.on_scan_event(bogus, 0.0);
    assert_eq!(b.drops.count("malformed scan event"), 1);
    assert_eq!(b.drops.total(), 13, "{:?}", b.drops.counts());
}

#[test]
fn a_scan_is_done_after_its_products_or_the_timeout() {
    let mut b = memory_bridge(BridgeParams {
        scans: 1,
        complete_timeout_s: 5.0,
        ..BridgeParams::default()
    });
    let header = msgs::std_msgs::Header {
        stamp: t(5),
        frame_id: String::new(),
    };
    let ev = |event| ScanEvent {
        header: header.clone(),
        scan_id: "scan_0000".into(),
        event,
        frame_count: 3,
        ..ScanEvent::default()
    };
    b.on_scan_event(ev(ScanEvent::START), 0.0);
    b.on_scan_event(ev(ScanEvent::COMPLETE), 1.0);
    b.tick(5.9);
    assert!(!b.finished());
    b.tick(6.0);
    assert!(
        b.finished(),
        "no points or mesh within complete_timeout_s: done anyway"
    );
    assert_eq!(b.scans_done(), 1);
}

#[test]
fn frames_are_decimated_by_frame_index_and_wait_for_their_frame_info() {
    let mut b = memory_bridge(BridgeParams {
        frame_decimation: 3,
        ..BridgeParams::default()
    });
    for k in 0..10u32 {
        let header = msgs::std_msgs::Header {
            stamp: t(100 + i64::from(k)),
            frame_id: String::new(),
        };
        let img = msgs::convert::gray_to_image(image::GrayImage::new(8, 4), header.clone());
        let fi = msgs::linematch_msgs::FrameInfo {
            header,
            scan_id: "scan_0000".into(),
            frame_index: k,
            ..Default::default()
        };
        // Half the pairs arrive before their frame_info, half after.
        if k % 2 == 0 {
            b.on_image_raw(0, img.clone());
            b.on_image_raw(1, img);
            b.on_frame_info(fi);
        } else {
            b.on_frame_info(fi);
            b.on_image_raw(1, img.clone());
            b.on_image_raw(0, img);
        }
    }
    // Frames 0, 3, 6, 9.
    assert_eq!(b.stats.frames_logged, [4, 4]);
    assert_eq!(b.stats.frames_seen, [10, 10]);
    assert_eq!(b.drops.total(), 0);
    let mut none = memory_bridge(BridgeParams {
        frame_decimation: 0,
        ..BridgeParams::default()
    });
    let header = msgs::std_msgs::Header {
        stamp: t(1),
        frame_id: String::new(),
    };
    none.on_frame_info(msgs::linematch_msgs::FrameInfo {
        header: header.clone(),
        scan_id: "a".into(),
        ..Default::default()
    });
    none.on_image_raw(
        0,
        msgs::convert::gray_to_image(image::GrayImage::new(8, 4), header),
    );
    assert_eq!(none.stats.frames_logged, [0, 0]);
}

#[test]
fn parameter_file_is_the_defaults() {
    let path = format!(
        "{}/../config/params/{}.yaml",
        env!("CARGO_MANIFEST_DIR"),
        BridgeParams::NODE
    );
    let file = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        file,
        params::defaults_yaml::<BridgeParams>().unwrap(),
        "{path} is stale: regenerate with `rerun_bridge --print-params`"
    );
    let loaded: BridgeParams = params::load(BridgeParams::NODE, &[&path], &[]).unwrap();
    assert_eq!(loaded, BridgeParams::default());
    assert_eq!(
        BridgeParams::specs().len(),
        serde_json::to_value(BridgeParams::default())
            .unwrap()
            .as_object()
            .unwrap()
            .len()
    );
    let bad = vec![params::parse_override("sink:=tape").unwrap()];
    assert!(params::load::<BridgeParams>(BridgeParams::NODE, &[&path], &bad).is_err());
}
