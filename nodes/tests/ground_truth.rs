//! A scan's ground truth on topics (`ground_truth/flow`, `ground_truth/mesh`)
//! against the old shared folder, through the step functions (the chain the
//! container runs, without DDS): the same metrics to the last bit, metrics with
//! no folder shared between the capture and the mesh publisher, the recorder and
//! the bag source carrying them, and scan ids that a restarted capture never
//! reuses.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::Path;

use linematch_nodes::node::bag_recorder::{recorded_topics, Recorder, RecorderParams};
use linematch_nodes::node::chain::Chain;
use linematch_nodes::node::dds::resolve;
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::stereo_capture::{run_id, scan_id, Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;

fn capture(ground_truth: &str, output_dir: &Path) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.2,
        line_positions: 48,
        ground_truth: ground_truth.into(),
        output_dir: output_dir.display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap()
}

fn chain(out: &Path) -> Chain {
    let mut matcher = LineMatcher::new(MatcherParams {
        complete_wait_s: 0.0,
        ..MatcherParams::default()
    })
    .unwrap();
    matcher.drops.quiet = true;
    Chain::new(
        matcher,
        GanRefiner::new(RefinerParams::default()).unwrap(),
        MeshPublisher::new(MeshParamsNode {
            output_dir: out.display().to_string(),
            ..MeshParamsNode::default()
        })
        .unwrap(),
    )
}

fn t(ns: i64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + ns)
}

/// One scan through the chain; `start` may rewrite the START batch (the
/// capture's START event, ground truth and textures). Returns the capture's
/// START batch as sent.
fn run(cap: &mut Capture, ch: &mut Chain, start: impl FnOnce(Vec<Out>) -> Vec<Out>) -> Vec<Out> {
    ch.feed_and_flush(cap.static_messages(t(0)), std::time::Instant::now());
    let batch = start(cap.start_scan(t(1_000)).unwrap());
    ch.feed_and_flush(batch.clone(), std::time::Instant::now());
    let mut k = 0i64;
    while cap.scanning() {
        ch.feed_and_flush(
            cap.step(t(1_000_000 + k * 8_333_333)).unwrap(),
            std::time::Instant::now(),
        );
        k += 1;
    }
    batch
}

fn start_event(batch: &[Out]) -> &ScanEvent {
    batch
        .iter()
        .find_map(|o| match &o.msg {
            Msg::ScanEvent(e) if e.event == ScanEvent::START => Some(e),
            _ => None,
        })
        .unwrap()
}

fn on(batch: &[Out], topic: &str) -> usize {
    batch.iter().filter(|o| o.topic == topic).count()
}

#[test]
fn metrics_from_the_ground_truth_topics_equal_the_folder_modes_exactly() {
    let dir = tempfile::tempdir().unwrap();
    // Folder mode: written to the capture's output_dir, named in START, no topics.
    let mut cap_f = capture("folder", &dir.path().join("samples"));
    let mut ch_f = chain(&dir.path().join("out_folder"));
    let batch_f = run(&mut cap_f, &mut ch_f, |b| b);
    assert_eq!(
        on(&batch_f, topics::GT_FLOW) + on(&batch_f, topics::GT_MESH),
        0
    );
    assert!(start_event(&batch_f).message.ends_with("scan_0000"));
    // Topics mode, no folder anywhere: the same scene, the same frames.
    let mut cap_t = capture("topics", Path::new(""));
    let mut ch_t = chain(&dir.path().join("out_topics"));
    let batch_t = run(&mut cap_t, &mut ch_t, |b| b);
    assert_eq!(
        (on(&batch_t, topics::GT_FLOW), on(&batch_t, topics::GT_MESH)),
        (1, 1)
    );
    assert_eq!(start_event(&batch_t).message, "");
    for o in &batch_t {
        let stamp = match &o.msg {
            Msg::Image(i) => &i.header.stamp,
            Msg::Marker(m) => &m.header.stamp,
            Msg::ScanEvent(e) => &e.header.stamp,
            _ => continue,
        };
        assert_eq!(*stamp, t(1_000), "{} not under the START stamp", o.topic);
    }
    let (rf, rt) = (&ch_f.mesh.reports[0], &ch_t.mesh.reports[0]);
    let ef = rf.evaluation.as_ref().expect("folder mode: metrics");
    let et = rt.evaluation.as_ref().expect("topics mode: metrics");
    // Every figure, serialised: equal to the last bit.
    assert_eq!(
        serde_json::to_string(ef).unwrap(),
        serde_json::to_string(et).unwrap()
    );
    assert!(
        et.epe.mean_px > 0.0 && et.epe.mean_px < 0.2,
        "EPE {}",
        et.epe.mean_px
    );
    assert!(et.surface.mean_mm > 0.0, "SD {}", et.surface.mean_mm);
    eprintln!(
        "folder and topics: EPE {:.6} px, SD {:.6} mm, {} points",
        et.epe.mean_px, et.surface.mean_mm, et.points
    );
}

#[test]
fn a_mesh_publisher_with_no_folder_of_the_capture_gets_metrics_from_the_topics() {
    let dir = tempfile::tempdir().unwrap();
    // The capture writes its folder on its own host; the mesh publisher, on
    // another, cannot read the path START names (rewritten to one that does not
    // exist here) and writes to its own output folder.
    let mut cap = capture("topics", &dir.path().join("host_a/samples"));
    let out = dir.path().join("host_b/out");
    let mut ch = chain(&out);
    run(&mut cap, &mut ch, |mut b| {
        for o in &mut b {
            if let Msg::ScanEvent(e) = &mut o.msg {
                assert!(Path::new(&e.message).join("B.exr").is_file());
                e.message = "/nonexistent/host_a/samples/scan_0000".into();
            }
        }
        b
    });
    let r = &ch.mesh.reports[0];
    assert!(
        r.evaluation.is_some(),
        "no metrics without the shared folder"
    );
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("scan_0000/metrics.json")).unwrap())
            .unwrap();
    assert!(m.pointer("/evaluation/epe/mean_px").is_some(), "{m}");
    // Without ground truth at all: a mesh and no metrics.
    let mut cap = capture("none", Path::new(""));
    let mut ch = chain(Path::new(""));
    let batch = run(&mut cap, &mut ch, |b| b);
    assert_eq!(on(&batch, topics::GT_FLOW) + on(&batch, topics::GT_MESH), 0);
    assert!(ch.mesh.reports[0].evaluation.is_none());
    assert!(ch.mesh.reports[0].triangles > 100);
}

#[test]
fn folder_mode_without_an_output_folder_is_refused_naming_the_parameter() {
    let e = Capture::new(CaptureParams {
        scale: 0.1,
        line_positions: 4,
        supersample: 1,
        ground_truth: "folder".into(),
        ..CaptureParams::default()
    })
    .err()
    .expect("refused");
    assert!(e.to_string().contains("ground_truth"), "{e}");
    let e = Capture::new(CaptureParams {
        ground_truth: "file".into(),
        scale: 0.1,
        line_positions: 4,
        supersample: 1,
        ..CaptureParams::default()
    })
    .err()
    .expect("refused");
    assert!(e.to_string().contains("ground_truth"), "{e}");
}

fn resolver(s: &str) -> String {
    resolve("/scanner", &Default::default(), s)
}

#[test]
fn the_recorder_records_the_ground_truth_when_told_and_a_bag_source_replays_it() {
    // Not by default (size: a flow image and a mesh per scan).
    let default = recorded_topics(&RecorderParams::default(), resolver).unwrap();
    assert!(!default.iter().any(|t| t.name.contains("ground_truth")));
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("gt.mcap");
    let params = RecorderParams {
        output: path.display().to_string(),
        topics: "/tf_static,left/camera_info,right/camera_info,projector/camera_info,scan_events,left/texture,right/texture,left/image_raw,right/image_raw,frame_info,ground_truth/flow,ground_truth/mesh".into(),
        ..RecorderParams::default()
    };
    let list = recorded_topics(&params, resolver).unwrap();
    let gt: Vec<_> = list
        .iter()
        .filter(|t| t.name.starts_with("/scanner/ground_truth/"))
        .map(|t| (t.name.as_str(), t.type_name.as_str()))
        .collect();
    assert_eq!(
        gt,
        [
            ("/scanner/ground_truth/flow", "sensor_msgs/msg/Image"),
            (
                "/scanner/ground_truth/mesh",
                "visualization_msgs/msg/Marker"
            )
        ]
    );
    let mut rec = Recorder::new(params, list).unwrap();
    let mut cap = Capture::new(CaptureParams {
        scale: 0.1,
        line_positions: 12,
        supersample: 1,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut outs = cap.static_messages(t(0));
    let start = cap.start_scan(t(1_000)).unwrap();
    let sent: Vec<Out> = start
        .iter()
        .filter(|o| o.topic.starts_with("ground_truth/"))
        .cloned()
        .collect();
    outs.extend(start);
    while cap.scanning() {
        outs.extend(cap.step(t(2_000_000_000)).unwrap());
    }
    for (n, o) in outs.iter().enumerate() {
        let full = resolver(o.topic);
        if let Some(i) = rec.topics().iter().position(|t| t.name == full) {
            rec.on_message(i, &o.msg.to_cdr().unwrap(), 1_000_000_000 + n as u64, 7)
                .unwrap();
        }
    }
    rec.finish().unwrap();
    // The bag as a capture's source: the recorded ground truth under the new START stamp.
    let mut replay = Capture::new(CaptureParams {
        source: "bag".into(),
        bag_file: path.display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap();
    let again = replay.start_scan(t(9_000)).unwrap();
    let replayed: Vec<&Out> = again
        .iter()
        .filter(|o| o.topic.starts_with("ground_truth/"))
        .collect();
    assert_eq!(replayed.len(), 2);
    for (a, b) in sent.iter().zip(replayed) {
        match (&a.msg, &b.msg) {
            (Msg::Image(x), Msg::Image(y)) => {
                assert_eq!((y.header.stamp, &x.data), (t(9_000), &y.data));
            }
            (Msg::Marker(x), Msg::Marker(y)) => {
                assert_eq!((y.header.stamp, &x.points), (t(9_000), &y.points));
            }
            _ => panic!("{} and {} differ in type", a.topic, b.topic),
        }
    }
}

#[test]
fn a_restarted_capture_never_reuses_a_scan_id() {
    let small = |output_dir: &Path| {
        Capture::new(CaptureParams {
            scale: 0.1,
            line_positions: 2,
            supersample: 1,
            ground_truth: "none".into(),
            output_dir: output_dir.display().to_string(),
            ..CaptureParams::default()
        })
        .unwrap()
    };
    let one_scan = |c: &mut Capture| {
        c.start_scan(t(1)).unwrap();
        let id = c.scan_id().unwrap().to_string();
        while c.scanning() {
            c.step(t(2)).unwrap();
        }
        id
    };
    // No output folder: the run (the capture's start time) is in the id.
    let mut first = small(Path::new(""));
    let a = [one_scan(&mut first), one_scan(&mut first)];
    std::thread::sleep(std::time::Duration::from_millis(5));
    let mut restarted = small(Path::new(""));
    let b = one_scan(&mut restarted);
    assert!(
        a[0].ends_with("Z_0000") && a[1].ends_with("Z_0001"),
        "{a:?}"
    );
    assert!(b.ends_with("Z_0000"), "{b}");
    assert!(
        a[0] < a[1] && a[1] < b,
        "ids sort in the order taken: {a:?} {b}"
    );
    assert_ne!(a[0], b);
    // With an output folder: the counter goes on after the ids there.
    let dir = tempfile::tempdir().unwrap();
    std::fs::create_dir_all(dir.path().join("scan_0000")).unwrap();
    std::fs::create_dir_all(dir.path().join("scan_0003")).unwrap();
    let mut c = small(dir.path());
    assert_eq!(one_scan(&mut c), "scan_0004");
    // The shape of an id.
    let run = run_id(chrono::DateTime::from_timestamp_millis(1_797_614_437_123).unwrap());
    assert_eq!(run, "20261218T172037.123Z");
    assert_eq!(
        scan_id("scan_", Some(&run), 7),
        "scan_20261218T172037.123Z_0007"
    );
    assert_eq!(scan_id("scan_", None, 7), "scan_0007");
}

/// Regression (a fresh-clone CI run of netns.rs: "no metrics from the
/// ground-truth topics"): the truth is published once, at START, and a
/// mesh_publisher whose reader matched after that, as discovery across hosts
/// allows, never got it from a volatile writer. Over RustDDS, between two
/// participants: a writer with the suite's QoS of `ground_truth/flow` publishes
/// before any reader exists; a reader created afterwards gets the sample.
/// End condition: the sample, or 20 s (discovery on one host takes well under
/// a second; the margin is for a loaded 2-core machine).
#[test]
fn a_ground_truth_reader_that_matches_after_start_still_gets_the_truth() {
    use linematch_nodes::node::dds::qos_for;
    use msgs::sensor_msgs::Image;
    use msgs::RosMessage;
    use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};

    let domain = (17 + (std::process::id() * 13) % 200) as u16;
    let name = Name::new("/late_gt_test/ground_truth", "flow").unwrap();
    let qos = qos_for(topics::GT_FLOW);
    let node_in = |ctx: &Context, n: &str| {
        ctx.new_node(
            NodeName::new("/late_gt_test", n).unwrap(),
            NodeOptions::new(),
        )
        .unwrap()
    };
    let writer_ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut writer_node = node_in(&writer_ctx, "capture");
    let t = writer_node
        .create_topic(&name, Image::message_type_name(), &qos)
        .unwrap();
    let publisher = writer_node.create_publisher::<Image>(&t, None).unwrap();
    let truth = Image {
        height: 1,
        width: 2,
        encoding: "32FC2".into(),
        step: 16,
        data: vec![7; 16],
        ..Image::default()
    };
    publisher.publish(truth.clone()).unwrap();

    let reader_ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut reader_node = node_in(&reader_ctx, "mesh_publisher");
    let t = reader_node
        .create_topic(&name, Image::message_type_name(), &qos)
        .unwrap();
    let sub = reader_node.create_subscription::<Image>(&t, None).unwrap();
    let t0 = std::time::Instant::now();
    let got = loop {
        if let Ok(Some((m, _))) = sub.take() {
            break Some(m);
        }
        if t0.elapsed().as_secs() >= 20 {
            break None;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let got = got.expect("the late reader got no ground truth in 20 s");
    assert_eq!((got.width, got.encoding.as_str()), (2, "32FC2"));
    assert_eq!(got.data, truth.data);
}
