//! `mesh_publisher`, `bag_recorder` and `bag_player` as managed nodes
//! (`--managed`, issue 16), driven as `ros2 lifecycle set` would (ros2-client
//! in rmw_fastrtps's mapping): each starts unconfigured, does its job once
//! configured and activated, stops on deactivate without losing what it has
//! done, and exits 0 after cleanup and shutdown (design.ros2.org, "Managed
//! nodes"; docs/nodes.md, "Lifecycle").

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/lifecycle_client.rs"]
mod lifecycle_client;

use std::path::{Path, PathBuf};
use std::time::Duration;

use lifecycle_client::{exit_within, root, start, wait_for, LcClient};

fn domain(offset: u32) -> u16 {
    (120 + (std::process::id() * 11 + offset) % 90) as u16
}

fn find(dir: &Path, name: &str) -> Option<PathBuf> {
    for e in std::fs::read_dir(dir).ok()?.flatten() {
        let p = e.path();
        if p.is_dir() {
            if let Some(f) = find(&p, name) {
                return Some(f);
            }
        } else if p.file_name().is_some_and(|n| n == name) {
            return Some(p);
        }
    }
    None
}

/// The recorded gnome scan's capture topics (as config/launch/replay.yaml).
const CAPTURE_TOPICS: &str = "/tf_static,/scanner/left/camera_info,/scanner/right/camera_info,/scanner/projector/camera_info,/scanner/scan_events,/scanner/left/texture,/scanner/right/texture,/scanner/left/image_raw,/scanner/right/image_raw,/scanner/frame_info";

/// Configured and active, `mesh_publisher` meshes a scan replayed through
/// `line_matcher` (its files are written); then deactivate, cleanup, shutdown.
#[test]
fn mesh_publisher_meshes_only_once_active_and_goes_down_cleanly() {
    let out = tempfile::tempdir().unwrap();
    let dom = domain(1);
    let out_p = format!("output_dir:={}", out.path().display());
    let mut mesh = start(
        "mesh_publisher",
        &[
            "--managed",
            "-p",
            "input:=rough",
            "-p",
            &out_p,
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let lc = LcClient::new(dom, "/scanner/mesh_publisher");
    // `ros2 param get /scanner/mesh_publisher managed`: a managed node says so.
    assert_eq!(lc.param_bool("managed"), Some(true));
    lc.bring_up();
    let bag = root().join("bags/gnome/scan.mcap");
    let bag_p = format!("bag:={}", bag.display());
    let topics_p = format!("topics:={CAPTURE_TOPICS}");
    let mut matcher = start(
        "line_matcher",
        &[
            "-p",
            "scans:=1",
            "-p",
            "method:=spacetime",
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mut player = start(
        "bag_player",
        &[
            "-p",
            &bag_p,
            "-p",
            &topics_p,
            "-p",
            "wait_for_subscribers:=2",
            "-p",
            "start_delay_s:=1.0",
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    assert!(
        wait_for(120, || find(out.path(), "mesh.ply").is_some()),
        "no mesh written by the active mesh_publisher"
    );
    assert!(exit_within(&mut matcher.0, 60).is_some_and(|s| s.success()));
    assert!(exit_within(&mut player.0, 60).is_some_and(|s| s.success()));
    lc.bring_down(&mut mesh.0);
}

/// `bag_recorder --managed`: configure creates the bag, activate records,
/// deactivate stops recording and puts what was recorded on disk (the chunk in
/// progress finished: readable before the bag is closed), cleanup closes it (a
/// complete MCAP holding the same messages).
#[test]
fn bag_recorder_keeps_what_it_recorded_across_deactivate_and_closes_on_cleanup() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    use msgs::sensor_msgs::Image;
    let tmp = tempfile::tempdir().unwrap();
    let file = tmp.path().join("rec.mcap");
    let dom = domain(2);
    let out_p = format!("output:={}", file.display());
    let mut rec = start(
        "bag_recorder",
        &[
            "--managed",
            "-p",
            &out_p,
            "-p",
            "topics:=scan_events,left/image_raw,right/image_raw",
            // No chunk is finished by size: only a flush puts frames on disk.
            "-p",
            "chunk_size_kib:=1048576",
            "-p",
            "compression:=none",
        ],
        dom,
    );
    let mut lc = LcClient::new(dom, "/scanner/bag_recorder");
    let frames_topic = lc
        .node
        .create_topic(
            &topic_name("/scanner/left/image_raw").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::LEFT_IMAGE),
        )
        .unwrap();
    assert!(!file.exists(), "no bag before configure");
    assert!(lc.set("configure"));
    assert!(file.exists(), "configure creates the bag");
    assert!(lc.set("activate"));
    // A 10 s scan (400 pairs at 40 Hz), deactivated in its middle: no COMPLETE
    // has flushed anything.
    let mut cap = start(
        "stereo_capture",
        &[
            "-p",
            "scale:=0.1",
            "-p",
            "supersample:=1",
            "-p",
            "line_positions:=400",
            "-p",
            "rate_hz:=40",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "start_delay_s:=0.5",
            "-p",
            "scans:=1",
        ],
        dom,
    );
    // Deactivated once the scan is well under way (20 frames seen here).
    let mut seen = 0;
    let sub = lc
        .node
        .create_subscription::<Image>(&frames_topic, None)
        .unwrap();
    assert!(
        wait_for(120, || {
            while let Ok(Some(_)) = sub.take() {
                seen += 1;
            }
            seen >= 20
        }),
        "the scan did not start: {seen} frames"
    );
    assert!(lc.set("deactivate"));
    assert_eq!(lc.state(), "inactive");
    let frames = |b: &bag::Bag| b.topic("/scanner/left/image_raw").map_or(0, |t| t.count);
    // A closed MCAP ends with its magic (after the footer).
    let closed_file = || std::fs::read(&file).unwrap().ends_with(b"\x89MCAP0\r\n");
    let open = bag::Bag::open(&file).unwrap();
    assert!(!closed_file(), "the bag is closed only by cleanup");
    let n = frames(&open);
    assert!(n > 0, "deactivate left no recorded frame on disk");
    // Inactive: nothing more is recorded.
    std::thread::sleep(Duration::from_secs(1));
    assert_eq!(frames(&bag::Bag::open(&file).unwrap()), n);
    assert!(lc.set("cleanup"));
    assert!(closed_file(), "cleanup closes the bag");
    let closed = bag::Bag::open(&file).unwrap();
    assert!(closed.damage.is_none(), "{:?}", closed.damage);
    assert_eq!(
        frames(&closed),
        n,
        "every frame recorded before the deactivate"
    );
    assert!(lc.set("shutdown"));
    let st = exit_within(&mut rec.0, 20).expect("the recorder exits after its shutdown");
    assert!(st.success(), "{st:?}");
    let _ = cap.0.kill();
}

/// `bag_player --managed`: nothing is played while unconfigured or inactive;
/// activate plays, deactivate pauses, a second activate resumes where it
/// paused (no message skipped), and the player exits 0 when the bag is done.
#[test]
fn bag_player_plays_only_while_active_and_resumes_after_a_pause() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    use msgs::sensor_msgs::Image;
    let dom = domain(3);
    let bag = root().join("bags/gnome/scan.mcap");
    let bag_p = format!("bag:={}", bag.display());
    let mut player = start(
        "bag_player",
        &[
            "--managed",
            "-p",
            &bag_p,
            "-p",
            "topics:=/scanner/left/image_raw",
            "-p",
            "wait_for_subscribers:=1",
            "-p",
            "start_delay_s:=0.5",
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mut lc = LcClient::new(dom, "/scanner/bag_player");
    let t = lc
        .node
        .create_topic(
            &topic_name("/scanner/left/image_raw").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::LEFT_IMAGE),
        )
        .unwrap();
    let sub = lc.node.create_subscription::<Image>(&t, None).unwrap();
    let mut got = 0usize;
    let mut count = |secs: f64| {
        std::thread::sleep(Duration::from_secs_f64(secs));
        while let Ok(Some(_)) = sub.take() {
            got += 1;
        }
        got
    };
    assert_eq!(lc.state(), "unconfigured");
    assert_eq!(count(1.5), 0, "played while unconfigured");
    assert!(lc.set("configure"));
    assert_eq!(count(1.5), 0, "played while inactive");
    assert!(lc.set("activate"));
    let mut n = 0;
    for _ in 0..100 {
        n = count(0.1);
        if n >= 20 {
            break;
        }
    }
    assert!(n >= 20, "not playing once active: {n}");
    assert!(lc.set("deactivate"));
    let paused = count(0.5);
    assert!(paused < 160, "the bag was done before the pause");
    assert_eq!(count(1.5), paused, "played while deactivated");
    assert!(lc.set("activate"));
    // Taken as they come (the reader keeps only the last few).
    let mut st = None;
    for _ in 0..1200 {
        count(0.05);
        st = player.0.try_wait().unwrap();
        if st.is_some() {
            break;
        }
    }
    let st = st.expect("the player exits when the bag is done");
    assert!(st.success(), "{st:?}");
    // Every frame of the bag (160 pairs), none skipped over the pause.
    assert_eq!(count(0.5), 160);
}

/// Configured (the reference loaded) and active, `inspector` gives a verdict
/// for a simulated part scanned through `line_matcher` and `mesh_publisher`;
/// then deactivate, cleanup, shutdown.
#[test]
fn inspector_gives_a_verdict_once_active_and_goes_down_cleanly() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    use msgs::linematch_msgs::InspectionVerdict;
    let out = tempfile::tempdir().unwrap();
    let dom = domain(4);
    let part = root().join("config/parts/stepped_block.stl");
    let reference_p = format!("reference:={}", part.display());
    let out_p = format!("output_dir:={}", out.path().join("inspection").display());
    let mut insp = start(
        "inspector",
        &[
            "--managed",
            "-p",
            &reference_p,
            "-p",
            "reference_scale:=0.001",
            "-p",
            &out_p,
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mut lc = LcClient::new(dom, "/scanner/inspector");
    let t = lc
        .node
        .create_topic(
            &topic_name("/scanner/inspection/verdict").unwrap(),
            <InspectionVerdict as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::VERDICT),
        )
        .unwrap();
    let verdicts = lc
        .node
        .create_subscription::<InspectionVerdict>(&t, None)
        .unwrap();
    lc.bring_up();
    let mesh_out = format!("output_dir:={}", out.path().display());
    let mut mesh = start(
        "mesh_publisher",
        &[
            "-p",
            "input:=rough",
            "-p",
            "scans:=1",
            "-p",
            &mesh_out,
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mut matcher = start(
        "line_matcher",
        &[
            "-p",
            "scans:=1",
            "-p",
            "method:=spacetime",
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mesh_file = format!("mesh:={}", part.display());
    let mut cap = start(
        "stereo_capture",
        &[
            "-p",
            "scale:=0.25",
            "-p",
            "supersample:=1",
            "-p",
            &mesh_file,
            "-p",
            "mesh_scale:=0.001",
            "-p",
            "pose:=0,0,0.7,25,150,0",
            "-p",
            "rate_hz:=60",
            "-p",
            "scans:=1",
            "-p",
            "wait_for_subscribers:=3",
            "-p",
            "start_delay_s:=1.0",
            "-p",
            "linger_s:=0.5",
        ],
        dom,
    );
    let mut got = Vec::new();
    assert!(
        wait_for(240, || {
            while let Ok(Some((v, _))) = verdicts.take() {
                got.push(v);
            }
            !got.is_empty()
        }),
        "no verdict from the active inspector"
    );
    for c in [&mut cap, &mut matcher, &mut mesh] {
        assert!(exit_within(&mut c.0, 60).is_some_and(|s| s.success()));
    }
    lc.bring_down(&mut insp.0);
}
