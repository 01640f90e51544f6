//! File formats: OpenEXR flow/depth, PNG images, mesh files, atomic output folders.

mod atomic;
mod exr;
mod mesh_files;
mod png;

pub use atomic::{replace_dir, write_file_atomic, AtomicDir};
pub use exr::{
    read_depth_exr, read_flow_exr, write_depth_exr, write_flow_exr, write_scalar_exr, FlowImage,
};
pub use mesh_files::{write_mesh, write_mesh_with_uncertainty, MeshFormat, PLY_UNCERTAINTY};
pub use png::{read_gray_png, read_rgb_png, save_png, write_mask_png};
