//! `std_srvs`: the `Trigger` service.

use serde::{Deserialize, Serialize};

use crate::{ros_message, RosService};

/// `std_srvs/srv/Trigger_Request`. The request has no fields; ROS 2 (rosidl)
/// gives every empty structure one `uint8 structure_needs_at_least_one_member`,
/// so it is one byte on the wire.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}

/// `std_srvs/srv/Trigger_Response`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    /// Whether the triggered action succeeded.
    pub success: bool,
    /// Informational, e.g. for error messages.
    pub message: String,
}

/// `std_srvs/srv/Trigger`.
#[derive(Clone, Copy, Debug)]
pub struct Trigger;

impl RosService for Trigger {
    type Request = TriggerRequest;
    type Response = TriggerResponse;
    const PACKAGE: &'static str = "std_srvs";
    const NAME: &'static str = "Trigger";
    const TYPE_NAME: &'static str = "std_srvs/srv/Trigger";
    const SRV_TEXT: &'static str = "---\nbool success\nstring message\n";
}

ros_message!(TriggerRequest, "std_srvs", "srv", "Trigger_Request", "", []);
ros_message!(
    TriggerResponse,
    "std_srvs",
    "srv",
    "Trigger_Response",
    "bool success\nstring message\n",
    []
);
