//! The recorder's and the player's logic without DDS: a scan from the capture
//! step recorded, read back, replayed on a fake clock; topic lists, filters,
//! remapping and bad bags.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use linematch_nodes::node::bag_player::{Player, PlayerParams};
use linematch_nodes::node::bag_recorder::{
    recorded_topics, Recorder, RecorderParams, SUITE_TOPICS,
};
use linematch_nodes::node::dds::resolve;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::Out;
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;

fn resolver(t: &str) -> String {
    resolve("/scanner", &Default::default(), t)
}

fn payload(o: &Out) -> Vec<u8> {
    o.msg.to_cdr().unwrap()
}

/// Records one small simulated scan as the recorder node would (the capture
/// step's messages in order, 10 ms apart); returns the bag's path and message count.
fn record_scan(dir: &std::path::Path, params: RecorderParams) -> (std::path::PathBuf, usize) {
    let path = dir.join("scan.mcap");
    let topics = recorded_topics(&params, resolver).unwrap();
    let mut rec = Recorder::new(
        RecorderParams {
            output: path.display().to_string(),
            ..params
        },
        topics.clone(),
    )
    .unwrap();
    let mut cap = Capture::new(CaptureParams {
        scale: 0.1,
        line_positions: 12,
        supersample: 1,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut outs = cap.static_messages(Time { sec: 1, nanosec: 0 });
    outs.extend(cap.start_scan(Time { sec: 2, nanosec: 0 }).unwrap());
    for k in 0..=12 {
        outs.extend(
            cap.step(Time {
                sec: 3 + k,
                nanosec: 0,
            })
            .unwrap(),
        );
    }
    let mut n = 0;
    // Recorded messages 10 ms apart (the preview topics, not recorded, take no slot).
    for o in &outs {
        let full = resolver(o.topic);
        if let Some(t) = rec.topics().iter().position(|t| t.name == full) {
            rec.on_message(t, &payload(o), 1_000_000_000 + n as u64 * 10_000_000, 7)
                .unwrap();
            n += 1;
        }
    }
    assert_eq!(rec.scans_complete(), 1);
    rec.finish().unwrap();
    (path, n)
}

#[test]
fn the_default_topics_are_everything_the_suite_publishes() {
    let t = recorded_topics(&RecorderParams::default(), resolver).unwrap();
    assert_eq!(t.len(), SUITE_TOPICS.len());
    assert!(t.iter().any(|t| t.name == "/scanner/left/image_raw"
        && t.type_name == "sensor_msgs/msg/Image"
        && t.qos == bag::QosDesc::reliable(64)));
    assert!(t
        .iter()
        .any(|t| t.name == "/tf_static" && t.qos == bag::QosDesc::latched(1)));
    let custom = RecorderParams {
        topics: "left/image_raw, /scanner/frame_info, /other/thing=std_msgs/msg/Header".into(),
        ..RecorderParams::default()
    };
    let t = recorded_topics(&custom, resolver).unwrap();
    assert_eq!(
        t.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        [
            "/scanner/left/image_raw",
            "/scanner/frame_info",
            "/other/thing"
        ]
    );
    let e = recorded_topics(
        &RecorderParams {
            topics: "/other/thing".into(),
            ..RecorderParams::default()
        },
        resolver,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("/other/thing") && e.contains("pkg/msg/Type"),
        "{e}"
    );
    let e = recorded_topics(
        &RecorderParams {
            topics: "/x=my_msgs/msg/Nope".into(),
            ..RecorderParams::default()
        },
        resolver,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("my_msgs/msg/Nope"), "{e}");
}

#[test]
fn a_recorded_scan_reads_back_and_replays_in_order_with_its_timing() {
    let dir = tempfile::tempdir().unwrap();
    let (path, n) = record_scan(dir.path(), RecorderParams::default());
    let b = bag::Bag::open(&path).unwrap();
    assert!(b.damage.is_none());
    assert_eq!(b.messages.len(), n);
    // 4 static + START + 2 textures + 12 × (2 images, their 2 camera_info,
    // frame_info) + COMPLETE (the preview topics are not recorded by default).
    assert_eq!(n, 4 + 1 + 2 + 12 * 5 + 1);
    assert_eq!(b.topic("/scanner/left/image_raw").unwrap().count, 12);
    let ev: ScanEvent = b
        .decode(
            b.messages
                .iter()
                .find(|m| b.topic_of(m).name == "/scanner/scan_events")
                .unwrap(),
        )
        .unwrap();
    assert_eq!(ev.event, ScanEvent::START);

    // Twice as fast: messages 10 ms apart in the bag are due 5 ms apart.
    let params = PlayerParams {
        bag: path.display().to_string(),
        rate: 2.0,
        remap: "/scanner/frame_info:=/elsewhere/frame_info".into(),
        ..PlayerParams::default()
    };
    let mut p = Player::new(params).unwrap();
    assert_eq!(p.len(), n);
    assert!(p.topics().iter().any(|t| t.name == "/elsewhere/frame_info"));
    let mut got = Vec::new();
    let mut now = 100.0;
    while !p.finished() {
        match p.next(now) {
            Some((t, data)) => got.push((now, t, data.to_vec())),
            None => now += 0.001,
        }
    }
    assert_eq!(got.len(), n);
    for (k, w) in got.windows(2).enumerate() {
        let dt = w[1].0 - w[0].0;
        assert!(
            (dt - 0.005).abs() < 0.0011,
            "message {k}: due {dt} s after the previous (1 ms clock steps)"
        );
    }
    // Payloads come out byte for byte as recorded.
    for (g, m) in got.iter().zip(&b.messages) {
        assert_eq!(g.2, m.data);
    }

    // Filter: only the frames; a topic the bag lacks is an error naming the bag's topics.
    let only = PlayerParams {
        bag: path.display().to_string(),
        topics: "/scanner/left/image_raw".into(),
        rate: 0.0,
        ..PlayerParams::default()
    };
    let mut p = Player::new(only).unwrap();
    assert_eq!(p.len(), 12);
    assert!(p.next(0.0).is_some(), "rate 0: every message due at once");
    let e = Player::new(PlayerParams {
        bag: path.display().to_string(),
        topics: "/nope".into(),
        ..PlayerParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.contains("/nope") && e.contains("/scanner/left/image_raw"),
        "{e}"
    );
}

#[test]
fn a_looping_player_starts_over() {
    let dir = tempfile::tempdir().unwrap();
    let (path, n) = record_scan(dir.path(), RecorderParams::default());
    let mut p = Player::new(PlayerParams {
        bag: path.display().to_string(),
        rate: 0.0,
        looping: true,
        ..PlayerParams::default()
    })
    .unwrap();
    for _ in 0..(2 * n + 3) {
        assert!(p.next(0.0).is_some());
    }
    assert!(!p.finished());
}

#[test]
fn bad_bags_are_parameter_errors_naming_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.mcap");
    std::fs::write(&junk, b"nope").unwrap();
    for bagfile in [
        junk.display().to_string(),
        dir.path().join("missing.mcap").display().to_string(),
        String::new(),
    ] {
        let e = Player::new(PlayerParams {
            bag: bagfile.clone(),
            ..PlayerParams::default()
        })
        .err()
        .unwrap()
        .to_string();
        assert!(e.contains("bag"), "{e}");
        if !bagfile.is_empty() {
            assert!(e.contains(&bagfile), "{e}");
        }
    }
    // A capture from a bag that holds no scan.
    let empty = dir.path().join("empty.mcap");
    let mut w = bag::BagWriter::create(&empty, bag::WriteOptions::default()).unwrap();
    let t = w
        .add_topic(
            "/diagnostics",
            "diagnostic_msgs/msg/DiagnosticArray",
            &bag::QosDesc::reliable(4),
        )
        .unwrap();
    w.write(
        t,
        1,
        1,
        &msgs::to_cdr_payload(&msgs::diagnostic_msgs::DiagnosticArray::default()).unwrap(),
    )
    .unwrap();
    w.finish().unwrap();
    let e = Capture::new(CaptureParams {
        source: "bag".into(),
        bag_file: empty.display().to_string(),
        ..CaptureParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("empty.mcap") && e.contains("camera_info"), "{e}");
}

/// stereo_capture on a recorded bag emits the same frames and textures (new stamps).
#[test]
fn capture_from_a_bag_replays_the_recorded_scan() {
    let dir = tempfile::tempdir().unwrap();
    let (path, _) = record_scan(dir.path(), RecorderParams::default());
    // The bag holds no ground truth (the recorder's default topics leave it
    // out), so the live capture sends none either; each counts its scan ids in
    // an output folder of its own, so both scans are scan_0000 (without one the
    // ids would carry each capture's start time).
    let (out_live, out_bag) = (dir.path().join("live"), dir.path().join("from_bag"));
    let mut live = Capture::new(CaptureParams {
        scale: 0.1,
        line_positions: 12,
        supersample: 1,
        ground_truth: "none".into(),
        output_dir: out_live.display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap();
    let mut from_bag = Capture::new(CaptureParams {
        source: "bag".into(),
        bag_file: path.display().to_string(),
        output_dir: out_bag.display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap();
    assert_eq!(from_bag.num_frames(), 12);
    assert_eq!(live.rig().left.width_px, from_bag.rig().left.width_px);
    assert!((live.rig().left.fx_px - from_bag.rig().left.fx_px).abs() < 1e-9);
    let now = Time {
        sec: 50,
        nanosec: 0,
    };
    let (a, b) = (
        live.start_scan(now).unwrap(),
        from_bag.start_scan(now).unwrap(),
    );
    assert_eq!(a.len(), b.len());
    for k in 0..13 {
        let t = Time {
            sec: 60 + k,
            nanosec: 0,
        };
        let (x, y) = (live.step(t).unwrap(), from_bag.step(t).unwrap());
        assert_eq!(x.len(), y.len());
        for (o, p) in x.iter().zip(&y) {
            assert_eq!(o.topic, p.topic);
            assert_eq!(payload(o), payload(p), "frame {k} on {}", o.topic);
        }
    }
    assert!(from_bag.finished());
}

/// The player's clock (what bag_player publishes on /clock with `clock_hz`):
/// the bag's time, advanced at the rate between messages, never ahead of the
/// next message, the bag's end at the end, the last message's time at rate 0,
/// back to the start when looping.
#[test]
fn the_player_clock_runs_on_the_bags_recorded_time() {
    let dir = tempfile::tempdir().unwrap();
    let (path, n) = record_scan(dir.path(), RecorderParams::default());
    let b = bag::Bag::open(&path).unwrap();
    let log: Vec<u64> = b.messages.iter().map(|m| m.log_time_ns).collect();
    let mut p = Player::new(PlayerParams {
        bag: path.display().to_string(),
        rate: 2.0,
        ..PlayerParams::default()
    })
    .unwrap();
    // Before the first message: the bag's start, whatever the wall time.
    assert_eq!(p.clock_ns(0.0), log[0]);
    assert_eq!(p.clock_ns(1e6), log[0]);
    let (_, t0, _) = p.next_stamped(100.0).unwrap();
    assert_eq!(t0, log[0]);
    assert_eq!(p.clock_ns(100.0), log[0]);
    // The recorded messages are 10 ms apart (record_scan); 2.5 ms of wall time at
    // rate 2 is 5 ms of bag time, and the clock stops at the next message's time.
    assert!(log[1] - log[0] >= 5_000_000, "{} ns apart", log[1] - log[0]);
    let mid = p.clock_ns(100.0025);
    assert!(
        mid.abs_diff(log[0] + 5_000_000) <= 1_000,
        "{mid} vs {}",
        log[0] + 5_000_000
    );
    assert_eq!(p.clock_ns(200.0), log[1], "never ahead of the next message");
    // The whole replay on a 1 ms fake clock: each message's own time comes with
    // it, and the clock never goes back.
    let mut now = 100.0;
    let mut last_clock = p.clock_ns(now);
    let mut k = 1;
    while !p.finished() {
        if let Some((_, t, _)) = p.next_stamped(now) {
            assert_eq!(t, log[k], "message {k}");
            k += 1;
        } else {
            now += 0.001;
        }
        let c = p.clock_ns(now);
        assert!(c >= last_clock, "the clock went back: {last_clock} -> {c}");
        last_clock = c;
    }
    assert_eq!(k, n);
    assert_eq!(p.clock_ns(now + 60.0), *log.iter().max().unwrap());

    // Rate 0 (as fast as possible): the last message's time.
    let mut fast = Player::new(PlayerParams {
        bag: path.display().to_string(),
        rate: 0.0,
        looping: true,
        ..PlayerParams::default()
    })
    .unwrap();
    for (i, want) in log.iter().enumerate().take(3) {
        fast.next_stamped(0.0).unwrap();
        assert_eq!(fast.clock_ns(5.0), *want, "message {i}");
    }
    // Looping: after the last message the clock starts over at the bag's start.
    for _ in 3..n {
        fast.next_stamped(0.0).unwrap();
    }
    assert_eq!(fast.clock_ns(0.0), log[n - 1]);
    fast.next_stamped(0.0).unwrap();
    assert_eq!(fast.clock_ns(0.0), log[0]);
}
