//! `stereo_capture` node: simulated or recorded scans onto DDS (see
//! `linematch_nodes::node::stereo_capture`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, CaptureServer, RosNode};
use linematch_nodes::node::scan_action::ScanActionPort;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Drops, Msg, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::{ScanFeedback, ScanResult};
use ros2_client::action::GoalStatusEnum;
use ros2_client::builtin_interfaces::Time as RosTime;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<CaptureParams>(
        "Stereo capture: a simulated or recorded line sweep as ROS 2 frame pairs",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    eprintln!("[{name}] preparing source `{}`…", p.source);
    let mut cap = Capture::new(p.clone())?;
    eprintln!(
        "[{name}] {} frame pairs per scan at {} Hz",
        cap.num_frames(),
        p.rate_hz
    );
    // Advertise everything first so discovery matches before the first scan.
    for t in [
        topics::LEFT_IMAGE,
        topics::RIGHT_IMAGE,
        topics::LEFT_TEXTURE,
        topics::RIGHT_TEXTURE,
    ] {
        ros.advertise(t, &Msg::Image(Default::default()))?;
    }
    ros.advertise(topics::FRAME_INFO, &Msg::FrameInfo(Default::default()))?;
    ros.advertise(topics::SCAN_EVENTS, &Msg::ScanEvent(Default::default()))?;
    ros.publish(cap.static_messages(Time::now()))?;
    let capture_srv = ros.capture_service()?;
    let mut action = ScanActionPort::new(ros.scan_action_server()?, &name);
    let mut goal_requested = false;
    let drops = Drops::default();
    let period = Duration::from_secs_f64(1.0 / p.rate_hz);
    ros.linger(p.start_delay_s);
    while !ros.stopping() && !cap.finished() {
        // Wait for the subscribers of the scan's bookkeeping.
        let waited = Instant::now();
        let ready = |ros: &RosNode| {
            (ros.subscription_count(topics::SCAN_EVENTS) as u32) >= p.wait_for_subscribers
                && [topics::LEFT_IMAGE, topics::RIGHT_IMAGE, topics::FRAME_INFO]
                    .iter()
                    .all(|t| p.wait_for_subscribers == 0 || ros.subscription_count(t) > 0)
        };
        while !ready(&ros) && waited.elapsed().as_secs_f64() < p.wait_timeout_s && !ros.stopping() {
            serve(&capture_srv, &mut action, &mut cap, &mut goal_requested);
            std::thread::sleep(Duration::from_millis(20));
        }
        // With start: trigger, wait for a ~/capture call or a ~/scan goal; both are
        // answered at every step (during a scan: busy).
        loop {
            serve(&capture_srv, &mut action, &mut cap, &mut goal_requested);
            if ros.stopping() || cap.take_trigger() {
                break;
            }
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
        let n = ros.subscription_count(topics::SCAN_EVENTS);
        eprintln!("[{name}] scan starts ({n} subscriber(s) of scan_events)");
        let started = Instant::now();
        let out = cap.start_scan(Time::now())?;
        ros.publish(out)?;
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
            }
            if let Some(why) = stopped {
                ros.publish(cap.abort(Time::now(), why))?;
                eprintln!("[{name}] scan {scan_id} aborted after {sent} frame pairs: {why}");
                break;
            }
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            let out = cap.step(Time::now())?;
            let frames = out.iter().any(|o| o.topic == topics::LEFT_IMAGE);
            let failed = ros.publish(out)?;
            if frames {
                sent += 1;
                if failed > 0 {
                    dropped += 1;
                }
            }
            serve(&capture_srv, &mut action, &mut cap, &mut goal_requested);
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
            let message = match stopped {
                Some(why) => format!("{why} after {sent} of {expected} frame pairs"),
                None if dropped > 0 => {
                    format!("{dropped} of {expected} frame pairs could not be published")
                }
                None => format!("{expected} frame pairs published"),
            };
            let status = if stopped.is_some() {
                GoalStatusEnum::Aborted
            } else {
                GoalStatusEnum::Succeeded
            };
            action.finish(
                id,
                status,
                ScanResult {
                    scan_id: scan_id.clone(),
                    frame_count: sent,
                    dropped_frames: dropped,
                    message,
                },
            );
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
    // Linger serving: a client that asks for a finished goal's result (or calls
    // ~/capture, refused: all scans done) during the linger gets its answer
    // (regression: the result request of a short goal, sent while the node
    // lingered without serving, got no reply).
    ros.linger_serving(p.linger_s, || {
        serve(&capture_srv, &mut action, &mut cap, &mut goal_requested)
    });
    Ok(())
}

/// Feedback of a `~/scan` goal at most this often (and after its last frame).
const FEEDBACK_PERIOD: Duration = Duration::from_millis(50);

/// Answers pending `~/capture` calls and `~/scan` requests (a scan they start
/// begins at the next `take_trigger`). `goal_requested`: the requested scan
/// belongs to a `~/scan` goal.
fn serve(
    srv: &CaptureServer,
    action: &mut ScanActionPort,
    cap: &mut Capture,
    goal_requested: &mut bool,
) {
    action.poll(RosTime::now(), |g| {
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

fn main() -> ExitCode {
    exit_code(run(), CaptureParams::NODE)
}
