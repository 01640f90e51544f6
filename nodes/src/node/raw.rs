//! Topics handled as CDR payloads of a type named at run time (the recorder and
//! the player): raw subscriptions and publishers over DDS, through the dispatch
//! of [`super::msg_types`], with the QoS of [`super::qos`] as ros2-client's.

use msgs::RosMessage;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::{Publisher, QosProfile, Subscription};
use std::time::Duration;

use super::dds::{create_topic, topic_name};
use super::ros::RosNode;
use super::NodeError;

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
