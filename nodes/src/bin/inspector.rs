//! `inspector` node: each scan's points against the part's CAD → a verdict
//! (see `linematch_nodes::node::inspector`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and the
//! reference (CAD and tolerance spec) and subscribes (the rig, latched, is
//! taken while inactive too), activate starts inspecting, deactivate stops it
//! (points and scan events that arrive meanwhile are dropped; the verdicts
//! given so far stand), cleanup unloads the reference, shutdown exits.

use std::process::ExitCode;

use linematch_nodes::node::dds::{exit_code, take_all};
use linematch_nodes::node::inspector::{Inspector, InspectorParams};
use linematch_nodes::node::lifecycle_services::{LifecycleServices, STATE_KEY};
use linematch_nodes::node::managed::{self, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::rig_subs::RigSubs;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::ScanEvent;
use msgs::sensor_msgs::PointCloud2;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

/// What configure makes: the inspector (reference loaded) and its subscriptions.
struct Configured {
    insp: Inspector,
    rig: RigSubs,
    events: Subscription<ScanEvent>,
    /// `line_matcher`'s ends of scans: the start of each scan's input timeout.
    ends: Subscription<ScanEvent>,
    points: Subscription<PointCloud2>,
    bad: u64,
}

impl Configured {
    /// The rig: camera_info of the cameras and the projector, `/tf_static`.
    fn take_rig(&mut self) -> bool {
        self.rig.take(&mut self.insp.rig, &mut self.bad)
    }
}

impl ManagedNode for Configured {
    type Params = InspectorParams;
    const ABOUT: &'static str = "Inspector: each scan's points against the part's CAD and tolerance spec, a PASS / FAIL / UNCERTAIN verdict";

    fn configure(ros: &mut RosNode, p: InspectorParams) -> Result<Configured, NodeError> {
        eprintln!("[{}] loading the reference {}…", ros.name(), p.reference);
        let insp = Inspector::new(p)?;
        let c = Configured {
            insp,
            rig: RigSubs::new(ros)?,
            events: ros.subscribe(topics::SCAN_EVENTS)?,
            ends: ros.subscribe(topics::SCAN_ENDS)?,
            points: ros.subscribe(topics::POINTS)?,
            bad: 0,
        };
        ros.advertise(topics::VERDICT, &Msg::Verdict(Default::default()))?;
        ros.advertise(topics::DEVIATION, &Msg::Cloud(Default::default()))?;
        Ok(c)
    }

    /// Inactive: the rig is kept; points and scan events are dropped.
    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        let mut any = self.take_rig();
        any |= !take_all(&self.events, &mut self.bad).is_empty();
        any |= !take_all(&self.ends, &mut self.bad).is_empty();
        any |= !take_all(&self.points, &mut self.bad).is_empty();
        any
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        if self.insp.finished() {
            return Ok(Round::Done);
        }
        let mut busy = false;
        self.take_rig();
        for ev in take_all(&self.events, &mut self.bad) {
            ros.publish(self.insp.on_scan_event(ev))?;
        }
        for pc in take_all(&self.points, &mut self.bad) {
            busy = true;
            ros.publish(self.insp.on_points(&pc))?;
        }
        // After the points: an end heard with its points in this round is done.
        let now = std::time::Instant::now();
        for ev in take_all(&self.ends, &mut self.bad) {
            busy = true;
            self.insp.on_scan_end(&ev, now);
        }
        ros.publish(self.insp.tick(now))?;
        let name = ros.name().to_string();
        let state = lifecycle.map(|l| l.state().label());
        let insp = &self.insp;
        ros.diagnostics(|| {
            let mut s = insp.status(&name);
            s.values.extend(state.map(|l| KeyValue::new(STATE_KEY, l)));
            s
        });
        Ok(Round::busy(busy))
    }

    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        let mut v: Vec<&mut dyn Source> = vec![&mut self.events, &mut self.ends, &mut self.points];
        v.extend(self.rig.sources());
        v
    }

    fn linger_s(&self) -> f64 {
        self.insp.params.linger_s
    }

    fn linger_of(p: &InspectorParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), InspectorParams::NODE)
}
