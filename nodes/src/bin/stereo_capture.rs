//! `stereo_capture` node: simulated or recorded scans onto DDS (see
//! `linematch_nodes::node::stereo_capture`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and prepares
//! the source (rig, scene), activate starts the capture loop (scans,
//! `~/capture`, `~/scan`), deactivate aborts a scan under way and stops it,
//! cleanup drops the source, shutdown exits.

use std::process::ExitCode;

use linematch_nodes::node::capture_loop::{run_capture, run_capture_while, DdsSink};
use linematch_nodes::node::dds::exit_code;
use linematch_nodes::node::lifecycle::{CallbackReturn, State};
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::managed::{self, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::NodeError;

/// What configure makes: the source, prepared, and the parameters it runs with.
struct Configured {
    cap: Capture,
    p: CaptureParams,
    /// Frames out over DDS; line_matcher's scan ends in.
    sink: DdsSink,
}

impl ManagedNode for Configured {
    type Params = CaptureParams;
    const ABOUT: &'static str =
        "Stereo capture: a simulated or recorded line sweep as ROS 2 frame pairs";

    fn configure(ros: &mut RosNode, p: CaptureParams) -> Result<Configured, NodeError> {
        let name = ros.name();
        eprintln!("[{name}] preparing source `{}`…", p.source);
        let cap = Capture::new(p.clone())?;
        eprintln!(
            "[{name}] {} frame pairs per scan at {} Hz",
            cap.num_frames(),
            p.rate_hz
        );
        let sink = DdsSink::new(ros)?;
        Ok(Configured { cap, p, sink })
    }

    /// The capture loop, which serves the lifecycle services itself; it returns
    /// when the node is no longer active (a scan under way aborted), or when
    /// its scans are done (then it has lingered, and the node exits as an
    /// unmanaged one does, without a shutdown transition).
    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        let Some(lc) = lifecycle else {
            run_capture(ros, &mut self.cap, &self.p, &mut self.sink)?;
            return Ok(Round::DoneLingered);
        };
        // While active only deactivate and shutdown are available: they need
        // nothing of the capture, which the loop holds (the runner's cleanup
        // drops it after a shutdown).
        let stopped = run_capture_while(ros, &mut self.cap, &self.p, &mut self.sink, &mut |_| {
            lc.serve(|_| CallbackReturn::Success);
            lc.state() == State::Active
        })?;
        Ok(if stopped {
            Round::Busy
        } else {
            Round::DoneLingered
        })
    }

    fn linger_s(&self) -> f64 {
        self.p.linger_s
    }

    fn linger_of(p: &CaptureParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), CaptureParams::NODE)
}
