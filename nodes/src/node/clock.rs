//! The clock a node stamps with: the system clock, or with `use_sim_time:=true`
//! the ROS time of `/clock` (rosgraph_msgs/Clock, as `ros2 bag play --clock` and
//! our `bag_player -p clock_hz:=40` publish it), as rclcpp's `TimeSource` does.
//!
//! [`NodeClock`] is the small abstraction the runtime loops take their time
//! from; the node logic never reads a clock itself, its steps take the time
//! passed in (`start_scan(now)`, `step(now)`, …), so tests drive them with any
//! time. With `use_sim_time` the clock reads the latest `/clock` message and,
//! as rclcpp's ROS time, 0 until the first one arrives; a `/clock` that goes
//! back (a looped bag) is followed, as rclcpp follows it.
//!
//! What a node *originates* is stamped with [`NodeClock::now`]: frame and scan
//! event headers of `stereo_capture`, the `/diagnostics` header, the `~/scan`
//! goal stamps. Waits and timeouts about liveness (waiting for subscribers, the
//! matcher's idle timeout, linger, the recorder's product wait, the 1 Hz
//! diagnostics period) stay on the monotonic wall clock: a paused or missing
//! `/clock` must not make a node wait forever.

use std::sync::atomic::{AtomicBool, AtomicI64, Ordering};
use std::sync::Arc;

use msgs::builtin_interfaces::Time;
use msgs::rosgraph_msgs::Clock;

use super::NodeError;

/// The latest `/clock` time, shared between the thread that reads `/clock` and
/// the node's loops.
#[derive(Debug, Default)]
struct SimTime {
    latest_ns: AtomicI64,
    received: AtomicBool,
}

/// The time source of one node: the system clock, or the ROS time of `/clock`.
/// Cloning shares it (one `/clock` reader feeds every clone).
#[derive(Clone, Debug, Default)]
pub struct NodeClock {
    sim: Option<Arc<SimTime>>,
}

impl NodeClock {
    /// The system clock (`use_sim_time` false).
    pub fn system() -> NodeClock {
        NodeClock { sim: None }
    }

    /// ROS time from `/clock` (`use_sim_time` true): 0 until [`NodeClock::on_clock`]
    /// is first called.
    pub fn sim() -> NodeClock {
        NodeClock {
            sim: Some(Arc::new(SimTime::default())),
        }
    }

    /// `sim()` when `use_sim_time`, else `system()`.
    pub fn new(use_sim_time: bool) -> NodeClock {
        if use_sim_time {
            NodeClock::sim()
        } else {
            NodeClock::system()
        }
    }

    /// Whether this clock follows `/clock`.
    pub fn is_sim(&self) -> bool {
        self.sim.is_some()
    }

    /// A `/clock` message arrived: the time from now on (ignored by a system
    /// clock, which has no use for it).
    pub fn on_clock(&self, t: Time) {
        if let Some(s) = &self.sim {
            s.latest_ns.store(t.to_nanos(), Ordering::SeqCst);
            s.received.store(true, Ordering::SeqCst);
        }
    }

    /// Whether a `/clock` message has arrived (always true for a system clock).
    pub fn has_time(&self) -> bool {
        self.sim
            .as_ref()
            .is_none_or(|s| s.received.load(Ordering::SeqCst))
    }

    /// The time to stamp with now.
    pub fn now(&self) -> Time {
        match &self.sim {
            None => Time::now(),
            Some(s) => Time::from_nanos(s.latest_ns.load(Ordering::SeqCst)),
        }
    }

    /// `system` or `sim (/clock)`, for logs and diagnostics.
    pub fn describe(&self) -> &'static str {
        if self.is_sim() {
            "sim (/clock)"
        } else {
            "system"
        }
    }
}

/// Reads `/clock` into a [`NodeClock`] on a thread of its own (the latest
/// sample, woken by each one that arrives, [`super::wake`]), until dropped or
/// the node's shutdown flag is set (seen within [`super::wake::IDLE_WAIT`]).
pub struct ClockReader {
    stop: Arc<AtomicBool>,
}

impl ClockReader {
    /// Starts reading `sub` (a `/clock` subscription, best effort keep last 1
    /// as rclcpp's `ClockQoS`) into `clock`; `node` names the node in warnings.
    pub fn start(
        mut sub: ros2_client::Subscription<Clock>,
        clock: NodeClock,
        node: &str,
        node_stopping: Arc<AtomicBool>,
    ) -> Result<ClockReader, NodeError> {
        let stop = Arc::new(AtomicBool::new(false));
        let s = Arc::clone(&stop);
        let who = node.to_string();
        std::thread::Builder::new()
            .name("clock".into())
            .spawn(move || {
                let mut wake = super::wake::Wake::new(&who, vec![&mut sub]);
                let mut bad = 0u64;
                while !s.load(Ordering::SeqCst) && !node_stopping.load(Ordering::SeqCst) {
                    let mut latest = None;
                    loop {
                        match sub.take() {
                            Ok(Some((m, _))) => latest = Some(m.clock),
                            Ok(None) => break,
                            Err(e) => {
                                bad += 1;
                                if bad <= 3 {
                                    eprintln!("[{who}] warning: undecodable /clock sample: {e:?}");
                                }
                                break;
                            }
                        }
                    }
                    if let Some(t) = latest {
                        clock.on_clock(t);
                    }
                    wake.wait(super::wake::IDLE_WAIT);
                }
            })
            .map_err(|e| NodeError::other("/clock thread", e.to_string()))?;
        Ok(ClockReader { stop })
    }
}

impl Drop for ClockReader {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_system_clock_reads_the_system_time_and_ignores_clock_messages() {
        let c = NodeClock::system();
        let before = Time::now().to_nanos();
        c.on_clock(Time::from_nanos(5));
        let t = c.now().to_nanos();
        let after = Time::now().to_nanos();
        assert!((before..=after).contains(&t), "{before} <= {t} <= {after}");
        assert!(c.has_time() && !c.is_sim());
    }

    #[test]
    fn a_sim_clock_reads_zero_then_the_latest_clock_message_shared_by_clones() {
        let c = NodeClock::sim();
        assert_eq!(c.now(), Time::default(), "0 before the first /clock");
        assert!(!c.has_time());
        let clone = c.clone();
        let bag_t = Time::from_nanos(1_700_000_000_123_456_789);
        c.on_clock(bag_t);
        assert_eq!(clone.now(), bag_t, "clones share the time");
        assert!(clone.has_time());
        // The time does not move by itself (the system clock does).
        std::thread::sleep(std::time::Duration::from_millis(2));
        assert_eq!(c.now(), bag_t);
        // A looped bag: back to its start.
        let start = Time::from_nanos(1_700_000_000_000_000_000);
        c.on_clock(start);
        assert_eq!(clone.now(), start);
        assert_eq!(NodeClock::new(true).describe(), "sim (/clock)");
        assert!(!NodeClock::new(false).is_sim());
    }
}
