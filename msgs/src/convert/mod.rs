//! Conversions between messages and the core types of `scan` — the one place
//! where the wire meets the algorithms.
//!
//! | core type | message | notes |
//! |---|---|---|
//! | `image::GrayImage` | `sensor_msgs/Image` `mono8` | frames Q_l, Q_r; `8UC1` is read too |
//! | `image::RgbImage` | `sensor_msgs/Image` `rgb8` | textures S_l, S_r; `bgr8` is read too |
//! | [`FlowImage`](scan::io::FlowImage) | `sensor_msgs/Image` `32FC2` | flow u, v in px, NaN = invalid |
//! | [`PointCloud`](scan::recon::PointCloud) (+ colours) | organised `sensor_msgs/PointCloud2` | fields x y z rgb (float32), NaN = no point |
//! | [`scan::scene::Mesh`] | `shape_msgs/Mesh`, `visualization_msgs/Marker` | TRIANGLE_LIST for RViz |
//! | [`Camera`](scan::rig::Camera) | `sensor_msgs/CameraInfo` | `plumb_bob`, K, D, R = I, P = [K 0] (raw images) |
//! | [`Rig`](scan::rig::Rig) | `tf2_msgs/TFMessage` | rig → left, right, projector (for `/tf_static`) |
//! | `nalgebra::Isometry3` | `geometry_msgs/Transform`, `Pose` | |
//!
//! Conversions *from* messages validate everything they read and return a
//! [`ConvertError`] naming the message type, the field and the cause; they never
//! panic. Conversions *to* messages take the header (stamp and frame) from the caller.
//!
//! One family per file, every function re-exported here (`msgs::convert::…`):
//! `images.rs` (frames, textures, flow), `cloud.rs` (PointCloud2), `mesh.rs`
//! (Mesh, Marker), `geometry.rs` (points, transforms, poses), `camera.rs`
//! (CameraInfo, the rig's tf).

mod camera;
mod cloud;
mod geometry;
mod images;
mod mesh;

pub use camera::*;
pub use cloud::*;
pub use geometry::*;
pub use images::*;
pub use mesh::*;

/// A message (or core value) that cannot be converted: which type, which field, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error("{what}: field `{field}`: {reason}")]
    Field {
        /// Message type (`sensor_msgs/msg/Image`) or core type (`scan::io::FlowImage`).
        what: &'static str,
        /// Field, with an index where it helps: `data`, `k[1]`, `vertices[7].x`.
        field: String,
        reason: String,
    },
}

impl ConvertError {
    pub(crate) fn new(
        what: &'static str,
        field: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        ConvertError::Field {
            what,
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The field the error is about.
    pub fn field(&self) -> &str {
        match self {
            ConvertError::Field { field, .. } => field,
        }
    }
}

pub(crate) type Result<T> = std::result::Result<T, ConvertError>;

pub(crate) const FLOW_WHAT: &str = "scan::io::FlowImage";
pub(crate) const CLOUD_WHAT: &str = "scan::recon::PointCloud";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_packing_follows_the_pcl_convention() {
        let f = pack_rgb(0x12, 0x34, 0x56);
        assert_eq!(f.to_bits(), 0x0012_3456);
        // Little-endian bytes of the float: b, g, r, 0.
        assert_eq!(f.to_le_bytes(), [0x56, 0x34, 0x12, 0x00]);
        assert_eq!(unpack_rgb(f), [0x12, 0x34, 0x56]);
    }

    #[test]
    fn padded_rows_are_packed() {
        let data = [1, 2, 0, 3, 4, 0];
        assert_eq!(packed_rows(&data, 3, 2), vec![1, 2, 3, 4]);
    }
}
