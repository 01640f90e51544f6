//! A managed node's lifecycle on DDS, as rclcpp_lifecycle serves it: the
//! services `~/change_state` (lifecycle_msgs/srv/ChangeState), `~/get_state`,
//! `~/get_available_states`, `~/get_available_transitions` and
//! `~/get_transition_graph` (GetAvailableTransitions), and the topic
//! `~/transition_event` (lifecycle_msgs/msg/TransitionEvent, one per change of
//! state, reliable, volatile, keep last 10 as rcl_lifecycle's publisher).
//!
//! The services are in the request/reply mapping `RMW_IMPLEMENTATION` names
//! ([`service_mapping`]), like the parameter services, so `ros2 lifecycle`
//! reaches the node on rmw_fastrtps_cpp and rmw_cyclonedds_cpp.
//!
//! Unlike the parameter services they are answered by the node's own loop
//! ([`LifecycleServices::serve`]): a transition runs the node's callbacks
//! (loading the model, creating subscriptions), which own the node's state, as
//! rclcpp's single-threaded executor runs them. The state machine is
//! [`StateMachine`] (`lifecycle.rs`).

use std::time::{Duration, SystemTime, UNIX_EPOCH};

use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use msgs::lifecycle_msgs::{
    self as lm, ChangeStateRequest, ChangeStateResponse, GetAvailableStatesRequest,
    GetAvailableStatesResponse, GetAvailableTransitionsRequest, GetAvailableTransitionsResponse,
    GetStateRequest, GetStateResponse, TransitionEvent,
};
use msgs::RosService;
use ros2_client::{Publisher, QosProfile, Server};

use super::lifecycle::{Available, Callback, CallbackReturn, State, StateMachine, Step};
use super::param_services::answer;
use super::dds::{service_mapping, service_qos};
use super::ros::RosNode;
use super::NodeError;

/// The lifecycle services and `~/transition_event` of one node.
pub struct LifecycleServices {
    machine: StateMachine,
    change: Server<ChangeStateRequest, ChangeStateResponse>,
    get: Server<GetStateRequest, GetStateResponse>,
    states: Server<GetAvailableStatesRequest, GetAvailableStatesResponse>,
    transitions: Server<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
    graph: Server<GetAvailableTransitionsRequest, GetAvailableTransitionsResponse>,
    events: Publisher<TransitionEvent>,
    who: String,
}

/// QoS of `~/transition_event`: rcl's default publisher (reliable, volatile,
/// keep last 10).
fn event_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::Wait(Duration::from_millis(100)))
        .history(ros2_client::qos::History::KeepLast { depth: 10 })
}

/// `lifecycle_msgs/msg/State` of a state.
pub fn state_msg(s: State) -> lm::State {
    lm::State {
        id: s.id(),
        label: s.label().to_string(),
    }
}

fn description(a: &Available) -> lm::TransitionDescription {
    lm::TransitionDescription {
        transition: lm::Transition {
            id: a.transition.id(),
            label: a.transition.label().to_string(),
        },
        start_state: state_msg(a.start),
        goal_state: state_msg(a.goal),
    }
}

/// The `~/transition_event` message of a step, stamped `timestamp_ns`.
pub fn event_msg(step: &Step, timestamp_ns: u64) -> TransitionEvent {
    TransitionEvent {
        timestamp: timestamp_ns,
        transition: lm::Transition {
            id: step.transition_id,
            label: step.transition_label.to_string(),
        },
        start_state: state_msg(step.start),
        goal_state: state_msg(step.goal),
    }
}

/// The `/diagnostics` key of a managed node's state.
pub const STATE_KEY: &str = "lifecycle state";

/// The `/diagnostics` status of a managed node that is not processing
/// (unconfigured, inactive): OK, saying the state and what starts it.
pub fn idle_status(node_name: &str, state: State) -> DiagnosticStatus {
    DiagnosticStatus {
        level: DiagnosticStatus::OK,
        name: node_name.to_string(),
        message: format!(
            "{}: not processing until activated (ros2 lifecycle set)",
            state.label()
        ),
        hardware_id: "linematch".to_string(),
        values: vec![KeyValue::new(STATE_KEY, state.label())],
    }
}

impl LifecycleServices {
    /// Creates the services and the topic on `ros`'s node; the node starts
    /// `unconfigured`.
    pub fn start(ros: &mut RosNode) -> Result<LifecycleServices, NodeError> {
        let qos = service_qos();
        macro_rules! server {
            ($base:literal, $srv:ty) => {{
                let name = ros.private_name($base)?;
                ros.node
                    .create_server(
                        service_mapping(),
                        &name,
                        &<$srv>::service_type_name(),
                        qos.clone(),
                        qos.clone(),
                    )
                    .map_err(|e| NodeError::other(concat!("service ~/", $base), format!("{e:?}")))?
            }};
        }
        let change = server!("change_state", lm::ChangeState);
        let get = server!("get_state", lm::GetState);
        let states = server!("get_available_states", lm::GetAvailableStates);
        let transitions = server!("get_available_transitions", lm::GetAvailableTransitions);
        let graph = server!("get_transition_graph", lm::GetAvailableTransitions);
        let name = ros.private_name("transition_event")?;
        let topic = super::dds::create_topic::<TransitionEvent>(
            &ros.node,
            &ros.participant(),
            &name,
            &event_qos(),
        )?;
        let events = ros
            .node
            .create_publisher(&topic, None)
            .map_err(|e| NodeError::other("publisher ~/transition_event", format!("{e:?}")))?;
        let who = ros.name().to_string();
        eprintln!(
            "[{who}] managed node: {}; `ros2 lifecycle set` configure, then activate",
            State::Unconfigured
        );
        Ok(LifecycleServices {
            machine: StateMachine::new(),
            change,
            get,
            states,
            transitions,
            graph,
            events,
            who,
        })
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.machine.state()
    }

    /// Answers every waiting request; a `change_state` runs its transition with
    /// `callback` (the node's on_configure, …) and announces each change of
    /// state on `~/transition_event`. Whether there was a request.
    pub fn serve(&mut self, mut callback: impl FnMut(Callback) -> CallbackReturn) -> bool {
        let who = self.who.clone();
        let mut any = false;
        loop {
            match self.change.receive_request() {
                Ok(Some((id, req))) => {
                    any = true;
                    let t = &req.transition;
                    let success = match self.machine.resolve(t.id, &t.label) {
                        Ok(tr) => {
                            let from = self.machine.state();
                            let out = self.machine.trigger(tr, &mut callback);
                            for step in &out.steps {
                                self.announce(step);
                            }
                            eprintln!(
                                "[{who}] lifecycle: {} from {from}: {} -> {}",
                                tr.label(),
                                if out.success {
                                    "success"
                                } else {
                                    "not successful"
                                },
                                self.machine.state()
                            );
                            out.success
                        }
                        Err(e) => {
                            eprintln!("[{who}] lifecycle: change_state refused: {e}");
                            false
                        }
                    };
                    if let Err(e) = self
                        .change
                        .send_response(id, ChangeStateResponse { success })
                    {
                        eprintln!("[{who}] warning: change_state response: {e:?}");
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    any = true;
                    eprintln!("[{who}] warning: change_state request dropped: {e:?}");
                }
            }
        }
        let state = self.machine.state();
        any |= answer(&self.get, &who, "get_state", |_| GetStateResponse {
            current_state: state_msg(state),
        });
        any |= answer(&self.states, &who, "get_available_states", |_| {
            GetAvailableStatesResponse {
                available_states: State::ALL.iter().map(|s| state_msg(*s)).collect(),
            }
        });
        let available: Vec<lm::TransitionDescription> =
            self.machine.available().iter().map(description).collect();
        any |= answer(&self.transitions, &who, "get_available_transitions", |_| {
            GetAvailableTransitionsResponse {
                available_transitions: available.clone(),
            }
        });
        any |= answer(&self.graph, &who, "get_transition_graph", |_| {
            GetAvailableTransitionsResponse {
                available_transitions: StateMachine::graph().iter().map(description).collect(),
            }
        });
        any
    }

    fn announce(&self, step: &Step) {
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        if let Err(e) = self.events.publish(event_msg(step, now)) {
            eprintln!("[{}] warning: ~/transition_event: {e:?}", self.who);
        }
    }
}
