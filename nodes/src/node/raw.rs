//! Topics handled as CDR payloads of a type named at run time (the recorder and
//! the player): one dispatch over every type of [`msgs`], raw subscriptions and
//! publishers, and the QoS of each topic as rosbag2 describes it.

use msgs::RosMessage;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Publisher, QosProfile, Subscription};
use std::time::Duration;

use super::ros::{create_topic, topic_name, RosNode};
use super::{topics, NodeError};

/// The QoS each of the suite's topics is offered with (see docs/nodes.md): the one
/// table that both the nodes' publishers ([`super::ros::qos_for`]) and the bags'
/// `offered_qos_profiles` come from.
pub fn qos_desc_for(topic: &str) -> bag::QosDesc {
    match topic {
        topics::TF_STATIC | topics::LEFT_INFO | topics::RIGHT_INFO | topics::PROJECTOR_INFO => {
            bag::QosDesc::latched(1)
        }
        topics::LEFT_IMAGE | topics::RIGHT_IMAGE => bag::QosDesc::reliable(64),
        // Viewers' stream: a late or slow viewer loses frames, never the pipeline.
        topics::LEFT_PREVIEW | topics::RIGHT_PREVIEW => bag::QosDesc {
            reliability: bag::qos::Reliability::BestEffort,
            ..bag::QosDesc::reliable(4)
        },
        topics::FRAME_INFO => bag::QosDesc::reliable(256),
        topics::SCAN_EVENTS | topics::SCAN_ENDS | topics::VERDICT => bag::QosDesc::reliable(32),
        // Published once per scan, at START: transient local, so a measuring node
        // whose reader matches after START (discovery across hosts can take
        // seconds) still gets the scan's truth while the capture lives.
        topics::GT_FLOW | topics::GT_MESH => bag::QosDesc::latched(4),
        // rclcpp::ClockQoS (what rclcpp's TimeSource reads and rosbag2's player
        // writes /clock with): best effort, keep last 1.
        topics::CLOCK => bag::QosDesc {
            reliability: bag::qos::Reliability::BestEffort,
            ..bag::QosDesc::reliable(1)
        },
        _ => bag::QosDesc::reliable(4),
    }
}

/// The QoS a player offers on `name` for a recording made with `recorded`: the
/// recorded profile, made transient local where the suite's readers of that
/// topic ask for it ([`qos_desc_for`] of the name's last segments). A transient
/// local writer matches volatile readers too, so the floor loses no match, and
/// a bag recorded before a topic became latched still reaches today's readers
/// (a transient-local reader does not match a volatile writer).
pub fn played_qos(name: &str, recorded: &bag::QosDesc) -> bag::QosDesc {
    let suite = [
        topics::TF_STATIC,
        topics::LEFT_INFO,
        topics::RIGHT_INFO,
        topics::PROJECTOR_INFO,
        topics::GT_FLOW,
        topics::GT_MESH,
    ]
    .into_iter()
    .find(|t| name == *t || name.ends_with(&format!("/{}", t.trim_start_matches('/'))));
    match suite.map(qos_desc_for) {
        Some(d) if d.durability == bag::qos::Durability::TransientLocal => bag::QosDesc {
            durability: bag::qos::Durability::TransientLocal,
            ..recorded.clone()
        },
        _ => recorded.clone(),
    }
}

/// A ros2-client QoS profile from a rosbag2 description (unknown and system-default
/// kinds become reliable / volatile / keep last; depth at least 1).
pub fn qos_from_desc(d: &bag::QosDesc) -> QosProfile {
    let mut q = QosProfile::publisher_default();
    q = match d.reliability {
        bag::qos::Reliability::BestEffort => q.reliability_best_effort(),
        _ => q.reliability_reliable(WhenFull::Wait(Duration::from_millis(500))),
    };
    q = q.durability(match d.durability {
        bag::qos::Durability::TransientLocal => Durability::TransientLocal,
        _ => Durability::Volatile,
    });
    q.history(match d.history {
        bag::qos::History::KeepAll => History::KeepAll,
        _ => History::KeepLast {
            depth: d.depth.max(1) as usize,
        },
    })
}

/// Messages taken from a subscription as CDR payloads with the publisher's source
/// time (ns since the epoch, when the sample carries one).
pub trait RawSubscription {
    fn take_raw(&self, bad: &mut u64) -> Vec<(Vec<u8>, Option<i64>)>;
    /// The subscription as an event source, for an idle wait ([`super::wake`]).
    fn wake_source(&mut self) -> &mut dyn Source;
}

impl<M: RosMessage + 'static> RawSubscription for Subscription<M> {
    fn wake_source(&mut self) -> &mut dyn Source {
        self
    }
    fn take_raw(&self, bad: &mut u64) -> Vec<(Vec<u8>, Option<i64>)> {
        let mut out = Vec::new();
        for _ in 0..256 {
            match self.take() {
                Ok(Some((m, info))) => match msgs::to_cdr_payload(&m) {
                    Ok(p) => out.push((p, info.source_timestamp().map(|t| t.to_nanos()))),
                    Err(_) => *bad += 1,
                },
                Ok(None) => break,
                Err(_) => *bad += 1,
            }
        }
        out
    }
}

/// Publishes CDR payloads (decoded to the topic's type first, so a payload that
/// is not one is refused with the reason instead of reaching the wire).
pub trait RawPublisher {
    fn publish_raw(&self, cdr: &[u8]) -> Result<(), String>;
    fn subscriptions(&self, node: &ros2_client::Node) -> usize;
}

impl<M: RosMessage + 'static> RawPublisher for Publisher<M> {
    fn publish_raw(&self, cdr: &[u8]) -> Result<(), String> {
        let m: M = msgs::from_cdr_payload(cdr)
            .map_err(|e| format!("does not decode as {}: {e}", M::TYPE_NAME))?;
        self.publish(m).map_err(|e| format!("{e:?}"))
    }
    fn subscriptions(&self, node: &ros2_client::Node) -> usize {
        self.get_subscription_count(node)
    }
}

/// Calls `$f::<T>($args…)` with the type whose full name is `$name`, or evaluates
/// `$unknown` when no type of msgs has that name.
macro_rules! with_type {
    ($name:expr, $f:ident, ($($args:expr),*), $unknown:expr) => {{
        use msgs::*;
        let n: &str = $name;
        if n == <sensor_msgs::Image as RosMessage>::TYPE_NAME { $f::<sensor_msgs::Image>($($args),*) }
        else if n == <sensor_msgs::CameraInfo as RosMessage>::TYPE_NAME { $f::<sensor_msgs::CameraInfo>($($args),*) }
        else if n == <sensor_msgs::CompressedImage as RosMessage>::TYPE_NAME { $f::<sensor_msgs::CompressedImage>($($args),*) }
        else if n == <sensor_msgs::PointCloud2 as RosMessage>::TYPE_NAME { $f::<sensor_msgs::PointCloud2>($($args),*) }
        else if n == <sensor_msgs::RegionOfInterest as RosMessage>::TYPE_NAME { $f::<sensor_msgs::RegionOfInterest>($($args),*) }
        else if n == <sensor_msgs::PointField as RosMessage>::TYPE_NAME { $f::<sensor_msgs::PointField>($($args),*) }
        else if n == <tf2_msgs::TFMessage as RosMessage>::TYPE_NAME { $f::<tf2_msgs::TFMessage>($($args),*) }
        else if n == <shape_msgs::Mesh as RosMessage>::TYPE_NAME { $f::<shape_msgs::Mesh>($($args),*) }
        else if n == <shape_msgs::MeshTriangle as RosMessage>::TYPE_NAME { $f::<shape_msgs::MeshTriangle>($($args),*) }
        else if n == <visualization_msgs::Marker as RosMessage>::TYPE_NAME { $f::<visualization_msgs::Marker>($($args),*) }
        else if n == <visualization_msgs::MeshFile as RosMessage>::TYPE_NAME { $f::<visualization_msgs::MeshFile>($($args),*) }
        else if n == <visualization_msgs::UVCoordinate as RosMessage>::TYPE_NAME { $f::<visualization_msgs::UVCoordinate>($($args),*) }
        else if n == <diagnostic_msgs::DiagnosticArray as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::DiagnosticArray>($($args),*) }
        else if n == <diagnostic_msgs::DiagnosticStatus as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::DiagnosticStatus>($($args),*) }
        else if n == <diagnostic_msgs::KeyValue as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::KeyValue>($($args),*) }
        else if n == <linematch_msgs::ScanEvent as RosMessage>::TYPE_NAME { $f::<linematch_msgs::ScanEvent>($($args),*) }
        else if n == <linematch_msgs::FrameInfo as RosMessage>::TYPE_NAME { $f::<linematch_msgs::FrameInfo>($($args),*) }
        else if n == <linematch_msgs::InspectionVerdict as RosMessage>::TYPE_NAME { $f::<linematch_msgs::InspectionVerdict>($($args),*) }
        else if n == <linematch_msgs::Metric as RosMessage>::TYPE_NAME { $f::<linematch_msgs::Metric>($($args),*) }
        else if n == <std_msgs::Header as RosMessage>::TYPE_NAME { $f::<std_msgs::Header>($($args),*) }
        else if n == <std_msgs::ColorRGBA as RosMessage>::TYPE_NAME { $f::<std_msgs::ColorRGBA>($($args),*) }
        else if n == <geometry_msgs::Point as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Point>($($args),*) }
        else if n == <geometry_msgs::Vector3 as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Vector3>($($args),*) }
        else if n == <geometry_msgs::Quaternion as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Quaternion>($($args),*) }
        else if n == <geometry_msgs::Pose as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Pose>($($args),*) }
        else if n == <geometry_msgs::Transform as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Transform>($($args),*) }
        else if n == <geometry_msgs::TransformStamped as RosMessage>::TYPE_NAME { $f::<geometry_msgs::TransformStamped>($($args),*) }
        else if n == <builtin_interfaces::Time as RosMessage>::TYPE_NAME { $f::<builtin_interfaces::Time>($($args),*) }
        else if n == <builtin_interfaces::Duration as RosMessage>::TYPE_NAME { $f::<builtin_interfaces::Duration>($($args),*) }
        else { $unknown }
    }};
}

fn unknown(type_name: &str) -> NodeError {
    NodeError::other(
        "message type",
        format!("`{type_name}` is not among linematch-msgs' types"),
    )
}

fn make_sub<M: RosMessage + 'static>(
    ros: &mut RosNode,
    full: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawSubscription>, NodeError> {
    let topic = create_topic::<M>(&ros.node, &ros.participant(), &topic_name(full)?, qos)?;
    let s: Subscription<M> = ros
        .node
        .create_subscription(&topic, None)
        .map_err(|e| NodeError::other(format!("subscription {full}"), format!("{e:?}")))?;
    Ok(Box::new(s))
}

fn make_pub<M: RosMessage + 'static>(
    ros: &mut RosNode,
    full: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawPublisher>, NodeError> {
    let topic = create_topic::<M>(&ros.node, &ros.participant(), &topic_name(full)?, qos)?;
    let p: Publisher<M> = ros
        .node
        .create_publisher(&topic, None)
        .map_err(|e| NodeError::other(format!("publisher {full}"), format!("{e:?}")))?;
    Ok(Box::new(p))
}

/// Whether `type_name` is one of msgs' types.
pub fn known_type(type_name: &str) -> bool {
    fn yes<M: RosMessage>() -> bool {
        !M::TYPE_NAME.is_empty()
    }
    with_type!(type_name, yes, (), false)
}

/// A raw subscription of the absolute topic `full` of type `type_name`.
pub fn subscribe_raw(
    ros: &mut RosNode,
    full: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawSubscription>, NodeError> {
    with_type!(
        type_name,
        make_sub,
        (ros, full, qos),
        Err(unknown(type_name))
    )
}

/// A raw publisher of the absolute topic `full` of type `type_name`.
pub fn publisher_raw(
    ros: &mut RosNode,
    full: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawPublisher>, NodeError> {
    with_type!(
        type_name,
        make_pub,
        (ros, full, qos),
        Err(unknown(type_name))
    )
}

/// A writer that waits, after each message, until every matched reliable reader
/// has acknowledged it: the player's "as fast as the subscribers keep up" (a plain
/// DDS writer on the same topic as ros2-client's, which does not expose the
/// acknowledgements).
pub struct AckedPublisher<M: RosMessage> {
    writer: ros2_client::dds::rustdds::no_key::DataWriterCdr<M>,
    /// A ros2-client publisher of the same topic that never publishes: RustDDS's
    /// own writer cannot count its matched readers (a placeholder in 0.15).
    counter: Publisher<M>,
    max_wait: Duration,
}

impl<M: RosMessage + 'static> RawPublisher for AckedPublisher<M> {
    fn publish_raw(&self, cdr: &[u8]) -> Result<(), String> {
        let m: M = msgs::from_cdr_payload(cdr)
            .map_err(|e| format!("does not decode as {}: {e}", M::TYPE_NAME))?;
        self.writer.write(m, None).map_err(|e| format!("{e:?}"))?;
        match self.writer.wait_for_acknowledgments(self.max_wait) {
            Ok(true) => Ok(()),
            Ok(false) => Err(format!(
                "not acknowledged by every subscriber within {:.1} s",
                self.max_wait.as_secs_f64()
            )),
            Err(e) => Err(format!("{e:?}")),
        }
    }
    fn subscriptions(&self, node: &ros2_client::Node) -> usize {
        self.counter.get_subscription_count(node)
    }
}

fn make_acked<M: RosMessage + 'static>(
    ros: &mut RosNode,
    full: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawPublisher>, NodeError> {
    let e = |what: &str, x: &dyn std::fmt::Debug| {
        NodeError::other(format!("{what} {full}"), format!("{x:?}"))
    };
    let topic = create_topic::<M>(&ros.node, &ros.participant(), &topic_name(full)?, qos)?;
    let policies: ros2_client::dds::rustdds::QosPolicies = qos.into();
    let publisher = ros
        .participant()
        .create_publisher(&policies)
        .map_err(|x| e("DDS publisher", &x))?;
    let writer = publisher
        .create_datawriter_no_key_cdr::<M>(&topic, None)
        .map_err(|x| e("DDS writer", &x))?;
    let counter: Publisher<M> = ros
        .node
        .create_publisher(&topic, None)
        .map_err(|x| e("publisher", &x))?;
    Ok(Box::new(AckedPublisher {
        writer,
        counter,
        max_wait: Duration::from_secs(10),
    }))
}

/// A raw publisher of `full` that waits for every matched reader's acknowledgement
/// after each message (see [`AckedPublisher`]).
pub fn publisher_raw_acked(
    ros: &mut RosNode,
    full: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<Box<dyn RawPublisher>, NodeError> {
    with_type!(
        type_name,
        make_acked,
        (ros, full, qos),
        Err(unknown(type_name))
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bag recorded while `ground_truth/*` was volatile: played transient
    /// local, as today's readers request (a volatile writer would not match
    /// them); everything else of the recorded profile is kept.
    #[test]
    fn a_bag_recorded_with_volatile_ground_truth_is_played_transient_local() {
        let recorded = bag::QosDesc::reliable(4);
        for name in ["/ground_truth/flow", "/scanner/ground_truth/mesh"] {
            let q = played_qos(name, &recorded);
            assert_eq!(q.durability, bag::qos::Durability::TransientLocal, "{name}");
            assert_eq!(
                (q.depth, q.reliability),
                (4, recorded.reliability),
                "{name}"
            );
        }
        // Not latched in the suite: played as recorded.
        let best_effort = bag::QosDesc {
            reliability: bag::qos::Reliability::BestEffort,
            ..bag::QosDesc::reliable(8)
        };
        assert_eq!(played_qos("/left/image_raw", &best_effort), best_effort);
        // A name that merely ends like a suite topic is not one.
        assert_eq!(played_qos("/other_ground_truth/flow", &recorded), recorded);
    }
}
