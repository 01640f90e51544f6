//! `stereo_capture`'s `calibration_file`: the simulator renders with the true rig,
//! the cameras announce the calibration, and the nodes downstream triangulate
//! with it. Driven through the step functions, without DDS.
//!
//! The calibration here is the true rig with its baseline longer by ε = 0.1 %
//! (camera translations scaled about the rig origin): the epipolar geometry is
//! unchanged, so the flow is the same, and every triangulated point is the true
//! rig's scaled by exactly (1 + ε) about the left camera. Allowance: the cloud's
//! f32 coordinates (below 1 m, half an ulp is 2^-25 m = 0.03 µm) and the
//! triangulation's f64 arithmetic: 0.1 µm per coordinate.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use linematch_nodes::node::chain::Chain;
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use msgs::builtin_interfaces::Time;

const EPS: f64 = 0.001;

fn capture(calibration_file: &str) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 40,
        calibration_file: calibration_file.to_string(),
        ..CaptureParams::default()
    })
    .unwrap()
}

fn chain() -> Chain {
    Chain::new(
        LineMatcher::new(MatcherParams {
            complete_wait_s: 0.0,
            ..MatcherParams::default()
        })
        .unwrap(),
        GanRefiner::new(RefinerParams::default()).unwrap(),
        MeshPublisher::new(MeshParamsNode::default()).unwrap(),
    )
}

fn t(ns: i64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + ns)
}

/// One scan through the chain: every left frame's bytes, and the cloud published.
fn scan(cap: &mut Capture) -> (Vec<Vec<u8>>, Vec<[f32; 3]>, Vec<Out>) {
    let mut ch = chain();
    let statics = cap.static_messages(t(0));
    let mut published = ch.feed_and_flush(statics.clone(), std::time::Instant::now());
    published
        .extend(ch.feed_and_flush(cap.start_scan(t(1_000)).unwrap(), std::time::Instant::now()));
    let mut frames = Vec::new();
    let mut k = 0;
    while cap.scanning() {
        let outs = cap.step(t(1_000_000 + k * 8_333_333)).unwrap();
        for o in &outs {
            if let (topics::LEFT_IMAGE, Msg::Image(i)) = (o.topic, &o.msg) {
                frames.push(i.data.clone());
            }
        }
        published.extend(ch.feed_and_flush(outs, std::time::Instant::now()));
        k += 1;
    }
    let cloud = published
        .iter()
        .find_map(|o| match (o.topic, &o.msg) {
            (topics::POINTS, Msg::Cloud(c)) => {
                Some(msgs::convert::point_cloud_from_msg(c).unwrap().0)
            }
            _ => None,
        })
        .expect("a cloud published");
    (frames, cloud.points_m, statics)
}

#[test]
fn the_cameras_announce_the_calibration_and_the_cloud_is_triangulated_with_it() {
    let dir = tempfile::tempdir().unwrap();
    let mut truth = capture("");
    let mut rig = truth.rig().clone();
    for cam in [&mut rig.left, &mut rig.right, &mut rig.projector] {
        cam.rig_from_camera.translation.vector *= 1.0 + EPS;
    }
    let est = dir.path().join("est.yaml");
    std::fs::write(&est, scan::rig::rig_to_yaml(&rig)).unwrap();
    let mut cal = capture(est.to_str().unwrap());

    let (frames_t, cloud_t, _) = scan(&mut truth);
    let (frames_c, cloud_c, statics_c) = scan(&mut cal);
    // Rendered with the true rig either way: the same frames, byte for byte.
    assert_eq!(frames_t.len(), 40);
    assert!(
        frames_t == frames_c,
        "the calibration changed the rendered frames"
    );
    // Announced: /tf_static carries the calibration's right-camera translation.
    let tf = statics_c
        .iter()
        .find_map(|o| match &o.msg {
            Msg::Tf(tf) => Some(tf.clone()),
            _ => None,
        })
        .unwrap();
    let right = tf
        .transforms
        .iter()
        .find(|t| t.child_frame_id.contains("right"))
        .unwrap();
    let x = right.transform.translation.x;
    assert!(
        (x - 0.15 * (1.0 + EPS)).abs() < 1e-12,
        "right camera at x = {x} m"
    );
    // Triangulated with it: every point scaled by 1 + ε about the left camera.
    assert_eq!(cloud_t.len(), cloud_c.len());
    let mut n = 0;
    for (a, b) in cloud_t.iter().zip(&cloud_c) {
        assert_eq!(a[0].is_finite(), b[0].is_finite(), "the same valid pixels");
        if a[0].is_finite() {
            for i in 0..3 {
                let want = f64::from(a[i]) * (1.0 + EPS);
                assert!((f64::from(b[i]) - want).abs() < 1e-7, "{a:?} -> {b:?}");
            }
            n += 1;
        }
    }
    assert!(n > 100, "{n} points");
}

#[test]
fn a_calibration_for_another_image_size_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let half = dir.path().join("half.yaml");
    std::fs::write(
        &half,
        scan::rig::rig_to_yaml(&scan::rig::Rig::table1().scaled(0.5)),
    )
    .unwrap();
    let e = Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 4,
        calibration_file: half.to_str().unwrap().to_string(),
        ..CaptureParams::default()
    })
    .err()
    .expect("refused")
    .to_string();
    assert!(
        e.contains("calibration_file") && e.contains("same scale"),
        "{e}"
    );
}
