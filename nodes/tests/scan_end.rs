//! A scan always ends (issue: "a lost COMPLETE leaves the matcher waiting
//! forever"): the step functions of capture → matcher → refiner → mesh publisher
//! without DDS, with a test hook that drops a named message (the COMPLETE, the
//! last pairs, everything after some pair as a killed capture would), and the
//! recorder's account of what it received.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use linematch_nodes::node::bag_recorder::{recorded_topics, Recorder, RecorderParams};
use linematch_nodes::node::chain::Chain;
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams, ScanEnd};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::scan_ledger::Product;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;

const PAIRS: u32 = 40;

fn capture(scans: u32) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.2,
        line_positions: PAIRS,
        scans,
        ..CaptureParams::default()
    })
    .unwrap()
}

/// A capture whose scan ids count in `dir` (a fresh folder starts again at scan_0000).
fn capture_in(scans: u32, dir: &std::path::Path) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.2,
        line_positions: PAIRS,
        scans,
        ground_truth: "none".into(),
        output_dir: dir.display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap()
}

fn chain(scans: u32) -> Chain {
    let mut matcher = LineMatcher::new(MatcherParams {
        scans,
        ..MatcherParams::default()
    })
    .unwrap();
    matcher.drops.quiet = true;
    Chain::new(
        matcher,
        GanRefiner::new(RefinerParams {
            scans,
            ..RefinerParams::default()
        })
        .unwrap(),
        MeshPublisher::new(MeshParamsNode {
            scans,
            ..MeshParamsNode::default()
        })
        .unwrap(),
    )
}

fn sec(s: f64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + (s * 1e9) as i64)
}

/// What a test drops of a scan's messages.
#[derive(Clone, Copy)]
enum Drop {
    Nothing,
    /// The capture's COMPLETE.
    Complete,
    /// Every message from frame pair `k` on, COMPLETE included (a capture killed
    /// mid-scan).
    From(u32),
}

/// Runs one scan from `t0_s` at 100 pairs/s through the chain, with `drop`.
/// Returns everything the chain published.
fn scan(cap: &mut Capture, chain: &mut Chain, t0_s: f64, drop: Drop) -> Vec<Out> {
    let mut published =
        chain.feed_and_flush(cap.static_messages(sec(t0_s)), std::time::Instant::now());
    published.extend(chain.feed_and_flush(
        cap.start_scan(sec(t0_s)).unwrap(),
        std::time::Instant::now(),
    ));
    let mut k = 0u32;
    while cap.scanning() {
        let now = sec(t0_s + 0.01 * f64::from(k + 1));
        let outs = cap.step(now).unwrap();
        let is_complete = outs.iter().any(|o| o.topic == topics::SCAN_EVENTS);
        let keep = match drop {
            Drop::Nothing => true,
            Drop::Complete => !is_complete,
            Drop::From(n) => k < n,
        };
        if keep {
            published.extend(chain.feed_and_flush(outs, std::time::Instant::now()));
        }
        let ticked = chain_tick(chain, now);
        published.extend(chain.feed_and_flush(ticked, std::time::Instant::now()));
        k += 1;
    }
    published
}

fn chain_tick(chain: &mut Chain, now: Time) -> Vec<Out> {
    chain.matcher.tick(now)
}

fn events(out: &[Out]) -> Vec<ScanEvent> {
    out.iter()
        .filter_map(|o| match &o.msg {
            Msg::ScanEvent(e) if o.topic == topics::SCAN_EVENTS => Some(e.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn regression_a_lost_complete_still_ends_the_scan_from_the_announced_count() {
    let mut cap = capture(1);
    let mut ch = chain(1);
    let out = scan(&mut cap, &mut ch, 1.0, Drop::Complete);
    // The last announced pair ended the scan: no COMPLETE needed, no wait.
    let r = &ch.matcher.reports[0];
    assert_eq!(r.ended, ScanEnd::AllPairs);
    assert_eq!((r.frames_received, r.frames_lost), (PAIRS, 0));
    assert!(LineMatcher::flow_of(&out).is_some());
    assert_eq!(ch.mesh.reports.len(), 1, "the mesh came out");
    for (node, done) in [
        ("line_matcher", ch.matcher.finished()),
        ("gan_refiner", ch.refiner.finished()),
        ("mesh_publisher", ch.mesh.finished()),
    ] {
        assert!(done, "{node} with scans: 1 has not finished");
    }
    // A COMPLETE that comes late for a scan that ended is not an error.
    let late = ScanEvent {
        scan_id: r.scan_id.clone(),
        event: ScanEvent::COMPLETE,
        ..ScanEvent::default()
    };
    assert!(ch.matcher.on_scan_event(late).is_empty());
    assert_eq!(ch.matcher.drops.total(), 0);
}

#[test]
fn a_capture_killed_mid_scan_ends_the_scan_after_idle_timeout_with_its_loss() {
    let mut cap = capture(1);
    let mut ch = chain(1);
    let idle = ch.matcher.params.idle_timeout_s;
    // 30 of 40 pairs, then nothing (75 % >= min_coverage 50 %): published incomplete.
    let out = scan(&mut cap, &mut ch, 1.0, Drop::From(30));
    assert!(ch.matcher.reports.is_empty(), "ended before the timeout");
    assert!(LineMatcher::flow_of(&out).is_none());
    // The first tick after the last pair (pair 29, ticked at t0 + 0.30 s) starts
    // the idle clock (time is passed in).
    let t_idle = 1.0 + 0.01 * 30.0;
    assert!(ch.matcher.tick(sec(t_idle + idle - 0.05)).is_empty());
    let ended = ch.matcher.tick(sec(t_idle + idle + 0.01));
    let evs = events(&ended);
    assert_eq!(evs.len(), 1, "the matcher announces the end it decided");
    assert_eq!(evs[0].event, ScanEvent::COMPLETE);
    assert_eq!(evs[0].frame_count, 30);
    assert!(
        evs[0].message.contains("10 of 40 pairs lost"),
        "{}",
        evs[0].message
    );
    let r = ch.matcher.reports[0].clone();
    assert_eq!(r.ended, ScanEnd::IdleTimeout);
    assert!(!r.aborted);
    assert_eq!((r.frames_received, r.frames_lost), (30, 10));
    // The flow goes on through the chain: a mesh, and every node's scan count.
    let downstream = ch.feed_and_flush(ended, std::time::Instant::now());
    assert!(downstream.iter().any(|o| o.topic == topics::POINTS));
    assert!(ch.matcher.finished() && ch.refiner.finished() && ch.mesh.finished());
}

#[test]
fn a_scan_below_min_coverage_is_aborted_and_still_ends_downstream() {
    let mut cap = capture(1);
    let mut ch = chain(1);
    let idle = ch.matcher.params.idle_timeout_s;
    // 8 of 40 pairs (20 % < 50 %).
    scan(&mut cap, &mut ch, 1.0, Drop::From(8));
    let t_last = 1.0 + 0.01 * f64::from(PAIRS + 1);
    assert!(ch.matcher.tick(sec(t_last)).is_empty());
    let ended = ch.matcher.tick(sec(t_last + idle));
    let evs = events(&ended);
    assert_eq!(evs.len(), 1);
    assert_eq!(evs[0].event, ScanEvent::ABORT);
    assert!(
        evs[0].message.contains("below min_coverage"),
        "{}",
        evs[0].message
    );
    // Stamped with the scan's START stamp, as every per-scan product.
    let flow = LineMatcher::flow_of(&ended).expect("an empty flow under the scan's stamp");
    assert!(flow.data.iter().all(|f| f[0].is_nan() && f[1].is_nan()));
    let r = &ch.matcher.reports[0];
    assert!(r.aborted && r.ended == ScanEnd::IdleTimeout);
    let downstream = ch.feed_and_flush(ended, std::time::Instant::now());
    assert!(
        !downstream.iter().any(|o| o.topic == topics::POINTS),
        "no mesh from an aborted scan"
    );
    assert_eq!(ch.mesh.aborted, 1);
    assert!(ch.matcher.finished() && ch.refiner.finished() && ch.mesh.finished());
}

#[test]
fn a_restarted_capture_reusing_a_scan_id_gets_its_scan_matched() {
    // The killed capture's scan_0000 (8 of 40 pairs) is aborted by the idle
    // timeout; a new capture process starts again at scan_0000 (a capture's ids
    // repeat only when its output folder is wiped: here each has a fresh one;
    // without one the run is in the id). Its frames are not
    // dropped as late, and the matcher's own ABORT of the old scan_0000, heard
    // back over DDS after the new START, does not discard the new scan.
    let (d1, d2) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let mut ch = chain(2);
    let mut first = capture_in(1, d1.path());
    scan(&mut first, &mut ch, 1.0, Drop::From(8));
    ch.matcher.tick(sec(2.0));
    let ended = ch.matcher.tick(sec(10.0));
    assert_eq!(events(&ended)[0].event, ScanEvent::ABORT);
    let mut second = capture_in(1, d2.path());
    let mut late_end = Some(ended);
    ch.feed_and_flush(second.static_messages(sec(20.0)), std::time::Instant::now());
    ch.feed_and_flush(
        second.start_scan(sec(20.0)).unwrap(),
        std::time::Instant::now(),
    );
    let mut k = 0;
    while second.scanning() {
        let outs = second.step(sec(20.0 + 0.01 * f64::from(k + 1))).unwrap();
        ch.feed_and_flush(outs, std::time::Instant::now());
        if k == 5 {
            ch.feed_and_flush(late_end.take().unwrap(), std::time::Instant::now());
        }
        k += 1;
    }
    assert_eq!(ch.matcher.reports.len(), 2);
    let r = &ch.matcher.reports[1];
    assert_eq!(r.scan_id, "scan_0000");
    assert_eq!((r.frames_received, r.frames_lost), (PAIRS, 0));
    assert_eq!(ch.matcher.drops.count("late frame"), 0);
    assert_eq!((ch.mesh.reports.len(), ch.mesh.aborted), (1, 1));
    assert!(ch.matcher.finished() && ch.refiner.finished() && ch.mesh.finished());
}

#[test]
fn a_start_before_complete_ends_the_open_scan_instead_of_discarding_it() {
    let mut cap = capture(2);
    let mut ch = chain(2);
    scan(&mut cap, &mut ch, 1.0, Drop::From(35));
    // The next scan starts before the idle timeout: the open one ends now, with
    // its 5 missing pairs lost, and counts.
    scan(&mut cap, &mut ch, 1.5, Drop::Nothing);
    let ends: Vec<ScanEnd> = ch.matcher.reports.iter().map(|r| r.ended).collect();
    assert_eq!(ends, vec![ScanEnd::Restarted, ScanEnd::AllPairs]);
    assert_eq!(ch.matcher.reports[0].frames_lost, 5);
    assert!(ch.matcher.finished() && ch.mesh.finished());
}

/// The recorder's account: a scan whose cloud never came is reported missing
/// after `product_wait_s`, and not before; the bag says so in its metadata.
#[test]
fn the_recorder_says_which_products_of_a_scan_it_missed() {
    let tmp = tempfile::tempdir().unwrap();
    let bag = tmp.path().join("s.mcap");
    let p = RecorderParams {
        output: bag.display().to_string(),
        scans: 1,
        product_wait_s: 2.0,
        ..RecorderParams::default()
    };
    let resolve = |t: &str| {
        if t.starts_with('/') {
            t.to_string()
        } else {
            format!("/scanner/{t}")
        }
    };
    let topics = recorded_topics(&p, resolve).unwrap();
    let mut rec = Recorder::new(p, topics.clone()).unwrap();
    let idx = |suffix: &str| {
        topics
            .iter()
            .position(|t| t.name == format!("/scanner/{suffix}"))
            .unwrap()
    };
    let mut cap = capture(1);
    let mut ch = chain(1);
    let out = scan(&mut cap, &mut ch, 1.0, Drop::Nothing);
    let capture_events: Vec<Out> = {
        let mut c2 = capture(1);
        let mut v = c2.start_scan(sec(1.0)).unwrap();
        while c2.scanning() {
            v.extend(c2.step(sec(2.0)).unwrap());
        }
        v
    };
    let t0 = 10_000_000_000u64;
    for o in capture_events
        .iter()
        .filter(|o| o.topic == topics::SCAN_EVENTS)
    {
        if let Msg::ScanEvent(e) = &o.msg {
            rec.on_message(
                idx(topics::SCAN_EVENTS),
                &msgs::to_cdr_payload(e).unwrap(),
                t0,
                t0,
            )
            .unwrap();
        }
    }
    assert_eq!(rec.scans_complete(), 1);
    // Every product but the cloud.
    for o in &out {
        let cdr = match &o.msg {
            Msg::Image(i) => msgs::to_cdr_payload(i).unwrap(),
            Msg::Mesh(m) => msgs::to_cdr_payload(m).unwrap(),
            Msg::Marker(m) => msgs::to_cdr_payload(m).unwrap(),
            _ => continue,
        };
        if [
            topics::FLOW_ROUGH,
            topics::FLOW_REFINED,
            topics::MESH,
            topics::MESH_MARKER,
        ]
        .contains(&o.topic)
        {
            rec.on_message(idx(o.topic), &cdr, t0, t0).unwrap();
        }
    }
    assert!(!rec.done(t0 + 1_000_000_000), "still waiting for the cloud");
    assert!(rec.done(t0 + 2_000_000_000), "the wait is bounded");
    let missing = rec.write_account().unwrap();
    assert_eq!(missing.len(), 1);
    assert_eq!(missing[0].products, vec![Product::Points]);
    assert!(missing[0].to_string().contains("points"));
    rec.finish().unwrap();
    // The account is in the bag (an MCAP Metadata record) for anyone to read.
    let bytes = std::fs::read(&bag).unwrap();
    let needle = b"linematch_scans";
    assert!(
        bytes.windows(needle.len()).any(|w| w == needle),
        "no linematch_scans metadata in the bag"
    );
}

/// Regression: an outside recorder of the container got 68–400 of the 640 raw
/// frames per camera, and part of camera_info and frame_info, and said nothing
/// of it (only products were accounted). Now a scan whose COMPLETE announced N
/// pairs and that has fewer than N of a recorded per-frame topic is reported
/// short of them, with both counts; a whole recording is `ok`.
#[test]
fn regression_the_recorder_said_nothing_of_the_frames_it_lost() {
    let tmp = tempfile::tempdir().unwrap();
    // Everything the capture publishes in one scan, in order (static messages,
    // START, PAIRS frame pairs with their camera_info and frame_info, COMPLETE).
    let mut c = capture(1);
    let mut outs = c.static_messages(sec(1.0));
    outs.extend(c.start_scan(sec(1.0)).unwrap());
    let mut k = 0;
    while c.scanning() {
        k += 1;
        outs.extend(c.step(sec(1.0 + 0.01 * f64::from(k))).unwrap());
    }
    let left_frames = outs
        .iter()
        .filter(|o| o.topic == topics::LEFT_IMAGE)
        .count();
    assert_eq!(left_frames, PAIRS as usize, "one left frame per pair");
    let record = |name: &str, drop_left: usize, drop_info: usize| {
        let p = RecorderParams {
            output: tmp.path().join(name).display().to_string(),
            scans: 1,
            product_wait_s: 0.0,
            ..RecorderParams::default()
        };
        let topics_ = recorded_topics(&p, |t: &str| {
            if t.starts_with('/') {
                t.to_string()
            } else {
                format!("/scanner/{t}")
            }
        })
        .unwrap();
        let mut rec = Recorder::new(p, topics_.clone()).unwrap();
        let (mut left, mut info) = (0, 0);
        for o in &outs {
            if o.topic == topics::LEFT_IMAGE {
                left += 1;
                if left <= drop_left {
                    continue; // lost on the way, as a lagging reader loses them
                }
            }
            if o.topic == topics::FRAME_INFO {
                info += 1;
                if info <= drop_info {
                    continue;
                }
            }
            let Some(i) = topics_
                .iter()
                .position(|t| t.name == format!("/scanner/{}", o.topic) || t.name == o.topic)
            else {
                continue;
            };
            rec.on_message(i, &o.msg.to_cdr().unwrap(), 5, 5).unwrap();
        }
        assert_eq!(rec.scans_complete(), 1);
        let text: Vec<String> = rec
            .write_account()
            .unwrap()
            .iter()
            .map(ToString::to_string)
            .collect();
        rec.finish().unwrap();
        text
    };
    // No products were fed, so those are missing too; the frames are the point.
    let whole = record("whole.mcap", 0, 0);
    assert_eq!(whole.len(), 1, "{whole:?}");
    assert!(!whole[0].contains(" of "), "no frame short: {whole:?}");
    let short = record("short.mcap", 7, 3);
    assert_eq!(short.len(), 1, "{short:?}");
    assert!(
        short[0].ends_with(&format!(
            "; left/image_raw {} of {PAIRS}; frame_info {} of {PAIRS}",
            PAIRS - 7,
            PAIRS - 3
        )),
        "{short:?}"
    );
}

/// The recorder's ledger counts a scan once however many ends it hears (the
/// capture's COMPLETE after the matcher's own), a reused id after a capture
/// restart as a new scan, and a capture's own ABORT (not stamped with the
/// scan's START stamp) not at all.
#[test]
fn the_ledger_counts_each_scan_once_and_a_reused_id_again() {
    use linematch_nodes::node::scan_ledger::ScanLedger;
    let mut l = ScanLedger::new(vec![Product::FlowRough]);
    l.on_start("scan_0000", 100);
    l.on_complete("scan_0000", 1);
    l.on_complete("scan_0000", 2);
    assert_eq!(l.scans_ended(), 1);
    // A canceled goal: the capture's ABORT, stamped when it stopped.
    l.on_start("scan_0001", 200);
    l.on_abort("scan_0001", 250, 3);
    assert_eq!(l.scans_ended(), 1);
    // The matcher's ABORT, under the START stamp: ended, no products expected.
    l.on_abort("scan_0001", 200, 4);
    assert_eq!((l.scans_ended(), l.scans_aborted()), (2, 1));
    // A restarted capture uses scan_0000 again: a new START stamp, a new scan.
    l.on_start("scan_0000", 300);
    l.on_complete("scan_0000", 5);
    assert_eq!(l.scans_ended(), 3);
    l.on_product(Product::FlowRough, Some(100));
    let missing: Vec<String> = l.missing().iter().map(ToString::to_string).collect();
    assert_eq!(missing, vec!["scan_0000: no flow/rough".to_string()]);
    l.on_product(Product::FlowRough, Some(300));
    assert!(l.missing().is_empty());
}

/// `line_matcher`'s ends on `scan_ends` in `out`.
fn scan_ends(out: &[Out]) -> Vec<ScanEvent> {
    out.iter()
        .filter_map(|o| match &o.msg {
            Msg::ScanEvent(e) if o.topic == topics::SCAN_ENDS => Some(e.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn the_matcher_announces_every_end_on_scan_ends_under_the_start_stamp_with_its_loss() {
    let idle = MatcherParams::default().idle_timeout_s;
    // (what is dropped, event, pairs in, how it ended): all pairs in; a capture
    // killed after 30 pairs (75 % >= min_coverage 50 %: published incomplete);
    // after 8 (20 %: aborted).
    for (drop, event, pairs_in, ended) in [
        (
            Drop::Nothing,
            ScanEvent::COMPLETE,
            PAIRS,
            "ended: all pairs in",
        ),
        (Drop::From(30), ScanEvent::COMPLETE, 30, "no frame pair for"),
        (Drop::From(8), ScanEvent::ABORT, 8, "below min_coverage"),
    ] {
        let mut cap = capture(1);
        let mut ch = chain(1);
        let t0 = 1.0;
        let mut out = scan(&mut cap, &mut ch, t0, drop);
        let t_last = t0 + 0.01 * f64::from(PAIRS + 1);
        out.extend(ch.matcher.tick(sec(t_last)));
        out.extend(ch.matcher.tick(sec(t_last + idle + 0.01)));
        let ends = scan_ends(&out);
        assert_eq!(ends.len(), 1, "one end per scan: {ends:?}");
        let e = &ends[0];
        assert_eq!(e.event, event, "{}", e.message);
        assert_eq!(e.header.stamp, sec(t0), "under the START stamp");
        assert_eq!((e.frame_count, e.line_positions), (pairs_in, PAIRS));
        let lost = PAIRS - pairs_in;
        assert_eq!(ch.matcher.reports[0].frames_lost, lost);
        assert!(e.message.contains(ended), "{}", e.message);
        assert!(
            e.message.contains(&format!("{lost} of {PAIRS} pairs lost")),
            "{}",
            e.message
        );
    }
}

mod goal_end {
    use super::*;
    use linematch_nodes::node::matcher_end::{
        CapturedScan, EndWait, MatcherEnds, Waited, KEEP_ENDS,
    };
    use ros2_client::action::GoalStatusEnum;

    fn captured(id: &str, start: Time) -> CapturedScan {
        CapturedScan {
            scan_id: id.into(),
            start,
            frames_sent: PAIRS,
            frames_expected: PAIRS,
            unpublished: 0,
        }
    }

    /// The matcher's end of one scan that lost everything from pair `from` on
    /// (`PAIRS`: none), as the chain publishes it, and the START stamp.
    fn matcher_end(from: u32) -> (ScanEvent, Time) {
        let mut cap = capture(1);
        let mut ch = chain(1);
        let drop = if from >= PAIRS {
            Drop::Nothing
        } else {
            Drop::From(from)
        };
        let mut out = scan(&mut cap, &mut ch, 1.0, drop);
        out.extend(ch.matcher.tick(sec(2.0)));
        out.extend(ch.matcher.tick(sec(10.0)));
        (scan_ends(&out).remove(0), sec(1.0))
    }

    #[test]
    fn a_goal_ends_with_the_matchers_end_heard_before_or_during_the_wait() {
        let (end, start) = matcher_end(PAIRS);
        let mut ends = MatcherEnds::default();
        // Heard before the capture's COMPLETE (every pair in ends the scan first).
        ends.on_end(end.clone());
        let wait = EndWait::new(captured(&end.scan_id, start), sec(3.0), 10.0);
        let Waited::Done(status, r) = wait.step(&mut ends, true, sec(3.0)) else {
            panic!("the end was heard");
        };
        assert_eq!(status, GoalStatusEnum::Succeeded);
        assert_eq!((r.frame_count, r.dropped_frames), (PAIRS, 0));
        assert!(
            r.message
                .contains("40 frame pairs published; line_matcher: ended: all pairs in"),
            "{}",
            r.message
        );
        // Taken: a second goal of the same id and stamp would wait.
        assert_eq!(wait.step(&mut ends, true, sec(3.5)), Waited::Waiting);
    }

    #[test]
    fn a_goal_whose_scan_the_matcher_aborted_is_aborted_with_the_loss() {
        let (end, start) = matcher_end(8);
        assert_eq!(end.event, ScanEvent::ABORT);
        let mut ends = MatcherEnds::default();
        let wait = EndWait::new(captured(&end.scan_id, start), sec(3.0), 10.0);
        assert_eq!(wait.step(&mut ends, true, sec(4.0)), Waited::Waiting);
        ends.on_end(end);
        let Waited::Done(status, r) = wait.step(&mut ends, true, sec(5.0)) else {
            panic!("the end was heard");
        };
        assert_eq!(status, GoalStatusEnum::Aborted);
        assert_eq!(
            r.dropped_frames,
            PAIRS - 8,
            "the pairs the matcher did not get"
        );
        assert!(r.message.contains("below min_coverage"), "{}", r.message);
    }

    #[test]
    fn a_goal_gives_up_after_matcher_wait_s_and_says_so_and_another_scans_end_is_not_its() {
        let (end, start) = matcher_end(PAIRS);
        let mut ends = MatcherEnds::default();
        // The same id under another START stamp: a restarted capture's scan.
        let mut other = end.clone();
        other.header.stamp = sec(0.5);
        ends.on_end(other);
        let wait = EndWait::new(captured(&end.scan_id, start), sec(3.0), 10.0);
        assert_eq!(wait.step(&mut ends, true, sec(12.99)), Waited::Waiting);
        let Waited::Done(status, r) = wait.step(&mut ends, true, sec(13.0)) else {
            panic!("10 s have passed");
        };
        assert_eq!(
            status,
            GoalStatusEnum::Succeeded,
            "the capture's part is done"
        );
        assert_eq!(r.dropped_frames, 0);
        assert!(
            r.message
                .contains("gave up after 10.0 s waiting for line_matcher's end"),
            "{}",
            r.message
        );
        // Cut short (a cancel): says after how long.
        let cut = wait.cut_short(sec(4.5), "canceled through ~/scan");
        assert!(
            cut.message
                .contains("canceled through ~/scan after 1.5 s waiting"),
            "{}",
            cut.message
        );
    }

    #[test]
    fn without_a_matcher_a_goal_ends_at_once_and_the_kept_ends_are_bounded() {
        let (end, start) = matcher_end(PAIRS);
        let mut ends = MatcherEnds::default();
        let wait = EndWait::new(captured(&end.scan_id, start), sec(3.0), 10.0);
        let Waited::Done(status, r) = wait.step(&mut ends, false, sec(3.0)) else {
            panic!("nobody to wait for");
        };
        assert_eq!(status, GoalStatusEnum::Succeeded);
        assert!(
            r.message.contains("no line_matcher publishes scan_ends"),
            "{}",
            r.message
        );
        // The oldest of KEEP_ENDS + 1 ends is forgotten, the others kept.
        for k in 0..=KEEP_ENDS {
            let mut e = end.clone();
            e.scan_id = format!("scan_{k:04}");
            ends.on_end(e);
        }
        assert!(ends.take("scan_0000", &start).is_none());
        assert!(ends.take("scan_0001", &start).is_some());
        assert!(ends.take(&format!("scan_{KEEP_ENDS:04}"), &start).is_some());
    }
}

/// The end `line_matcher` announces on `scan_ends` for a scan started at `t_s`.
fn matcher_end(id: &str, t_s: f64) -> ScanEvent {
    let mut ev = ScanEvent {
        scan_id: id.into(),
        event: ScanEvent::COMPLETE,
        frame_count: PAIRS,
        line_positions: PAIRS,
        ..ScanEvent::default()
    };
    ev.header.stamp = sec(t_s);
    ev
}

/// Regression: a replayed scan whose rough flow never reached `gan_refiner` left
/// it, and `mesh_publisher` behind it, waiting until killed (the launch of
/// `nodes/tests/bags.rs` hung 15 min on a loaded machine). Now each gives the
/// scan up `input_timeout_s` after `line_matcher`'s end, counts it toward
/// `scans` (so `scans: 1` ends) and says so; not a moment before.
#[test]
fn regression_a_lost_flow_is_given_up_input_timeout_s_after_the_matchers_end() {
    let timeout_s = 30.0;
    let mut refiner = GanRefiner::new(RefinerParams {
        scans: 1,
        input_timeout_s: timeout_s,
        ..RefinerParams::default()
    })
    .unwrap();
    let mut mesh = MeshPublisher::new(MeshParamsNode {
        scans: 1,
        input_timeout_s: timeout_s,
        ..MeshParamsNode::default()
    })
    .unwrap();
    let end = matcher_end("scan_0007", 5.0);
    let mut start = end.clone();
    start.event = ScanEvent::START;
    mesh.on_scan_event(start);
    let t0 = std::time::Instant::now();
    refiner.on_scan_end(&end, t0);
    mesh.on_scan_end(&end, t0);
    let just_before = t0 + std::time::Duration::from_secs_f64(timeout_s - 0.001);
    refiner.tick(just_before);
    mesh.tick(just_before);
    assert_eq!((refiner.given_up, mesh.given_up), (0, 0));
    assert!(!refiner.finished() && !mesh.finished());
    let after = t0 + std::time::Duration::from_secs_f64(timeout_s);
    refiner.tick(after);
    mesh.tick(after);
    assert_eq!((refiner.given_up, mesh.given_up), (1, 1));
    assert!(refiner.finished() && mesh.finished());
    assert_eq!(refiner.scans_done(), 0, "nothing was published");
    // Given up once: later ticks count nothing more.
    refiner.tick(after + std::time::Duration::from_secs(100));
    mesh.tick(after + std::time::Duration::from_secs(100));
    assert_eq!((refiner.given_up, mesh.given_up), (1, 1));
}

/// A scan whose flow came is never given up, whichever of the flow and the
/// matcher's end arrives first; and a scan whose START the mesh publisher
/// missed is opened from the end, so it still ends.
#[test]
fn a_scan_whose_flow_came_is_not_given_up_and_a_lost_start_still_ends() {
    let mut refiner = GanRefiner::new(RefinerParams {
        input_timeout_s: 1.0,
        ..RefinerParams::default()
    })
    .unwrap();
    let t0 = std::time::Instant::now();
    let later = t0 + std::time::Duration::from_secs(10);
    // Flow first (pass-through: published at once), end after it.
    let a = matcher_end("scan_0001", 1.0);
    let flow =
        msgs::convert::flow_to_image(&scan::io::FlowImage::new_invalid(8, 6), a.header.clone())
            .unwrap();
    assert_eq!(refiner.on_rough(flow).len(), 1);
    refiner.on_scan_end(&a, t0);
    // End first, flow within the timeout.
    let b = matcher_end("scan_0002", 2.0);
    refiner.on_scan_end(&b, t0);
    let flow =
        msgs::convert::flow_to_image(&scan::io::FlowImage::new_invalid(8, 6), b.header.clone())
            .unwrap();
    assert_eq!(refiner.on_rough(flow).len(), 1);
    refiner.tick(later);
    assert_eq!(refiner.given_up, 0);
    assert_eq!(refiner.scans_done(), 2);

    let mut mesh = MeshPublisher::new(MeshParamsNode {
        scans: 1,
        input_timeout_s: 1.0,
        ..MeshParamsNode::default()
    })
    .unwrap();
    mesh.on_scan_end(&matcher_end("scan_0003", 3.0), t0);
    mesh.tick(later);
    assert_eq!(mesh.given_up, 1);
    assert!(mesh.finished());
}
