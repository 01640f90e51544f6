//! `diagnostic_msgs`: `DiagnosticArray`, `DiagnosticStatus`, `KeyValue`.

use serde::{Deserialize, Serialize};

use crate::ros_message;
use crate::std_msgs::Header;

/// `diagnostic_msgs/msg/KeyValue`.
#[derive(Clone, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct KeyValue {
    pub key: String,
    pub value: String,
}

impl KeyValue {
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> KeyValue {
        KeyValue {
            key: key.into(),
            value: value.into(),
        }
    }
}

/// `diagnostic_msgs/msg/DiagnosticStatus`: the state of one component.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// `DiagnosticStatus::OK`, `WARN`, `ERROR` or `STALE`.
    pub level: u8,
    pub name: String,
    pub message: String,
    pub hardware_id: String,
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    pub const OK: u8 = 0;
    pub const WARN: u8 = 1;
    pub const ERROR: u8 = 2;
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/msg/DiagnosticArray` (what `/diagnostics` carries).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    pub header: Header,
    pub status: Vec<DiagnosticStatus>,
}

ros_message!(
    KeyValue,
    "diagnostic_msgs",
    "msg",
    "KeyValue",
    "string key\nstring value\n",
    []
);
ros_message!(
    DiagnosticStatus,
    "diagnostic_msgs",
    "msg",
    "DiagnosticStatus",
    "byte OK=0\n\
     byte WARN=1\n\
     byte ERROR=2\n\
     byte STALE=3\n\
     \n\
     byte level\n\
     string name\n\
     string message\n\
     string hardware_id\n\
     KeyValue[] values\n",
    [KeyValue]
);
ros_message!(
    DiagnosticArray,
    "diagnostic_msgs",
    "msg",
    "DiagnosticArray",
    "std_msgs/Header header\nDiagnosticStatus[] status\n",
    [Header, DiagnosticStatus]
);
