//! `gan_refiner` node: rough flow plus textures to refined flow (see
//! `linematch_nodes::node::gan_refiner`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and the model
//! and subscribes, activate starts refining, deactivate stops it (samples that
//! arrive meanwhile are dropped), cleanup unloads the model, shutdown exits.

use std::process::ExitCode;

use linematch_nodes::node::dds::{exit_code, take_all};
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::managed::{self, state_kv, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::ScanEvent;
use msgs::sensor_msgs::Image;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

/// What configure makes: the refiner (model loaded) and its subscriptions.
struct Configured {
    r: GanRefiner,
    tl: Subscription<Image>,
    tr: Subscription<Image>,
    rough: Subscription<Image>,
    /// `line_matcher`'s ends of scans: the start of each scan's input timeout.
    ends: Subscription<ScanEvent>,
    /// Samples that could not be decoded.
    bad: u64,
}

impl ManagedNode for Configured {
    type Params = RefinerParams;
    const ABOUT: &'static str =
        "GAN refiner: LineMatchGAN refinement of the rough flow (or a flagged pass-through)";

    fn configure(ros: &mut RosNode, p: RefinerParams) -> Result<Configured, NodeError> {
        let r = GanRefiner::new(p)?;
        eprintln!("[{}] mode: {}", ros.name(), r.mode());
        let c = Configured {
            r,
            tl: ros.subscribe(topics::LEFT_TEXTURE)?,
            tr: ros.subscribe(topics::RIGHT_TEXTURE)?,
            rough: ros.subscribe(topics::FLOW_ROUGH)?,
            ends: ros.subscribe(topics::SCAN_ENDS)?,
            bad: 0,
        };
        ros.advertise(topics::FLOW_REFINED, &Msg::Image(Default::default()))?;
        Ok(c)
    }

    /// Inactive: configured but not processing; what arrives is dropped.
    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        let mut any = false;
        for s in [&self.tl, &self.tr, &self.rough] {
            any |= !take_all(s, &mut self.bad).is_empty();
        }
        any |= !take_all(&self.ends, &mut self.bad).is_empty();
        any
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        if self.r.finished() {
            return Ok(Round::Done);
        }
        let name = ros.name().to_string();
        if let Some(np) = ros.param_update::<RefinerParams>() {
            if let Err(e) = self.r.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        let mut busy = false;
        for img in take_all(&self.tl, &mut self.bad) {
            busy = true;
            ros.publish(self.r.on_texture(0, img))?;
        }
        for img in take_all(&self.tr, &mut self.bad) {
            busy = true;
            ros.publish(self.r.on_texture(1, img))?;
        }
        for img in take_all(&self.rough, &mut self.bad) {
            busy = true;
            ros.publish(self.r.on_rough(img))?;
        }
        let now = std::time::Instant::now();
        for ev in take_all(&self.ends, &mut self.bad) {
            busy = true;
            self.r.on_scan_end(&ev, now);
        }
        self.r.tick(now);
        let (mode, done, given_up) = (self.r.mode(), self.r.scans_done(), self.r.given_up);
        let r = &self.r;
        let managed_kv = state_kv(&lifecycle);
        ros.diagnostics(|| {
            let mut values = vec![
                KeyValue::new("mode", mode),
                KeyValue::new("flows published", done.to_string()),
                KeyValue::new("scans given up", given_up.to_string()),
            ];
            values.extend(managed_kv);
            r.drops.status(&name, values)
        });
        Ok(Round::busy(busy))
    }

    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        vec![&mut self.tl, &mut self.tr, &mut self.rough, &mut self.ends]
    }

    fn linger_s(&self) -> f64 {
        self.r.params.linger_s
    }

    fn linger_of(p: &RefinerParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), RefinerParams::NODE)
}
