//! `scanner_container`: stereo_capture, line_matcher, gan_refiner and
//! mesh_publisher (and optionally the inspector and the bag recorder) in one
//! process, handing messages over in memory (see
//! `linematch_nodes::node::container`); with `--managed` each hosted node is a
//! lifecycle node (`linematch_nodes::node::hosted`).

use std::process::ExitCode;

use linematch_nodes::node::capture_loop::run_capture;
use linematch_nodes::node::container::{self, ContainerParams};
use linematch_nodes::node::dds::exit_code;
use linematch_nodes::node::hosted::{run_managed_capture, Hosted, InProcess};
use linematch_nodes::node::node_args::{
    load_params, node_args_from, ros_args_to_ours, take_managed_flag, MANAGED_FLAG, MANAGED_PARAM,
};
use linematch_nodes::node::params::{self, NodeParams};
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::NodeError;

fn run() -> Result<(), NodeError> {
    let help = format!(
        "Hosted nodes take their parameters from their own sections of the parameter files \
         (stereo_capture:, line_matcher:, gan_refiner:, mesh_publisher:, inspector:, bag_recorder:) and from \
         -p NODE.NAME:=VALUE. {MANAGED_FLAG} (or -p {MANAGED_PARAM}:=true): every hosted node but the \
         recorder is a managed (lifecycle) node that starts unconfigured, with its own lifecycle services \
         (`ros2 lifecycle set /scanner/line_matcher configure`, docs/nodes.md, \"Lifecycle\"). \
         The container's own parameters (-p NAME:=VALUE):\n\n{}",
        params::help_table::<ContainerParams>()
    );
    let (argv, managed) = take_managed_flag(ros_args_to_ours(std::env::args().collect())?)?;
    let args = node_args_from(
        ContainerParams::NODE,
        "The scanner's nodes composed in one process, with in-memory hand-off",
        help,
        argv,
    )?;
    if args.print_params {
        print!("{}", params::defaults_yaml::<ContainerParams>()?);
        return Ok(());
    }
    let cp = load_params::<ContainerParams>(&container::own_args(&args)?)?;
    let (ac, pc) = container::load_hosted::<CaptureParams>(&args)?;
    let ros = RosNode::new(&ac, &pc)?;
    // Unmanaged, the source is prepared before the other nodes start; managed,
    // at its configure.
    let (unmanaged, managed_ros) = if managed {
        (None, Some(ros))
    } else {
        let cap = Hosted::<InProcess<Capture, CaptureParams>>::start(ros, pc.clone(), false)?;
        (Some(cap), None)
    };
    let (mut sink, ports) = container::channel(cp.channel_depth);
    let chain_args = args.clone();
    let chain_params = cp.clone();
    let chain = std::thread::spawn(move || {
        container::run_chain(&chain_args, ports, &chain_params, managed)
    });
    let captured = match (unmanaged, managed_ros) {
        (Some(mut cap), _) => {
            let r = cap.with_node(|ros, c| run_capture(ros, &mut c.node, &pc, &mut sink));
            r.unwrap_or(Ok(())).and(cap.cleanup())
        }
        (None, Some(ros)) => run_managed_capture(ros, pc.clone(), &mut sink),
        (None, None) => Ok(()),
    };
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
