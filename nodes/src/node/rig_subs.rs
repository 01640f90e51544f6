//! The rig's topics over DDS for an executable that needs the rig
//! (`line_matcher`, `mesh_publisher`, `inspector`): the three camera_info
//! subscriptions and `/tf_static`, and what they hand to the pure node's
//! [`RigSource`].
//!
//! ```ignore
//! let rig = RigSubs::new(&mut ros)?;            // beside the node's other subscriptions
//! rig.take(&mut node.rig, &mut bad);            // every round, before the scan's data
//! ```

use msgs::sensor_msgs::CameraInfo;
use msgs::tf2_msgs::TFMessage;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

use super::dds::take_all;
use super::ros::RosNode;
use super::{topics, NodeError, RigSource};

/// Subscriptions of the left, right and projector camera_info, and `/tf_static`.
pub struct RigSubs {
    infos: [Subscription<CameraInfo>; 3],
    tf: Subscription<TFMessage>,
}

impl RigSubs {
    pub fn new(ros: &mut RosNode) -> Result<RigSubs, NodeError> {
        Ok(RigSubs {
            infos: [
                ros.subscribe(topics::LEFT_INFO)?,
                ros.subscribe(topics::RIGHT_INFO)?,
                ros.subscribe(topics::PROJECTOR_INFO)?,
            ],
            tf: ros.subscribe(topics::TF_STATIC)?,
        })
    }

    /// Hands what came to `rig` (camera_info by index: left, right, projector);
    /// whether anything came. `bad` counts samples that could not be read.
    pub fn take(&self, rig: &mut RigSource, bad: &mut u64) -> bool {
        let mut any = false;
        for (i, s) in self.infos.iter().enumerate() {
            for info in take_all(s, bad) {
                any = true;
                rig.on_camera_info(i, info);
            }
        }
        for t in take_all(&self.tf, bad) {
            any = true;
            rig.on_tf(t);
        }
        any
    }

    /// The four subscriptions, for an idle wait ([`super::wake`]).
    pub fn sources(&mut self) -> [&mut dyn Source; 4] {
        let [a, b, c] = &mut self.infos;
        [a, b, c, &mut self.tf]
    }
}
