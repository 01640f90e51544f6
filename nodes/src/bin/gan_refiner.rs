//! `gan_refiner` node: rough flow plus textures to refined flow (see
//! `linematch_nodes::node::gan_refiner`).

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, take_all, RosNode};
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<RefinerParams>(
        "GAN refiner: LineMatchGAN refinement of the rough flow (or a flagged pass-through)",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let mut r = GanRefiner::new(p.clone())?;
    eprintln!("[{name}] mode: {}", r.mode());
    let tl = ros.subscribe(topics::LEFT_TEXTURE)?;
    let tr = ros.subscribe(topics::RIGHT_TEXTURE)?;
    let rough = ros.subscribe(topics::FLOW_ROUGH)?;
    ros.advertise(topics::FLOW_REFINED, &Msg::Image(Default::default()))?;
    let mut bad = 0u64;
    ros.accept_param_updates();
    while !ros.stopping() && !r.finished() {
        if let Some(np) = ros.param_update::<RefinerParams>() {
            if let Err(e) = r.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        let mut busy = false;
        for img in take_all(&tl, &mut bad) {
            busy = true;
            ros.publish(r.on_texture(0, img))?;
        }
        for img in take_all(&tr, &mut bad) {
            busy = true;
            ros.publish(r.on_texture(1, img))?;
        }
        for img in take_all(&rough, &mut bad) {
            busy = true;
            ros.publish(r.on_rough(img))?;
        }
        let (mode, done) = (r.mode(), r.scans_done());
        ros.diagnostics(|| {
            r.drops.status(
                &name,
                vec![
                    KeyValue::new("mode", mode),
                    KeyValue::new("flows published", done.to_string()),
                ],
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
    exit_code(run(), RefinerParams::NODE)
}
