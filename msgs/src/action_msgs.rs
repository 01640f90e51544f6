//! The types ROS 2 actions are made of, as definitions only (texts for type
//! descriptions and RIHS01 hashes; ros2-client brings its own Rust types for
//! them): `unique_identifier_msgs/msg/UUID`, `action_msgs`' `GoalInfo`,
//! `GoalStatus`, `GoalStatusArray` and the `CancelGoal` service's parts, and
//! [`ActionParts`], the five messages rosidl derives from an action's goal,
//! result and feedback (`Name_SendGoal_Request` …), with [`action_parts!`].
//!
//! Texts are ROS 2 Jazzy's (constants kept, comments stripped). The endpoints of
//! an action carry these types' hashes in discovery (docs/nodes.md, "Type
//! hashes in discovery").
//!
//! ```
//! use msgs::action_msgs::{GOAL_STATUS_ARRAY, SCAN_PARTS};
//! use msgs::type_description::describe;
//! let d = describe(&GOAL_STATUS_ARRAY).unwrap();
//! let names: Vec<&str> = d.referenced_type_descriptions.iter().map(|t| t.type_name.as_str()).collect();
//! assert_eq!(names, ["action_msgs/msg/GoalInfo", "action_msgs/msg/GoalStatus",
//!     "builtin_interfaces/msg/Time", "unique_identifier_msgs/msg/UUID"]);
//! let goal = describe(&SCAN_PARTS.send_goal_request).unwrap();
//! assert_eq!(goal.type_description.type_name, "linematch_msgs/action/Scan_SendGoal_Request");
//! assert_eq!(goal.type_description.fields[1].field_type.nested_type_name, "linematch_msgs/action/Scan_Goal");
//! ```

use crate::builtin_interfaces::Time;
use crate::linematch_msgs::{ScanFeedback, ScanGoal, ScanResult};
use crate::{MessageDefinition, RosMessage};

/// `unique_identifier_msgs/msg/UUID`.
pub static UUID: MessageDefinition = MessageDefinition {
    package: "unique_identifier_msgs",
    interface: "msg",
    name: "UUID",
    type_name: "unique_identifier_msgs/msg/UUID",
    schema_name: "unique_identifier_msgs/UUID",
    text: "uint8[16] uuid\n",
    dependencies: &[],
};

/// `action_msgs/msg/GoalInfo`.
pub static GOAL_INFO: MessageDefinition = MessageDefinition {
    package: "action_msgs",
    interface: "msg",
    name: "GoalInfo",
    type_name: "action_msgs/msg/GoalInfo",
    schema_name: "action_msgs/GoalInfo",
    text: "unique_identifier_msgs/UUID goal_id\nbuiltin_interfaces/Time stamp\n",
    dependencies: &[&UUID, Time::DEFINITION],
};

/// `action_msgs/msg/GoalStatus`.
pub static GOAL_STATUS: MessageDefinition = MessageDefinition {
    package: "action_msgs",
    interface: "msg",
    name: "GoalStatus",
    type_name: "action_msgs/msg/GoalStatus",
    schema_name: "action_msgs/GoalStatus",
    text: "int8 STATUS_UNKNOWN   = 0\n\
           int8 STATUS_ACCEPTED  = 1\n\
           int8 STATUS_EXECUTING = 2\n\
           int8 STATUS_CANCELING = 3\n\
           int8 STATUS_SUCCEEDED = 4\n\
           int8 STATUS_CANCELED  = 5\n\
           int8 STATUS_ABORTED   = 6\n\
           GoalInfo goal_info\n\
           int8 status\n",
    dependencies: &[&GOAL_INFO],
};

/// `action_msgs/msg/GoalStatusArray`: what an action server publishes on
/// `_action/status`.
pub static GOAL_STATUS_ARRAY: MessageDefinition = MessageDefinition {
    package: "action_msgs",
    interface: "msg",
    name: "GoalStatusArray",
    type_name: "action_msgs/msg/GoalStatusArray",
    schema_name: "action_msgs/GoalStatusArray",
    text: "GoalStatus[] status_list\n",
    dependencies: &[&GOAL_STATUS],
};

/// `action_msgs/srv/CancelGoal_Request` (the `_action/cancel_goal` service).
pub static CANCEL_GOAL_REQUEST: MessageDefinition = MessageDefinition {
    package: "action_msgs",
    interface: "srv",
    name: "CancelGoal_Request",
    type_name: "action_msgs/srv/CancelGoal_Request",
    schema_name: "action_msgs/CancelGoal_Request",
    text: "GoalInfo goal_info\n",
    dependencies: &[&GOAL_INFO],
};

/// `action_msgs/srv/CancelGoal_Response`.
pub static CANCEL_GOAL_RESPONSE: MessageDefinition = MessageDefinition {
    package: "action_msgs",
    interface: "srv",
    name: "CancelGoal_Response",
    type_name: "action_msgs/srv/CancelGoal_Response",
    schema_name: "action_msgs/CancelGoal_Response",
    text: "int8 ERROR_NONE=0\n\
           int8 ERROR_REJECTED=1\n\
           int8 ERROR_UNKNOWN_GOAL_ID=2\n\
           int8 ERROR_GOAL_TERMINATED=3\n\
           int8 return_code\n\
           action_msgs/GoalInfo[] goals_canceling\n",
    dependencies: &[&GOAL_INFO],
};

/// The five messages rosidl derives from an action `pkg/action/Name`
/// (rosidl_parser's action expansion), carried by its services and feedback
/// topic: `Name_SendGoal_Request` {goal_id, goal}, `Name_SendGoal_Response`
/// {accepted, stamp}, `Name_GetResult_Request` {goal_id},
/// `Name_GetResult_Response` {status, result}, `Name_FeedbackMessage`
/// {goal_id, feedback}.
#[derive(Debug)]
pub struct ActionParts {
    pub send_goal_request: MessageDefinition,
    pub send_goal_response: MessageDefinition,
    pub get_result_request: MessageDefinition,
    pub get_result_response: MessageDefinition,
    pub feedback_message: MessageDefinition,
}

impl ActionParts {
    /// The five definitions.
    pub fn all(&'static self) -> [&'static MessageDefinition; 5] {
        [
            &self.send_goal_request,
            &self.send_goal_response,
            &self.get_result_request,
            &self.get_result_response,
            &self.feedback_message,
        ]
    }
}

/// `action_parts!("pkg", "Name", GOAL_DEF, RESULT_DEF, FEEDBACK_DEF)`: the
/// [`ActionParts`] of the action `pkg/action/Name`, whose goal, result and
/// feedback definitions (`&'static MessageDefinition`, named `Name_Goal` …) are
/// given.
#[macro_export]
macro_rules! action_parts {
    ($pkg:literal, $name:literal, $goal:expr, $result:expr, $feedback:expr) => {
        $crate::action_msgs::ActionParts {
            send_goal_request: $crate::MessageDefinition {
                package: $pkg,
                interface: "action",
                name: concat!($name, "_SendGoal_Request"),
                type_name: concat!($pkg, "/action/", $name, "_SendGoal_Request"),
                schema_name: concat!($pkg, "/", $name, "_SendGoal_Request"),
                text: concat!(
                    "unique_identifier_msgs/UUID goal_id\n",
                    $pkg,
                    "/action/",
                    $name,
                    "_Goal goal\n"
                ),
                dependencies: &[&$crate::action_msgs::UUID, $goal],
            },
            send_goal_response: $crate::MessageDefinition {
                package: $pkg,
                interface: "action",
                name: concat!($name, "_SendGoal_Response"),
                type_name: concat!($pkg, "/action/", $name, "_SendGoal_Response"),
                schema_name: concat!($pkg, "/", $name, "_SendGoal_Response"),
                text: "bool accepted\nbuiltin_interfaces/Time stamp\n",
                dependencies: &[
                    <$crate::builtin_interfaces::Time as $crate::RosMessage>::DEFINITION,
                ],
            },
            get_result_request: $crate::MessageDefinition {
                package: $pkg,
                interface: "action",
                name: concat!($name, "_GetResult_Request"),
                type_name: concat!($pkg, "/action/", $name, "_GetResult_Request"),
                schema_name: concat!($pkg, "/", $name, "_GetResult_Request"),
                text: "unique_identifier_msgs/UUID goal_id\n",
                dependencies: &[&$crate::action_msgs::UUID],
            },
            get_result_response: $crate::MessageDefinition {
                package: $pkg,
                interface: "action",
                name: concat!($name, "_GetResult_Response"),
                type_name: concat!($pkg, "/action/", $name, "_GetResult_Response"),
                schema_name: concat!($pkg, "/", $name, "_GetResult_Response"),
                text: concat!("int8 status\n", $pkg, "/action/", $name, "_Result result\n"),
                dependencies: &[$result],
            },
            feedback_message: $crate::MessageDefinition {
                package: $pkg,
                interface: "action",
                name: concat!($name, "_FeedbackMessage"),
                type_name: concat!($pkg, "/action/", $name, "_FeedbackMessage"),
                schema_name: concat!($pkg, "/", $name, "_FeedbackMessage"),
                text: concat!(
                    "unique_identifier_msgs/UUID goal_id\n",
                    $pkg,
                    "/action/",
                    $name,
                    "_Feedback feedback\n"
                ),
                dependencies: &[&$crate::action_msgs::UUID, $feedback],
            },
        }
    };
}

/// The parts of `linematch_msgs/action/Scan` (the `~/scan` action).
pub static SCAN_PARTS: ActionParts = action_parts!(
    "linematch_msgs",
    "Scan",
    ScanGoal::DEFINITION,
    ScanResult::DEFINITION,
    ScanFeedback::DEFINITION
);

/// Every definition of this module: the action plumbing types, then the Scan
/// action's parts.
pub fn definitions() -> Vec<&'static MessageDefinition> {
    let mut all = vec![
        &UUID,
        &GOAL_INFO,
        &GOAL_STATUS,
        &GOAL_STATUS_ARRAY,
        &CANCEL_GOAL_REQUEST,
        &CANCEL_GOAL_RESPONSE,
    ];
    all.extend(SCAN_PARTS.all());
    all
}
