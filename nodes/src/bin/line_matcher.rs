//! `line_matcher` node: frame pairs to rough flow (see
//! `linematch_nodes::node::line_matcher`).

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, take_all, take_all_stamped, RosNode};
use linematch_nodes::node::{topics, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;

/// A frame-topic or scan-event sample of one loop round.
enum Input {
    Image(usize, msgs::sensor_msgs::Image),
    Info(msgs::linematch_msgs::FrameInfo),
    Event(msgs::linematch_msgs::ScanEvent),
}

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<MatcherParams>(
        "Line matcher: assembles scans from frame pairs and publishes the rough flow",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let mut m = LineMatcher::new(p.clone())?;
    let infos = [
        ros.subscribe(topics::LEFT_INFO)?,
        ros.subscribe(topics::RIGHT_INFO)?,
        ros.subscribe(topics::PROJECTOR_INFO)?,
    ];
    let tf = ros.subscribe(topics::TF_STATIC)?;
    let events = ros.subscribe(topics::SCAN_EVENTS)?;
    let left = ros.subscribe(topics::LEFT_IMAGE)?;
    let right = ros.subscribe(topics::RIGHT_IMAGE)?;
    let frame_info = ros.subscribe(topics::FRAME_INFO)?;
    ros.advertise(
        topics::FLOW_ROUGH,
        &linematch_nodes::node::Msg::Image(Default::default()),
    )?;
    // A scan the matcher ends without the capture's COMPLETE is announced here.
    ros.advertise(
        topics::SCAN_EVENTS,
        &linematch_nodes::node::Msg::ScanEvent(Default::default()),
    )?;
    let mut bad = 0u64;
    let mut reported = 0usize;
    ros.accept_param_updates();
    while !ros.stopping() && !m.finished() {
        if let Some(np) = ros.param_update::<MatcherParams>() {
            if let Err(e) = m.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        for (i, s) in infos.iter().enumerate() {
            for info in take_all(s, &mut bad) {
                m.on_camera_info(i, info);
            }
        }
        for t in take_all(&tf, &mut bad) {
            m.on_tf(t);
        }
        // Frames and events of this round in the order the capture wrote them (its
        // source timestamps): a COMPLETE finds its scan's last frames in, and the
        // next scan's first frames come after its START (continuous scanning).
        let mut round: Vec<(i64, Input)> = Vec::new();
        round.extend(
            take_all_stamped(&left, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(0, m))),
        );
        round.extend(
            take_all_stamped(&right, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(1, m))),
        );
        round.extend(
            take_all_stamped(&frame_info, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Info(m))),
        );
        round.extend(
            take_all_stamped(&events, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Event(m))),
        );
        round.sort_by_key(|(t, _)| *t);
        let busy = !round.is_empty();
        let mut outs = Vec::new();
        for (_, input) in round {
            outs.extend(match input {
                Input::Image(side, img) => m.on_image(side, img),
                Input::Info(fi) => m.on_frame_info(fi),
                Input::Event(ev) => m.on_scan_event(ev),
            });
        }
        outs.extend(m.tick(Time::now()));
        for r in &m.reports[reported..] {
            eprintln!("[{name}] {r}");
        }
        reported = m.reports.len();
        ros.publish(outs)?;
        ros.diagnostics(|| {
            m.status(
                &name,
                vec![KeyValue::new("undecodable samples", bad.to_string())],
            )
        });
        if !busy {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    ros.linger(p.linger_s);
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), MatcherParams::NODE)
}
