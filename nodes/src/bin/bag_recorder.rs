//! `bag_recorder` node: records the suite's topics (or chosen ones) into an MCAP
//! bag (see `linematch_nodes::node::bag_recorder`). With `--managed` a
//! lifecycle node (docs/nodes.md, "Lifecycle"): configure loads the parameters
//! and creates the bag (`output`), activate subscribes and records, deactivate
//! stops recording (drops the subscriptions) and finishes the chunk in
//! progress, so everything recorded so far is on disk; cleanup and shutdown
//! close the bag (the per-scan account, summary and footer: a complete MCAP).

use std::process::ExitCode;
use std::time::Instant;

use linematch_nodes::node::bag_recorder::{recorded_topics, Recorder, RecorderParams};
use linematch_nodes::node::dds::exit_code;
use linematch_nodes::node::dds::qos_from_desc;
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::managed::{self, state_kv, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::raw::{subscribe_raw, RawSubscription};
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::NodeError;
use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use ros2_client::dds::rustdds::mio1::event::Source;

fn now_ns() -> u64 {
    u64::try_from(msgs::builtin_interfaces::Time::now().to_nanos()).unwrap_or(0)
}

/// What configure makes: the bag, open; the subscriptions while active.
struct Configured {
    rec: Recorder,
    subs: Vec<Box<dyn RawSubscription>>,
    bad: u64,
    done_at: Option<Instant>,
    stopping_since: Option<Instant>,
}

impl Configured {
    fn subscribe(&mut self, ros: &mut RosNode) -> Result<(), NodeError> {
        let mut subs = Vec::new();
        for t in self.rec.topics() {
            subs.push(subscribe_raw(
                ros,
                &t.name,
                &t.type_name,
                &qos_from_desc(&t.qos),
            )?);
        }
        self.subs = subs;
        Ok(())
    }
}

impl ManagedNode for Configured {
    type Params = RecorderParams;
    const ABOUT: &'static str =
        "Bag recorder: the suite's topics (or chosen ones) into an MCAP bag in the rosbag2 profile";

    fn configure(ros: &mut RosNode, p: RecorderParams) -> Result<Configured, NodeError> {
        let topics = recorded_topics(&p, |t| ros.resolve(t))?;
        let rec = Recorder::new(p, topics)?;
        eprintln!(
            "[{}] recording {} topics to {}",
            ros.name(),
            rec.topics().len(),
            rec.params.output
        );
        // It records from activate (unmanaged: at once).
        Ok(Configured {
            rec,
            subs: Vec::new(),
            bad: 0,
            done_at: None,
            stopping_since: None,
        })
    }

    fn activate(&mut self, ros: &mut RosNode) -> Result<(), NodeError> {
        self.subscribe(ros)
    }

    /// Stops recording: no subscription any more, and the chunk in progress
    /// finished, so nothing recorded so far is lost.
    fn deactivate(&mut self, _ros: &mut RosNode) -> Result<(), NodeError> {
        self.subs.clear();
        self.rec.flush()
    }

    fn cleanup(mut self, ros: &mut RosNode) -> Result<(), NodeError> {
        self.subs.clear();
        self.rec.close(ros.name()).map(|_| ())
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        let mut busy = false;
        for (i, s) in self.subs.iter().enumerate() {
            for (cdr, source_ns) in s.take_raw(&mut self.bad) {
                busy = true;
                let now = now_ns();
                let publish = source_ns.and_then(|t| u64::try_from(t).ok()).unwrap_or(now);
                self.rec.on_message(i, &cdr, now, publish)?;
            }
        }
        let rec = &self.rec;
        if rec.done(now_ns()) && self.done_at.is_none() {
            self.done_at = Some(Instant::now());
        }
        if self
            .done_at
            .is_some_and(|t| t.elapsed().as_secs_f64() >= rec.params.linger_s)
        {
            // Its scans are recorded and it lingered (linger_s: late messages).
            return Ok(Round::DoneLingered);
        }
        let (n, scans, short) = (
            rec.messages(),
            rec.scans_complete(),
            if rec.products_settled(now_ns()) {
                rec.missing().len()
            } else {
                0
            },
        );
        let bad = self.bad;
        let name = ros.name().to_string();
        let managed_kv = state_kv(&lifecycle);
        ros.diagnostics(|| {
            let mut values = vec![
                KeyValue::new("messages", n.to_string()),
                KeyValue::new("scans complete", scans.to_string()),
                KeyValue::new("scans missing products", short.to_string()),
                KeyValue::new("output", rec.params.output.clone()),
            ];
            values.extend(managed_kv);
            DiagnosticStatus {
                level: if bad == 0 && short == 0 {
                    DiagnosticStatus::OK
                } else {
                    DiagnosticStatus::WARN
                },
                name,
                message: if short > 0 {
                    format!("{short} scan(s) recorded without all their products")
                } else if bad == 0 {
                    "recording".into()
                } else {
                    format!("{bad} samples could not be taken")
                },
                hardware_id: "linematch".into(),
                values,
            }
        });
        Ok(Round::busy(busy))
    }

    /// Asked to stop while recording: the products of ended scans still on the
    /// way are waited for (at most product_wait_s after the scan ended).
    fn may_stop(&mut self, _ros: &mut RosNode) -> bool {
        if self.subs.is_empty() {
            return true;
        }
        let since = *self.stopping_since.get_or_insert_with(Instant::now);
        self.rec.products_settled(now_ns())
            || since.elapsed().as_secs_f64() >= self.rec.params.product_wait_s
    }

    /// Unmanaged, the recorder's linger_s is spent recording before it closes
    /// the bag (and it exits at once after); managed, a finalized recorder
    /// answers `~/get_state` that long before it exits.
    fn wake_sources(&mut self) -> Vec<&mut dyn Source> {
        self.subs.iter_mut().map(|s| s.wake_source()).collect()
    }

    fn linger_s(&self) -> f64 {
        self.rec.params.linger_s
    }

    fn linger_of(p: &RecorderParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), RecorderParams::NODE)
}
