//! Mesh import (OBJ, PLY, STL) through well-kept crates: tobj, ply-rs-bw, stl_io.

use std::path::Path;

use nalgebra::Point3;

use super::Mesh;
use crate::{Error, Result};

/// Loads a mesh; `scale` converts file units to metres (0.001 for millimetres).
pub fn load_mesh(path: &Path, scale: f64) -> Result<Mesh> {
    load(path, scale, None).map(|(mesh, _)| mesh)
}

/// [`load_mesh`], and the per-vertex scalar property `name` of a PLY file (e.g.
/// [`crate::io::PLY_UNCERTAINTY`]) in vertex order, from the same parse, not
/// scaled; `None` for another format or a PLY whose vertices have no such
/// property. A vertex whose value is not a number fails the load.
pub fn load_mesh_with_vertex_scalar(
    path: &Path,
    scale: f64,
    name: &str,
) -> Result<(Mesh, Option<Vec<f64>>)> {
    load(path, scale, Some(name))
}

fn load(path: &Path, scale: f64, scalar: Option<&str>) -> Result<(Mesh, Option<Vec<f64>>)> {
    let bad = |reason: String| Error::Mesh {
        path: path.to_path_buf(),
        reason,
    };
    if !(scale.is_finite() && scale > 0.0) {
        return Err(bad(format!("unit scale must be positive, got {scale}")));
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    let (mut mesh, values) = match ext.as_str() {
        "obj" => (load_obj(path).map_err(bad)?, None),
        "ply" => {
            let ply = read_ply(path).map_err(bad)?;
            let values = match scalar {
                Some(name) => vertex_scalar(&ply, name).map_err(bad)?,
                None => None,
            };
            (mesh_from_ply(&ply).map_err(bad)?, values)
        }
        "stl" => (load_stl(path).map_err(bad)?, None),
        other => {
            return Err(bad(format!(
                "unknown mesh format `.{other}` (use .obj, .ply or .stl)"
            )))
        }
    };
    for v in &mut mesh.vertices_m {
        *v = Point3::from(v.coords * scale);
    }
    mesh.validate(&path.display().to_string())
        .map_err(|e| bad(e.to_string()))?;
    Ok((mesh, values))
}

fn load_obj(path: &Path) -> Result<Mesh, String> {
    let opts = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let (models, _materials) = tobj::load_obj(path, &opts).map_err(|e| e.to_string())?;
    let mut mesh = Mesh {
        uvs: Some(Vec::new()),
        ..Default::default()
    };
    for m in models {
        let part = &m.mesh;
        let n = part.positions.len() / 3;
        let sub = Mesh {
            vertices_m: part
                .positions
                .chunks_exact(3)
                .map(|p| Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])))
                .collect(),
            triangles: part
                .indices
                .chunks_exact(3)
                .map(|t| [t[0], t[1], t[2]])
                .collect(),
            uvs: (part.texcoords.len() == 2 * n).then(|| {
                part.texcoords
                    .chunks_exact(2)
                    .map(|t| [f64::from(t[0]), f64::from(t[1])])
                    .collect()
            }),
        };
        if sub.triangles.iter().flatten().any(|&i| i as usize >= n) {
            return Err(format!("object `{}` indexes a missing vertex", m.name));
        }
        mesh.append(&sub);
    }
    Ok(mesh)
}

/// The vertices' scalar property `name`, in vertex order; `None` when they have
/// no such property.
fn vertex_scalar(ply: &Ply, name: &str) -> Result<Option<Vec<f64>>, String> {
    let has = ply
        .header
        .elements
        .get("vertex")
        .is_some_and(|e| e.properties.contains_key(name));
    if !has {
        return Ok(None);
    }
    let verts = ply.payload.get("vertex").map_or(&[][..], |v| &v[..]);
    verts
        .iter()
        .enumerate()
        .map(|(i, v)| {
            ply_number(v.get(name)).ok_or_else(|| format!("vertex {i}'s `{name}` is not a number"))
        })
        .collect::<Result<Vec<f64>, String>>()
        .map(Some)
}

type Ply = ply_rs_bw::ply::Ply<ply_rs_bw::ply::DefaultElement>;

fn read_ply(path: &Path) -> Result<Ply, String> {
    use ply_rs_bw::parser::Parser;
    let f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let mut reader = std::io::BufReader::new(f);
    Parser::<ply_rs_bw::ply::DefaultElement>::new()
        .read_ply(&mut reader)
        .map_err(|e| e.to_string())
}

fn ply_number(p: Option<&ply_rs_bw::ply::Property>) -> Option<f64> {
    use ply_rs_bw::ply::Property;
    match p? {
        Property::Float(v) => Some(f64::from(*v)),
        Property::Double(v) => Some(*v),
        Property::Int(v) => Some(f64::from(*v)),
        Property::UInt(v) => Some(f64::from(*v)),
        Property::Short(v) => Some(f64::from(*v)),
        Property::UShort(v) => Some(f64::from(*v)),
        Property::Char(v) => Some(f64::from(*v)),
        Property::UChar(v) => Some(f64::from(*v)),
        _ => None,
    }
}

fn mesh_from_ply(ply: &Ply) -> Result<Mesh, String> {
    use ply_rs_bw::ply::Property;
    let num = ply_number;
    let verts = ply.payload.get("vertex").ok_or("no `vertex` element")?;
    let mut mesh = Mesh::default();
    for (i, v) in verts.iter().enumerate() {
        let p = (num(v.get("x")), num(v.get("y")), num(v.get("z")));
        match p {
            (Some(x), Some(y), Some(z)) => mesh.vertices_m.push(Point3::new(x, y, z)),
            _ => return Err(format!("vertex {i} lacks numeric x, y, z")),
        }
    }
    let faces = ply.payload.get("face").ok_or("no `face` element")?;
    for (i, f) in faces.iter().enumerate() {
        let idx: Vec<u32> = match f.get("vertex_indices").or_else(|| f.get("vertex_index")) {
            Some(Property::ListInt(l)) => l.iter().map(|&x| x as u32).collect(),
            Some(Property::ListUInt(l)) => l.clone(),
            Some(Property::ListUChar(l)) => l.iter().map(|&x| u32::from(x)).collect(),
            Some(Property::ListShort(l)) => l.iter().map(|&x| x as u32).collect(),
            Some(Property::ListUShort(l)) => l.iter().map(|&x| u32::from(x)).collect(),
            _ => return Err(format!("face {i} lacks a vertex_indices list")),
        };
        if idx.len() < 3 {
            return Err(format!("face {i} has {} vertices", idx.len()));
        }
        for k in 1..idx.len() - 1 {
            mesh.triangles.push([idx[0], idx[k], idx[k + 1]]);
        }
    }
    Ok(mesh)
}

fn load_stl(path: &Path) -> Result<Mesh, String> {
    let mut f = std::fs::File::open(path).map_err(|e| e.to_string())?;
    let stl = stl_io::read_stl(&mut f).map_err(|e| e.to_string())?;
    Ok(Mesh {
        vertices_m: stl
            .vertices
            .iter()
            .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
            .collect(),
        triangles: stl
            .faces
            .iter()
            .map(|f| f.vertices.map(|i| i as u32))
            .collect(),
        uvs: None,
    })
}
