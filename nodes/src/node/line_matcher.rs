//! `line_matcher`: assembles each scan from `scan_events` (START … COMPLETE) and
//! the frame topics — left image, right image and `FrameInfo` paired by exact
//! stamp, the scan by `FrameInfo.scan_id` — and streams the pairs into
//! [`scan::matching::Matcher`] as they arrive, in frame-index order (a bounded
//! reorder buffer of `max_pending` pairs; a frame still missing when the buffer is
//! full, or at the end of the scan, is lost and replaced by a dark frame). The
//! scan ends at COMPLETE when every pair is in, else when the missing pairs have
//! come or `complete_wait_s` after COMPLETE (frames and events are separate
//! topics: the last pairs may arrive after COMPLETE); it then publishes
//! `flow/rough` (`32FC2`, NaN invalid) stamped with the scan's stamp, and on
//! `scan_ends` how the scan ended (see [`super::matcher_end`]). Pairs of a
//! scan whose START has not arrived yet are held for it (bounded).

use std::collections::BTreeMap;

use msgs::builtin_interfaces::Time;
use msgs::convert::{flow_to_image, image_to_gray};
use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::sensor_msgs::{CameraInfo, Image};
use msgs::std_msgs::Header;
use msgs::tf2_msgs::TFMessage;
use scan::io::FlowImage;
use scan::matching::{MatchParams, Matcher, Method};
use serde::{Deserialize, Serialize};

use super::params::{NodeParams, ParamSpec, Range};
use super::{stamp_key, topics, Drops, Msg, NodeError, Out, RigSource};

/// Parameters of `line_matcher`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MatcherParams {
    pub method: String,
    pub rig_file: String,
    pub max_pending: u32,
    pub max_unpaired: u32,
    pub complete_wait_s: f64,
    pub idle_timeout_s: f64,
    pub min_coverage: f64,
    pub scans: u32,
    pub linger_s: f64,
}

impl Default for MatcherParams {
    fn default() -> Self {
        MatcherParams {
            method: "paper".into(),
            rig_file: String::new(),
            max_pending: 16,
            max_unpaired: 64,
            complete_wait_s: 0.5,
            idle_timeout_s: 3.0,
            min_coverage: 0.5,
            scans: 0,
            linger_s: 1.0,
        }
    }
}

impl NodeParams for MatcherParams {
    const NODE: &'static str = "line_matcher";
    /// Applied at the next START ([`LineMatcher::set_params`]).
    const WRITABLE: &'static [&'static str] = &[
        "method",
        "complete_wait_s",
        "idle_timeout_s",
        "min_coverage",
    ];
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "method", description: "line matcher: the paper's Algorithm 1 or spacetime (temporal peak)", unit: "-", range: Range::Choice(&["paper", "spacetime"]) },
            ParamSpec { name: "rig_file", description: "rig calibration YAML; empty = from the camera_info topics and /tf_static", unit: "path", range: Range::Any },
            ParamSpec { name: "max_pending", description: "frame pairs held to reorder before a missing one is declared lost", unit: "1", range: Range::Num(1.0, 4096.0) },
            ParamSpec { name: "max_unpaired", description: "images / frame infos held while waiting for the rest of their pair", unit: "1", range: Range::Num(3.0, 65536.0) },
            ParamSpec { name: "complete_wait_s", description: "after a scan's COMPLETE, longest wait for its frame pairs still on the way (frames and events are separate topics) before the missing ones are declared lost; 0 = none", unit: "s", range: Range::Num(0.0, 60.0) },
            ParamSpec { name: "idle_timeout_s", description: "a scan with no new frame pair for this long ends with the missing pairs lost (a lost COMPLETE, a capture killed mid-scan); a few frame periods plus the capture's pauses", unit: "s", range: Range::Num(0.05, 3600.0) },
            ParamSpec { name: "min_coverage", description: "share of a scan's announced frame pairs below which a scan that ended early is ABORTed (no flow) instead of published with its loss", unit: "1", range: Range::Num(0.0, 1.0) },
            ParamSpec { name: "scans", description: "scans to match before exiting, 0 = run until stopped", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last scan so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
        ];
        S
    }
}

struct ScanState {
    id: String,
    header: Header,
    matcher: Matcher,
    expected: usize,
    next: usize,
    pending: BTreeMap<usize, (Vec<u8>, Vec<u8>)>,
    lost: u32,
    received: u32,
    frame_len: usize,
    /// Width and height of the cameras (px).
    matcher_size: (usize, usize),
    /// COMPLETE came while frame pairs were missing: waiting for them.
    completing: bool,
    /// The first [`LineMatcher::tick`] after COMPLETE.
    completing_since: Option<i64>,
    /// The first [`LineMatcher::tick`] after the last pair (or START).
    idle_since: Option<i64>,
}

#[derive(Default)]
struct Partial {
    left: Option<Vec<u8>>,
    right: Option<Vec<u8>>,
    info: Option<FrameInfo>,
}

/// How a scan ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ScanEnd {
    /// The capture's COMPLETE (after any wait for late pairs).
    Complete,
    /// Every pair START announced was in before COMPLETE came.
    AllPairs,
    /// No pair for `idle_timeout_s`: the missing pairs are lost.
    IdleTimeout,
    /// The next scan's START came first.
    Restarted,
}

impl ScanEnd {
    pub fn name(self) -> &'static str {
        match self {
            ScanEnd::Complete => "complete",
            ScanEnd::AllPairs => "all pairs in",
            ScanEnd::IdleTimeout => "idle timeout",
            ScanEnd::Restarted => "restarted",
        }
    }
}

/// What an ended scan gave.
#[derive(Clone, Debug, PartialEq)]
pub struct ScanReport {
    pub scan_id: String,
    pub frames_received: u32,
    pub frames_lost: u32,
    pub valid_pixels: usize,
    pub ended: ScanEnd,
    /// Ended early with fewer than `min_coverage` of its pairs: no flow published.
    pub aborted: bool,
}

/// The matcher's log line of an ended scan (tests parse "N frame pairs, L lost").
impl std::fmt::Display for ScanReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "scan {}: {} frame pairs, {} lost, {} valid pixels, ended: {}{}",
            self.scan_id,
            self.frames_received,
            self.frames_lost,
            self.valid_pixels,
            self.ended.name(),
            if self.aborted { " (aborted)" } else { "" }
        )
    }
}

/// The matcher node's logic.
pub struct LineMatcher {
    pub params: MatcherParams,
    method: Method,
    pub rig: RigSource,
    partial: BTreeMap<i64, Partial>,
    scan: Option<ScanState>,
    finished_ids: std::collections::VecDeque<String>,
    /// START stamps (ns) of the last scans this matcher ended.
    ended_starts: std::collections::VecDeque<i64>,
    pub drops: Drops,
    pub reports: Vec<ScanReport>,
    /// Writable parameters set at run time, for the next scan.
    pending: Option<(MatcherParams, Method)>,
}

const NODE: &str = "line_matcher";

impl LineMatcher {
    pub fn new(params: MatcherParams) -> Result<LineMatcher, NodeError> {
        let method = Method::from_name(&params.method).ok_or_else(|| {
            NodeError::param("method", format!("unknown method `{}`", params.method))
        })?;
        Ok(LineMatcher {
            rig: RigSource::new(&params.rig_file)?,
            params,
            method,
            partial: BTreeMap::new(),
            scan: None,
            finished_ids: Default::default(),
            ended_starts: Default::default(),
            drops: Drops::default(),
            reports: Vec::new(),
            pending: None,
        })
    }

    /// New values of the writable parameters ([`MatcherParams`]'s
    /// `WRITABLE`), taking effect at the next scan's START (a scan under way
    /// keeps its method and timeouts); the other fields of `p` are ignored.
    /// An unknown method is an error and changes nothing.
    pub fn set_params(&mut self, p: MatcherParams) -> Result<(), NodeError> {
        let method = Method::from_name(&p.method)
            .ok_or_else(|| NodeError::param("method", format!("unknown method `{}`", p.method)))?;
        let mut next = self.params.clone();
        next.method = p.method;
        next.complete_wait_s = p.complete_wait_s;
        next.idle_timeout_s = p.idle_timeout_s;
        next.min_coverage = p.min_coverage;
        if self.scan.is_none() {
            self.params = next;
            self.method = method;
        } else {
            self.pending = Some((next, method));
        }
        Ok(())
    }

    /// The matcher's `/diagnostics` values (the executable and the container
    /// publish the same), with its drop counts.
    pub fn status(&self, name: &str, extra: Vec<KeyValue>) -> DiagnosticStatus {
        let lost: u32 = self.reports.iter().map(|r| r.frames_lost).sum();
        let aborted = self.reports.iter().filter(|r| r.aborted).count();
        let early = self
            .reports
            .iter()
            .filter(|r| !r.aborted && r.frames_lost > 0)
            .count();
        let mut values = vec![
            KeyValue::new("scans matched", self.scans_done().to_string()),
            KeyValue::new("frames lost", lost.to_string()),
            KeyValue::new("scans aborted", aborted.to_string()),
            KeyValue::new("scans published incomplete", early.to_string()),
        ];
        values.extend(extra);
        self.drops.status(name, values)
    }

    /// Whether a scan is open (started, not ended yet).
    pub fn in_scan(&self) -> bool {
        self.scan.is_some()
    }

    /// Scans matched so far.
    pub fn scans_done(&self) -> u32 {
        self.reports.len() as u32
    }

    /// Whether every requested scan is done (never with `scans` 0).
    pub fn finished(&self) -> bool {
        self.params.scans > 0 && self.scans_done() >= self.params.scans
    }

    pub fn on_camera_info(&mut self, which: usize, info: CameraInfo) {
        self.rig.on_camera_info(which, info);
    }

    pub fn on_tf(&mut self, tf: TFMessage) {
        self.rig.on_tf(tf);
    }

    pub fn on_scan_event(&mut self, ev: ScanEvent) -> Vec<Out> {
        match ev.event {
            ScanEvent::START => {
                // A scan still waiting for its last frames ends now (they are lost).
                let mut out = if self.scan.as_ref().is_some_and(|s| s.completing) {
                    self.finish(ScanEnd::Complete)
                } else {
                    Vec::new()
                };
                // A capture restarted after a scan ended early starts again with an
                // id it used before: its START is authoritative.
                self.finished_ids.retain(|i| *i != ev.scan_id);
                // A scan that never completed ends now, early, with what it has.
                if let Some(old) = self.scan.as_ref() {
                    eprintln!(
                        "[{NODE}] scan {}: START of {} before its COMPLETE",
                        old.id, ev.scan_id
                    );
                    out.extend(self.finish(ScanEnd::Restarted));
                }
                self.start(ev);
                // Frames that arrived before START (reordered) are used now; held
                // pairs of any other scan are stale (that scan never started before
                // this one did).
                let keys: Vec<i64> = self.partial.keys().copied().collect();
                for k in keys {
                    out.extend(self.try_pair(k));
                }
                let id = self.scan.as_ref().map(|s| s.id.clone());
                let stale: Vec<i64> = self
                    .partial
                    .iter()
                    .filter(|(_, p)| {
                        p.left.is_some()
                            && p.right.is_some()
                            && p.info
                                .as_ref()
                                .is_some_and(|i| Some(&i.scan_id) != id.as_ref())
                    })
                    .map(|(k, _)| *k)
                    .collect();
                for k in stale {
                    if let Some(Partial { info: Some(i), .. }) = self.partial.remove(&k) {
                        let during = id.as_deref().unwrap_or("none");
                        self.drops.drop(
                            NODE,
                            "unknown scan id",
                            format!(
                                "frame of `{}`, a scan that never started (now: `{during}`)",
                                i.scan_id
                            ),
                        );
                    }
                }
                out
            }
            ScanEvent::COMPLETE => self.complete(&ev),
            ScanEvent::ABORT => {
                // An ABORT stamped with a START stamp is a per-scan product: the
                // end that a matcher (this one, heard back) announced for a scan
                // it already ended. Only the capture's own ABORT (stamped when it
                // stopped) discards the open scan; a capture restarted with the
                // same ids must not lose its new scan to the old one's ABORT.
                let stamp = stamp_key(&ev.header.stamp);
                if self.ended_starts.contains(&stamp)
                    || self
                        .scan
                        .as_ref()
                        .is_some_and(|s| stamp_key(&s.header.stamp) == stamp)
                {
                    return Vec::new();
                }
                if self.scan.as_ref().is_some_and(|s| s.id == ev.scan_id) {
                    self.scan = None;
                }
                self.remember_finished(ev.scan_id);
                Vec::new()
            }
            other => {
                self.drops
                    .drop(NODE, "bad scan event", format!("event {other}"));
                Vec::new()
            }
        }
    }

    /// Keeps the ids of the last few ended scans (their late frames are dropped
    /// as late, not held for a scan to come).
    fn remember_finished(&mut self, id: String) {
        if self.finished_ids.len() >= 16 {
            self.finished_ids.pop_front();
        }
        self.finished_ids.push_back(id);
    }

    fn start(&mut self, ev: ScanEvent) {
        if let Some((p, m)) = self.pending.take() {
            self.params = p;
            self.method = m;
        }
        let rig = match self.rig.rig() {
            Ok(r) => r.clone(),
            Err(why) => {
                self.drops
                    .drop(NODE, "no rig", format!("scan {}: {why}", ev.scan_id));
                return;
            }
        };
        let n = ev.line_positions as usize;
        match Matcher::new(self.method, &rig, n, &MatchParams::default()) {
            Ok(matcher) => {
                self.scan = Some(ScanState {
                    id: ev.scan_id,
                    header: Header::new(ev.header.stamp, msgs::convert::RigFrames::default().left),
                    matcher,
                    expected: n,
                    next: 0,
                    pending: BTreeMap::new(),
                    lost: 0,
                    received: 0,
                    frame_len: (rig.left.width_px * rig.left.height_px) as usize,
                    matcher_size: (rig.left.width_px as usize, rig.left.height_px as usize),
                    completing: false,
                    completing_since: None,
                    idle_since: None,
                })
            }
            Err(e) => self
                .drops
                .drop(NODE, "bad scan event", format!("scan {}: {e}", ev.scan_id)),
        }
    }

    fn frame_len(&mut self) -> Option<(u32, u32)> {
        self.rig
            .rig()
            .ok()
            .map(|r| (r.left.width_px, r.left.height_px))
    }

    /// A left (`side` 0) or right (1) frame.
    pub fn on_image(&mut self, side: usize, img: Image) -> Vec<Out> {
        let gray = match image_to_gray(&img) {
            Ok(g) => g,
            Err(e) => {
                self.drops.drop(NODE, "malformed image", e);
                return Vec::new();
            }
        };
        if let Some((w, h)) = self.frame_len() {
            if gray.dimensions() != (w, h) {
                self.drops.drop(
                    NODE,
                    "wrong image size",
                    format!(
                        "{}x{} but the rig's cameras are {w}x{h}",
                        gray.width(),
                        gray.height()
                    ),
                );
                return Vec::new();
            }
        }
        let key = stamp_key(&img.header.stamp);
        let slot = self.partial.entry(key).or_default();
        let data = gray.into_raw();
        if side == 0 {
            slot.left = Some(data)
        } else {
            slot.right = Some(data)
        }
        let out = self.try_pair(key);
        self.evict();
        out
    }

    pub fn on_frame_info(&mut self, info: FrameInfo) -> Vec<Out> {
        let key = stamp_key(&info.header.stamp);
        self.partial.entry(key).or_default().info = Some(info);
        let out = self.try_pair(key);
        self.evict();
        out
    }

    /// Called every loop round with the current time: a scan whose COMPLETE came
    /// while frame pairs were missing ends `complete_wait_s` after the first tick
    /// that saw it waiting (the missing pairs are lost); any scan ends
    /// `idle_timeout_s` after the first tick that followed its last pair (or its
    /// START), announced on `scan_events` (see the module doc).
    pub fn tick(&mut self, now: Time) -> Vec<Out> {
        let now_ns = now.to_nanos();
        let wait_ns = (self.params.complete_wait_s * 1e9) as i64;
        let idle_ns = (self.params.idle_timeout_s * 1e9) as i64;
        let Some(scan) = self.scan.as_mut() else {
            return Vec::new();
        };
        if scan.completing {
            let since = *scan.completing_since.get_or_insert(now_ns);
            if now_ns - since >= wait_ns {
                return self.finish(ScanEnd::Complete);
            }
        }
        let idle = *scan.idle_since.get_or_insert(now_ns);
        if now_ns - idle >= idle_ns {
            return self.finish(ScanEnd::IdleTimeout);
        }
        Vec::new()
    }

    fn evict(&mut self) {
        let cap = self.params.max_unpaired as usize;
        while self.partial.len() > cap {
            if let Some((k, _)) = self.partial.pop_first() {
                self.drops.drop(
                    NODE,
                    "unpaired frame",
                    format!("stamp {k} ns never got its left image, right image and frame_info"),
                );
            }
        }
    }

    fn try_pair(&mut self, key: i64) -> Vec<Out> {
        let complete = self
            .partial
            .get(&key)
            .is_some_and(|p| p.left.is_some() && p.right.is_some() && p.info.is_some());
        if !complete {
            return Vec::new();
        }
        let Some(Partial {
            left: Some(l),
            right: Some(r),
            info: Some(info),
        }) = self.partial.remove(&key)
        else {
            return Vec::new();
        };
        let current = self.scan.as_ref().map(|s| s.id.clone());
        if current.as_deref() != Some(info.scan_id.as_str()) {
            if self.finished_ids.contains(&info.scan_id) {
                self.drops.drop(
                    NODE,
                    "late frame",
                    format!(
                        "frame {} of `{}` after its scan ended",
                        info.frame_index, info.scan_id
                    ),
                );
            } else if self.partial.len() < self.params.max_unpaired as usize {
                // A scan not started yet (its START still on the way: the frames and
                // the events are separate topics): keep the pair for it, bounded.
                self.partial.insert(
                    key,
                    Partial {
                        left: Some(l),
                        right: Some(r),
                        info: Some(info),
                    },
                );
            } else {
                let during = current.map_or("outside any scan".to_string(), |c| {
                    format!("during scan `{c}`")
                });
                self.drops.drop(
                    NODE,
                    "unknown scan id",
                    format!("frame of `{}` {during}", info.scan_id),
                );
            }
            return Vec::new();
        }
        let Some(scan) = self.scan.as_mut() else {
            return Vec::new();
        };
        if info.kind != FrameInfo::LINE {
            return Vec::new();
        }
        let k = info.frame_index as usize;
        if k >= scan.expected || k < scan.next || scan.pending.contains_key(&k) {
            self.drops.drop(
                NODE,
                "bad frame index",
                format!("frame {k} of {} (next {})", scan.expected, scan.next),
            );
            return Vec::new();
        }
        scan.received += 1;
        scan.idle_since = None;
        scan.pending.insert(k, (l, r));
        let cap = self.params.max_pending as usize;
        if let Err(e) = drain(scan, cap) {
            self.drops.drop(NODE, "matcher error", e);
        }
        if all_in(scan) {
            let how = if scan.completing {
                ScanEnd::Complete
            } else {
                ScanEnd::AllPairs
            };
            return self.finish(how);
        }
        Vec::new()
    }

    fn complete(&mut self, ev: &ScanEvent) -> Vec<Out> {
        let wait = self.params.complete_wait_s > 0.0;
        match self.scan.as_mut() {
            Some(s) if s.id == ev.scan_id => {
                if wait && !all_in(s) {
                    // Some pairs are still on the way: wait for them (see tick).
                    s.completing = true;
                    return Vec::new();
                }
            }
            // Ended already (every pair was in, or it timed out): nothing to do.
            _ if self.finished_ids.contains(&ev.scan_id) => return Vec::new(),
            _ => {
                self.drops.drop(
                    NODE,
                    "unknown scan id",
                    format!("COMPLETE of `{}` without its START", ev.scan_id),
                );
                return Vec::new();
            }
        }
        self.finish(ScanEnd::Complete)
    }

    /// Ends the current scan: missing pairs are lost, the flow is published
    /// (or, for a scan that ended early below `min_coverage`, an ABORT).
    fn finish(&mut self, ended: ScanEnd) -> Vec<Out> {
        let Some(mut scan) = self.scan.take() else {
            return Vec::new();
        };
        self.remember_finished(scan.id.clone());
        if self.ended_starts.len() >= 16 {
            self.ended_starts.pop_front();
        }
        self.ended_starts.push_back(stamp_key(&scan.header.stamp));
        let early = matches!(ended, ScanEnd::IdleTimeout | ScanEnd::Restarted);
        let coverage = if scan.expected == 0 {
            1.0
        } else {
            f64::from(scan.received) / scan.expected as f64
        };
        let mut out = Vec::new();
        let mut early_message = None;
        if early {
            let abort = coverage < self.params.min_coverage;
            let missing = scan.expected.saturating_sub(scan.received as usize);
            let why = match ended {
                ScanEnd::Restarted => "the next scan started before its COMPLETE".to_string(),
                _ => format!("no frame pair for {} s", self.params.idle_timeout_s),
            };
            let message = format!(
                "line_matcher: {why}, {missing} of {} pairs lost{}",
                scan.expected,
                if abort {
                    format!(
                        "; below min_coverage {} ({:.1} % in): aborted",
                        self.params.min_coverage,
                        100.0 * coverage
                    )
                } else {
                    String::new()
                }
            );
            eprintln!("[{NODE}] scan {}: {message}", scan.id);
            let event = if abort {
                ScanEvent::ABORT
            } else {
                ScanEvent::COMPLETE
            };
            out.push(end_event(
                topics::SCAN_EVENTS,
                &scan,
                event,
                message.clone(),
            ));
            if abort {
                // An empty flow under the scan's stamp ends the scan in the
                // refiner and the mesh publisher too (it counts toward `scans`).
                let (w, h) = (scan.matcher_size.0, scan.matcher_size.1);
                match flow_to_image(&FlowImage::new_invalid(w, h), scan.header.clone()) {
                    Ok(img) => out.insert(0, Out::new(topics::FLOW_ROUGH, Msg::Image(img))),
                    Err(e) => self.drops.drop(NODE, "matcher error", e),
                }
                self.reports.push(ScanReport {
                    scan_id: scan.id.clone(),
                    frames_received: scan.received,
                    frames_lost: missing as u32,
                    valid_pixels: 0,
                    ended,
                    aborted: true,
                });
                out.push(end_event(topics::SCAN_ENDS, &scan, event, message));
                return out;
            }
            early_message = Some(message);
        }
        if let Err(e) = drain(&mut scan, 0) {
            out.push(matcher_error(&scan, &e));
            self.drops.drop(NODE, "matcher error", e);
            return out;
        }
        if scan.lost > 0 {
            eprintln!(
                "[{NODE}] scan {}: {} of {} frame pairs lost (replaced by dark frames)",
                scan.id, scan.lost, scan.expected
            );
        }
        // How the scan ended, made before `finish` consumes the matcher.
        let mut end = end_msg(&scan, ScanEvent::COMPLETE, String::new());
        let result = match scan.matcher.finish() {
            Ok(r) => r,
            Err(e) => {
                end.event = ScanEvent::ABORT;
                end.message = format!("line_matcher: matcher error: {e}");
                out.push(Out::new(topics::SCAN_ENDS, Msg::ScanEvent(end)));
                self.drops.drop(NODE, "matcher error", e);
                return out;
            }
        };
        let report = ScanReport {
            scan_id: scan.id.clone(),
            frames_received: scan.received,
            frames_lost: scan.lost,
            valid_pixels: result.valid_count(),
            ended,
            aborted: false,
        };
        let message = early_message.unwrap_or_else(|| {
            format!(
                "line_matcher: ended: {}, {} of {} pairs lost, {} valid pixels",
                ended.name(),
                report.frames_lost,
                scan.expected,
                report.valid_pixels
            )
        });
        self.reports.push(report);
        match flow_to_image(&result.flow, scan.header.clone()) {
            // The flow first: a node that ends its scan on the event finds it in.
            Ok(img) => out.insert(0, Out::new(topics::FLOW_ROUGH, Msg::Image(img))),
            Err(e) => self.drops.drop(NODE, "matcher error", e),
        }
        // Last: how the scan ended, for the capture's `~/scan` goal.
        end.message = message;
        out.push(Out::new(topics::SCAN_ENDS, Msg::ScanEvent(end)));
        out
    }

    /// The flow of a finished scan, for tests: the last `flow/rough` as core type.
    pub fn flow_of(out: &[Out]) -> Option<FlowImage> {
        out.iter().find_map(|o| match &o.msg {
            Msg::Image(i) if o.topic == topics::FLOW_ROUGH => msgs::convert::image_to_flow(i).ok(),
            _ => None,
        })
    }
}

/// A `ScanEvent` on `topic` about the end of `scan`, under its START stamp:
/// `frame_count` = the pairs that came, `line_positions` = those announced.
fn end_event(topic: &'static str, scan: &ScanState, event: u8, message: String) -> Out {
    Out::new(topic, Msg::ScanEvent(end_msg(scan, event, message)))
}

/// The `ScanEvent` of [`end_event`].
fn end_msg(scan: &ScanState, event: u8, message: String) -> ScanEvent {
    ScanEvent {
        header: scan.header.clone(),
        scan_id: scan.id.clone(),
        event,
        frame_count: scan.received,
        line_positions: scan.expected as u32,
        message,
    }
}

/// The end of a scan the matcher could not finish (no flow): an ABORT on
/// `scan_ends`, so that a `~/scan` goal does not wait for it.
fn matcher_error(scan: &ScanState, e: &impl std::fmt::Display) -> Out {
    end_event(
        topics::SCAN_ENDS,
        scan,
        ScanEvent::ABORT,
        format!("line_matcher: matcher error: {e}"),
    )
}

/// Whether every expected pair of the scan has been pushed or is pending.
fn all_in(scan: &ScanState) -> bool {
    scan.next + scan.pending.len() >= scan.expected
}

/// Pushes pending pairs in index order; while more than `cap` wait behind a gap
/// (all of them when `cap` is 0, i.e. at COMPLETE), the gap is a lost frame.
fn drain(scan: &mut ScanState, cap: usize) -> scan::Result<()> {
    loop {
        if let Some((l, r)) = scan.pending.remove(&scan.next) {
            scan.matcher.push(&l, &r)?;
            scan.next += 1;
            continue;
        }
        let flush = if cap == 0 {
            scan.next < scan.expected
        } else {
            scan.pending.len() > cap
        };
        if !flush {
            return Ok(());
        }
        if scan.lost < 5 {
            eprintln!("[{NODE}] scan {}: frame {} lost", scan.id, scan.next);
        }
        let dark = vec![0u8; scan.frame_len];
        scan.matcher.push(&dark, &dark)?;
        scan.lost += 1;
        scan.next += 1;
    }
}
