#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The CAD files in `config/parts/` are the synthetic parts they say they are
//! (written by `cargo run -p linematch-inspect --example write_parts`): same
//! triangles, vertices within the STL reader's f32 rounding (coordinates ≤ 120 mm:
//! 120 mm × 2⁻²⁴ = 7.2 nm per coordinate, 12.4 nm per vertex; bound 20 nm).

use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap()
}

fn same(file: &str, want: &scan::scene::Mesh) {
    let got = scan::scene::load_mesh(&root().join("config/parts").join(file), 0.001).unwrap();
    assert_eq!(got.triangles.len(), want.triangles.len(), "{file}");
    for (tg, tw) in got.triangles.iter().zip(&want.triangles) {
        for k in 0..3 {
            let (a, b) = (got.vertices_m[tg[k] as usize], want.vertices_m[tw[k] as usize]);
            assert!((a - b).norm() < 2e-8, "{file}: {a} vs {b}");
        }
    }
}

#[test]
fn the_plate_bracket_and_large_block_files_are_the_synthetic_parts() {
    same(
        "plate_with_hole.stl",
        &inspect::synthetic::plate_with_hole(0.06, 0.04, 0.005, 0.01, 128),
    );
    same("bracket.stl", &inspect::synthetic::bracket(0.06, 0.04, 0.003, 0.03));
    same(
        "stepped_block_large.stl",
        &inspect::synthetic::stepped_block(0.12, 0.08, 0.04, 0.02),
    );
}

#[test]
fn the_plates_spec_names_its_hole_where_the_part_has_it() {
    let s = inspect::spec::Spec::load(&root().join("config/specs/plate_with_hole.yaml")).unwrap();
    let h = &s.holes[0];
    // The part's hole: Ø10 mm about (30, 20) mm, its entry face the top, z = 5 mm.
    assert_eq!(h.geometry.centre_m, nalgebra::Point3::new(0.03, 0.02, 0.005));
    assert_eq!(h.geometry.diameter_mm, 10.0);
    assert_eq!(h.geometry.axis, nalgebra::Vector3::z());
}
