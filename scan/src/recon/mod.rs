//! Reconstruction: flow → organised point cloud (left-camera frame) → grid mesh.

mod mesh;
mod triangulate;

pub use mesh::{grid_mesh, vertex_values, MeshParams};
pub use triangulate::{triangulate_flow, PointCloud};
