//! The publishers' QoS as rosbag2 writes it into a channel's `offered_qos_profiles`
//! metadata: a YAML list of maps (history, depth, reliability, durability, deadline,
//! lifespan, liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions;
//! enums as lowercase strings, "infinite" durations as sec 9223372036 nsec 854775807).

use serde::{Deserialize, Serialize};

use crate::BagError;

/// History kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum History {
    KeepLast,
    KeepAll,
    SystemDefault,
    Unknown,
}

/// Reliability kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reliability {
    Reliable,
    BestEffort,
    SystemDefault,
    Unknown,
}

/// Durability kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Durability {
    Volatile,
    TransientLocal,
    SystemDefault,
    Unknown,
}

/// A duration as rosbag2 writes it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct RosDuration {
    pub sec: i64,
    pub nsec: u64,
}

/// rosbag2's "infinite" duration (`RMW_DURATION_INFINITE`).
pub const INFINITE: RosDuration = RosDuration {
    sec: 9_223_372_036,
    nsec: 854_775_807,
};

/// One offered QoS profile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QosDesc {
    pub history: History,
    pub depth: u32,
    pub reliability: Reliability,
    pub durability: Durability,
    #[serde(default = "infinite")]
    pub deadline: RosDuration,
    #[serde(default = "infinite")]
    pub lifespan: RosDuration,
    #[serde(default = "automatic")]
    pub liveliness: String,
    #[serde(default = "infinite")]
    pub liveliness_lease_duration: RosDuration,
    #[serde(default)]
    pub avoid_ros_namespace_conventions: bool,
}

fn infinite() -> RosDuration {
    INFINITE
}
fn automatic() -> String {
    "automatic".into()
}

impl QosDesc {
    /// Reliable, volatile, keep last `depth`.
    pub fn reliable(depth: u32) -> QosDesc {
        QosDesc {
            history: History::KeepLast,
            depth,
            reliability: Reliability::Reliable,
            durability: Durability::Volatile,
            deadline: INFINITE,
            lifespan: INFINITE,
            liveliness: automatic(),
            liveliness_lease_duration: INFINITE,
            avoid_ros_namespace_conventions: false,
        }
    }

    /// Reliable, transient local, keep last `depth` (latched topics such as `/tf_static`).
    pub fn latched(depth: u32) -> QosDesc {
        QosDesc {
            durability: Durability::TransientLocal,
            ..QosDesc::reliable(depth)
        }
    }

    /// The `offered_qos_profiles` YAML of publishers offering these profiles.
    ///
    /// ```
    /// let y = bag::qos::QosDesc::to_yaml(&[bag::QosDesc::latched(1)]).unwrap();
    /// assert!(y.starts_with("- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: transient_local\n"));
    /// assert_eq!(bag::QosDesc::from_yaml(&y).unwrap(), vec![bag::QosDesc::latched(1)]);
    /// ```
    pub fn to_yaml(profiles: &[QosDesc]) -> Result<String, BagError> {
        serde_yaml_ng::to_string(profiles)
            .map_err(|e| BagError::Invalid(format!("QoS profile: {e}")))
    }

    /// Parses `offered_qos_profiles` (an empty string is no profile).
    pub fn from_yaml(text: &str) -> Result<Vec<QosDesc>, BagError> {
        if text.trim().is_empty() || text.trim() == "[]" {
            return Ok(Vec::new());
        }
        serde_yaml_ng::from_str(text)
            .map_err(|e| BagError::Invalid(format!("offered_qos_profiles: {e}")))
    }
}
