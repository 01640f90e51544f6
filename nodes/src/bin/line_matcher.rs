//! `line_matcher` node: frame pairs to rough flow (see
//! `linematch_nodes::node::line_matcher`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and subscribes
//! (the rig comes in on the latched camera_info and `/tf_static`, taken while
//! inactive too), activate starts matching, deactivate stops it (frames and
//! scan events that arrive meanwhile are dropped), cleanup drops the matcher,
//! shutdown exits.

use std::process::ExitCode;

use linematch_nodes::node::dds::{exit_code, take_all, take_all_stamped};
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::managed::{self, state_kv, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::rig_subs::RigSubs;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::sensor_msgs::Image;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

/// A frame-topic or scan-event sample of one loop round.
enum Input {
    Image(usize, Image),
    Info(FrameInfo),
    Event(ScanEvent),
}

/// What configure makes: the matcher and its subscriptions.
struct Configured {
    m: LineMatcher,
    rig: RigSubs,
    events: Subscription<ScanEvent>,
    left: Subscription<Image>,
    right: Subscription<Image>,
    frame_info: Subscription<FrameInfo>,
    reported: usize,
    /// Samples that could not be decoded.
    bad: u64,
}

impl Configured {
    /// The rig: camera_info of the cameras and the projector, `/tf_static`.
    fn take_rig(&mut self, bad: &mut u64) -> bool {
        self.rig.take(&mut self.m.rig, bad)
    }

    /// Drops the frames and scan events that came (an inactive node's).
    fn drop_frames(&self, bad: &mut u64) -> bool {
        let mut any = !take_all(&self.left, bad).is_empty();
        any |= !take_all(&self.right, bad).is_empty();
        any |= !take_all(&self.frame_info, bad).is_empty();
        any |= !take_all(&self.events, bad).is_empty();
        any
    }
}

impl ManagedNode for Configured {
    type Params = MatcherParams;
    const ABOUT: &'static str =
        "Line matcher: assembles scans from frame pairs and publishes the rough flow";

    fn configure(ros: &mut RosNode, p: MatcherParams) -> Result<Configured, NodeError> {
        let m = LineMatcher::new(p)?;
        let c = Configured {
            m,
            rig: RigSubs::new(ros)?,
            events: ros.subscribe(topics::SCAN_EVENTS)?,
            left: ros.subscribe(topics::LEFT_IMAGE)?,
            right: ros.subscribe(topics::RIGHT_IMAGE)?,
            frame_info: ros.subscribe(topics::FRAME_INFO)?,
            reported: 0,
            bad: 0,
        };
        ros.advertise(topics::FLOW_ROUGH, &Msg::Image(Default::default()))?;
        // A scan the matcher ends without the capture's COMPLETE is announced here.
        ros.advertise(topics::SCAN_EVENTS, &Msg::ScanEvent(Default::default()))?;
        // How every scan ended, for the capture's ~/scan goals.
        ros.advertise(topics::SCAN_ENDS, &Msg::ScanEvent(Default::default()))?;
        Ok(c)
    }

    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        let mut bad = self.bad;
        let any = self.take_rig(&mut bad) | self.drop_frames(&mut bad);
        self.bad = bad;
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
        let name = ros.name().to_string();
        if let Some(np) = ros.param_update::<MatcherParams>() {
            if let Err(e) = self.m.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        let mut bad = self.bad;
        self.take_rig(&mut bad);
        // Frames and events of this round in the order the capture wrote them (its
        // source timestamps): a COMPLETE finds its scan's last frames in, and the
        // next scan's first frames come after its START (continuous scanning).
        let mut round: Vec<(i64, Input)> = Vec::new();
        round.extend(
            take_all_stamped(&self.left, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(0, m))),
        );
        round.extend(
            take_all_stamped(&self.right, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(1, m))),
        );
        round.extend(
            take_all_stamped(&self.frame_info, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Info(m))),
        );
        round.extend(
            take_all_stamped(&self.events, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Event(m))),
        );
        self.bad = bad;
        round.sort_by_key(|(t, _)| *t);
        let busy = !round.is_empty();
        let mut outs = Vec::new();
        for (_, input) in round {
            outs.extend(match input {
                Input::Image(side, img) => self.m.on_image(side, img),
                Input::Info(fi) => self.m.on_frame_info(fi),
                Input::Event(ev) => self.m.on_scan_event(ev),
            });
        }
        outs.extend(self.m.tick(Time::now()));
        for r in &self.m.reports[self.reported..] {
            eprintln!("[{name}] {r}");
        }
        self.reported = self.m.reports.len();
        ros.publish(outs)?;
        let m = &self.m;
        let managed_kv = state_kv(&lifecycle);
        ros.diagnostics(|| {
            let mut values = vec![KeyValue::new("undecodable samples", bad.to_string())];
            values.extend(managed_kv);
            m.status(&name, values)
        });
        Ok(Round::busy(busy))
    }

    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        let mut v: Vec<&mut dyn Source> = vec![
            &mut self.events,
            &mut self.left,
            &mut self.right,
            &mut self.frame_info,
        ];
        v.extend(self.rig.sources());
        v
    }

    fn linger_s(&self) -> f64 {
        self.m.params.linger_s
    }

    fn linger_of(p: &MatcherParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), MatcherParams::NODE)
}
