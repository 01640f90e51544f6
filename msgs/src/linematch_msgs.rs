//! `linematch_msgs`: LineMatch's own package, only for what has no standard type:
//! scan bookkeeping (`ScanEvent`, `FrameInfo`), the inspection verdict
//! (`InspectionVerdict`, `Metric`) and the `Scan` action.
//!
//! The definitions are the files of the ROS 2 interface package that `msgs/` also
//! is (`package.xml`, `CMakeLists.txt`, `msg/*.msg`, `action/Scan.action`; README,
//! "Using it from a ROS 2 system"): the texts below are those files, read with
//! `include_str!`, so what a colcon workspace builds and what this crate serialises
//! against and writes into bag schemas cannot drift. The action's three parts are
//! spelt out again (a `const` split of the file needs Rust 1.87, the crate's MSRV
//! is 1.85); `tests/schema.rs` checks that they join to the file, and
//! `tests/interface_package.rs` that rosidl's split of the file gives them.

use serde::{Deserialize, Serialize};

use crate::std_msgs::Header;
use crate::{ros_message, RosAction};

/// `linematch_msgs/msg/ScanEvent`: a scan started, completed or was aborted.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScanEvent {
    pub header: Header,
    /// Unique id of the scan; every message of the scan carries it.
    pub scan_id: String,
    /// `ScanEvent::START`, `COMPLETE` or `ABORT`.
    pub event: u8,
    /// Frame pairs captured so far (0 at START, all of them at COMPLETE).
    pub frame_count: u32,
    /// Projector line positions the scan sweeps.
    pub line_positions: u32,
    /// Why the scan was aborted; empty otherwise.
    pub message: String,
}

impl ScanEvent {
    pub const START: u8 = 0;
    pub const COMPLETE: u8 = 1;
    pub const ABORT: u8 = 2;
}

/// `linematch_msgs/msg/FrameInfo`: what one captured frame pair shows. Its
/// `header.stamp` equals the stamps of the left and right images it describes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FrameInfo {
    pub header: Header,
    pub scan_id: String,
    /// `FrameInfo::LINE`, `BLACK`, `WHITE` or `TEXTURE`.
    pub kind: u8,
    /// Index of the line frame in the sweep, from 0 (0 for the other kinds).
    pub frame_index: u32,
    /// Projector column of the line, projector pixels (0 unless kind is LINE).
    pub projector_column: f64,
}

impl FrameInfo {
    pub const LINE: u8 = 0;
    pub const BLACK: u8 = 1;
    pub const WHITE: u8 = 2;
    pub const TEXTURE: u8 = 3;
}

/// `linematch_msgs/msg/Metric`: one named quality figure with its unit.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Metric {
    /// e.g. `epe_mean`, `surface_distance_mean`, `coverage`.
    pub name: String,
    pub value: f64,
    /// e.g. `px`, `mm`, `1` (a fraction).
    pub unit: String,
}

/// `linematch_msgs/msg/InspectionVerdict`: the verdict on one inspected part
/// (scan) against its CAD, with the figures it was judged on (as the
/// `inspection.json` of `linematch inspect`). `header.stamp` is the scan's
/// START stamp (as its points').
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InspectionVerdict {
    pub header: Header,
    pub scan_id: String,
    /// `verdict == PASS`.
    pub pass: bool,
    /// e.g. `alignment_rms` (mm), `overlap` (1), `deviation_p95_abs` (mm),
    /// `in_tolerance_share` (1), `coverage` (1), `defects` (1).
    pub metrics: Vec<Metric>,
    /// One line for an operator: the reason for the verdict.
    pub summary: String,
    /// `InspectionVerdict::PASS`, `FAIL` or `UNCERTAIN` (the measurement cannot
    /// decide, or the scan could not be inspected: `summary` says which).
    pub verdict: u8,
    /// Centres of the out-of-tolerance regions, reference (CAD) frame, metres.
    pub defect_centres: Vec<crate::geometry_msgs::Point>,
    /// Their signed peak deviations, mm (negative: a dent).
    pub defect_peaks_mm: Vec<f64>,
    /// Their areas, mm².
    pub defect_areas_mm2: Vec<f64>,
    /// The alignment, reference from scan (scan = the points' frame), 4×4 row
    /// by row; empty when the scan could not be aligned.
    pub reference_from_scan: Vec<f64>,
    /// Folder of the per-part report (inspection.json, deviation.ply,
    /// report.md); empty when none was written.
    pub report_path: String,
}

impl InspectionVerdict {
    pub const PASS: u8 = 0;
    pub const FAIL: u8 = 1;
    pub const UNCERTAIN: u8 = 2;
}

/// Goal of the `Scan` action (`linematch_msgs/action/Scan_Goal`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScanGoal {
    /// Object to scan: a simulator object name; empty for whatever is in the cell.
    pub object: String,
}

/// Result of the `Scan` action (`linematch_msgs/action/Scan_Result`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScanResult {
    pub scan_id: String,
    /// Frame pairs captured.
    pub frame_count: u32,
    /// Frame pairs lost or incomplete.
    pub dropped_frames: u32,
    /// One line for an operator: what happened, or why the scan did not finish.
    pub message: String,
}

/// Feedback of the `Scan` action (`linematch_msgs/action/Scan_Feedback`).
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ScanFeedback {
    pub frames_captured: u32,
    pub frames_expected: u32,
}

/// `linematch_msgs/action/Scan`: capture one scan.
#[derive(Clone, Copy, Debug)]
pub struct Scan;

impl RosAction for Scan {
    type Goal = ScanGoal;
    type Result = ScanResult;
    type Feedback = ScanFeedback;
    const PACKAGE: &'static str = "linematch_msgs";
    const NAME: &'static str = "Scan";
    const TYPE_NAME: &'static str = "linematch_msgs/action/Scan";
    const ACTION_TEXT: &'static str = include_str!("../action/Scan.action");
}

ros_message!(
    ScanEvent,
    "linematch_msgs",
    "msg",
    "ScanEvent",
    include_str!("../msg/ScanEvent.msg"),
    [Header]
);
ros_message!(
    FrameInfo,
    "linematch_msgs",
    "msg",
    "FrameInfo",
    include_str!("../msg/FrameInfo.msg"),
    [Header]
);
ros_message!(
    Metric,
    "linematch_msgs",
    "msg",
    "Metric",
    include_str!("../msg/Metric.msg"),
    []
);
ros_message!(
    InspectionVerdict,
    "linematch_msgs",
    "msg",
    "InspectionVerdict",
    include_str!("../msg/InspectionVerdict.msg"),
    [Header, Metric, crate::geometry_msgs::Point]
);
ros_message!(
    ScanGoal,
    "linematch_msgs",
    "action",
    "Scan_Goal",
    "string object\n",
    []
);
ros_message!(
    ScanResult,
    "linematch_msgs",
    "action",
    "Scan_Result",
    "string scan_id\nuint32 frame_count\nuint32 dropped_frames\nstring message\n",
    []
);
ros_message!(
    ScanFeedback,
    "linematch_msgs",
    "action",
    "Scan_Feedback",
    "uint32 frames_captured\nuint32 frames_expected\n",
    []
);
