//! `line_matcher` node: frame pairs to rough flow (see
//! `linematch_nodes::node::line_matcher`).

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, take_all, RosNode};
use linematch_nodes::node::{topics, NodeError};
use msgs::diagnostic_msgs::KeyValue;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<MatcherParams>("Line matcher: assembles scans from frame pairs and publishes the rough flow")? else {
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
    ros.advertise(topics::FLOW_ROUGH, &linematch_nodes::node::Msg::Image(Default::default()))?;
    let mut bad = 0u64;
    while !ros.stopping() && !m.finished() {
        let mut busy = false;
        for (i, s) in infos.iter().enumerate() {
            for info in take_all(s, &mut bad) {
                m.on_camera_info(i, info);
            }
        }
        for t in take_all(&tf, &mut bad) {
            m.on_tf(t);
        }
        // Frames before events: a COMPLETE taken in this round finds its last frames in.
        for img in take_all(&left, &mut bad) {
            busy = true;
            ros.publish(m.on_image(0, img))?;
        }
        for img in take_all(&right, &mut bad) {
            busy = true;
            ros.publish(m.on_image(1, img))?;
        }
        for fi in take_all(&frame_info, &mut bad) {
            busy = true;
            ros.publish(m.on_frame_info(fi))?;
        }
        for ev in take_all(&events, &mut bad) {
            busy = true;
            let out = m.on_scan_event(ev);
            if !out.is_empty() {
                if let Some(r) = m.reports.last() {
                    eprintln!("[{name}] scan {}: {} frame pairs, {} lost, {} valid pixels", r.scan_id, r.frames_received, r.frames_lost, r.valid_pixels);
                }
            }
            ros.publish(out)?;
        }
        let (scans, lost) = (m.scans_done(), m.reports.iter().map(|r| r.frames_lost).sum::<u32>());
        ros.diagnostics(|| {
            m.drops.status(&name, vec![
                KeyValue::new("scans matched", scans.to_string()),
                KeyValue::new("frames lost", lost.to_string()),
                KeyValue::new("undecodable samples", bad.to_string()),
            ])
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
