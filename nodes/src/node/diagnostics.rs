//! `/diagnostics` at 1 Hz from every node while it runs, as ROS 2's
//! `diagnostic_updater::Updater` publishes them: a thread of its own publishes
//! the node's latest status once a period (the updater's default
//! `diagnostic_updater.period` is 1.0 s), whatever the node's loop is doing
//! (loading a model, waiting for a trigger or for subscribers, lingering),
//! each status named `node_name: task` (`Updater::publish` prefixes
//! `node_name_ + ": "`), with its `hardware_id`, level, message and key values,
//! under a header stamped with the node's clock (`clock_->now()`: the `/clock`
//! time with `use_sim_time`).
//!
//! The node's loop hands its status in with [`Diagnostics::update`] (built at
//! most once a period, the closure may be costly); before the first one the
//! thread publishes a "starting" status. [`named`] is the pure part.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use msgs::std_msgs::Header;
use ros2_client::Publisher;

use super::clock::NodeClock;
use super::NodeError;

/// The publishing period (`diagnostic_updater`'s default).
pub const DIAGNOSTICS_PERIOD: Duration = Duration::from_secs(1);

/// The task name of a node's one status when the node gives none of its own
/// (its status is named after the node, as `Drops::status` names it).
pub const DEFAULT_TASK: &str = "status";

/// `status` as `diagnostic_updater` publishes it for the node `node_name`
/// (`/ns/name` is `fully_qualified`): named `node_name: task` (the task is the
/// status's own name, [`DEFAULT_TASK`] when that is the node's name or empty),
/// `hardware_id` `linematch` when unset, the node and its clock as key values.
pub fn named(
    mut status: DiagnosticStatus,
    node_name: &str,
    fully_qualified: &str,
    clock: &NodeClock,
) -> DiagnosticStatus {
    let task = if status.name.is_empty() || status.name == node_name {
        DEFAULT_TASK.to_string()
    } else {
        status.name.clone()
    };
    status.name = format!("{node_name}: {task}");
    if status.hardware_id.is_empty() {
        status.hardware_id = "linematch".to_string();
    }
    status
        .values
        .push(KeyValue::new("node", fully_qualified.to_string()));
    status
        .values
        .push(KeyValue::new("clock", clock.describe().to_string()));
    status
}

/// The status before the node's first [`Diagnostics::update`].
pub fn starting(node_name: &str) -> DiagnosticStatus {
    DiagnosticStatus {
        level: DiagnosticStatus::OK,
        name: node_name.to_string(),
        message: "starting".to_string(),
        hardware_id: "linematch".to_string(),
        values: vec![],
    }
}

/// The 1 Hz publisher of one node's status; stops when dropped or when the
/// node's shutdown flag is set.
pub struct Diagnostics {
    latest: Arc<Mutex<DiagnosticStatus>>,
    stop: Arc<AtomicBool>,
    last_update: Option<Instant>,
}

impl Diagnostics {
    /// Starts the publishing thread (the first status goes out at once).
    pub fn start(
        publisher: Publisher<DiagnosticArray>,
        node_name: &str,
        fully_qualified: &str,
        clock: NodeClock,
        node_stopping: Arc<AtomicBool>,
    ) -> Result<Diagnostics, NodeError> {
        let latest = Arc::new(Mutex::new(starting(node_name)));
        let stop = Arc::new(AtomicBool::new(false));
        let (l, s) = (Arc::clone(&latest), Arc::clone(&stop));
        let (name, fq) = (node_name.to_string(), fully_qualified.to_string());
        std::thread::Builder::new()
            .name("diagnostics".into())
            .spawn(move || {
                let mut next = Instant::now();
                while !s.load(Ordering::SeqCst) && !node_stopping.load(Ordering::SeqCst) {
                    if Instant::now() >= next {
                        let status = match l.lock() {
                            Ok(g) => g.clone(),
                            Err(p) => p.into_inner().clone(),
                        };
                        let msg = DiagnosticArray {
                            header: Header::new(clock.now(), String::new()),
                            status: vec![named(status, &name, &fq, &clock)],
                        };
                        if let Err(e) = publisher.publish(msg) {
                            eprintln!("[{name}] warning: /diagnostics: {e:?}");
                        }
                        next += DIAGNOSTICS_PERIOD;
                        // A thread that fell behind (suspended) does not burst.
                        if next < Instant::now() {
                            next = Instant::now() + DIAGNOSTICS_PERIOD;
                        }
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
            .map_err(|e| NodeError::other("diagnostics thread", e.to_string()))?;
        Ok(Diagnostics {
            latest,
            stop,
            last_update: None,
        })
    }

    /// The node's current status, built by `status` at most once a period.
    pub fn update(&mut self, status: impl FnOnce() -> DiagnosticStatus) {
        if self
            .last_update
            .is_some_and(|t| t.elapsed() < DIAGNOSTICS_PERIOD)
        {
            return;
        }
        self.last_update = Some(Instant::now());
        let s = status();
        match self.latest.lock() {
            Ok(mut g) => *g = s,
            Err(p) => *p.into_inner() = s,
        }
    }
}

impl Drop for Diagnostics {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_status_is_named_node_colon_task_with_hardware_id_node_and_clock() {
        let clock = NodeClock::sim();
        let s = named(
            starting("line_matcher"),
            "line_matcher",
            "/scanner/line_matcher",
            &clock,
        );
        assert_eq!(s.name, "line_matcher: status");
        assert_eq!(s.hardware_id, "linematch");
        assert_eq!(s.level, DiagnosticStatus::OK);
        assert!(s
            .values
            .contains(&KeyValue::new("node", "/scanner/line_matcher")));
        assert!(s.values.contains(&KeyValue::new("clock", "sim (/clock)")));
        let own = DiagnosticStatus {
            name: "rig".into(),
            hardware_id: "sim-rig".into(),
            ..DiagnosticStatus::default()
        };
        let s = named(
            own,
            "stereo_capture",
            "/s/stereo_capture",
            &NodeClock::system(),
        );
        assert_eq!(s.name, "stereo_capture: rig");
        assert_eq!(s.hardware_id, "sim-rig");
    }
}
