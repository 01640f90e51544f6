//! The LineMatch ROS 2 node suite, thin over the `scan` core.
//!
//! - [`node`]: one module per node — a parameter struct and a pure step function
//!   (messages in, messages out, time passed in, no DDS) that tests drive directly —
//!   plus the ros2-client runtime the node executables share ([`node::ros`],
//!   [`node::dds`], …) and their command line ([`node::node_args`]).
//! - [`launch`]: `linematch launch FILE`, starting the nodes as processes from a
//!   ROS-2-YAML-launch-shaped file.

pub mod launch;
pub mod node;
