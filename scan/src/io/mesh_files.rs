//! Mesh writers: PLY (binary little-endian and ASCII), binary STL, OBJ.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::scene::Mesh;
use crate::{Error, Result};

/// Mesh file formats we write.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MeshFormat {
    PlyBinary,
    PlyAscii,
    Stl,
    Obj,
}

impl MeshFormat {
    /// From a file extension (`.ply` is binary PLY).
    pub fn from_path(path: &Path) -> Option<MeshFormat> {
        match path.extension()?.to_str()?.to_ascii_lowercase().as_str() {
            "ply" => Some(MeshFormat::PlyBinary),
            "stl" => Some(MeshFormat::Stl),
            "obj" => Some(MeshFormat::Obj),
            _ => None,
        }
    }
}

/// The PLY vertex property that carries each vertex's standard uncertainty
/// (metres, k = 1), as the scanner estimated it. We write only known values
/// (ASCII PLY has no NaN); a reader takes NaN in a binary file as unknown.
pub const PLY_UNCERTAINTY: &str = "uncertainty";

/// Writes `mesh` to `path` in `format`. Coordinates are written in metres.
pub fn write_mesh(path: &Path, mesh: &Mesh, format: MeshFormat) -> Result<()> {
    write_mesh_with_uncertainty(path, mesh, format, None)
}

/// [`write_mesh`], with each vertex's standard uncertainty (m, k = 1, in the
/// order of `mesh.vertices_m`, each finite and at least 0) as the PLY vertex
/// property [`PLY_UNCERTAINTY`] when given. STL and OBJ have no place for it and
/// are written without.
pub fn write_mesh_with_uncertainty(
    path: &Path,
    mesh: &Mesh,
    format: MeshFormat,
    vertex_sigma_m: Option<&[f32]>,
) -> Result<()> {
    if let Some(s) = vertex_sigma_m {
        if s.len() != mesh.vertices_m.len() {
            return Err(Error::invalid(
                "per-vertex uncertainty",
                format!(
                    "{} values for a mesh of {} vertices",
                    s.len(),
                    mesh.vertices_m.len()
                ),
            ));
        }
        if let Some((i, v)) = s
            .iter()
            .enumerate()
            .find(|(_, v)| !(v.is_finite() && **v >= 0.0))
        {
            return Err(Error::invalid(
                "per-vertex uncertainty",
                format!("vertex {i}'s is {v} m (must be finite and at least 0)"),
            ));
        }
    }
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = BufWriter::new(f);
    let r = match format {
        MeshFormat::PlyBinary => write_ply(&mut w, mesh, true, vertex_sigma_m),
        MeshFormat::PlyAscii => write_ply(&mut w, mesh, false, vertex_sigma_m),
        MeshFormat::Stl => write_stl(&mut w, mesh),
        MeshFormat::Obj => write_obj(&mut w, mesh),
    };
    r.and_then(|_| w.flush()).map_err(|e| Error::io(path, e))
}

fn write_ply(
    w: &mut impl Write,
    m: &Mesh,
    binary: bool,
    sigma_m: Option<&[f32]>,
) -> std::io::Result<()> {
    let fmt = if binary {
        "binary_little_endian"
    } else {
        "ascii"
    };
    let extra = match sigma_m {
        Some(_) => format!(
            "comment {PLY_UNCERTAINTY}: standard uncertainty of the vertex, metres, k = 1\n\
             property float {PLY_UNCERTAINTY}\n"
        ),
        None => String::new(),
    };
    write!(
        w,
        "ply\nformat {fmt} 1.0\ncomment LineMatch mesh, metres\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\n{extra}element face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        m.vertices_m.len(),
        m.triangles.len()
    )?;
    let sigma_of = |i: usize| sigma_m.map(|s| s[i]);
    if binary {
        for (i, v) in m.vertices_m.iter().enumerate() {
            for c in [v.x, v.y, v.z] {
                w.write_all(&(c as f32).to_le_bytes())?;
            }
            if let Some(u) = sigma_of(i) {
                w.write_all(&u.to_le_bytes())?;
            }
        }
        for t in &m.triangles {
            w.write_all(&[3u8])?;
            for i in t {
                w.write_all(&(*i as i32).to_le_bytes())?;
            }
        }
    } else {
        for (i, v) in m.vertices_m.iter().enumerate() {
            match sigma_of(i) {
                Some(u) => writeln!(w, "{} {} {} {u}", v.x as f32, v.y as f32, v.z as f32)?,
                None => writeln!(w, "{} {} {}", v.x as f32, v.y as f32, v.z as f32)?,
            }
        }
        for t in &m.triangles {
            writeln!(w, "3 {} {} {}", t[0], t[1], t[2])?;
        }
    }
    Ok(())
}

fn write_stl(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    let mut header = [0u8; 80];
    let text = b"LineMatch binary STL, metres";
    header[..text.len()].copy_from_slice(text);
    w.write_all(&header)?;
    w.write_all(&(m.triangles.len() as u32).to_le_bytes())?;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.vertices_m[i as usize]);
        let n = (b - a).cross(&(c - a));
        let n = if n.norm() > 0.0 { n.normalize() } else { n };
        for v in [n.x, n.y, n.z, a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z] {
            w.write_all(&(v as f32).to_le_bytes())?;
        }
        w.write_all(&[0, 0])?;
    }
    Ok(())
}

fn write_obj(w: &mut impl Write, m: &Mesh) -> std::io::Result<()> {
    writeln!(w, "# LineMatch mesh, metres")?;
    for v in &m.vertices_m {
        writeln!(w, "v {} {} {}", v.x, v.y, v.z)?;
    }
    for t in &m.triangles {
        writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::{load_mesh, load_mesh_with_vertex_scalar};
    use nalgebra::Point3;

    fn triangle() -> Mesh {
        Mesh {
            vertices_m: vec![
                Point3::new(0.0, 0.0, 0.7),
                Point3::new(0.01, 0.0, 0.7),
                Point3::new(0.0, 0.01, 0.71),
            ],
            triangles: vec![[0, 1, 2]],
            uvs: None,
        }
    }

    #[test]
    fn the_uncertainty_property_reads_back_from_binary_and_ascii_ply() {
        let t = tempfile::tempdir().unwrap();
        let sigma = [1e-5_f32, 0.0, 2.5e-4];
        for f in [MeshFormat::PlyBinary, MeshFormat::PlyAscii] {
            let p = t.path().join(format!("{f:?}.ply"));
            write_mesh_with_uncertainty(&p, &triangle(), f, Some(&sigma)).unwrap();
            // The mesh itself loads as without the property.
            let m = load_mesh(&p, 1.0).unwrap();
            assert_eq!(m.triangles, triangle().triangles);
            assert_eq!(m.vertices_m.len(), 3);
            let back = load_mesh_with_vertex_scalar(&p, 1.0, PLY_UNCERTAINTY)
                .unwrap()
                .1
                .unwrap();
            assert_eq!(back.len(), 3);
            assert_eq!(back[0], f64::from(sigma[0]), "{f:?}");
            assert_eq!(back[1], 0.0, "{f:?}");
            assert_eq!(back[2], f64::from(sigma[2]), "{f:?}");
        }
    }

    #[test]
    fn a_ply_without_the_property_has_none_and_a_wrong_length_or_nan_is_refused() {
        let t = tempfile::tempdir().unwrap();
        let p = t.path().join("plain.ply");
        write_mesh(&p, &triangle(), MeshFormat::PlyBinary).unwrap();
        assert_eq!(
            load_mesh_with_vertex_scalar(&p, 1.0, PLY_UNCERTAINTY)
                .unwrap()
                .1,
            None
        );
        let e = write_mesh_with_uncertainty(&p, &triangle(), MeshFormat::PlyBinary, Some(&[0.0]))
            .unwrap_err();
        assert!(
            e.to_string().contains("1 values for a mesh of 3 vertices"),
            "{e}"
        );
    }
}
