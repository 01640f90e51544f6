//! The `calibrator` node (issue 15: "collects board views from the cameras'
//! topics and writes the same file, reporting progress"): board images rendered
//! by `calib::capture` (paper rig at scale 0.5, the simulator's physics) go in as
//! `sensor_msgs/Image` pairs, through the step functions and over DDS to the
//! node's binary.
//!
//! Expectations, derived: the calibrator's views are the capture's images
//! (mono8 PNG is lossless), so its solve equals `calib::solve` of the capture
//! exactly; the baseline within 4 of its σ of the true rig's (as
//! calib/tests/recovery.rs); a pair equal to a view taken moved 0 px, below any
//! positive `min_move_px`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/kill_on_drop.rs"]
mod kill_on_drop;
use kill_on_drop::KillOnDrop;

#[path = "common/logs.rs"]
mod logs;

use std::path::Path;
use std::time::{Duration, Instant};

use calib::capture::image_names;
use calib::{capture, working_volume_poses, Board, PoseRanges};
use linematch_nodes::node::calibrator::{Calibrator, CalibratorParams, Outcome};
use msgs::builtin_interfaces::Time;
use msgs::convert::gray_to_image;
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use scan::rig::Rig;
use scan::sim::SimParams;

const VIEWS: usize = 10;

/// Renders `VIEWS` chessboard views into `dir`; returns the true rig.
fn render(dir: &Path) -> Rig {
    let rig = Rig::table1().scaled(0.5);
    let board = Board::standard();
    let poses = working_volume_poses(&board, VIEWS, 5, &PoseRanges::default());
    let params = SimParams {
        supersample: 4,
        ..SimParams::default()
    };
    capture(&rig, &board, &poses, 5, &params, dir, &mut |_, _| {}).unwrap();
    rig
}

fn stamp(s: u64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + (s * 1_000_000_000) as i64)
}

/// View `v` of the capture as the two cameras' messages under `t`.
fn pair(dir: &Path, v: usize, t: Time) -> (Image, Image) {
    let (l, r) = image_names(v);
    let msg = |name: &str, frame: &str| {
        let img = image::open(dir.join(name)).unwrap().to_luma8();
        gray_to_image(
            img,
            Header {
                stamp: t,
                frame_id: frame.into(),
            },
        )
    };
    (
        msg(&l, "scanner_left_optical"),
        msg(&r, "scanner_right_optical"),
    )
}

fn true_baseline_mm(rig: &Rig) -> f64 {
    (rig.right.rig_from_camera.translation.vector - rig.left.rig_from_camera.translation.vector)
        .norm()
        * 1e3
}

#[test]
fn board_views_from_the_cameras_give_the_same_calibration_as_calibrate_solve() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = tmp.path().join("capture");
    let rig = render(&cap);
    // The working volume's poses differ by ≥ 17 px at this scale; the repeat
    // below moved 0 px.
    let mut cal = Calibrator::new(CalibratorParams {
        views: VIEWS as u32,
        min_move_px: 1.0,
        output_dir: tmp.path().join("cal").display().to_string(),
        ..CalibratorParams::default()
    })
    .unwrap();
    let t0 = Instant::now();
    let mut s = 0;
    for v in 0..VIEWS {
        let (l, r) = pair(&cap, v, stamp(s));
        s += 1;
        cal.on_left(l, t0);
        cal.on_right(r, t0);
        assert!(cal.tick(t0));
        assert_eq!(cal.views_taken(), v + 1, "{:?}", cal.status("c").values);
        if v == 0 {
            // The board held still: the same pair again is not a new view.
            let (l, r) = pair(&cap, 0, stamp(s));
            s += 1;
            cal.on_left(l, t0);
            cal.on_right(r, t0);
            assert!(cal.tick(t0));
            assert_eq!(cal.views_taken(), 1);
            let st = cal.status("c");
            assert!(
                st.values.iter().any(|k| k.value.contains("moved 0.0 px")),
                "{:?}",
                st.values
            );
            // A colour image is not a camera's mono8: not taken, said why.
            let (mut l, r) = pair(&cap, 1, stamp(s));
            s += 1;
            l.encoding = "rgb8".into();
            cal.on_left(l, t0);
            cal.on_right(r, t0);
            cal.tick(t0);
            assert_eq!(cal.views_taken(), 1);
            assert!(
                cal.status("c")
                    .values
                    .iter()
                    .any(|k| k.value.contains("not mono8")),
                "{:?}",
                cal.status("c").values
            );
        }
    }
    let Some(Outcome::Solved(solved)) = cal.outcome() else {
        panic!("not solved: {:?}", cal.outcome());
    };
    assert!(solved.rig_file.is_file());
    assert_eq!(solved.views_used, VIEWS);
    let offline = calib::solve(&cap, &Default::default(), &|_| {}).unwrap();
    assert_eq!(solved.baseline_mm, offline.report.baseline_mm.value);
    assert_eq!(solved.stereo_rms_px, offline.report.rms.stereo_px);
    let truth = true_baseline_mm(&rig);
    assert!(
        (solved.baseline_mm - truth).abs() < 4.0 * solved.baseline_std_mm,
        "baseline {} ± {} mm, true {truth} mm",
        solved.baseline_mm,
        solved.baseline_std_mm
    );
    let written = scan::rig::load_rig(&solved.rig_file).unwrap();
    assert_eq!(written.left.width_px, rig.left.width_px);
    assert!(cal.status("c").message.starts_with("calibrated"));
}

#[test]
fn too_few_views_at_the_timeout_give_up_saying_how_many() {
    let tmp = tempfile::tempdir().unwrap();
    let cap = tmp.path().join("capture");
    render(&cap);
    let mut cal = Calibrator::new(CalibratorParams {
        views: 10,
        min_views: 3,
        timeout_s: 1.0,
        output_dir: tmp.path().join("cal").display().to_string(),
        ..CalibratorParams::default()
    })
    .unwrap();
    let t0 = Instant::now();
    let (l, r) = pair(&cap, 0, stamp(0));
    cal.on_left(l, t0);
    cal.on_right(r, t0);
    cal.tick(t0);
    assert!(!cal.finished());
    cal.tick(t0 + Duration::from_secs(2));
    let Some(Outcome::Failed(why)) = cal.outcome() else {
        panic!("{:?}", cal.outcome());
    };
    assert!(why.contains("1 of the 3 views"), "{why}");
    // No camera ever sent: the timeout counts from the start all the same.
    let mut idle = Calibrator::new(CalibratorParams {
        timeout_s: 1.0,
        output_dir: tmp.path().join("idle").display().to_string(),
        ..CalibratorParams::default()
    })
    .unwrap();
    idle.tick(t0);
    idle.tick(t0 + Duration::from_secs(2));
    assert!(
        matches!(idle.outcome(), Some(Outcome::Failed(w)) if w.contains("0 of the 6 views")),
        "{:?}",
        idle.outcome()
    );
    // Bad parameters are refused naming the parameter.
    let e = Calibrator::new(CalibratorParams {
        views: 4,
        min_views: 5,
        ..CalibratorParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("min_views"), "{e}");
    let e = Calibrator::new(CalibratorParams {
        rig_file: tmp.path().join("no_such_rig.yaml").display().to_string(),
        output_dir: tmp.path().join("cal3").display().to_string(),
        ..CalibratorParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("rig_file"), "{e}");
}

/// Over DDS: the node's binary subscribes to the cameras' topics; the test
/// publishes the rendered pairs as a camera driver would (reliable, the suite's
/// QoS), and the node exits 0 with the rig file written. End conditions: 30 s
/// for the node's subscriptions to match, 120 s for it to exit.
#[test]
fn the_calibrator_node_collects_views_over_dds_and_writes_the_rig() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    use msgs::RosMessage;
    use ros2_client::{Context, ContextOptions, NodeName, NodeOptions};

    let tmp = tempfile::tempdir().unwrap();
    let cap = tmp.path().join("capture");
    render(&cap);
    let domain = (30 + (std::process::id() * 7) % 90) as u16;
    let logs = logs::Logs::new();
    let out = tmp.path().join("cal");
    let mut child = KillOnDrop(
        std::process::Command::new(env!("CARGO_BIN_EXE_calibrator"))
            .args(["-p", &format!("views:={VIEWS}"), "-p", "min_move_px:=1"])
            .args(["-p", &format!("output_dir:={}", out.display())])
            .env("ROS_DOMAIN_ID", domain.to_string())
            .stderr(logs.to("calibrator"))
            .spawn()
            .unwrap(),
    );
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/scanner", "camera_driver").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let publisher = |node: &mut ros2_client::Node, t: &str| {
        let topic = node
            .create_topic(
                &topic_name(&format!("/scanner/{t}")).unwrap(),
                Image::message_type_name(),
                &qos_for(t),
            )
            .unwrap();
        node.create_publisher::<Image>(&topic, None).unwrap()
    };
    let left = publisher(&mut node, topics::LEFT_IMAGE);
    let right = publisher(&mut node, topics::RIGHT_IMAGE);
    // The spinner keeps the graph (and so the subscription counts) up to date.
    let spinner = node.spinner().unwrap();
    std::thread::spawn(move || futures::executor::block_on(spinner.spin()));
    let t0 = Instant::now();
    while left.get_subscription_count(&node) == 0 || right.get_subscription_count(&node) == 0 {
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the calibrator's subscriptions did not match in 30 s\n{}",
            logs.all()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    for v in 0..VIEWS {
        let (l, r) = pair(&cap, v, stamp(v as u64));
        left.publish(l).unwrap();
        right.publish(r).unwrap();
        // A camera stream, slower than detection (a view takes well under this).
        std::thread::sleep(Duration::from_millis(400));
    }
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.0.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(120) {
            let _ = child.0.kill();
            panic!("the calibrator did not exit in 120 s\n{}", logs.all());
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let log = logs.all();
    assert!(status.success(), "{log}");
    assert!(out.join("est.yaml").is_file(), "{log}");
    assert!(out.join("est.report.json").is_file(), "{log}");
    assert!(
        log.contains(&format!("view {VIEWS}/{VIEWS} taken")),
        "{log}"
    );
    assert!(log.contains("calibrated from"), "{log}");
}
