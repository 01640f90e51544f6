//! The `stereo_capture` runtime loop over DDS (scans paced at `rate_hz`, the
//! `~/capture` service and `~/scan` action, waiting for subscribers, linger),
//! shared by the `stereo_capture` executable and `scanner_container`, which hands
//! the same messages to in-process nodes through a [`CaptureSink`].

use std::time::{Duration, Instant};

use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::{ScanEvent, ScanFeedback, ScanResult};
use ros2_client::action::GoalStatusEnum;
use ros2_client::builtin_interfaces::Time as RosTime;
use ros2_client::Subscription;

use super::matcher_end::{CapturedScan, EndWait, MatcherEnds, Waited};
use super::dds::take_all;
use super::ros::{CaptureServer, RosNode};
use super::scan_action::ScanActionPort;
use super::stereo_capture::{Capture, CaptureParams};
use super::{topics, Drops, Msg, NodeError, Out};

/// Where the capture's messages go.
pub trait CaptureSink {
    /// Publishes one batch (a step's messages); returns how many failed.
    fn publish(&mut self, ros: &mut RosNode, outs: Vec<Out>) -> Result<usize, NodeError>;
    /// Subscribers of `topic` in this process (not counted by DDS).
    fn local_subscribers(&self, _topic: &str) -> usize {
        0
    }
    /// `line_matcher`'s scan ends (`scan_ends`) heard since the last call.
    fn scan_ends(&mut self, ros: &RosNode) -> Vec<ScanEvent>;
    /// Whether a `line_matcher` is there to end the scans (a `~/scan` goal
    /// waits for its end only then).
    fn matcher_present(&self, ros: &RosNode) -> bool;
}

/// Everything over DDS (the `stereo_capture` executable).
pub struct DdsSink {
    ends: Subscription<ScanEvent>,
    bad: u64,
}

impl DdsSink {
    /// Subscribes to `scan_ends` (before the first scan: the topic is volatile).
    pub fn new(ros: &mut RosNode) -> Result<DdsSink, NodeError> {
        Ok(DdsSink {
            ends: ros.subscribe(topics::SCAN_ENDS)?,
            bad: 0,
        })
    }
}

impl CaptureSink for DdsSink {
    fn publish(&mut self, ros: &mut RosNode, outs: Vec<Out>) -> Result<usize, NodeError> {
        ros.publish(outs)
    }
    fn scan_ends(&mut self, _ros: &RosNode) -> Vec<ScanEvent> {
        take_all(&self.ends, &mut self.bad)
    }
    fn matcher_present(&self, ros: &RosNode) -> bool {
        self.ends.get_publisher_count(&ros.node) > 0
    }
}

/// Runs the capture until its scans are done or a signal comes.
pub fn run_capture(
    ros: &mut RosNode,
    cap: &mut Capture,
    p: &CaptureParams,
    sink: &mut dyn CaptureSink,
) -> Result<(), NodeError> {
    run_capture_while(ros, cap, p, sink, &mut |_| true).map(|_| ())
}

/// Why a scan ends when a managed capture is deactivated or shut down.
pub const DEACTIVATED: &str = "the capture node was deactivated (~/change_state)";

/// [`run_capture`] for a managed node: `active` is asked whenever the loop
/// serves its services (waiting and at every frame pair); when it says no, a
/// scan under way is aborted ([`DEACTIVATED`], its `~/scan` goal too) and the
/// loop returns at once, without lingering: `Ok(true)`. `Ok(false)`: the scans
/// are done or a signal came (then it lingered).
pub fn run_capture_while(
    ros: &mut RosNode,
    cap: &mut Capture,
    p: &CaptureParams,
    sink: &mut dyn CaptureSink,
    active: &mut dyn FnMut(&mut RosNode) -> bool,
) -> Result<bool, NodeError> {
    let name = ros.name().to_string();
    // Advertise everything first so discovery matches before the first scan.
    for t in [
        topics::LEFT_IMAGE,
        topics::RIGHT_IMAGE,
        topics::LEFT_TEXTURE,
        topics::RIGHT_TEXTURE,
        topics::LEFT_PREVIEW,
        topics::RIGHT_PREVIEW,
    ] {
        ros.advertise(t, &Msg::Image(Default::default()))?;
    }
    ros.advertise(topics::FRAME_INFO, &Msg::FrameInfo(Default::default()))?;
    ros.advertise(topics::SCAN_EVENTS, &Msg::ScanEvent(Default::default()))?;
    if p.ground_truth == "topics" {
        // Volatile: a reader must have matched before the first scan's START.
        ros.advertise(topics::GT_FLOW, &Msg::Image(Default::default()))?;
        ros.advertise(topics::GT_MESH, &Msg::Marker(Default::default()))?;
    }
    sink.publish(ros, cap.static_messages(ros.now()))?;
    let capture_srv = ros.capture_service()?;
    let mut action = ScanActionPort::new(ros.scan_action_server()?, &name);
    let mut goal_requested = false;
    let drops = Drops::default();
    // line_matcher's ends of the last scans, for the ~/scan goals.
    let mut ends = MatcherEnds::default();
    let mut period = Duration::from_secs_f64(1.0 / p.rate_hz);
    // `rate_hz` may change between scans (`ros2 param set`): taken at each start.
    ros.accept_param_updates();
    ros.pause_serving(p.start_delay_s, || {});
    let mut deactivated = false;
    while !ros.stopping() && !cap.finished() {
        if deactivated || !active(ros) {
            return Ok(true);
        }
        // Wait for the subscribers of the scan's bookkeeping.
        let waited = Instant::now();
        let ready = |ros: &RosNode, sink: &dyn CaptureSink| {
            let count = |t: &str| ros.subscription_count(t) + sink.local_subscribers(t);
            (count(topics::SCAN_EVENTS) as u32) >= p.wait_for_subscribers
                && [topics::LEFT_IMAGE, topics::RIGHT_IMAGE, topics::FRAME_INFO]
                    .iter()
                    .all(|t| p.wait_for_subscribers == 0 || count(t) > 0)
        };
        while !ready(ros, &*sink)
            && waited.elapsed().as_secs_f64() < p.wait_timeout_s
            && !ros.stopping()
        {
            serve(ros, &capture_srv, &mut action, cap, &mut goal_requested);
            if !active(ros) {
                return Ok(true);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        // With start: trigger, wait for a ~/capture call or a ~/scan goal; both are
        // answered at every step (during a scan: busy).
        loop {
            serve(ros, &capture_srv, &mut action, cap, &mut goal_requested);
            if ros.stopping() || cap.take_trigger() {
                break;
            }
            if !active(ros) {
                if goal_requested {
                    // A ~/scan goal accepted but not started: it ends with the node.
                    if let Some((id, _)) = action.goals.start_next() {
                        action.finish(
                            id,
                            GoalStatusEnum::Aborted,
                            ScanResult {
                                message: DEACTIVATED.to_string(),
                                ..ScanResult::default()
                            },
                        );
                    }
                }
                return Ok(true);
            }
            // /diagnostics between scans too, not only while scanning.
            ros.diagnostics(|| {
                drops.status(
                    &name,
                    vec![
                        KeyValue::new("scans done", cap.scans_done().to_string()),
                        KeyValue::new("state", "waiting for a trigger"),
                    ],
                )
            });
            std::thread::sleep(Duration::from_millis(10));
        }
        if ros.stopping() {
            break;
        }
        // A ~/scan goal owns this scan when one was accepted.
        let goal = if goal_requested {
            action.goals.start_next()
        } else {
            None
        };
        goal_requested = false;
        if let Some((id, g)) = &goal {
            if let Err(e) = cap.set_object(&g.object) {
                eprintln!("[{name}] ~/scan: goal aborted: {e}");
                action.finish(
                    *id,
                    GoalStatusEnum::Aborted,
                    ScanResult {
                        message: e.to_string(),
                        ..ScanResult::default()
                    },
                );
                continue;
            }
        }
        let n = ros.subscription_count(topics::SCAN_EVENTS)
            + sink.local_subscribers(topics::SCAN_EVENTS);
        eprintln!("[{name}] scan starts ({n} subscriber(s) of scan_events)");
        if let Some(np) = ros.param_update::<CaptureParams>() {
            eprintln!("[{name}] this scan's frame pairs at {} Hz", np.rate_hz);
            period = Duration::from_secs_f64(1.0 / np.rate_hz);
        }
        let started = Instant::now();
        let start_stamp = ros.now();
        let out = cap.start_scan(start_stamp)?;
        sink.publish(ros, out)?;
        let scan_id = cap.scan_id().unwrap_or_default().to_string();
        let expected = cap.num_frames() as u32;
        let (mut sent, mut dropped) = (0u32, 0u32);
        let mut last_feedback: Option<Instant> = None;
        let mut stopped = None;
        let mut next = Instant::now();
        while cap.scanning() {
            if ros.stopping() {
                stopped = Some("the capture node is shutting down");
            } else if goal.is_some() && action.goals.cancel_requested() {
                stopped = Some("canceled through ~/scan");
            } else if !active(ros) {
                stopped = Some(DEACTIVATED);
                deactivated = true;
            }
            if let Some(why) = stopped {
                let out = cap.abort(ros.now(), why);
                sink.publish(ros, out)?;
                eprintln!("[{name}] scan {scan_id} aborted after {sent} frame pairs: {why}");
                break;
            }
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            let out = cap.step(ros.now())?;
            let frames = out.iter().any(|o| o.topic == topics::LEFT_IMAGE);
            let failed = sink.publish(ros, out)?;
            if frames {
                sent += 1;
                if failed > 0 {
                    dropped += 1;
                }
            }
            serve(ros, &capture_srv, &mut action, cap, &mut goal_requested);
            for ev in sink.scan_ends(ros) {
                ends.on_end(ev);
            }
            if let Some((id, _)) = &goal {
                if last_feedback.is_none_or(|t| t.elapsed() >= FEEDBACK_PERIOD) || !cap.scanning() {
                    action.feedback(
                        *id,
                        ScanFeedback {
                            frames_captured: sent,
                            frames_expected: expected,
                        },
                    );
                    last_feedback = Some(Instant::now());
                }
            }
            ros.diagnostics(|| {
                drops.status(
                    &name,
                    vec![KeyValue::new("scans done", cap.scans_done().to_string())],
                )
            });
        }
        if let Some((id, _)) = goal {
            let (status, result) = match stopped {
                Some(why) => (
                    GoalStatusEnum::Aborted,
                    ScanResult {
                        scan_id: scan_id.clone(),
                        frame_count: sent,
                        dropped_frames: dropped,
                        message: format!("{why} after {sent} of {expected} frame pairs"),
                    },
                ),
                // The goal ends when line_matcher says how it ended the scan, or
                // when no matcher is there, or after matcher_wait_s.
                None => {
                    let scanned = CapturedScan {
                        scan_id: scan_id.clone(),
                        start: start_stamp,
                        frames_sent: sent,
                        frames_expected: expected,
                        unpublished: dropped,
                    };
                    let wait = EndWait::new(scanned, Time::now(), p.matcher_wait_s);
                    loop {
                        for ev in sink.scan_ends(ros) {
                            ends.on_end(ev);
                        }
                        let now = Time::now();
                        if let Waited::Done(s, r) =
                            wait.step(&mut ends, sink.matcher_present(ros), now)
                        {
                            break (s, r);
                        }
                        let cut = if ros.stopping() {
                            Some("the capture node is shutting down")
                        } else if action.goals.cancel_requested() {
                            Some("canceled through ~/scan")
                        } else if !active(ros) {
                            deactivated = true;
                            Some(DEACTIVATED)
                        } else {
                            None
                        };
                        if let Some(why) = cut {
                            break (GoalStatusEnum::Succeeded, wait.cut_short(now, why));
                        }
                        serve(ros, &capture_srv, &mut action, cap, &mut goal_requested);
                        std::thread::sleep(Duration::from_millis(10));
                    }
                }
            };
            if status == GoalStatusEnum::Aborted && stopped.is_none() {
                eprintln!("[{name}] ~/scan: goal aborted: {}", result.message);
            }
            action.finish(id, status, result);
        }
        if stopped.is_none() {
            eprintln!(
                "[{name}] scan {} done: {} frame pairs in {:.2} s",
                cap.scans_done(),
                cap.num_frames(),
                started.elapsed().as_secs_f64()
            );
        }
    }
    if deactivated {
        return Ok(true);
    }
    // Linger serving: a client that asks for a finished goal's result (or calls
    // ~/capture, refused: all scans done) during the linger gets its answer
    // (regression: the result request of a short goal, sent while the node
    // lingered without serving, got no reply).
    ros.linger_serving(p.linger_s, || {
        serve(ros, &capture_srv, &mut action, cap, &mut goal_requested)
    });
    Ok(false)
}

/// Feedback of a `~/scan` goal at most this often (and after its last frame).
const FEEDBACK_PERIOD: Duration = Duration::from_millis(50);

/// Answers pending `~/capture` calls and `~/scan` requests (a scan they start
/// begins at the next `take_trigger`). `goal_requested`: the requested scan
/// belongs to a `~/scan` goal.
fn serve(
    ros: &RosNode,
    srv: &CaptureServer,
    action: &mut ScanActionPort,
    cap: &mut Capture,
    goal_requested: &mut bool,
) {
    action.poll(RosTime::from(ros.now()), |g| {
        cap.can_request().and_then(|()| cap.check_object(&g.object))
    });
    if action.goals.pending() && !*goal_requested && !cap.scanning() {
        cap.request_scan();
        *goal_requested = true;
    } else if *goal_requested && !action.goals.pending() {
        // Its goal was canceled before the scan started.
        cap.clear_request();
        *goal_requested = false;
    }
    loop {
        match srv.receive_request() {
            Ok(Some((id, _req))) => {
                let r = cap.on_trigger();
                eprintln!("[stereo_capture] ~/capture: {}", r.message);
                if let Err(e) = srv.send_response(id, r) {
                    eprintln!("[stereo_capture] warning: ~/capture response not sent: {e:?}");
                }
            }
            Ok(None) => break,
            Err(e) => {
                eprintln!("[stereo_capture] warning: ~/capture request unreadable: {e:?}");
                break;
            }
        }
    }
}
