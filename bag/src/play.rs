//! [`Schedule`]: when each message of a replay is due. Time is passed in (seconds
//! on any monotonic clock), so tests drive it without sleeping.

/// How fast a bag is replayed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pace {
    /// The recorded timing divided by this factor (1 = original, 2 = twice as fast).
    Rate(f64),
    /// Every message as soon as the previous one is published (the publisher's
    /// reliable QoS then paces the replay to what the subscribers keep up with).
    AsFastAsPossible,
}

/// Due times of a replay's messages, with optional looping.
///
/// ```
/// use bag::{Schedule, Pace};
/// // Messages logged at 0, 0.5 s and 1.0 s, replayed twice as fast.
/// let mut s = Schedule::new(&[0, 500_000_000, 1_000_000_000], Pace::Rate(2.0), false);
/// assert_eq!(s.next_due(10.0), Some(0));  // the first message starts the clock
/// assert_eq!(s.next_due(10.2), None);     // the second is due at 10.25
/// assert_eq!(s.next_due(10.25), Some(1));
/// assert_eq!(s.next_due(10.6), Some(2));
/// assert_eq!(s.next_due(99.0), None);     // done
/// assert!(s.finished());
/// ```
#[derive(Clone, Debug)]
pub struct Schedule {
    offsets_s: Vec<f64>,
    pace: Pace,
    looping: bool,
    next: usize,
    start_s: Option<f64>,
    passes: u64,
}

impl Schedule {
    /// `log_times_ns` in replay order; offsets are taken from the first one (a
    /// time earlier than a predecessor is due at once).
    pub fn new(log_times_ns: &[u64], pace: Pace, looping: bool) -> Schedule {
        let t0 = log_times_ns.first().copied().unwrap_or(0);
        let rate = match pace {
            Pace::Rate(r) if r.is_finite() && r > 0.0 => r,
            _ => f64::INFINITY,
        };
        let mut last = 0.0f64;
        let offsets_s = log_times_ns
            .iter()
            .map(|&t| {
                let o = if rate.is_finite() {
                    t.saturating_sub(t0) as f64 * 1e-9 / rate
                } else {
                    0.0
                };
                last = last.max(o);
                last
            })
            .collect();
        Schedule {
            offsets_s,
            pace,
            looping,
            next: 0,
            start_s: None,
            passes: 0,
        }
    }

    /// The index of the next message if it is due at `now_s`, advancing past it.
    pub fn next_due(&mut self, now_s: f64) -> Option<usize> {
        if self.offsets_s.is_empty() {
            return None;
        }
        if self.next >= self.offsets_s.len() {
            if !self.looping {
                return None;
            }
            self.next = 0;
            self.start_s = None;
            self.passes += 1;
        }
        let start = *self.start_s.get_or_insert(now_s);
        let due = match self.pace {
            Pace::AsFastAsPossible => true,
            Pace::Rate(_) => now_s >= start + self.offsets_s[self.next],
        };
        if due {
            self.next += 1;
            Some(self.next - 1)
        } else {
            None
        }
    }

    /// Seconds from `now_s` until the next message is due (0 when due or not started).
    pub fn wait_s(&self, now_s: f64) -> f64 {
        match (self.start_s, self.offsets_s.get(self.next)) {
            (Some(start), Some(o)) => (start + o - now_s).max(0.0),
            _ => 0.0,
        }
    }

    /// Whether every message was handed out (never when looping).
    pub fn finished(&self) -> bool {
        !self.looping && self.next >= self.offsets_s.len()
    }

    /// Completed passes over the bag (looping).
    pub fn passes(&self) -> u64 {
        self.passes
    }

    /// Messages in one pass.
    pub fn len(&self) -> usize {
        self.offsets_s.len()
    }

    pub fn is_empty(&self) -> bool {
        self.offsets_s.is_empty()
    }
}
