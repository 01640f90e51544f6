//! When a downstream node gives up waiting for a scan's inputs: `line_matcher`
//! announces every scan's end on `scan_ends` (under the scan's START stamp), and
//! a node that has not ended the scan by `input_timeout_s` after that gives it up
//! (`gan_refiner`, `mesh_publisher`). Time is passed in.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use linematch_nodes::node::input_deadlines::InputDeadlines;
//! let mut d = InputDeadlines::default();
//! let t0 = Instant::now();
//! d.arm(7, "scan_0007", t0, 30.0);
//! d.arm(8, "scan_0008", t0, 30.0);
//! d.done(8); // its flow came
//! d.arm(8, "scan_0008", t0, 30.0); // a late end: ignored
//! assert!(d.due(t0 + Duration::from_secs(29)).is_empty());
//! assert_eq!(d.due(t0 + Duration::from_secs(30)), vec![(7, "scan_0007".to_string())]);
//! assert!(d.due(t0 + Duration::from_secs(99)).is_empty()); // given up once
//! ```

use std::collections::{BTreeMap, VecDeque};
use std::time::{Duration, Instant};

/// Scans by START stamp, each with what the node keeps of it (`T`: its id, or
/// its end event), bounded by [`CAP`].
#[derive(Debug)]
pub struct InputDeadlines<T = String> {
    /// START stamp → (what is kept, when to give it up).
    armed: BTreeMap<i64, (T, Instant)>,
    /// START stamps of the scans ended lately (an end heard after them).
    recent: VecDeque<i64>,
}

/// Scans kept armed and remembered as ended (the oldest go first).
pub const CAP: usize = 64;

impl<T> Default for InputDeadlines<T> {
    fn default() -> Self {
        InputDeadlines {
            armed: BTreeMap::new(),
            recent: VecDeque::new(),
        }
    }
}

impl<T> InputDeadlines<T> {
    /// The end of scan `key` was heard at `now`: give it up `timeout_s` later
    /// (a node's `input_timeout_s`), unless it has ended here already. Returns
    /// whether it was armed.
    pub fn arm(&mut self, key: i64, kept: impl Into<T>, now: Instant, timeout_s: f64) -> bool {
        if self.recent.contains(&key) {
            return false;
        }
        let at = now + Duration::from_secs_f64(timeout_s.max(0.0));
        super::bounded_insert(&mut self.armed, key, (kept.into(), at), CAP);
        true
    }

    /// Scan `key` ended here (its product went out, or it was given up).
    pub fn done(&mut self, key: i64) {
        self.armed.remove(&key);
        if self.recent.len() >= CAP {
            self.recent.pop_front();
        }
        self.recent.push_back(key);
    }

    /// The scans whose time has come at `now`, as (START stamp, what was kept);
    /// each is marked ended, so it comes once.
    pub fn due(&mut self, now: Instant) -> Vec<(i64, T)> {
        let keys: Vec<i64> = self
            .armed
            .iter()
            .filter(|(_, (_, at))| *at <= now)
            .map(|(k, _)| *k)
            .collect();
        let mut out = Vec::new();
        for key in keys {
            if let Some((id, _)) = self.armed.remove(&key) {
                self.done(key);
                out.push((key, id));
            }
        }
        out
    }
}
