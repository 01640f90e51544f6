//! Writes the synthetic test parts with holes and flanges as ASCII STL in
//! millimetres into `config/parts/` (or the folder given):
//! `cargo run -p linematch-inspect --example write_parts [DIR]`.
//! `inspect/tests/parts_files.rs` checks the files against the functions.

use std::io::Write;

use scan::scene::Mesh;

fn write_stl_mm(path: &std::path::Path, name: &str, m: &Mesh) -> std::io::Result<()> {
    let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
    writeln!(w, "solid {name}")?;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| m.vertices_m[i as usize] * 1e3);
        let n = (b - a).cross(&(c - a)).try_normalize(0.0).unwrap_or_default();
        writeln!(w, " facet normal {} {} {}", n.x, n.y, n.z)?;
        writeln!(w, "  outer loop")?;
        for v in [a, b, c] {
            writeln!(w, "   vertex {} {} {}", v.x, v.y, v.z)?;
        }
        writeln!(w, "  endloop\n endfacet")?;
    }
    writeln!(w, "endsolid {name}")?;
    w.flush()
}

fn main() -> std::io::Result<()> {
    let dir = std::env::args()
        .nth(1)
        .map_or_else(|| std::path::PathBuf::from("config/parts"), Into::into);
    let parts = [
        (
            "plate_with_hole.stl",
            "plate_60x40x5mm_hole_d10mm",
            inspect::synthetic::plate_with_hole(0.06, 0.04, 0.005, 0.01, 128),
        ),
        (
            "stepped_block_large.stl",
            "stepped_block_120x80x40mm_step20mm",
            inspect::synthetic::stepped_block(0.12, 0.08, 0.04, 0.02),
        ),
        (
            "bracket.stl",
            "bracket_60x40mm_flange30mm_t3mm",
            inspect::synthetic::bracket(0.06, 0.04, 0.003, 0.03),
        ),
    ];
    for (file, name, mesh) in parts {
        let path = dir.join(file);
        write_stl_mm(&path, name, &mesh)?;
        println!("{}: {} triangles", path.display(), mesh.triangles.len());
    }
    Ok(())
}
