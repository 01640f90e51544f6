//! `inspector` node: each scan's points against the part's CAD → a verdict
//! (see `linematch_nodes::node::inspector`).

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::inspector::{Inspector, InspectorParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, take_all, RosNode};
use linematch_nodes::node::{topics, Msg, NodeError};

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<InspectorParams>(
        "Inspector: each scan's points against the part's CAD and tolerance spec, a PASS / FAIL / UNCERTAIN verdict",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    eprintln!("[{name}] loading the reference {}…", p.reference);
    let mut insp = Inspector::new(p.clone())?;
    let infos = [
        ros.subscribe(topics::LEFT_INFO)?,
        ros.subscribe(topics::RIGHT_INFO)?,
        ros.subscribe(topics::PROJECTOR_INFO)?,
    ];
    let tf = ros.subscribe(topics::TF_STATIC)?;
    let events = ros.subscribe(topics::SCAN_EVENTS)?;
    let points = ros.subscribe(topics::POINTS)?;
    ros.advertise(topics::VERDICT, &Msg::Verdict(Default::default()))?;
    ros.advertise(topics::DEVIATION, &Msg::Cloud(Default::default()))?;
    let mut bad = 0u64;
    while !ros.stopping() && !insp.finished() {
        let mut busy = false;
        for (i, s) in infos.iter().enumerate() {
            for info in take_all(s, &mut bad) {
                insp.on_camera_info(i, info);
            }
        }
        for t in take_all(&tf, &mut bad) {
            insp.on_tf(t);
        }
        for ev in take_all(&events, &mut bad) {
            ros.publish(insp.on_scan_event(ev))?;
        }
        for pc in take_all(&points, &mut bad) {
            busy = true;
            ros.publish(insp.on_points(&pc))?;
        }
        ros.diagnostics(|| insp.status(&name));
        if !busy {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    ros.linger(p.linger_s);
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), InspectorParams::NODE)
}
