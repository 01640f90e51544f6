//! `rerun_bridge`: logs what the scanner publishes to a [rerun](https://rerun.io)
//! recording: the frame pairs (every `frame_decimation`-th), the textures, rough and
//! refined flow (colour-coded, magnitude, and EPE against the scan's ground truth
//! when the START event names it), the point cloud, the mesh, the rig (cameras and
//! projector as pinholes in a 3D view) and the scan events. See `docs/rerun.md`.
//!
//! Like the other nodes, the logic is a step struct ([`RerunBridge`]): `on_*` calls
//! with a message, time passed in, no DDS; the executable
//! (`src/bin/rerun_bridge.rs`) subscribes and calls it. Its output is a
//! [`rr::RecordingStream`] (an `.rrd` file, a running viewer, or a spawned one:
//! [`open_recording`]). Messages that cannot be used are dropped and counted in
//! [`Drops`](linematch_nodes::node::Drops), never a panic.

mod bridge;
mod convert;
mod from_bag;
mod params;
pub mod paths;
mod recording;
pub mod rr;
pub mod timelines;

pub use bridge::{BridgeStats, FlowKind, RerunBridge};
pub use from_bag::{log_bag, BagLogged};
pub use params::{BridgeParams, NODE};
pub use recording::{default_blueprint, open_recording};
