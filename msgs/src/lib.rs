//! LineMatch's ROS 2 wire types: serde structs field for field and in order as in
//! ROS 2 Jazzy, each with its `.msg` definition, plus the conversions to the core
//! types of `scan` ([`convert`]).
//!
//! | module | package | types |
//! |---|---|---|
//! | [`builtin_interfaces`] | `builtin_interfaces` | `Time`, `Duration` |
//! | [`std_msgs`] | `std_msgs` | `Header`, `ColorRGBA` |
//! | [`geometry_msgs`] | `geometry_msgs` | `Point`, `Vector3`, `Quaternion`, `Pose`, `Transform`, `TransformStamped` |
//! | [`sensor_msgs`] | `sensor_msgs` | `Image`, `CompressedImage`, `CameraInfo`, `RegionOfInterest`, `PointCloud2`, `PointField` |
//! | [`shape_msgs`] | `shape_msgs` | `Mesh`, `MeshTriangle` |
//! | [`tf2_msgs`] | `tf2_msgs` | `TFMessage` |
//! | [`visualization_msgs`] | `visualization_msgs` | `Marker`, `UVCoordinate`, `MeshFile` |
//! | [`diagnostic_msgs`] | `diagnostic_msgs` | `DiagnosticArray`, `DiagnosticStatus`, `KeyValue` |
//! | [`rosgraph_msgs`] | `rosgraph_msgs` | `Clock` |
//! | [`std_srvs`] | `std_srvs` | `Trigger` (`TriggerRequest`, `TriggerResponse`) |
//! | [`lifecycle_msgs`] | `lifecycle_msgs` | `State`, `Transition`, `TransitionDescription`, `TransitionEvent`, services `ChangeState`, `GetState`, `GetAvailableStates`, `GetAvailableTransitions` |
//! | [`linematch_msgs`] | `linematch_msgs` | `ScanEvent`, `FrameInfo`, `InspectionVerdict`, `Metric`, action `Scan` |
//!
//! Every message implements [`RosMessage`]: its full type name
//! (`sensor_msgs/msg/Image`), its definition text (the Jazzy `.msg` without
//! comments) and its dependencies, from which [`ros2msg_schema`] builds the schema
//! that rosbag2 writes into MCAP files. With the default feature `ros2-client`
//! every type also implements `ros2_client::Message`, and [`RosMessage`],
//! [`RosService`], [`RosAction`] give the `MessageTypeName`, `ServiceTypeName`,
//! `ActionTypeName` to pass to ros2-client 0.12.
//!
//! [`ground_truth`] carries a scan's ground truth (true flow, reference mesh) on
//! standard stamped messages.
//!
//! [`type_description`] builds the REP 2011 type description of each type from
//! those texts and [`type_hash`] its RIHS01 hash, the one Jazzy's RMWs advertise
//! and rosbag2 records per topic ([`RosMessage::type_hash`]).
//!
//! [`cdr`] encodes and decodes the payloads ros2-client (RustDDS) puts on the
//! wire: the encapsulation header `00 01 00 00` and little-endian CDR.
//!
//! Large byte arrays (`uint8[] data`) are `Vec<u8>` serialised with `serde_bytes`,
//! one length prefix and a block copy instead of a sequence of single bytes.

pub mod action_msgs;
pub mod builtin_interfaces;
pub mod cdr;
pub mod convert;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod ground_truth;
pub mod lifecycle_msgs;
pub mod linematch_msgs;
pub mod rcl_interfaces;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
pub mod shape_msgs;
pub mod std_msgs;
pub mod std_srvs;
pub mod tf2_msgs;
pub mod type_description;
pub mod type_hash;
pub mod visualization_msgs;

pub use cdr::{from_cdr_payload, to_cdr_payload, CdrError};
pub use convert::ConvertError;
pub use type_hash::TypeHash;

use std::fmt::Debug;

use serde::{de::DeserializeOwned, Serialize};

/// The line of 80 `=` that separates definitions in a `ros2msg` schema.
pub const SCHEMA_SEPARATOR: &str =
    "================================================================================";

/// The definition of one ROS 2 interface type: names, `.msg` text, dependencies.
#[derive(Debug)]
pub struct MessageDefinition {
    /// Package, e.g. `sensor_msgs`.
    pub package: &'static str,
    /// Interface kind: `msg`, or `srv` / `action` for the parts of services and actions.
    pub interface: &'static str,
    /// Type name inside the package, e.g. `Image` or `Trigger_Request`.
    pub name: &'static str,
    /// Full type name, e.g. `sensor_msgs/msg/Image`.
    pub type_name: &'static str,
    /// The name used in `MSG:` lines of a schema: `sensor_msgs/Image` (no `/msg/`).
    pub schema_name: &'static str,
    /// The Jazzy definition text (comments stripped), one field or constant per line.
    pub text: &'static str,
    /// The message types its fields use directly, in order of first use.
    pub dependencies: &'static [&'static MessageDefinition],
}

impl MessageDefinition {
    /// Every message type this one depends on, directly or not, once each, in the
    /// order rosbag2 writes them (depth first, in field order).
    pub fn all_dependencies(&self) -> Vec<&'static MessageDefinition> {
        fn visit(def: &MessageDefinition, seen: &mut Vec<&'static MessageDefinition>, root: &str) {
            for dep in def.dependencies {
                if dep.type_name != root && !seen.iter().any(|s| s.type_name == dep.type_name) {
                    seen.push(dep);
                    visit(dep, seen, root);
                }
            }
        }
        let mut seen = Vec::new();
        visit(self, &mut seen, self.type_name);
        seen
    }
}

/// Builds the rosbag2 / MCAP `ros2msg` schema of `def`: its text, then for each
/// dependency (recursively, once each) a line of 80 `=`, `MSG: pkg/Name` and the
/// dependency's text.
///
/// ```
/// use msgs::{ros2msg_schema, RosMessage, std_msgs::Header};
/// let s = ros2msg_schema(Header::DEFINITION);
/// assert_eq!(
///     s,
///     format!(
///         "builtin_interfaces/Time stamp\nstring frame_id\n{}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n",
///         "=".repeat(80)
///     )
/// );
/// ```
pub fn ros2msg_schema(def: &MessageDefinition) -> String {
    let mut out = String::new();
    push_text(&mut out, def.text);
    for dep in def.all_dependencies() {
        out.push_str(SCHEMA_SEPARATOR);
        out.push('\n');
        out.push_str("MSG: ");
        out.push_str(dep.schema_name);
        out.push('\n');
        push_text(&mut out, dep.text);
    }
    out
}

fn push_text(out: &mut String, text: &str) {
    let t = text.trim_end_matches('\n');
    if !t.is_empty() {
        out.push_str(t);
        out.push('\n');
    }
}

/// A ROS 2 message type: serde-serialisable in field order, with its definition.
pub trait RosMessage: Serialize + DeserializeOwned + Clone + Debug + PartialEq + Default {
    /// Names, text and dependencies.
    const DEFINITION: &'static MessageDefinition;
    /// Full type name, e.g. `sensor_msgs/msg/Image`.
    const TYPE_NAME: &'static str = Self::DEFINITION.type_name;
    /// The `.msg` text (Jazzy, comments stripped).
    const MSG_TEXT: &'static str = Self::DEFINITION.text;

    /// Every dependency (direct or not, once each, in schema order) as
    /// `(schema name such as "std_msgs/Header", its .msg text)`.
    fn dependencies() -> Vec<(&'static str, &'static str)> {
        Self::DEFINITION
            .all_dependencies()
            .into_iter()
            .map(|d| (d.schema_name, d.text))
            .collect()
    }

    /// The rosbag2 / MCAP `ros2msg` schema text (see [`ros2msg_schema`]).
    fn schema_text() -> String {
        ros2msg_schema(Self::DEFINITION)
    }

    /// The RIHS01 type hash (REP 2011) of this type, as ROS 2 Jazzy computes it
    /// (see [`type_hash`]).
    fn type_hash() -> Result<TypeHash, type_description::DescriptionError> {
        type_hash::type_hash(Self::DEFINITION)
    }

    /// `(package, type)` as ros2-client's `MessageTypeName::new` takes them,
    /// e.g. `("sensor_msgs", "Image")`.
    fn type_name_parts() -> (&'static str, &'static str) {
        (Self::DEFINITION.package, Self::DEFINITION.name)
    }

    /// The ros2-client type name for topics of this type (messages of kind `msg`;
    /// the parts of services and actions are named through [`RosService`] and
    /// [`RosAction`]).
    #[cfg(feature = "ros2-client")]
    fn message_type_name() -> ros2_client::MessageTypeName {
        ros2_client::MessageTypeName::new(Self::DEFINITION.package, Self::DEFINITION.name)
    }
}

/// A ROS 2 service type: request and response messages.
pub trait RosService {
    type Request: RosMessage;
    type Response: RosMessage;
    /// Package, e.g. `std_srvs`.
    const PACKAGE: &'static str;
    /// Service name inside the package, e.g. `Trigger`.
    const NAME: &'static str;
    /// Full type name, e.g. `std_srvs/srv/Trigger`.
    const TYPE_NAME: &'static str;
    /// The `.srv` text: request, `---`, response.
    const SRV_TEXT: &'static str;

    /// The ros2-client service type name.
    #[cfg(feature = "ros2-client")]
    fn service_type_name() -> ros2_client::ServiceTypeName {
        ros2_client::ServiceTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

/// A ROS 2 action type: goal, result and feedback messages.
pub trait RosAction {
    type Goal: RosMessage;
    type Result: RosMessage;
    type Feedback: RosMessage;
    /// Package, e.g. `linematch_msgs`.
    const PACKAGE: &'static str;
    /// Action name inside the package, e.g. `Scan`.
    const NAME: &'static str;
    /// Full type name, e.g. `linematch_msgs/action/Scan`.
    const TYPE_NAME: &'static str;
    /// The `.action` text: goal, `---`, result, `---`, feedback.
    const ACTION_TEXT: &'static str;

    /// The ros2-client action type name.
    #[cfg(feature = "ros2-client")]
    fn action_type_name() -> ros2_client::ActionTypeName {
        ros2_client::ActionTypeName::new(Self::PACKAGE, Self::NAME)
    }
}

/// Implements [`RosMessage`] (and `ros2_client::Message`) for a type:
/// `ros_message!(Type, "pkg", "msg", "Name", TEXT, [Dep1, Dep2])`.
macro_rules! ros_message {
    ($ty:ty, $pkg:literal, $iface:literal, $name:literal, $text:expr, [$($dep:ty),* $(,)?]) => {
        impl $crate::RosMessage for $ty {
            const DEFINITION: &'static $crate::MessageDefinition = &$crate::MessageDefinition {
                package: $pkg,
                interface: $iface,
                name: $name,
                type_name: concat!($pkg, "/", $iface, "/", $name),
                schema_name: concat!($pkg, "/", $name),
                text: $text,
                dependencies: &[$(<$dep as $crate::RosMessage>::DEFINITION),*],
            };
        }
        #[cfg(feature = "ros2-client")]
        impl ros2_client::Message for $ty {}
    };
}
pub(crate) use ros_message;

/// Every message type of this crate, as definitions (for schema registries and tests).
pub fn all_definitions() -> Vec<&'static MessageDefinition> {
    vec![
        builtin_interfaces::Time::DEFINITION,
        builtin_interfaces::Duration::DEFINITION,
        std_msgs::Header::DEFINITION,
        std_msgs::ColorRGBA::DEFINITION,
        geometry_msgs::Point::DEFINITION,
        geometry_msgs::Vector3::DEFINITION,
        geometry_msgs::Quaternion::DEFINITION,
        geometry_msgs::Pose::DEFINITION,
        geometry_msgs::Transform::DEFINITION,
        geometry_msgs::TransformStamped::DEFINITION,
        sensor_msgs::Image::DEFINITION,
        sensor_msgs::CompressedImage::DEFINITION,
        sensor_msgs::RegionOfInterest::DEFINITION,
        sensor_msgs::CameraInfo::DEFINITION,
        sensor_msgs::PointField::DEFINITION,
        sensor_msgs::PointCloud2::DEFINITION,
        shape_msgs::MeshTriangle::DEFINITION,
        shape_msgs::Mesh::DEFINITION,
        tf2_msgs::TFMessage::DEFINITION,
        visualization_msgs::UVCoordinate::DEFINITION,
        visualization_msgs::MeshFile::DEFINITION,
        visualization_msgs::Marker::DEFINITION,
        diagnostic_msgs::KeyValue::DEFINITION,
        diagnostic_msgs::DiagnosticStatus::DEFINITION,
        diagnostic_msgs::DiagnosticArray::DEFINITION,
        rosgraph_msgs::Clock::DEFINITION,
        std_srvs::TriggerRequest::DEFINITION,
        std_srvs::TriggerResponse::DEFINITION,
        lifecycle_msgs::State::DEFINITION,
        lifecycle_msgs::Transition::DEFINITION,
        lifecycle_msgs::TransitionDescription::DEFINITION,
        lifecycle_msgs::TransitionEvent::DEFINITION,
        lifecycle_msgs::ChangeStateRequest::DEFINITION,
        lifecycle_msgs::ChangeStateResponse::DEFINITION,
        lifecycle_msgs::GetStateRequest::DEFINITION,
        lifecycle_msgs::GetStateResponse::DEFINITION,
        lifecycle_msgs::GetAvailableStatesRequest::DEFINITION,
        lifecycle_msgs::GetAvailableStatesResponse::DEFINITION,
        lifecycle_msgs::GetAvailableTransitionsRequest::DEFINITION,
        lifecycle_msgs::GetAvailableTransitionsResponse::DEFINITION,
        linematch_msgs::ScanEvent::DEFINITION,
        linematch_msgs::FrameInfo::DEFINITION,
        linematch_msgs::Metric::DEFINITION,
        linematch_msgs::InspectionVerdict::DEFINITION,
        linematch_msgs::ScanGoal::DEFINITION,
        linematch_msgs::ScanResult::DEFINITION,
        linematch_msgs::ScanFeedback::DEFINITION,
    ]
}
