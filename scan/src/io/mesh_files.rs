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

/// Writes `mesh` to `path` in `format`. Coordinates are written in metres.
pub fn write_mesh(path: &Path, mesh: &Mesh, format: MeshFormat) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = BufWriter::new(f);
    let r = match format {
        MeshFormat::PlyBinary => write_ply(&mut w, mesh, true),
        MeshFormat::PlyAscii => write_ply(&mut w, mesh, false),
        MeshFormat::Stl => write_stl(&mut w, mesh),
        MeshFormat::Obj => write_obj(&mut w, mesh),
    };
    r.and_then(|_| w.flush()).map_err(|e| Error::io(path, e))
}

fn write_ply(w: &mut impl Write, m: &Mesh, binary: bool) -> std::io::Result<()> {
    let fmt = if binary {
        "binary_little_endian"
    } else {
        "ascii"
    };
    write!(
        w,
        "ply\nformat {fmt} 1.0\ncomment LineMatch mesh, metres\nelement vertex {}\n\
         property float x\nproperty float y\nproperty float z\nelement face {}\n\
         property list uchar int vertex_indices\nend_header\n",
        m.vertices_m.len(),
        m.triangles.len()
    )?;
    if binary {
        for v in &m.vertices_m {
            for c in [v.x, v.y, v.z] {
                w.write_all(&(c as f32).to_le_bytes())?;
            }
        }
        for t in &m.triangles {
            w.write_all(&[3u8])?;
            for i in t {
                w.write_all(&(*i as i32).to_le_bytes())?;
            }
        }
    } else {
        for v in &m.vertices_m {
            writeln!(w, "{} {} {}", v.x as f32, v.y as f32, v.z as f32)?;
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
