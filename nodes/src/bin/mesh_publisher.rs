//! `mesh_publisher` node: flow to point cloud, mesh and RViz marker, files and
//! metrics (see `linematch_nodes::node::mesh_publisher`).

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, take_all, RosNode};
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<MeshParamsNode>(
        "Mesh publisher: triangulates flow into a point cloud, a mesh and an RViz marker",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let mut m = MeshPublisher::new(p.clone())?;
    let infos = [
        ros.subscribe(topics::LEFT_INFO)?,
        ros.subscribe(topics::RIGHT_INFO)?,
        ros.subscribe(topics::PROJECTOR_INFO)?,
    ];
    let tf = ros.subscribe(topics::TF_STATIC)?;
    let events = ros.subscribe(topics::SCAN_EVENTS)?;
    let texture = ros.subscribe(topics::LEFT_TEXTURE)?;
    let flow = ros.subscribe(m.input_topic())?;
    ros.advertise(topics::POINTS, &Msg::Cloud(Default::default()))?;
    ros.advertise(topics::MESH, &Msg::Mesh(Default::default()))?;
    ros.advertise(topics::MESH_MARKER, &Msg::Marker(Default::default()))?;
    let mut bad = 0u64;
    ros.accept_param_updates();
    while !ros.stopping() && !m.finished() {
        if let Some(np) = ros.param_update::<MeshParamsNode>() {
            m.set_params(np);
        }
        let mut busy = false;
        for (i, s) in infos.iter().enumerate() {
            for info in take_all(s, &mut bad) {
                m.on_camera_info(i, info);
            }
        }
        for t in take_all(&tf, &mut bad) {
            m.on_tf(t);
        }
        for ev in take_all(&events, &mut bad) {
            m.on_scan_event(ev);
        }
        for img in take_all(&texture, &mut bad) {
            m.on_left_texture(img);
        }
        for img in take_all(&flow, &mut bad) {
            busy = true;
            ros.publish(m.on_flow(img))?;
            // Files and metrics after the products are out.
            m.finish_pending();
        }
        let done = m.scans_done();
        ros.diagnostics(|| {
            m.drops.status(
                &name,
                vec![KeyValue::new("scans published", done.to_string())],
            )
        });
        if !busy {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    ros.linger(p.linger_s);
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), MeshParamsNode::NODE)
}
