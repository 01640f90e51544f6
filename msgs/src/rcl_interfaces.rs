//! The rcl_interfaces types of the parameter services, `/parameter_events` and
//! `/rosout`, as definitions only (texts for type descriptions and RIHS01
//! hashes, so those endpoints carry their type hashes in discovery; the Rust
//! types on the wire are ros2-client's). Texts are ROS 2 Jazzy's, comments
//! stripped.
//!
//! ```
//! use msgs::rcl_interfaces::{definitions, PARAMETER_EVENT};
//! use msgs::type_description::describe;
//! let d = describe(&PARAMETER_EVENT).unwrap();
//! assert_eq!(d.type_description.fields.len(), 5);
//! assert_eq!(d.referenced_type_descriptions.len(), 3); // Time, Parameter, ParameterValue
//! assert_eq!(definitions().len(), 21);
//! ```

use crate::builtin_interfaces::Time;
use crate::{MessageDefinition, RosMessage};

macro_rules! def {
    ($ident:ident, $iface:literal, $name:literal, $text:expr, [$($dep:expr),* $(,)?]) => {
        #[doc = concat!("`rcl_interfaces/", $iface, "/", $name, "`.")]
        pub static $ident: MessageDefinition = MessageDefinition {
            package: "rcl_interfaces",
            interface: $iface,
            name: $name,
            type_name: concat!("rcl_interfaces/", $iface, "/", $name),
            schema_name: concat!("rcl_interfaces/", $name),
            text: $text,
            dependencies: &[$($dep),*],
        };
    };
}

def!(
    PARAMETER_VALUE,
    "msg",
    "ParameterValue",
    "uint8 type\n\
     bool bool_value\n\
     int64 integer_value\n\
     float64 double_value\n\
     string string_value\n\
     byte[] byte_array_value\n\
     bool[] bool_array_value\n\
     int64[] integer_array_value\n\
     float64[] double_array_value\n\
     string[] string_array_value\n",
    []
);
def!(
    PARAMETER,
    "msg",
    "Parameter",
    "string name\nParameterValue value\n",
    [&PARAMETER_VALUE]
);
def!(
    FLOATING_POINT_RANGE,
    "msg",
    "FloatingPointRange",
    "float64 from_value\nfloat64 to_value\nfloat64 step\n",
    []
);
def!(
    INTEGER_RANGE,
    "msg",
    "IntegerRange",
    "int64 from_value\nint64 to_value\nuint64 step\n",
    []
);
def!(
    PARAMETER_DESCRIPTOR,
    "msg",
    "ParameterDescriptor",
    "string name\n\
     uint8 type\n\
     string description\n\
     string additional_constraints\n\
     bool read_only false\n\
     bool dynamic_typing false\n\
     FloatingPointRange[<=1] floating_point_range\n\
     IntegerRange[<=1] integer_range\n",
    [&FLOATING_POINT_RANGE, &INTEGER_RANGE]
);
def!(
    SET_PARAMETERS_RESULT,
    "msg",
    "SetParametersResult",
    "bool successful\nstring reason\n",
    []
);
def!(
    LIST_PARAMETERS_RESULT,
    "msg",
    "ListParametersResult",
    "string[] names\nstring[] prefixes\n",
    []
);
def!(
    PARAMETER_EVENT,
    "msg",
    "ParameterEvent",
    "builtin_interfaces/Time stamp\n\
     string node\n\
     Parameter[] new_parameters\n\
     Parameter[] changed_parameters\n\
     Parameter[] deleted_parameters\n",
    [Time::DEFINITION, &PARAMETER]
);
def!(
    LOG,
    "msg",
    "Log",
    "byte DEBUG=10\n\
     byte INFO=20\n\
     byte WARN=30\n\
     byte ERROR=40\n\
     byte FATAL=50\n\
     builtin_interfaces/Time stamp\n\
     uint8 level\n\
     string name\n\
     string msg\n\
     string file\n\
     string function\n\
     uint32 line\n",
    [Time::DEFINITION]
);
def!(
    LIST_PARAMETERS_REQUEST,
    "srv",
    "ListParameters_Request",
    "uint64 DEPTH_RECURSIVE=0\nstring[] prefixes\nuint64 depth\n",
    []
);
def!(
    LIST_PARAMETERS_RESPONSE,
    "srv",
    "ListParameters_Response",
    "rcl_interfaces/ListParametersResult result\n",
    [&LIST_PARAMETERS_RESULT]
);
def!(
    GET_PARAMETERS_REQUEST,
    "srv",
    "GetParameters_Request",
    "string[] names\n",
    []
);
def!(
    GET_PARAMETERS_RESPONSE,
    "srv",
    "GetParameters_Response",
    "rcl_interfaces/ParameterValue[] values\n",
    [&PARAMETER_VALUE]
);
def!(
    GET_PARAMETER_TYPES_REQUEST,
    "srv",
    "GetParameterTypes_Request",
    "string[] names\n",
    []
);
def!(
    GET_PARAMETER_TYPES_RESPONSE,
    "srv",
    "GetParameterTypes_Response",
    "uint8[] types\n",
    []
);
def!(
    DESCRIBE_PARAMETERS_REQUEST,
    "srv",
    "DescribeParameters_Request",
    "string[] names\n",
    []
);
def!(
    DESCRIBE_PARAMETERS_RESPONSE,
    "srv",
    "DescribeParameters_Response",
    "rcl_interfaces/ParameterDescriptor[] descriptors\n",
    [&PARAMETER_DESCRIPTOR]
);
def!(
    SET_PARAMETERS_REQUEST,
    "srv",
    "SetParameters_Request",
    "rcl_interfaces/Parameter[] parameters\n",
    [&PARAMETER]
);
def!(
    SET_PARAMETERS_RESPONSE,
    "srv",
    "SetParameters_Response",
    "rcl_interfaces/SetParametersResult[] results\n",
    [&SET_PARAMETERS_RESULT]
);
def!(
    SET_PARAMETERS_ATOMICALLY_REQUEST,
    "srv",
    "SetParametersAtomically_Request",
    "rcl_interfaces/Parameter[] parameters\n",
    [&PARAMETER]
);
def!(
    SET_PARAMETERS_ATOMICALLY_RESPONSE,
    "srv",
    "SetParametersAtomically_Response",
    "rcl_interfaces/SetParametersResult result\n",
    [&SET_PARAMETERS_RESULT]
);

/// Every definition of this module: the messages, then the parameter services'
/// requests and responses.
pub fn definitions() -> Vec<&'static MessageDefinition> {
    vec![
        &PARAMETER_VALUE,
        &PARAMETER,
        &FLOATING_POINT_RANGE,
        &INTEGER_RANGE,
        &PARAMETER_DESCRIPTOR,
        &SET_PARAMETERS_RESULT,
        &LIST_PARAMETERS_RESULT,
        &PARAMETER_EVENT,
        &LOG,
        &LIST_PARAMETERS_REQUEST,
        &LIST_PARAMETERS_RESPONSE,
        &GET_PARAMETERS_REQUEST,
        &GET_PARAMETERS_RESPONSE,
        &GET_PARAMETER_TYPES_REQUEST,
        &GET_PARAMETER_TYPES_RESPONSE,
        &DESCRIBE_PARAMETERS_REQUEST,
        &DESCRIBE_PARAMETERS_RESPONSE,
        &SET_PARAMETERS_REQUEST,
        &SET_PARAMETERS_RESPONSE,
        &SET_PARAMETERS_ATOMICALLY_REQUEST,
        &SET_PARAMETERS_ATOMICALLY_RESPONSE,
    ]
}
