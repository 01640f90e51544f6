//! `calibrator` node: board views from `left/image_raw` and `right/image_raw`
//! → the rig calibration file (see `linematch_nodes::node::calibrator`). It
//! exits 0 once the file is written, 1 when it gave up at `timeout_s` or the
//! solve failed (saying why), 2 on bad parameters. With `--managed` a
//! lifecycle node: activate starts collecting, deactivate pauses it (images
//! that arrive meanwhile are dropped; the views taken stay).

use std::process::ExitCode;

use linematch_nodes::node::calibrator::{Calibrator, CalibratorParams, Outcome};
use linematch_nodes::node::dds::{exit_code, take_all};
use linematch_nodes::node::lifecycle_services::{LifecycleServices, STATE_KEY};
use linematch_nodes::node::managed::{self, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::{topics, NodeError};
use msgs::diagnostic_msgs::KeyValue;
use msgs::sensor_msgs::Image;
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

struct Configured {
    cal: Calibrator,
    left: Subscription<Image>,
    right: Subscription<Image>,
    bad: u64,
}

impl ManagedNode for Configured {
    type Params = CalibratorParams;
    const ABOUT: &'static str = "Calibrator: board views from the cameras' topics, solved into the rig calibration file (linematch calibrate solve's)";

    fn configure(ros: &mut RosNode, p: CalibratorParams) -> Result<Configured, NodeError> {
        let cal = Calibrator::new(p)?;
        eprintln!(
            "[{}] collecting {} board views from {} and {} into {}",
            ros.name(),
            cal.params.views,
            ros.resolve(topics::LEFT_IMAGE),
            ros.resolve(topics::RIGHT_IMAGE),
            cal.dir().display()
        );
        Ok(Configured {
            cal,
            left: ros.subscribe(topics::LEFT_IMAGE)?,
            right: ros.subscribe(topics::RIGHT_IMAGE)?,
            bad: 0,
        })
    }

    /// Inactive: images are dropped.
    fn idle(&mut self, _ros: &mut RosNode) -> bool {
        let a = !take_all(&self.left, &mut self.bad).is_empty();
        let b = !take_all(&self.right, &mut self.bad).is_empty();
        a || b
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        match self.cal.outcome() {
            Some(Outcome::Solved(_)) => return Ok(Round::Done),
            Some(Outcome::Failed(e)) => return Err(NodeError::other("calibration", e.clone())),
            None => {}
        }
        let now = std::time::Instant::now();
        let mut busy = false;
        for img in take_all(&self.left, &mut self.bad) {
            busy = true;
            self.cal.on_left(img, now);
        }
        for img in take_all(&self.right, &mut self.bad) {
            busy = true;
            self.cal.on_right(img, now);
        }
        busy |= self.cal.tick(now);
        let name = ros.name().to_string();
        let state = lifecycle.map(|l| l.state().label());
        let cal = &self.cal;
        ros.diagnostics(|| {
            let mut s = cal.status(&name);
            s.values.extend(state.map(|l| KeyValue::new(STATE_KEY, l)));
            s
        });
        // The end comes with the next round (Done, or the error), after the
        // diagnostics have said it.
        Ok(Round::busy(busy || cal.finished()))
    }

    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        vec![&mut self.left, &mut self.right]
    }

    fn linger_s(&self) -> f64 {
        self.cal.params.linger_s
    }

    fn linger_of(p: &CalibratorParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), CalibratorParams::NODE)
}
