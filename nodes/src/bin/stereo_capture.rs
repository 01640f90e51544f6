//! `stereo_capture` node: simulated or recorded scans onto DDS (see
//! `linematch_nodes::node::stereo_capture`).

use std::process::ExitCode;

use linematch_nodes::node::capture_loop::DdsSink;
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_args, RosNode};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::NodeError;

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
    linematch_nodes::node::capture_loop::run_capture(&mut ros, &mut cap, &p, &mut DdsSink)
}

fn main() -> ExitCode {
    exit_code(run(), CaptureParams::NODE)
}
