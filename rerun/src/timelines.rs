//! Timeline names of the recording.

/// Scan counter: 0 for the first scan the bridge saw, then 1, 2, ...
pub const SCAN: &str = "scan";
/// Frame index in the sweep (per-scan products sit after the last frame).
pub const FRAME: &str = "frame";
/// The message's ROS header stamp.
pub const ROS_TIME: &str = "ros_time";
