//! `stereo_capture` node: simulated or recorded scans onto DDS (see
//! `linematch_nodes::node::stereo_capture`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and prepares
//! the source (rig, scene), activate starts the capture loop (scans,
//! `~/capture`, `~/scan`), deactivate aborts a scan under way and stops it,
//! cleanup drops the source, shutdown exits.

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::capture_loop::{run_capture, run_capture_while, DdsSink};
use linematch_nodes::node::lifecycle::{Callback, CallbackReturn, State};
use linematch_nodes::node::lifecycle_services::{idle_status, LifecycleServices};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_managed_args, RosNode};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::NodeError;

fn prepare(name: &str, p: &CaptureParams) -> Result<Capture, NodeError> {
    eprintln!("[{name}] preparing source `{}`…", p.source);
    let cap = Capture::new(p.clone())?;
    eprintln!(
        "[{name}] {} frame pairs per scan at {} Hz",
        cap.num_frames(),
        p.rate_hz
    );
    Ok(cap)
}

fn run() -> Result<(), NodeError> {
    let Some((args, p, managed)) = parse_managed_args::<CaptureParams>(
        "Stereo capture: a simulated or recorded line sweep as ROS 2 frame pairs",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    if !managed {
        let mut cap = prepare(&name, &p)?;
        return run_capture(&mut ros, &mut cap, &p, &mut DdsSink);
    }
    let mut lc = LifecycleServices::start(&mut ros)?;
    let mut configured: Option<(Capture, CaptureParams)> = None;
    while !ros.stopping() {
        let busy = lc.serve(|cb| match cb {
            // Configure (re)reads the parameters, with the changes set meanwhile;
            // a source that cannot be prepared is an error (rclcpp: an exception).
            Callback::Configure => match ros
                .current_params::<CaptureParams>()
                .and_then(|np| prepare(&name, &np).map(|c| (c, np)))
            {
                Ok(c) => {
                    configured = Some(c);
                    CallbackReturn::Success
                }
                Err(e) => {
                    eprintln!("[{name}] error: configure: {e}");
                    CallbackReturn::Error
                }
            },
            Callback::Cleanup | Callback::Shutdown(_) | Callback::Error(_) => {
                configured = None;
                CallbackReturn::Success
            }
            Callback::Activate | Callback::Deactivate => CallbackReturn::Success,
        });
        match (lc.state(), configured.as_mut()) {
            (State::Finalized, _) => break,
            (State::Active, Some((cap, cp))) => {
                // While active only deactivate and shutdown are available: they
                // need nothing of the capture, which the loop holds.
                let stopped = run_capture_while(&mut ros, cap, cp, &mut DdsSink, &mut |_| {
                    lc.serve(|_| CallbackReturn::Success);
                    lc.state() == State::Active
                })?;
                if !stopped {
                    // Its scans are done (or a signal came): the node exits, as unmanaged.
                    return Ok(());
                }
            }
            (state, _) => {
                ros.diagnostics(|| idle_status(&name, state));
                if !busy {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        }
    }
    // Finalized: `~/get_state` is answered while the node lingers.
    ros.linger_serving(p.linger_s, || {
        lc.serve(|_| CallbackReturn::Failure);
    });
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), CaptureParams::NODE)
}
