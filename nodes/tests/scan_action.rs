//! The `~/scan` action of `stereo_capture` over DDS: goals sent with `linematch
//! request scan` (feedback, result, an object switch, a rejection), a goal
//! canceled mid-scan by a plain ros2-client action client, and `linematch request
//! capture`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::log_of;

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use msgs::linematch_msgs::{Scan, ScanFeedback, ScanGoal, ScanResult};
use msgs::RosAction;
use ros2_client::action::{ActionClientQosPolicies, GoalStatusEnum};
use ros2_client::{
    Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile, ServiceMapping,
};

fn bin(name: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(name)
}

/// A small trigger-mode capture: `frames` line positions at `rate` Hz.
fn capture(dom: u16, frames: u32, rate: u32, scans: u32) -> Child {
    Command::new(bin("stereo_capture"))
        .args([
            "-p",
            "scale:=0.1",
            "-p",
            "supersample:=1",
            "-p",
            "start:=trigger",
            "-p",
            "start_delay_s:=0.2",
            "-p",
            "linger_s:=0.3",
        ])
        .args([
            "-p",
            &format!("line_positions:={frames}"),
            "-p",
            &format!("rate_hz:={rate}"),
            "-p",
            &format!("scans:={scans}"),
        ])
        .env("ROS_DOMAIN_ID", dom.to_string())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn request(dom: u16, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .arg("request")
        .args(args)
        .args(["--timeout-s", "30"])
        .env("ROS_DOMAIN_ID", dom.to_string())
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

#[test]
fn goals_run_scans_with_feedback_and_results_and_bad_goals_are_rejected() {
    let dom = (150 + std::process::id() % 25) as u16;
    // 40 frame pairs at 40 Hz: a 1 s scan, long enough for several feedbacks
    // (sent every 50 ms, printed every 0.5 s).
    let child = capture(dom, 40, 40, 2);
    let o = request(dom, &["scan"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("accepted: goal"), "{out}");
    assert!(
        out.contains("feedback: 40 of 40 frame pairs"),
        "the last feedback is printed: {out}"
    );
    assert!(
        out.lines().filter(|l| l.starts_with("feedback:")).count() >= 2,
        "{out}"
    );
    assert!(
        out.contains("succeeded: scan_id scan_")
            && out.contains("Z_0000 frame_count 40 dropped_frames 0"),
        "{out}"
    );

    let o = request(dom, &["scan", "--object", "teapot"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("rejected"), "{}", text(&o));

    // Another object: the capture renders it before the scan.
    let o = request(dom, &["scan", "--object", "sphere"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("succeeded: scan_id scan_") && out.contains("Z_0001 frame_count 40"),
        "{out}"
    );

    let (status, log) = log_of(child);
    assert!(status.success(), "{log}");
    assert!(
        log.contains("rejected: unknown object `teapot`"),
        "the node names why: {log}"
    );
    assert!(log.contains("scan 2 done"), "{log}");
}

#[test]
fn a_goal_canceled_mid_scan_ends_canceled_and_the_next_goal_scans_in_full() {
    let dom = (175 + std::process::id() % 25) as u16;
    // 60 frame pairs at 20 Hz: 3 s, so the cancel lands mid-scan.
    let child = capture(dom, 60, 20, 1);
    let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "scan_client").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let rel = QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::Wait(Duration::from_millis(100)));
    let qos = ActionClientQosPolicies {
        goal_service: rel.clone(),
        result_service: rel.clone(),
        cancel_service: rel.clone(),
        feedback_subscription: rel.clone(),
        status_subscription: rel
            .clone()
            .durability(ros2_client::qos::Durability::TransientLocal),
    };
    let name = Name::new("/scanner/stereo_capture", "scan").unwrap();
    let client = node
        .create_action_client::<ScanGoal, ScanResult, ScanFeedback>(
            ServiceMapping::Enhanced,
            &name,
            &Scan::action_type_name(),
            qos,
        )
        .unwrap();
    // Discovery (no spinner here: a fixed wait, as in capture_service.rs).
    std::thread::sleep(Duration::from_secs(3));
    let wait = |what: &str, mut f: Box<dyn FnMut() -> bool + '_>| {
        let t0 = Instant::now();
        while !f() {
            assert!(t0.elapsed() < Duration::from_secs(30), "no {what} in 30 s");
            std::thread::sleep(Duration::from_millis(10));
        }
    };

    let (rid, gid) = client.send_goal(ScanGoal::default()).unwrap();
    let mut accepted = None;
    wait(
        "goal response",
        Box::new(|| {
            accepted = client
                .receive_goal_response(rid)
                .unwrap()
                .map(|r| r.accepted);
            accepted.is_some()
        }),
    );
    assert_eq!(accepted, Some(true));
    let rr = client.request_result(gid).unwrap();
    let mut seen = 0;
    wait(
        "feedback of 5 frame pairs",
        Box::new(|| {
            while let Some(fb) = client.receive_feedback(gid).unwrap() {
                assert_eq!(fb.frames_expected, 60);
                seen = seen.max(fb.frames_captured);
            }
            seen >= 5
        }),
    );
    let cid = client.cancel_goal(gid).unwrap();
    let mut cancel = None;
    wait(
        "cancel response",
        Box::new(|| {
            cancel = client.receive_cancel_response(cid).unwrap();
            cancel.is_some()
        }),
    );
    let cancel = cancel.unwrap();
    assert_eq!(cancel.goals_canceling.len(), 1);
    assert_eq!(cancel.goals_canceling[0].goal_id, gid);
    let mut result = None;
    wait(
        "result",
        Box::new(|| {
            result = client.receive_result(rr).unwrap();
            result.is_some()
        }),
    );
    let (status, result) = result.unwrap();
    assert_eq!(status, GoalStatusEnum::Canceled);
    assert!(
        result.scan_id.starts_with("scan_") && result.scan_id.ends_with("Z_0000"),
        "{}",
        result.scan_id
    );
    assert!(
        result.frame_count >= 5 && result.frame_count < 60,
        "{result:?}"
    );
    assert!(result.message.contains("canceled"), "{result:?}");

    // The canceled scan does not count: with scans 1 a second goal runs in full
    // and the capture then exits.
    let o = request(dom, &["scan"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(
        out.contains("succeeded: scan_id scan_")
            && out.contains("Z_0001 frame_count 60 dropped_frames 0"),
        "{out}"
    );
    let (st, log) = log_of(child);
    assert!(st.success(), "{log}");
    assert!(log.contains("Z_0000 aborted after"), "{log}");
    assert!(log.contains("scan 1 done"), "{log}");
}

#[test]
fn request_capture_starts_a_scan_and_reports_a_refusal() {
    let dom = (200 + std::process::id() % 25) as u16;
    let child = capture(dom, 8, 100, 1);
    let o = request(dom, &["capture"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("accepted: scan_")
            && text(&o).contains("Z_0000 starts (8 frame pairs)"),
        "{}",
        text(&o)
    );
    let (st, log) = log_of(child);
    assert!(st.success(), "{log}");
    // Nothing listens any more: the request says so instead of hanging.
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["request", "capture", "--timeout-s", "2"])
        .env("ROS_DOMAIN_ID", dom.to_string())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o).contains("no /scanner/stereo_capture/capture service found in 2 s"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_goal_result_says_how_line_matcher_ended_the_scan() {
    // Capture and matcher over DDS: the goal ends when the matcher's end of its
    // scan comes on scan_ends, and the result carries it.
    let dom = (125 + std::process::id() % 25) as u16;
    let child = capture(dom, 40, 40, 1);
    let matcher = Command::new(bin("line_matcher"))
        .args(["-p", "scans:=1", "-p", "linger_s:=0.3"])
        .env("ROS_DOMAIN_ID", dom.to_string())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // The capture's goal waits for the matcher only once it is discovered:
    // give discovery the time the other tests give it.
    std::thread::sleep(Duration::from_secs(3));
    let o = request(dom, &["scan"]);
    let out = text(&o);
    assert!(o.status.success(), "{out}");
    assert!(out.contains("; line_matcher: ended: "), "{out}");
    let (st, mlog) = log_of(matcher);
    assert!(st.success(), "{mlog}");
    // The matcher's own count of lost pairs is the result's dropped_frames.
    let lost: u32 = mlog
        .lines()
        .find_map(|l| {
            let (_, rest) = l.split_once(" frame pairs, ")?;
            rest.split_once(" lost")?.0.parse().ok()
        })
        .unwrap_or_else(|| panic!("no scan line in the matcher's log: {mlog}"));
    assert!(
        out.contains(&format!("dropped_frames {lost}: 40 frame pairs published")),
        "{out}"
    );
    assert!(out.contains(&format!("{lost} of 40 pairs lost")), "{out}");
    let (st, log) = log_of(child);
    assert!(st.success(), "{log}");
}
