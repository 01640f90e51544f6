//! How a `~/scan` goal learns how its scan ended downstream: `line_matcher`
//! announces the end of every scan on [`topics::SCAN_ENDS`](super::topics::SCAN_ENDS)
//! (a `ScanEvent` COMPLETE or ABORT under the scan's START stamp, `frame_count`
//! = pairs matched of `line_positions`, `message` = how it ended). The capture
//! keeps the last ends it heard ([`MatcherEnds`]: the matcher may end a scan
//! before the capture has published its COMPLETE) and, after its own end of a
//! goal's scan, waits for the matcher's ([`EndWait`]), at most `matcher_wait_s`.
//! Pure: the time is passed in.

use std::collections::VecDeque;

use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::{ScanEvent, ScanResult};
use ros2_client::action::GoalStatusEnum;

use super::stamp_key;

/// Matcher ends kept for a goal's scan that has not finished on the capture's side.
pub const KEEP_ENDS: usize = 16;

/// The last matcher ends heard, oldest first, at most [`KEEP_ENDS`].
#[derive(Debug, Default)]
pub struct MatcherEnds {
    heard: VecDeque<ScanEvent>,
}

impl MatcherEnds {
    /// An end heard on `scan_ends` (anything but COMPLETE or ABORT is ignored).
    pub fn on_end(&mut self, ev: ScanEvent) {
        if ev.event != ScanEvent::COMPLETE && ev.event != ScanEvent::ABORT {
            return;
        }
        if self.heard.len() >= KEEP_ENDS {
            self.heard.pop_front();
        }
        self.heard.push_back(ev);
    }

    /// Takes the end of the scan `scan_id` started at `start` (id and START
    /// stamp both: a restarted capture may repeat an id).
    pub fn take(&mut self, scan_id: &str, start: &Time) -> Option<ScanEvent> {
        let key = stamp_key(start);
        let i = self
            .heard
            .iter()
            .position(|e| e.scan_id == scan_id && stamp_key(&e.header.stamp) == key)?;
        self.heard.remove(i)
    }
}

/// The capture's side of a goal's scan, as it ended there (COMPLETE published).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CapturedScan {
    pub scan_id: String,
    /// The scan's START stamp (the matcher stamps its end with it).
    pub start: Time,
    /// Frame pairs published.
    pub frames_sent: u32,
    pub frames_expected: u32,
    /// Of those, pairs whose left, right or frame_info could not be published.
    pub unpublished: u32,
}

impl CapturedScan {
    fn published(&self) -> String {
        if self.unpublished > 0 {
            format!(
                "{} of {} frame pairs could not be published",
                self.unpublished, self.frames_expected
            )
        } else {
            format!("{} frame pairs published", self.frames_sent)
        }
    }
}

/// How the wait for the matcher's end stands.
#[derive(Debug, PartialEq)]
pub enum Waited {
    /// Not heard yet, not given up: call [`EndWait::step`] again.
    Waiting,
    /// The goal ends with this status and result.
    Done(GoalStatusEnum, ScanResult),
}

/// A goal's wait for `line_matcher`'s end of its scan, from the capture's
/// COMPLETE on, at most `timeout_s`.
#[derive(Debug)]
pub struct EndWait {
    scan: CapturedScan,
    since_ns: i64,
    timeout_s: f64,
}

impl EndWait {
    /// Starts waiting at `now` (the capture has just published the scan's COMPLETE).
    pub fn new(scan: CapturedScan, now: Time, timeout_s: f64) -> EndWait {
        EndWait {
            scan,
            since_ns: now.to_nanos(),
            timeout_s,
        }
    }

    /// One round at `now`: the matcher's end from `ends` (taken), else giving up
    /// when no matcher is there to hear from (`matcher_present` false), or when
    /// `timeout_s` has passed since the wait began.
    pub fn step(&self, ends: &mut MatcherEnds, matcher_present: bool, now: Time) -> Waited {
        if let Some(end) = ends.take(&self.scan.scan_id, &self.scan.start) {
            let (status, result) = with_matcher_end(&self.scan, &end);
            return Waited::Done(status, result);
        }
        let waited_s = (now.to_nanos() - self.since_ns) as f64 * 1e-9;
        let why = if !matcher_present {
            "no line_matcher publishes scan_ends: how the scan ended downstream is not known"
                .to_string()
        } else if waited_s >= self.timeout_s {
            format!(
                "gave up after {:.1} s waiting for line_matcher's end of the scan (matcher_wait_s {})",
                waited_s.max(0.0),
                self.timeout_s
            )
        } else {
            return Waited::Waiting;
        };
        Waited::Done(
            GoalStatusEnum::Succeeded,
            without_matcher_end(&self.scan, &why),
        )
    }

    /// The goal ends before the matcher's end came (a cancel, a shutdown):
    /// `why`, after how long it had waited at `now`.
    pub fn cut_short(&self, now: Time, why: &str) -> ScanResult {
        let waited_s = ((now.to_nanos() - self.since_ns) as f64 * 1e-9).max(0.0);
        without_matcher_end(
            &self.scan,
            &format!("{why} after {waited_s:.1} s waiting for line_matcher's end of the scan"),
        )
    }
}

/// The result of a goal whose scan the matcher ended with `end`: ABORTED when
/// the matcher ABORTed it (below `min_coverage`, no flow), else SUCCEEDED;
/// `dropped_frames` = the pairs the matcher did not get.
pub fn with_matcher_end(scan: &CapturedScan, end: &ScanEvent) -> (GoalStatusEnum, ScanResult) {
    let lost = end.line_positions.saturating_sub(end.frame_count);
    let status = if end.event == ScanEvent::ABORT {
        GoalStatusEnum::Aborted
    } else {
        GoalStatusEnum::Succeeded
    };
    let result = ScanResult {
        scan_id: scan.scan_id.clone(),
        frame_count: scan.frames_sent,
        dropped_frames: lost,
        message: format!("{}; {}", scan.published(), end.message),
    };
    (status, result)
}

/// The result of a goal whose scan's end downstream is not known: the capture's
/// own count, and `why`.
pub fn without_matcher_end(scan: &CapturedScan, why: &str) -> ScanResult {
    ScanResult {
        scan_id: scan.scan_id.clone(),
        frame_count: scan.frames_sent,
        dropped_frames: scan.unpublished,
        message: format!("{}; {why}", scan.published()),
    }
}
