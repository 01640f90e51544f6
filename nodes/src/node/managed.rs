//! The main loop every node executable shares, managed (`--managed`, a ROS 2
//! lifecycle node, docs/nodes.md "Lifecycle") or not.
//!
//! A node says what it does in each state by implementing [`ManagedNode`]: what
//! configure makes (the value of the trait's type: parameters read, rig or
//! model or reference loaded, output opened, subscriptions made), what a round
//! does while active ([`ManagedNode::step`]) and while inactive
//! ([`ManagedNode::idle`]), and what cleanup releases
//! ([`ManagedNode::cleanup`]: a recorder closes its bag there). [`run`] parses
//! the command line, creates the DDS node and, managed, the lifecycle services
//! ([`LifecycleServices`]), and runs the callbacks as rclcpp_lifecycle does:
//!
//! - on_configure: [`ManagedNode::configure`] with the parameters as they are
//!   now (with any `ros2 param set` since start);
//! - on_activate / on_deactivate: [`ManagedNode::activate`] /
//!   [`ManagedNode::deactivate`];
//! - on_cleanup, on_shutdown, on_error: [`ManagedNode::cleanup`], dropping what
//!   configure made;
//! - a callback that fails is an error (rclcpp: an exception): the machine goes
//!   through errorprocessing (`lifecycle.rs`).
//!
//! Unmanaged, the node is configured and activated at start, steps until it is
//! done or a signal comes, then cleans up. Either way it lingers before it exits
//! ([`RosNode::linger`]); managed, it answers `~/get_state` (finalized) meanwhile.

use msgs::diagnostic_msgs::KeyValue;
use ros2_client::dds::rustdds::mio1::event::Source;

use super::lifecycle::{Callback, CallbackReturn, State};
use super::lifecycle_services::{idle_status, LifecycleServices, STATE_KEY};
use super::params::NodeParams;
use super::node_args::parse_managed_args;
use super::ros::RosNode;
use super::wake::{Wake, IDLE_WAIT};
use super::NodeError;

/// What one round of processing came to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Round {
    /// Nothing came: the loop waits for a sample on the node's
    /// [`ManagedNode::wake_sources`], at most [`IDLE_WAIT`].
    Idle,
    /// Something was processed: the loop goes on at once.
    Busy,
    /// The node's work is done (its scans, its bag): it cleans up, lingers, exits.
    Done,
    /// Done, and the node has lingered already (the capture loop lingers itself).
    DoneLingered,
}

impl Round {
    /// [`Round::Busy`] if `busy`, else [`Round::Idle`].
    pub fn busy(busy: bool) -> Round {
        if busy {
            Round::Busy
        } else {
            Round::Idle
        }
    }
}

/// A node that [`run`] hosts; a value of it is the node configured.
pub trait ManagedNode: Sized {
    /// The node's parameters.
    type Params: NodeParams;
    /// The `--help` line.
    const ABOUT: &'static str;

    /// on_configure (or the start of an unmanaged node): reads `p`, prepares
    /// what the node needs, subscribes and advertises.
    fn configure(ros: &mut RosNode, p: Self::Params) -> Result<Self, NodeError>;

    /// on_activate: processing starts with the next [`ManagedNode::step`].
    fn activate(&mut self, _ros: &mut RosNode) -> Result<(), NodeError> {
        Ok(())
    }

    /// on_deactivate: processing stops; nothing done so far is lost.
    fn deactivate(&mut self, _ros: &mut RosNode) -> Result<(), NodeError> {
        Ok(())
    }

    /// on_cleanup, on_shutdown and on_error, and the end of an unmanaged run:
    /// finishes and releases what configure made (closes files).
    fn cleanup(self, _ros: &mut RosNode) -> Result<(), NodeError> {
        Ok(())
    }

    /// One round while inactive: takes what must be kept (the latched rig) and
    /// drops what a stopped node does not process. Whether anything came.
    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        false
    }

    /// One round of processing (active, or unmanaged). `lifecycle` is the
    /// node's lifecycle services when it is managed: a step that blocks (the
    /// capture loop) serves them itself and returns when the node is no longer
    /// active ([`state_kv`] gives its key for `/diagnostics`).
    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError>;

    /// The subscriptions whose samples end an idle wait (every one that
    /// [`ManagedNode::step`] or [`ManagedNode::idle`] reads). A node with none
    /// paces its idle rounds itself (the bag player sleeps until its next
    /// message is due): the loop then goes on at once.
    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        Vec::new()
    }

    /// Whether a node asked to stop (SIGINT / SIGTERM) may end now (a recorder
    /// waits for the products of scans that ended); until then it keeps stepping.
    fn may_stop(&mut self, _ros: &mut RosNode) -> bool {
        true
    }

    /// How long the node lingers before it exits (its `linger_s`).
    fn linger_s(&self) -> f64;

    /// [`ManagedNode::linger_s`] of a node that is not configured.
    fn linger_of(p: &Self::Params) -> f64;
}

/// The `/diagnostics` key of the state of a managed node (none when unmanaged).
pub fn state_kv(lifecycle: &Option<&mut LifecycleServices>) -> Option<KeyValue> {
    lifecycle
        .as_ref()
        .map(|l| KeyValue::new(STATE_KEY, l.state().label()))
}

/// Runs one lifecycle callback of node `N` on `conf` (the node configured, or
/// `None`).
pub fn on_transition<N: ManagedNode>(
    ros: &mut RosNode,
    conf: &mut Option<N>,
    cb: Callback,
) -> CallbackReturn {
    let what = match cb {
        Callback::Configure => "configure",
        Callback::Activate => "activate",
        Callback::Deactivate => "deactivate",
        Callback::Cleanup => "cleanup",
        Callback::Shutdown(_) => "shutdown",
        Callback::Error(_) => "on_error",
    };
    let r = match cb {
        Callback::Configure => ros
            .current_params::<N::Params>()
            .and_then(|p| N::configure(ros, p))
            .map(|c| *conf = Some(c)),
        Callback::Activate => conf.as_mut().map_or(Ok(()), |c| c.activate(ros)),
        Callback::Deactivate => conf.as_mut().map_or(Ok(()), |c| c.deactivate(ros)),
        Callback::Cleanup | Callback::Shutdown(_) | Callback::Error(_) => {
            conf.take().map_or(Ok(()), |c| c.cleanup(ros))
        }
    };
    match r {
        Ok(()) => CallbackReturn::Success,
        Err(e) => {
            eprintln!("[{}] error: {what}: {e}", ros.name());
            CallbackReturn::Error
        }
    }
}

/// The wait of an idle loop on `conf`'s subscriptions (none: an unconfigured
/// managed node waits for its lifecycle requests).
fn make_wake<N: ManagedNode>(name: &str, conf: Option<&mut N>) -> Option<Wake> {
    conf.map(|c| Wake::new(name, c.wake_sources()))
}

/// An idle round's wait: for a sample, at most [`IDLE_WAIT`]; after an active
/// `step` of a node without wake sources not at all (`self_paced`: it paces
/// itself), else [`IDLE_WAIT`].
fn idle_wait(wake: &mut Option<Wake>, self_paced: bool) {
    match wake {
        Some(w) if w.sources() == 0 && self_paced => {}
        Some(w) => {
            w.wait(IDLE_WAIT);
        }
        None => std::thread::sleep(IDLE_WAIT),
    }
}

/// The main of node `N`: command line, DDS node, then the loop (managed with
/// `--managed` or `managed: true`, see the module's documentation).
pub fn run<N: ManagedNode>() -> Result<(), NodeError> {
    let Some((args, p, managed)) = parse_managed_args::<N::Params>(N::ABOUT)? else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    ros.set_started_managed(managed);
    let name = ros.name().to_string();
    let mut lifecycle = if managed {
        Some(LifecycleServices::start(&mut ros)?)
    } else {
        None
    };
    let mut conf: Option<N> = if managed {
        None
    } else {
        let mut c = N::configure(&mut ros, p.clone())?;
        c.activate(&mut ros)?;
        Some(c)
    };
    ros.accept_param_updates();
    let mut lingered = false;
    // Registered anew after each lifecycle request (configure and activate
    // make the subscriptions, cleanup drops them).
    let mut wake = make_wake(&name, conf.as_mut());
    let mut result = loop {
        if ros.stopping() && conf.as_mut().is_none_or(|c| c.may_stop(&mut ros)) {
            break Ok(());
        }
        let mut busy = false;
        if let Some(lc) = lifecycle.as_mut() {
            if lc.serve(|cb| on_transition(&mut ros, &mut conf, cb)) {
                busy = true;
                wake = make_wake(&name, conf.as_mut());
            }
            match lc.state() {
                State::Finalized => break Ok(()),
                State::Active => {}
                state => {
                    ros.diagnostics(|| idle_status(&name, state));
                    if let Some(c) = conf.as_mut() {
                        busy |= c.idle(&mut ros);
                    }
                    if !busy {
                        idle_wait(&mut wake, false);
                    }
                    continue;
                }
            }
        }
        let Some(c) = conf.as_mut() else {
            // Active without being configured cannot happen; end rather than spin.
            break Ok(());
        };
        match c.step(&mut ros, lifecycle.as_mut()) {
            Ok(Round::Idle) if !busy => idle_wait(&mut wake, true),
            Ok(Round::Idle | Round::Busy) => {}
            Ok(Round::Done) => break Ok(()),
            Ok(Round::DoneLingered) => {
                lingered = true;
                break Ok(());
            }
            Err(e) => break Err(e),
        }
    };
    let linger = conf.as_ref().map_or(N::linger_of(&p), |c| c.linger_s());
    if let Some(c) = conf.take() {
        if let Err(e) = c.cleanup(&mut ros) {
            eprintln!("[{name}] error: cleanup: {e}");
            result = result.and(Err(e));
        }
    }
    if !lingered {
        match lifecycle.as_mut() {
            // A managed node answers `~/get_state` (finalized, after a shutdown)
            // while it lingers; no transition is available any more.
            Some(lc) => ros.linger_serving(linger, || {
                lc.serve(|_| CallbackReturn::Failure);
            }),
            None => ros.linger(linger),
        }
    }
    result
}
