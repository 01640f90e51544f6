//! The managed-node state machine of ROS 2 (design.ros2.org "Managed nodes"),
//! with the ids and labels of rcl_lifecycle's default state machine
//! (`rcl_lifecycle/src/default_state_machine.c`, Jazzy) and the constants of
//! `lifecycle_msgs/msg/State` and `Transition`: pure, no DDS (the services that
//! put it on the wire are `lifecycle_services.rs`).
//!
//! Primary states: `unconfigured` (1, where a node starts), `inactive` (2),
//! `active` (3), `finalized` (4); transition states: `configuring` (10),
//! `cleaningup` (11), `shuttingdown` (12), `activating` (13), `deactivating`
//! (14), `errorprocessing` (15).
//!
//! | from | transition (id) | via | callback success | failure | error |
//! |---|---|---|---|---|---|
//! | unconfigured | configure (1) | configuring | inactive | unconfigured | errorprocessing |
//! | inactive | cleanup (2) | cleaningup | unconfigured | inactive | errorprocessing |
//! | inactive | activate (3) | activating | active | inactive | errorprocessing |
//! | active | deactivate (4) | deactivating | inactive | active | errorprocessing |
//! | unconfigured / inactive / active | shutdown (5 / 6 / 7) | shuttingdown | finalized | finalized | errorprocessing |
//! | errorprocessing | (on_error) | | unconfigured | finalized | finalized |
//!
//! The result transitions carry rcl's ids (`TRANSITION_ON_CONFIGURE_SUCCESS` =
//! 10, …, `TRANSITION_ON_ERROR_ERROR` = 62) and labels (`transition_success`,
//! `transition_failure`, `transition_error`). A request names a transition by
//! label (as `ros2 lifecycle set NODE configure` does; the label wins when
//! given, as in rclcpp_lifecycle) or by id; one the current state does not
//! have is refused and nothing changes.
//!
//! ```
//! use linematch_nodes::node::lifecycle::{CallbackReturn, StateMachine, State};
//! let mut m = StateMachine::new();
//! let t = m.resolve(0, "configure").unwrap();
//! let out = m.trigger(t, |_| CallbackReturn::Success);
//! assert!(out.success);
//! assert_eq!(m.state(), State::Inactive);
//! assert_eq!(out.steps.len(), 2); // unconfigured -> configuring -> inactive
//! assert!(m.resolve(0, "deactivate").is_err());
//! ```

use std::fmt;

/// A state of the managed node (`lifecycle_msgs/msg/State`'s ids).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum State {
    Unknown,
    Unconfigured,
    Inactive,
    Active,
    Finalized,
    Configuring,
    CleaningUp,
    ShuttingDown,
    Activating,
    Deactivating,
    ErrorProcessing,
}

impl State {
    /// Every state, in the order rcl registers them (`~/get_available_states`).
    pub const ALL: [State; 11] = [
        State::Unknown,
        State::Unconfigured,
        State::Inactive,
        State::Active,
        State::Finalized,
        State::Configuring,
        State::CleaningUp,
        State::ShuttingDown,
        State::Activating,
        State::Deactivating,
        State::ErrorProcessing,
    ];

    /// `lifecycle_msgs/msg/State` id (`PRIMARY_STATE_*`, `TRANSITION_STATE_*`).
    pub fn id(self) -> u8 {
        match self {
            State::Unknown => 0,
            State::Unconfigured => 1,
            State::Inactive => 2,
            State::Active => 3,
            State::Finalized => 4,
            State::Configuring => 10,
            State::CleaningUp => 11,
            State::ShuttingDown => 12,
            State::Activating => 13,
            State::Deactivating => 14,
            State::ErrorProcessing => 15,
        }
    }

    /// rcl's label (`unconfigured`, `cleaningup`, …).
    pub fn label(self) -> &'static str {
        match self {
            State::Unknown => "unknown",
            State::Unconfigured => "unconfigured",
            State::Inactive => "inactive",
            State::Active => "active",
            State::Finalized => "finalized",
            State::Configuring => "configuring",
            State::CleaningUp => "cleaningup",
            State::ShuttingDown => "shuttingdown",
            State::Activating => "activating",
            State::Deactivating => "deactivating",
            State::ErrorProcessing => "errorprocessing",
        }
    }

    /// A primary (steady) state, as opposed to a transition state.
    pub fn is_primary(self) -> bool {
        self.id() < 10
    }
}

impl fmt::Display for State {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]", self.label(), self.id())
    }
}

/// A transition a client can request of a primary state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Transition {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    /// Shutdown from the given primary state (ids 5, 6, 7).
    Shutdown(State),
}

impl Transition {
    /// `lifecycle_msgs/msg/Transition` id.
    pub fn id(self) -> u8 {
        match self {
            Transition::Configure => 1,
            Transition::Cleanup => 2,
            Transition::Activate => 3,
            Transition::Deactivate => 4,
            Transition::Shutdown(State::Inactive) => 6,
            Transition::Shutdown(State::Active) => 7,
            Transition::Shutdown(_) => 5,
        }
    }

    /// rcl's label (`configure`, …; every shutdown is `shutdown`).
    pub fn label(self) -> &'static str {
        match self {
            Transition::Configure => "configure",
            Transition::Cleanup => "cleanup",
            Transition::Activate => "activate",
            Transition::Deactivate => "deactivate",
            Transition::Shutdown(_) => "shutdown",
        }
    }

    /// The transition state it passes through.
    pub fn via(self) -> State {
        match self {
            Transition::Configure => State::Configuring,
            Transition::Cleanup => State::CleaningUp,
            Transition::Activate => State::Activating,
            Transition::Deactivate => State::Deactivating,
            Transition::Shutdown(_) => State::ShuttingDown,
        }
    }

    /// The primary state it starts from.
    pub fn from(self) -> State {
        match self {
            Transition::Configure => State::Unconfigured,
            Transition::Cleanup | Transition::Activate => State::Inactive,
            Transition::Deactivate => State::Active,
            Transition::Shutdown(s) => s,
        }
    }

    /// The primary state each callback result leads to (success, failure); an
    /// error always leads to `errorprocessing`.
    fn goals(self) -> (State, State) {
        match self {
            Transition::Configure => (State::Inactive, State::Unconfigured),
            Transition::Cleanup => (State::Unconfigured, State::Inactive),
            Transition::Activate => (State::Active, State::Inactive),
            Transition::Deactivate => (State::Inactive, State::Active),
            Transition::Shutdown(_) => (State::Finalized, State::Finalized),
        }
    }

    /// The id of its result transition: 10 × (1 configure … 5 shutdown) + 0
    /// success, 1 failure, 2 error (`TRANSITION_ON_*`).
    fn result_id(self, r: CallbackReturn) -> u8 {
        let base = match self {
            Transition::Configure => 10,
            Transition::Cleanup => 20,
            Transition::Activate => 30,
            Transition::Deactivate => 40,
            Transition::Shutdown(_) => 50,
        };
        base + r.offset()
    }
}

/// What a transition's callback returned (rclcpp_lifecycle's `CallbackReturn`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CallbackReturn {
    Success,
    Failure,
    Error,
}

impl CallbackReturn {
    fn offset(self) -> u8 {
        match self {
            CallbackReturn::Success => 0,
            CallbackReturn::Failure => 1,
            CallbackReturn::Error => 2,
        }
    }

    /// rcl's label of the result transition.
    pub fn label(self) -> &'static str {
        match self {
            CallbackReturn::Success => "transition_success",
            CallbackReturn::Failure => "transition_failure",
            CallbackReturn::Error => "transition_error",
        }
    }
}

/// The callback a transition runs (the node's `on_configure`, …).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Callback {
    Configure,
    Cleanup,
    Activate,
    Deactivate,
    /// `on_shutdown`, from the given primary state.
    Shutdown(State),
    /// `on_error`, after a callback of the given transition state failed with an error.
    Error(State),
}

/// One change of state, as `~/transition_event` announces it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Step {
    pub transition_id: u8,
    pub transition_label: &'static str,
    pub start: State,
    pub goal: State,
}

/// An available transition (`lifecycle_msgs/msg/TransitionDescription`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Available {
    pub transition: Transition,
    pub start: State,
    pub goal: State,
}

/// The result of a requested transition.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Outcome {
    /// The callback returned success (what `~/change_state` answers).
    pub success: bool,
    /// Every change of state, in order.
    pub steps: Vec<Step>,
}

/// A transition that cannot be requested now.
#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum LifecycleError {
    #[error(
        "transition `{label}` [{id}] is not available in state {state} (available: {available})"
    )]
    NotAvailable {
        id: u8,
        label: String,
        state: State,
        available: String,
    },
}

/// The state machine: the current state, the transitions of it, and running one.
#[derive(Clone, Debug)]
pub struct StateMachine {
    state: State,
}

impl Default for StateMachine {
    fn default() -> Self {
        StateMachine::new()
    }
}

impl StateMachine {
    /// A machine in `unconfigured`, as a managed node starts.
    pub fn new() -> StateMachine {
        StateMachine {
            state: State::Unconfigured,
        }
    }

    pub fn state(&self) -> State {
        self.state
    }

    /// The transitions a client can request now (`~/get_available_transitions`).
    pub fn available(&self) -> Vec<Available> {
        let ts: &[Transition] = match self.state {
            State::Unconfigured => &[
                Transition::Configure,
                Transition::Shutdown(State::Unconfigured),
            ],
            State::Inactive => &[
                Transition::Cleanup,
                Transition::Activate,
                Transition::Shutdown(State::Inactive),
            ],
            State::Active => &[Transition::Deactivate, Transition::Shutdown(State::Active)],
            _ => &[],
        };
        ts.iter()
            .map(|&t| Available {
                transition: t,
                start: t.from(),
                goal: t.via(),
            })
            .collect()
    }

    /// Every requestable transition of every primary state (`~/get_transition_graph`).
    pub fn graph() -> Vec<Available> {
        [State::Unconfigured, State::Inactive, State::Active]
            .into_iter()
            .flat_map(|s| StateMachine { state: s }.available())
            .collect()
    }

    /// The transition a request names: by `label` when it is not empty (as
    /// rclcpp_lifecycle), else by `id`; an error naming the state and what it
    /// allows when the current state has no such transition.
    pub fn resolve(&self, id: u8, label: &str) -> Result<Transition, LifecycleError> {
        let available = self.available();
        let found = available.iter().find(|a| {
            if label.is_empty() {
                a.transition.id() == id
            } else {
                a.transition.label() == label
            }
        });
        match found {
            Some(a) => Ok(a.transition),
            None => Err(LifecycleError::NotAvailable {
                id,
                label: label.to_string(),
                state: self.state,
                available: if available.is_empty() {
                    "none".to_string()
                } else {
                    available
                        .iter()
                        .map(|a| format!("{} [{}]", a.transition.label(), a.transition.id()))
                        .collect::<Vec<_>>()
                        .join(", ")
                },
            }),
        }
    }

    /// Runs transition `t` (from [`StateMachine::resolve`]): enters its
    /// transition state, calls `callback` with its callback, moves on by the
    /// result; an error moves to `errorprocessing` and calls `on_error`
    /// (`Callback::Error`), whose success leads to `unconfigured`, anything
    /// else to `finalized`. A `t` the current state does not have changes
    /// nothing and is no success.
    pub fn trigger(
        &mut self,
        t: Transition,
        mut callback: impl FnMut(Callback) -> CallbackReturn,
    ) -> Outcome {
        if t.from() != self.state || !self.available().iter().any(|a| a.transition == t) {
            return Outcome {
                success: false,
                steps: Vec::new(),
            };
        }
        let mut steps = vec![Step {
            transition_id: t.id(),
            transition_label: t.label(),
            start: self.state,
            goal: t.via(),
        }];
        let cb = match t {
            Transition::Configure => Callback::Configure,
            Transition::Cleanup => Callback::Cleanup,
            Transition::Activate => Callback::Activate,
            Transition::Deactivate => Callback::Deactivate,
            Transition::Shutdown(from) => Callback::Shutdown(from),
        };
        let r = callback(cb);
        let (on_success, on_failure) = t.goals();
        let goal = match r {
            CallbackReturn::Success => on_success,
            CallbackReturn::Failure => on_failure,
            CallbackReturn::Error => State::ErrorProcessing,
        };
        steps.push(Step {
            transition_id: t.result_id(r),
            transition_label: r.label(),
            start: t.via(),
            goal,
        });
        self.state = goal;
        if r == CallbackReturn::Error {
            let e = callback(Callback::Error(t.via()));
            let goal = if e == CallbackReturn::Success {
                State::Unconfigured
            } else {
                State::Finalized
            };
            steps.push(Step {
                transition_id: 60 + e.offset(),
                transition_label: e.label(),
                start: State::ErrorProcessing,
                goal,
            });
            self.state = goal;
        }
        Outcome {
            success: r == CallbackReturn::Success,
            steps,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A machine brought to `state` by successful transitions.
    fn at(state: State) -> StateMachine {
        let mut m = StateMachine::new();
        let path: &[&str] = match state {
            State::Unconfigured => &[],
            State::Inactive => &["configure"],
            State::Active => &["configure", "activate"],
            State::Finalized => &["shutdown"],
            _ => panic!("not a primary state: {state}"),
        };
        for l in path {
            let t = m.resolve(0, l).unwrap();
            assert!(m.trigger(t, |_| CallbackReturn::Success).success);
        }
        assert_eq!(m.state(), state);
        m
    }

    fn labels(m: &StateMachine) -> Vec<(&'static str, u8)> {
        m.available()
            .iter()
            .map(|a| (a.transition.label(), a.transition.id()))
            .collect()
    }

    #[test]
    fn ids_and_labels_are_those_of_lifecycle_msgs_and_rcl() {
        let ids: Vec<(u8, &str)> = State::ALL.iter().map(|s| (s.id(), s.label())).collect();
        assert_eq!(
            ids,
            vec![
                (0, "unknown"),
                (1, "unconfigured"),
                (2, "inactive"),
                (3, "active"),
                (4, "finalized"),
                (10, "configuring"),
                (11, "cleaningup"),
                (12, "shuttingdown"),
                (13, "activating"),
                (14, "deactivating"),
                (15, "errorprocessing"),
            ]
        );
        assert_eq!(StateMachine::new().state(), State::Unconfigured);
        assert_eq!(
            labels(&at(State::Unconfigured)),
            vec![("configure", 1), ("shutdown", 5)]
        );
        assert_eq!(
            labels(&at(State::Inactive)),
            vec![("cleanup", 2), ("activate", 3), ("shutdown", 6)]
        );
        assert_eq!(
            labels(&at(State::Active)),
            vec![("deactivate", 4), ("shutdown", 7)]
        );
        assert!(labels(&at(State::Finalized)).is_empty());
        assert_eq!(StateMachine::graph().len(), 7);
    }

    /// Every requestable transition with every callback result: the states it
    /// passes and the result transition's id and label.
    #[test]
    fn every_valid_transition_goes_where_rcl_goes_for_each_result() {
        use CallbackReturn::*;
        use State::*;
        // (from, label, result, via, result id, end state)
        let cases = [
            (
                Unconfigured,
                "configure",
                Success,
                Configuring,
                10,
                Inactive,
            ),
            (
                Unconfigured,
                "configure",
                Failure,
                Configuring,
                11,
                Unconfigured,
            ),
            (
                Unconfigured,
                "configure",
                Error,
                Configuring,
                12,
                ErrorProcessing,
            ),
            (Inactive, "cleanup", Success, CleaningUp, 20, Unconfigured),
            (Inactive, "cleanup", Failure, CleaningUp, 21, Inactive),
            (Inactive, "cleanup", Error, CleaningUp, 22, ErrorProcessing),
            (Inactive, "activate", Success, Activating, 30, Active),
            (Inactive, "activate", Failure, Activating, 31, Inactive),
            (Inactive, "activate", Error, Activating, 32, ErrorProcessing),
            (Active, "deactivate", Success, Deactivating, 40, Inactive),
            (Active, "deactivate", Failure, Deactivating, 41, Active),
            (
                Active,
                "deactivate",
                Error,
                Deactivating,
                42,
                ErrorProcessing,
            ),
            (
                Unconfigured,
                "shutdown",
                Success,
                ShuttingDown,
                50,
                Finalized,
            ),
            (Inactive, "shutdown", Failure, ShuttingDown, 51, Finalized),
            (Active, "shutdown", Error, ShuttingDown, 52, ErrorProcessing),
        ];
        for (from, label, result, via, rid, end) in cases {
            let mut m = at(from);
            let t = m.resolve(0, label).unwrap();
            let mut calls = Vec::new();
            let out = m.trigger(t, |cb| {
                calls.push(cb);
                match cb {
                    Callback::Error(_) => Success,
                    _ => result,
                }
            });
            let what = format!("{from} {label} {result:?}");
            assert_eq!(out.success, result == Success, "{what}");
            assert_eq!(out.steps[0].start, from, "{what}");
            assert_eq!(out.steps[0].goal, via, "{what}");
            assert_eq!(out.steps[0].transition_id, t.id(), "{what}");
            assert_eq!(out.steps[0].transition_label, label, "{what}");
            assert_eq!(out.steps[1].start, via, "{what}");
            assert_eq!(out.steps[1].goal, end, "{what}");
            assert_eq!(out.steps[1].transition_id, rid, "{what}");
            assert_eq!(out.steps[1].transition_label, result.label(), "{what}");
            if result == Error {
                // on_error succeeded: back to unconfigured.
                assert_eq!(out.steps.len(), 3, "{what}");
                assert_eq!(out.steps[2].transition_id, 60, "{what}");
                assert_eq!(out.steps[2].goal, Unconfigured, "{what}");
                assert_eq!(m.state(), Unconfigured, "{what}");
                assert_eq!(calls.last(), Some(&Callback::Error(via)), "{what}");
            } else {
                assert_eq!(out.steps.len(), 2, "{what}");
                assert_eq!(m.state(), end, "{what}");
                assert_eq!(calls.len(), 1, "{what}");
            }
        }
    }

    #[test]
    fn a_failed_or_erroneous_error_processing_finalizes() {
        for (on_error, id) in [(CallbackReturn::Failure, 61), (CallbackReturn::Error, 62)] {
            let mut m = at(State::Inactive);
            let t = m.resolve(0, "activate").unwrap();
            let out = m.trigger(t, |cb| match cb {
                Callback::Error(State::Activating) => on_error,
                _ => CallbackReturn::Error,
            });
            assert!(!out.success);
            let last = out.steps.last().unwrap();
            assert_eq!((last.transition_id, last.goal), (id, State::Finalized));
            assert_eq!(m.state(), State::Finalized);
            assert!(m.available().is_empty());
        }
    }

    #[test]
    fn every_invalid_transition_is_refused_naming_the_state_and_nothing_changes() {
        let all = ["configure", "cleanup", "activate", "deactivate", "shutdown"];
        for state in [
            State::Unconfigured,
            State::Inactive,
            State::Active,
            State::Finalized,
        ] {
            let m = at(state);
            let valid: Vec<&str> = labels(&m).iter().map(|(l, _)| *l).collect();
            for label in all.iter().filter(|l| !valid.contains(l)) {
                let e = m.resolve(0, label).unwrap_err();
                let msg = e.to_string();
                assert!(msg.contains(label) && msg.contains(state.label()), "{msg}");
                assert_eq!(m.state(), state);
            }
            // By id: every id 0..=99 but the valid ones.
            let valid_ids: Vec<u8> = labels(&m).iter().map(|(_, i)| *i).collect();
            for id in 0..=99u8 {
                assert_eq!(
                    m.resolve(id, "").is_ok(),
                    valid_ids.contains(&id),
                    "{state} {id}"
                );
            }
        }
        // A label wins over the id (rclcpp_lifecycle: `ros2 service call` leaves id 0).
        let m = at(State::Unconfigured);
        assert_eq!(m.resolve(3, "configure"), Ok(Transition::Configure));
        assert!(m.resolve(1, "activate").is_err());
        assert!(m.resolve(1, "nonsense").is_err());
        // A transition of another state, passed to trigger anyway, changes nothing.
        let mut m = at(State::Active);
        let out = m.trigger(Transition::Configure, |_| panic!("no callback runs"));
        assert!(!out.success && out.steps.is_empty());
        assert_eq!(m.state(), State::Active);
        let out = m.trigger(Transition::Shutdown(State::Inactive), |_| {
            panic!("no callback runs")
        });
        assert!(!out.success && out.steps.is_empty());
        assert_eq!(m.state(), State::Active);
    }

    #[test]
    fn a_full_cycle_runs_each_callback_once() {
        let mut m = StateMachine::new();
        let mut calls = Vec::new();
        for l in [
            "configure",
            "activate",
            "deactivate",
            "cleanup",
            "configure",
            "shutdown",
        ] {
            let t = m.resolve(0, l).unwrap();
            assert!(
                m.trigger(t, |cb| {
                    calls.push(cb);
                    CallbackReturn::Success
                })
                .success
            );
        }
        assert_eq!(
            calls,
            vec![
                Callback::Configure,
                Callback::Activate,
                Callback::Deactivate,
                Callback::Cleanup,
                Callback::Configure,
                Callback::Shutdown(State::Inactive),
            ]
        );
        assert_eq!(m.state(), State::Finalized);
    }
}
