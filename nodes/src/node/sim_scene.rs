//! The scene `stereo_capture` simulates: a built-in object, or a part's mesh
//! (`mesh`, e.g. its CAD) with an optional simulated defect pressed in
//! (`defect`) at a pose (`pose`), as `linematch sim|scan --mesh … --defect …
//! --pose …` builds it. The reference a cell inspects against stays nominal.

use std::path::Path;

use scan::scene::{load_mesh, BuiltinObject, Material, Pattern, Pose, Scene};

use super::stereo_capture::CaptureParams;
use super::NodeError;

/// The scene of `params` (source `sim`).
pub fn sim_scene(params: &CaptureParams) -> Result<Scene, NodeError> {
    let mut scene = if params.mesh.is_empty() {
        if !params.defect.is_empty() {
            return Err(NodeError::param(
                "defect",
                "a simulated defect needs a part mesh (`mesh`), not a built-in object",
            ));
        }
        let object = BuiltinObject::from_name(&params.object).ok_or_else(|| {
            NodeError::param(
                "object",
                format!(
                    "unknown object `{}` (known: {})",
                    params.object,
                    BuiltinObject::names()
                ),
            )
        })?;
        Scene::builtin(object, params.seed)
    } else {
        let path = Path::new(&params.mesh);
        let mut mesh = load_mesh(path, params.mesh_scale)
            .map_err(|e| NodeError::param("mesh", format!("{}: {e}", path.display())))?;
        if !params.defect.is_empty() {
            let d = inspect::defect::Defect::parse(&params.defect)
                .map_err(|e| NodeError::param("defect", e.to_string()))?;
            mesh = d.apply(&mesh);
        }
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        Scene::from_mesh(&name, mesh, Material::matte(Pattern::Strokes, params.seed))
    };
    if !params.pose.is_empty() {
        scene.pose = Pose::parse(&params.pose).ok_or_else(|| {
            NodeError::param(
                "pose",
                format!(
                    "expected 6 numbers x,y,z,yaw,pitch,roll (metres, degrees), got `{}`",
                    params.pose
                ),
            )
        })?;
    }
    Ok(scene)
}
