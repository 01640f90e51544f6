//! `lifecycle_msgs` (ROS 2 Jazzy): what a managed node's `~/change_state`,
//! `~/get_state`, `~/get_available_states`, `~/get_available_transitions` (and
//! `~/get_transition_graph`) services and its `~/transition_event` topic carry.
//! The constants are those of `State.msg` and `Transition.msg`.

use serde::{Deserialize, Serialize};

use crate::{ros_message, RosService};

/// `lifecycle_msgs/msg/State`: a state's id (`PRIMARY_STATE_*`,
/// `TRANSITION_STATE_*`) and label.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct State {
    pub id: u8,
    pub label: String,
}

impl State {
    pub const PRIMARY_STATE_UNKNOWN: u8 = 0;
    pub const PRIMARY_STATE_UNCONFIGURED: u8 = 1;
    pub const PRIMARY_STATE_INACTIVE: u8 = 2;
    pub const PRIMARY_STATE_ACTIVE: u8 = 3;
    pub const PRIMARY_STATE_FINALIZED: u8 = 4;
    pub const TRANSITION_STATE_CONFIGURING: u8 = 10;
    pub const TRANSITION_STATE_CLEANINGUP: u8 = 11;
    pub const TRANSITION_STATE_SHUTTINGDOWN: u8 = 12;
    pub const TRANSITION_STATE_ACTIVATING: u8 = 13;
    pub const TRANSITION_STATE_DEACTIVATING: u8 = 14;
    pub const TRANSITION_STATE_ERRORPROCESSING: u8 = 15;
}

/// `lifecycle_msgs/msg/Transition`: a transition's id and label.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Transition {
    pub id: u8,
    pub label: String,
}

impl Transition {
    pub const TRANSITION_CREATE: u8 = 0;
    pub const TRANSITION_CONFIGURE: u8 = 1;
    pub const TRANSITION_CLEANUP: u8 = 2;
    pub const TRANSITION_ACTIVATE: u8 = 3;
    pub const TRANSITION_DEACTIVATE: u8 = 4;
    pub const TRANSITION_UNCONFIGURED_SHUTDOWN: u8 = 5;
    pub const TRANSITION_INACTIVE_SHUTDOWN: u8 = 6;
    pub const TRANSITION_ACTIVE_SHUTDOWN: u8 = 7;
    pub const TRANSITION_DESTROY: u8 = 8;
    pub const TRANSITION_ON_CONFIGURE_SUCCESS: u8 = 10;
    pub const TRANSITION_ON_CONFIGURE_FAILURE: u8 = 11;
    pub const TRANSITION_ON_CONFIGURE_ERROR: u8 = 12;
    pub const TRANSITION_ON_CLEANUP_SUCCESS: u8 = 20;
    pub const TRANSITION_ON_CLEANUP_FAILURE: u8 = 21;
    pub const TRANSITION_ON_CLEANUP_ERROR: u8 = 22;
    pub const TRANSITION_ON_ACTIVATE_SUCCESS: u8 = 30;
    pub const TRANSITION_ON_ACTIVATE_FAILURE: u8 = 31;
    pub const TRANSITION_ON_ACTIVATE_ERROR: u8 = 32;
    pub const TRANSITION_ON_DEACTIVATE_SUCCESS: u8 = 40;
    pub const TRANSITION_ON_DEACTIVATE_FAILURE: u8 = 41;
    pub const TRANSITION_ON_DEACTIVATE_ERROR: u8 = 42;
    pub const TRANSITION_ON_SHUTDOWN_SUCCESS: u8 = 50;
    pub const TRANSITION_ON_SHUTDOWN_FAILURE: u8 = 51;
    pub const TRANSITION_ON_SHUTDOWN_ERROR: u8 = 52;
    pub const TRANSITION_ON_ERROR_SUCCESS: u8 = 60;
    pub const TRANSITION_ON_ERROR_FAILURE: u8 = 61;
    pub const TRANSITION_ON_ERROR_ERROR: u8 = 62;
    pub const TRANSITION_CALLBACK_SUCCESS: u8 = 97;
    pub const TRANSITION_CALLBACK_FAILURE: u8 = 98;
    pub const TRANSITION_CALLBACK_ERROR: u8 = 99;
}

/// `lifecycle_msgs/msg/TransitionDescription`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionDescription {
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}

/// `lifecycle_msgs/msg/TransitionEvent` (`~/transition_event`): `timestamp` in
/// nanoseconds of the system clock, as rcl_lifecycle stamps it.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TransitionEvent {
    pub timestamp: u64,
    pub transition: Transition,
    pub start_state: State,
    pub goal_state: State,
}

/// `lifecycle_msgs/srv/ChangeState_Request`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateRequest {
    pub transition: Transition,
}

/// `lifecycle_msgs/srv/ChangeState_Response`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ChangeStateResponse {
    pub success: bool,
}

/// `lifecycle_msgs/srv/GetState_Request` (no fields: the one placeholder byte).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetStateRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// `lifecycle_msgs/srv/GetState_Response`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetStateResponse {
    pub current_state: State,
}

/// `lifecycle_msgs/srv/GetAvailableStates_Request` (no fields).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableStatesRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// `lifecycle_msgs/srv/GetAvailableStates_Response`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableStatesResponse {
    pub available_states: Vec<State>,
}

/// `lifecycle_msgs/srv/GetAvailableTransitions_Request` (no fields).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// `lifecycle_msgs/srv/GetAvailableTransitions_Response`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct GetAvailableTransitionsResponse {
    pub available_transitions: Vec<TransitionDescription>,
}

macro_rules! service {
    ($srv:ident, $req:ty, $resp:ty, $name:literal, $text:literal) => {
        #[doc = concat!("`lifecycle_msgs/srv/", $name, "`.")]
        #[derive(Clone, Copy, Debug)]
        pub struct $srv;
        impl RosService for $srv {
            type Request = $req;
            type Response = $resp;
            const PACKAGE: &'static str = "lifecycle_msgs";
            const NAME: &'static str = $name;
            const TYPE_NAME: &'static str = concat!("lifecycle_msgs/srv/", $name);
            const SRV_TEXT: &'static str = $text;
        }
    };
}

service!(
    ChangeState,
    ChangeStateRequest,
    ChangeStateResponse,
    "ChangeState",
    "Transition transition\n---\nbool success\n"
);
service!(
    GetState,
    GetStateRequest,
    GetStateResponse,
    "GetState",
    "---\nState current_state\n"
);
service!(
    GetAvailableStates,
    GetAvailableStatesRequest,
    GetAvailableStatesResponse,
    "GetAvailableStates",
    "---\nState[] available_states\n"
);
service!(
    GetAvailableTransitions,
    GetAvailableTransitionsRequest,
    GetAvailableTransitionsResponse,
    "GetAvailableTransitions",
    "---\nTransitionDescription[] available_transitions\n"
);

ros_message!(
    State,
    "lifecycle_msgs",
    "msg",
    "State",
    "uint8 PRIMARY_STATE_UNKNOWN = 0\n\
     uint8 PRIMARY_STATE_UNCONFIGURED = 1\n\
     uint8 PRIMARY_STATE_INACTIVE = 2\n\
     uint8 PRIMARY_STATE_ACTIVE = 3\n\
     uint8 PRIMARY_STATE_FINALIZED = 4\n\
     uint8 TRANSITION_STATE_CONFIGURING = 10\n\
     uint8 TRANSITION_STATE_CLEANINGUP = 11\n\
     uint8 TRANSITION_STATE_SHUTTINGDOWN = 12\n\
     uint8 TRANSITION_STATE_ACTIVATING = 13\n\
     uint8 TRANSITION_STATE_DEACTIVATING = 14\n\
     uint8 TRANSITION_STATE_ERRORPROCESSING = 15\n\
     uint8 id\n\
     string label\n",
    []
);
ros_message!(
    Transition,
    "lifecycle_msgs",
    "msg",
    "Transition",
    "uint8 TRANSITION_CREATE = 0\n\
     uint8 TRANSITION_CONFIGURE = 1\n\
     uint8 TRANSITION_CLEANUP = 2\n\
     uint8 TRANSITION_ACTIVATE = 3\n\
     uint8 TRANSITION_DEACTIVATE = 4\n\
     uint8 TRANSITION_UNCONFIGURED_SHUTDOWN = 5\n\
     uint8 TRANSITION_INACTIVE_SHUTDOWN = 6\n\
     uint8 TRANSITION_ACTIVE_SHUTDOWN = 7\n\
     uint8 TRANSITION_DESTROY = 8\n\
     uint8 TRANSITION_ON_CONFIGURE_SUCCESS = 10\n\
     uint8 TRANSITION_ON_CONFIGURE_FAILURE = 11\n\
     uint8 TRANSITION_ON_CONFIGURE_ERROR = 12\n\
     uint8 TRANSITION_ON_CLEANUP_SUCCESS = 20\n\
     uint8 TRANSITION_ON_CLEANUP_FAILURE = 21\n\
     uint8 TRANSITION_ON_CLEANUP_ERROR = 22\n\
     uint8 TRANSITION_ON_ACTIVATE_SUCCESS = 30\n\
     uint8 TRANSITION_ON_ACTIVATE_FAILURE = 31\n\
     uint8 TRANSITION_ON_ACTIVATE_ERROR = 32\n\
     uint8 TRANSITION_ON_DEACTIVATE_SUCCESS = 40\n\
     uint8 TRANSITION_ON_DEACTIVATE_FAILURE = 41\n\
     uint8 TRANSITION_ON_DEACTIVATE_ERROR = 42\n\
     uint8 TRANSITION_ON_SHUTDOWN_SUCCESS = 50\n\
     uint8 TRANSITION_ON_SHUTDOWN_FAILURE = 51\n\
     uint8 TRANSITION_ON_SHUTDOWN_ERROR = 52\n\
     uint8 TRANSITION_ON_ERROR_SUCCESS = 60\n\
     uint8 TRANSITION_ON_ERROR_FAILURE = 61\n\
     uint8 TRANSITION_ON_ERROR_ERROR = 62\n\
     uint8 TRANSITION_CALLBACK_SUCCESS = 97\n\
     uint8 TRANSITION_CALLBACK_FAILURE = 98\n\
     uint8 TRANSITION_CALLBACK_ERROR = 99\n\
     uint8 id\n\
     string label\n",
    []
);
ros_message!(
    TransitionDescription,
    "lifecycle_msgs",
    "msg",
    "TransitionDescription",
    "Transition transition\n\
     State start_state\n\
     State goal_state\n",
    [Transition, State]
);
ros_message!(
    TransitionEvent,
    "lifecycle_msgs",
    "msg",
    "TransitionEvent",
    "uint64 timestamp\n\
     Transition transition\n\
     State start_state\n\
     State goal_state\n",
    [Transition, State]
);
ros_message!(
    ChangeStateRequest,
    "lifecycle_msgs",
    "srv",
    "ChangeState_Request",
    "Transition transition\n",
    [Transition]
);
ros_message!(
    ChangeStateResponse,
    "lifecycle_msgs",
    "srv",
    "ChangeState_Response",
    "bool success\n",
    []
);
ros_message!(
    GetStateRequest,
    "lifecycle_msgs",
    "srv",
    "GetState_Request",
    "",
    []
);
ros_message!(
    GetStateResponse,
    "lifecycle_msgs",
    "srv",
    "GetState_Response",
    "State current_state\n",
    [State]
);
ros_message!(
    GetAvailableStatesRequest,
    "lifecycle_msgs",
    "srv",
    "GetAvailableStates_Request",
    "",
    []
);
ros_message!(
    GetAvailableStatesResponse,
    "lifecycle_msgs",
    "srv",
    "GetAvailableStates_Response",
    "State[] available_states\n",
    [State]
);
ros_message!(
    GetAvailableTransitionsRequest,
    "lifecycle_msgs",
    "srv",
    "GetAvailableTransitions_Request",
    "",
    []
);
ros_message!(
    GetAvailableTransitionsResponse,
    "lifecycle_msgs",
    "srv",
    "GetAvailableTransitions_Response",
    "TransitionDescription[] available_transitions\n",
    [TransitionDescription]
);
