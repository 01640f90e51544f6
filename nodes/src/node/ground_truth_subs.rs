//! The ground-truth topics over DDS for an executable that measures
//! (`mesh_publisher`): two subscriptions and what they hand to the pure node.
//!
//! ```ignore
//! let gt = GroundTruthSubs::new(&mut ros)?;      // beside the node's other subscriptions
//! gt.take(&mut mesh_publisher, &mut bad);        // every round, before the flows
//! ```

use msgs::sensor_msgs::Image;
use msgs::visualization_msgs::Marker;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

use super::mesh_publisher::MeshPublisher;
use super::dds::take_all;
use super::ros::RosNode;
use super::{topics, NodeError};

/// Subscriptions of `ground_truth/flow` and `ground_truth/mesh` (reliable, as
/// the products).
pub struct GroundTruthSubs {
    flow: Subscription<Image>,
    mesh: Subscription<Marker>,
}

impl GroundTruthSubs {
    pub fn new(ros: &mut RosNode) -> Result<GroundTruthSubs, NodeError> {
        Ok(GroundTruthSubs {
            flow: ros.subscribe(topics::GT_FLOW)?,
            mesh: ros.subscribe(topics::GT_MESH)?,
        })
    }

    /// Hands what came to `m`; whether anything came. `bad` counts samples
    /// that could not be read.
    pub fn take(&self, m: &mut MeshPublisher, bad: &mut u64) -> bool {
        let mut any = false;
        for img in take_all(&self.flow, bad) {
            any = true;
            m.on_ground_truth_flow(img);
        }
        for mk in take_all(&self.mesh, bad) {
            any = true;
            m.on_ground_truth_mesh(mk);
        }
        any
    }

    /// The two subscriptions, for an idle wait ([`super::wake`]).
    pub fn sources(&mut self) -> [&mut dyn Source; 2] {
        [&mut self.flow, &mut self.mesh]
    }

    /// Drops what came (an inactive node); whether anything came.
    pub fn discard(&self, bad: &mut u64) -> bool {
        let a = !take_all(&self.flow, bad).is_empty();
        let b = !take_all(&self.mesh, bad).is_empty();
        a || b
    }
}
