//! `stereo_capture` node: simulated or recorded scans onto DDS (see
//! `linematch_nodes::node::stereo_capture`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, CaptureServer, RosNode};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Drops, Msg, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<CaptureParams>("Stereo capture: a simulated or recorded line sweep as ROS 2 frame pairs")? else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    eprintln!("[{name}] preparing source `{}`…", p.source);
    let mut cap = Capture::new(p.clone())?;
    eprintln!("[{name}] {} frame pairs per scan at {} Hz", cap.num_frames(), p.rate_hz);
    // Advertise everything first so discovery matches before the first scan.
    for t in [topics::LEFT_IMAGE, topics::RIGHT_IMAGE, topics::LEFT_TEXTURE, topics::RIGHT_TEXTURE] {
        ros.advertise(t, &Msg::Image(Default::default()))?;
    }
    ros.advertise(topics::FRAME_INFO, &Msg::FrameInfo(Default::default()))?;
    ros.advertise(topics::SCAN_EVENTS, &Msg::ScanEvent(Default::default()))?;
    ros.publish(cap.static_messages(Time::now()))?;
    let capture_srv = ros.capture_service()?;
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
        while !ready(&ros)
            && waited.elapsed().as_secs_f64() < p.wait_timeout_s
            && !ros.stopping()
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        // With start: trigger, wait for a ~/capture call; calls are answered at
        // every step (during a scan: busy).
        while !ros.stopping() && !answer(&capture_srv, &mut cap) {
            std::thread::sleep(Duration::from_millis(10));
        }
        if ros.stopping() {
            break;
        }
        let n = ros.subscription_count(topics::SCAN_EVENTS);
        eprintln!("[{name}] scan starts ({n} subscriber(s) of scan_events)");
        let started = Instant::now();
        let out = cap.start_scan(Time::now())?;
        ros.publish(out)?;
        let mut next = Instant::now();
        while cap.scanning() && !ros.stopping() {
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            let out = cap.step(Time::now())?;
            ros.publish(out)?;
            answer(&capture_srv, &mut cap);
            ros.diagnostics(|| drops.status(&name, vec![KeyValue::new("scans done", cap.scans_done().to_string())]));
        }
        eprintln!("[{name}] scan {} done: {} frame pairs in {:.2} s", cap.scans_done(), cap.num_frames(), started.elapsed().as_secs_f64());
    }
    ros.linger(p.linger_s);
    Ok(())
}

/// Answers pending `~/capture` calls; whether a scan may start now.
fn answer(srv: &CaptureServer, cap: &mut Capture) -> bool {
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
    !cap.scanning() && cap.take_trigger()
}

fn main() -> ExitCode {
    exit_code(run(), CaptureParams::NODE)
}
