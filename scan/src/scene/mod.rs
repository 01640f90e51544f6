//! Scenes: an object (mesh + material) placed with a pose in the working volume.

pub mod artefacts;
mod import;
mod mesh;
mod objects;
mod pose;
pub mod procedural;
mod texture;
mod tracer;

pub mod shapes;
pub use import::{load_mesh, load_mesh_with_vertex_scalar};
pub use mesh::Mesh;
pub use objects::BuiltinObject;
pub use pose::Pose;
pub use procedural::{procedural_default_pose, procedural_mesh, ProceduralShape};
pub(crate) use texture::hash64;
pub use texture::{luminance, Albedo, ImageTexture, Material, Pattern};
pub use tracer::{Hit, Tracer};

use nalgebra::Isometry3;

/// One object in front of the rig.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Object name (a built-in name or the mesh file's stem).
    pub name: String,
    /// The mesh in its object frame.
    pub mesh_object: Mesh,
    pub material: Material,
    pub pose: Pose,
}

impl Scene {
    /// A built-in object with its default material and pose.
    pub fn builtin(object: BuiltinObject, seed: u64) -> Scene {
        Scene {
            name: object.name().to_string(),
            mesh_object: object.mesh(seed),
            material: object.material(seed),
            pose: object.default_pose(),
        }
    }

    /// An imported mesh, re-centred on its bounding-box centre, with a material.
    pub fn from_mesh(name: &str, mut mesh: Mesh, material: Material) -> Scene {
        if let Some((lo, hi)) = mesh.bounds() {
            let c = nalgebra::center(&lo, &hi).coords;
            for v in &mut mesh.vertices_m {
                *v -= c;
            }
        }
        Scene {
            name: name.to_string(),
            mesh_object: mesh,
            material,
            pose: Pose::at_distance(0.7),
        }
    }

    /// Maps object-frame points to the rig frame.
    pub fn rig_from_object(&self) -> Isometry3<f64> {
        self.pose.rig_from_object()
    }
}
