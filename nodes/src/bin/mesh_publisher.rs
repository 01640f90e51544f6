//! `mesh_publisher` node: flow to point cloud, mesh and RViz marker, files and
//! metrics (see `linematch_nodes::node::mesh_publisher`). With `--managed` a
//! lifecycle node (docs/nodes.md, "Lifecycle"): configure loads the parameters
//! and subscribes (the rig comes in on the latched camera_info and
//! `/tf_static`, taken while inactive too), activate starts meshing,
//! deactivate stops it (flows, textures and scan events that arrive meanwhile
//! are dropped; every scan meshed so far has its files written), cleanup drops
//! the publisher, shutdown exits.

use std::process::ExitCode;

use linematch_nodes::node::dds::{exit_code, take_all};
use linematch_nodes::node::ground_truth_subs::GroundTruthSubs;
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::managed::{self, state_kv, ManagedNode, Round};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::rig_subs::RigSubs;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::ScanEvent;
use msgs::sensor_msgs::Image;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

/// What configure makes: the publisher and its subscriptions.
struct Configured {
    m: MeshPublisher,
    rig: RigSubs,
    events: Subscription<ScanEvent>,
    /// `line_matcher`'s ends of scans: the start of each scan's input timeout.
    ends: Subscription<ScanEvent>,
    texture: Subscription<Image>,
    flow: Subscription<Image>,
    /// `flow/rough` beside a refined input when `max_uncertainty_mm` is set at
    /// configure (its scatter gives the refined points' σ).
    rough: Option<Subscription<Image>>,
    /// The simulator's ground truth (`ground_truth/flow`, `ground_truth/mesh`).
    gt: GroundTruthSubs,
    bad: u64,
}

impl Configured {
    /// The rig: camera_info of the cameras and the projector, `/tf_static`.
    fn take_rig(&mut self) -> bool {
        self.rig.take(&mut self.m.rig, &mut self.bad)
    }
}

impl ManagedNode for Configured {
    type Params = MeshParamsNode;
    const ABOUT: &'static str =
        "Mesh publisher: triangulates flow into a point cloud, a mesh and an RViz marker";

    fn configure(ros: &mut RosNode, p: MeshParamsNode) -> Result<Configured, NodeError> {
        let m = MeshPublisher::new(p)?;
        let c = Configured {
            rig: RigSubs::new(ros)?,
            events: ros.subscribe(topics::SCAN_EVENTS)?,
            ends: ros.subscribe(topics::SCAN_ENDS)?,
            texture: ros.subscribe(topics::LEFT_TEXTURE)?,
            flow: ros.subscribe(m.input_topic())?,
            rough: if m.wants_rough_flow() {
                Some(ros.subscribe(topics::FLOW_ROUGH)?)
            } else {
                None
            },
            gt: GroundTruthSubs::new(ros)?,
            m,
            bad: 0,
        };
        ros.advertise(topics::POINTS, &Msg::Cloud(Default::default()))?;
        ros.advertise(topics::MESH, &Msg::Mesh(Default::default()))?;
        ros.advertise(topics::MESH_MARKER, &Msg::Marker(Default::default()))?;
        Ok(c)
    }

    /// Inactive: the rig is kept; flows, textures and scan events are dropped.
    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        let mut any = self.take_rig();
        any |= !take_all(&self.events, &mut self.bad).is_empty();
        any |= !take_all(&self.ends, &mut self.bad).is_empty();
        any |= !take_all(&self.texture, &mut self.bad).is_empty();
        any |= !take_all(&self.flow, &mut self.bad).is_empty();
        if let Some(r) = &self.rough {
            any |= !take_all(r, &mut self.bad).is_empty();
        }
        any |= self.gt.discard(&mut self.bad);
        any
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        if self.m.finished() {
            return Ok(Round::Done);
        }
        if let Some(np) = ros.param_update::<MeshParamsNode>() {
            self.m.set_params(np);
        }
        let mut busy = false;
        self.take_rig();
        for ev in take_all(&self.events, &mut self.bad) {
            self.m.on_scan_event(ev);
        }
        for img in take_all(&self.texture, &mut self.bad) {
            self.m.on_left_texture(img);
        }
        // Before the flows: a scan's ground truth is published at its START, its
        // rough flow before its refined flow.
        self.gt.take(&mut self.m, &mut self.bad);
        if let Some(r) = &self.rough {
            for img in take_all(r, &mut self.bad) {
                self.m.on_rough_flow(&img);
            }
        }
        for img in take_all(&self.flow, &mut self.bad) {
            busy = true;
            ros.publish(self.m.on_flow(img))?;
            // Files and metrics after the products are out.
            self.m.finish_pending();
        }
        // After the flows: an end heard with its flow in this round is done.
        let now = std::time::Instant::now();
        for ev in take_all(&self.ends, &mut self.bad) {
            busy = true;
            self.m.on_scan_end(&ev, now);
        }
        self.m.tick(now);
        let (done, given_up) = (self.m.scans_done(), self.m.given_up);
        let name = ros.name().to_string();
        let m = &self.m;
        let managed_kv = state_kv(&lifecycle);
        ros.diagnostics(|| {
            let mut values = vec![
                KeyValue::new("scans published", done.to_string()),
                KeyValue::new("scans given up", given_up.to_string()),
            ];
            values.extend(managed_kv);
            m.drops.status(&name, values)
        });
        Ok(Round::busy(busy))
    }

    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        let mut v: Vec<&mut dyn Source> = vec![
            &mut self.events,
            &mut self.ends,
            &mut self.texture,
            &mut self.flow,
        ];
        v.extend(self.gt.sources());
        v.extend(self.rig.sources());
        v
    }

    fn linger_s(&self) -> f64 {
        self.m.params.linger_s
    }

    fn linger_of(p: &MeshParamsNode) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), MeshParamsNode::NODE)
}
