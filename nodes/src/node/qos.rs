//! The QoS each of the suite's topics is offered with, as rosbag2 describes it
//! ([`bag::QosDesc`]): the one table that the nodes' publishers
//! ([`super::dds::qos_for`]), the bags' `offered_qos_profiles` and the player
//! ([`played_qos`]) use. Pure: no DDS here ([`super::dds::qos_from_desc`] makes
//! ros2-client's profile of it).

use super::topics;

/// The QoS `topic` (a suite topic name of [`topics`]) is offered with (see
/// docs/nodes.md for the reasons); any other name gets reliable, keep last 4.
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
