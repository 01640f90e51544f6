//! A node that `scanner_container` hosts, managed (a ROS 2 lifecycle node, as
//! rclcpp_components hosts rclcpp_lifecycle nodes) or not.
//!
//! Each hosted node keeps its own ROS node (name, parameter services,
//! `/diagnostics`) and, managed, its own lifecycle services, so `ros2 lifecycle
//! set /scanner/line_matcher configure` reaches it in the container as it does
//! the separate executable. The same callbacks run ([`on_transition`]):
//! configure builds the node from its parameters as they are now (the refiner
//! loads its model, the inspector its reference), activate lets it process,
//! deactivate stops it (what it would receive is dropped, as an inactive
//! lifecycle node drops it), cleanup and shutdown drop it. Unmanaged, it is
//! configured and active from the start.

use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};

use super::capture_loop::{run_capture_while, CaptureSink};
use super::gan_refiner::{GanRefiner, RefinerParams};
use super::inspector::{Inspector, InspectorParams};
use super::lifecycle::{CallbackReturn, State};
use super::lifecycle_services::{idle_status, LifecycleServices, STATE_KEY};
use super::line_matcher::{LineMatcher, MatcherParams};
use super::managed::{on_transition, ManagedNode, Round};
use super::mesh_publisher::{MeshParamsNode, MeshPublisher};
use super::ros::RosNode;
use super::stereo_capture::{Capture, CaptureParams};
use super::wake::IDLE_WAIT;
use super::NodeError;

/// A node's core as the container hosts it, with the parameters it was
/// configured with.
pub struct InProcess<T, P> {
    pub node: T,
    pub params: P,
}

/// [`ManagedNode`] for a hosted core: configure builds it with `$build` (which
/// may print what it prepares); the container, not [`ManagedNode::step`],
/// drives it.
macro_rules! hosted_node {
    ($node:ty, $params:ty, $about:literal, |$ros:ident, $p:ident| $build:expr) => {
        impl ManagedNode for InProcess<$node, $params> {
            type Params = $params;
            const ABOUT: &'static str = $about;
            fn configure($ros: &mut RosNode, $p: $params) -> Result<Self, NodeError> {
                let node = $build;
                Ok(InProcess { node, params: $p })
            }
            fn step(
                &mut self,
                _ros: &mut RosNode,
                _lifecycle: Option<&mut LifecycleServices>,
            ) -> Result<Round, NodeError> {
                // Hosted: the container delivers the node's messages itself.
                Ok(Round::Idle)
            }
            fn linger_s(&self) -> f64 {
                self.params.linger_s
            }
            fn linger_of(p: &$params) -> f64 {
                p.linger_s
            }
        }
    };
}

hosted_node!(
    LineMatcher,
    MatcherParams,
    "line_matcher in scanner_container",
    |_ros, p| {
        let mut m = LineMatcher::new(p.clone())?;
        m.drops.quiet = false;
        m
    }
);
hosted_node!(
    GanRefiner,
    RefinerParams,
    "gan_refiner in scanner_container",
    |ros, p| {
        let r = GanRefiner::new(p.clone())?;
        eprintln!("[{}] mode: {}", ros.name(), r.mode());
        r
    }
);
hosted_node!(
    MeshPublisher,
    MeshParamsNode,
    "mesh_publisher in scanner_container",
    |_ros, p| { MeshPublisher::new(p.clone())? }
);
hosted_node!(
    Inspector,
    InspectorParams,
    "inspector in scanner_container",
    |ros, p| {
        eprintln!("[{}] loading the reference {}…", ros.name(), p.reference);
        Inspector::new(p.clone())?
    }
);
hosted_node!(
    Capture,
    CaptureParams,
    "stereo_capture in scanner_container",
    |ros, p| {
        eprintln!("[{}] preparing source `{}`…", ros.name(), p.source);
        let cap = Capture::new(p.clone())?;
        eprintln!(
            "[{}] {} frame pairs per scan at {} Hz (in scanner_container)",
            ros.name(),
            cap.num_frames(),
            p.rate_hz
        );
        cap
    }
);

/// A hosted node: its ROS node, its core once configured, and its lifecycle
/// services when managed.
pub struct Hosted<N> {
    pub ros: RosNode,
    node: Option<N>,
    lifecycle: Option<LifecycleServices>,
}

impl<N: ManagedNode> Hosted<N> {
    /// The node on `ros`: managed, unconfigured with its lifecycle services up;
    /// else configured with `p` and active.
    pub fn start(mut ros: RosNode, p: N::Params, managed: bool) -> Result<Hosted<N>, NodeError> {
        ros.set_started_managed(managed);
        let hosted = if managed {
            let lc = LifecycleServices::start(&mut ros)?;
            Hosted {
                ros,
                node: None,
                lifecycle: Some(lc),
            }
        } else {
            let mut n = N::configure(&mut ros, p)?;
            n.activate(&mut ros)?;
            Hosted {
                ros,
                node: Some(n),
                lifecycle: None,
            }
        };
        hosted.ros.accept_param_updates();
        Ok(hosted)
    }

    /// Answers the lifecycle requests that came (managed), running their
    /// callbacks; whether any came.
    pub fn serve(&mut self) -> bool {
        let Some(lc) = self.lifecycle.as_mut() else {
            return false;
        };
        let (ros, node) = (&mut self.ros, &mut self.node);
        lc.serve(|cb| on_transition::<N>(ros, node, cb))
    }

    /// The lifecycle state (an unmanaged node is active).
    pub fn state(&self) -> State {
        self.lifecycle.as_ref().map_or(State::Active, |l| l.state())
    }

    /// Answers lifecycle requests (managed), refusing every transition: the
    /// node has ended and lingers (`~/get_state` still answers).
    pub fn refuse_transitions(&mut self) {
        if let Some(lc) = self.lifecycle.as_mut() {
            lc.serve(|_| CallbackReturn::Failure);
        }
    }

    /// The core while it processes (configured and active), else `None`.
    pub fn active(&mut self) -> Option<&mut N> {
        if self.state() == State::Active {
            self.node.as_mut()
        } else {
            None
        }
    }

    /// Whether the node is active.
    pub fn is_active(&self) -> bool {
        self.state() == State::Active && self.node.is_some()
    }

    /// The core, when configured.
    pub fn node(&self) -> Option<&N> {
        self.node.as_ref()
    }

    /// The core, when configured, active or not.
    pub fn node_mut(&mut self) -> Option<&mut N> {
        self.node.as_mut()
    }

    /// `f` of the ROS node and the core, when configured.
    pub fn with_node<R>(&mut self, f: impl FnOnce(&mut RosNode, &mut N) -> R) -> Option<R> {
        self.node.as_mut().map(|n| f(&mut self.ros, n))
    }

    /// Whether the node is done: shut down, or configured and `done` says so
    /// (its `scans` are done).
    pub fn finished(&self, done: impl FnOnce(&N) -> bool) -> bool {
        self.state() == State::Finalized || self.node.as_ref().is_some_and(done)
    }

    /// Ends the node: drops the core after its cleanup (the end of the run).
    pub fn cleanup(&mut self) -> Result<(), NodeError> {
        match self.node.take() {
            Some(n) => n.cleanup(&mut self.ros),
            None => Ok(()),
        }
    }

    /// `/diagnostics` at 1 Hz: `status` of the core (with the lifecycle state
    /// when managed), or the state alone while not configured.
    pub fn diagnostics(&mut self, status: impl FnOnce(&N, &str) -> DiagnosticStatus) {
        let name = self.ros.name().to_string();
        let state = self.state();
        let managed = self.lifecycle.is_some();
        match self.node.as_ref() {
            Some(n) => self.ros.diagnostics(|| {
                let mut s = status(n, &name);
                if managed {
                    s.values.push(KeyValue::new(STATE_KEY, state.label()));
                }
                s
            }),
            None => self.ros.diagnostics(|| idle_status(&name, state)),
        }
    }
}

/// The capture of a managed container (on its main thread, as the separate
/// `stereo_capture --managed`): its lifecycle services on `ros`; while active,
/// the capture loop into `sink` (deactivate aborts a scan under way, as in the
/// separate node). Returns when its scans are done (it has lingered), when it
/// is shut down, or on a signal.
pub fn run_managed_capture(
    ros: RosNode,
    p: CaptureParams,
    sink: &mut dyn CaptureSink,
) -> Result<(), NodeError> {
    let mut hosted = Hosted::<InProcess<Capture, CaptureParams>>::start(ros, p, true)?;
    let name = hosted.ros.name().to_string();
    loop {
        if hosted.ros.stopping() {
            break;
        }
        let busy = hosted.serve();
        let state = hosted.state();
        match (state, hosted.node.as_mut(), hosted.lifecycle.as_mut()) {
            (State::Finalized, _, _) => break,
            (State::Active, Some(c), Some(lc)) => {
                let p = c.params.clone();
                let deactivated =
                    run_capture_while(&mut hosted.ros, &mut c.node, &p, sink, &mut |_| {
                        lc.serve(|_| CallbackReturn::Success);
                        lc.state() == State::Active
                    })?;
                if !deactivated {
                    break;
                }
            }
            _ => {
                hosted.ros.diagnostics(|| idle_status(&name, state));
                if !busy {
                    std::thread::sleep(IDLE_WAIT);
                }
            }
        }
    }
    hosted.cleanup()
}
