//! `scanner_container`: stereo_capture, line_matcher, gan_refiner and
//! mesh_publisher (and optionally the bag recorder) in one process, handing
//! messages over in memory (see `linematch_nodes::node::container`).

use std::process::ExitCode;

use linematch_nodes::node::capture_loop::run_capture;
use linematch_nodes::node::container::{self, ContainerParams};
use linematch_nodes::node::dds::exit_code;
use linematch_nodes::node::node_args::{load_params, node_args_from, ros_args_to_ours};
use linematch_nodes::node::params::{self, NodeParams};
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::NodeError;

fn run() -> Result<(), NodeError> {
    let help = format!(
        "Hosted nodes take their parameters from their own sections of the parameter files \
         (stereo_capture:, line_matcher:, gan_refiner:, mesh_publisher:, inspector:, bag_recorder:) and from \
         -p NODE.NAME:=VALUE; the container's own (-p NAME:=VALUE):\n\n{}",
        params::help_table::<ContainerParams>()
    );
    let args = node_args_from(
        ContainerParams::NODE,
        "The scanner's nodes composed in one process, with in-memory hand-off",
        help,
        ros_args_to_ours(std::env::args().collect())?,
    )?;
    if args.print_params {
        print!("{}", params::defaults_yaml::<ContainerParams>()?);
        return Ok(());
    }
    let cp = load_params::<ContainerParams>(&container::own_args(&args)?)?;
    let (ac, pc) = container::load_hosted::<CaptureParams>(&args)?;
    let mut ros = RosNode::new(&ac, &pc)?;
    eprintln!("[stereo_capture] preparing source `{}`…", pc.source);
    let mut cap = Capture::new(pc.clone())?;
    eprintln!(
        "[stereo_capture] {} frame pairs per scan at {} Hz (in scanner_container)",
        cap.num_frames(),
        pc.rate_hz
    );
    let (mut sink, ports) = container::channel(cp.channel_depth);
    let chain_args = args.clone();
    let chain_params = cp.clone();
    let chain = std::thread::spawn(move || container::run_chain(&chain_args, ports, &chain_params));
    let captured = run_capture(&mut ros, &mut cap, &pc, &mut sink);
    // The chain ends once the capture's channel is closed and no scan is open.
    drop(sink);
    let summary = chain
        .join()
        .map_err(|_| NodeError::other("scanner_container", "the chain thread panicked"))??;
    captured?;
    eprintln!(
        "[scanner_container] done: {} scans through the mesh publisher, {} frame pairs lost{}",
        summary.scans,
        summary.frames_lost,
        summary
            .recorded
            .map(|(n, missing)| format!(
                ", {n} messages recorded, {} scans short of a product or of frames",
                missing.len()
            ))
            .unwrap_or_default()
    );
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), ContainerParams::NODE)
}
