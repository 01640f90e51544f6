#![allow(clippy::unwrap_used, clippy::expect_used)]
//! File round-trips: PNG, EXR (with NaN), meshes.

use scan::io::{
    read_depth_exr, read_flow_exr, read_gray_png, read_rgb_png, save_png, write_depth_exr,
    write_flow_exr, write_mesh, FlowImage, MeshFormat,
};
use scan::scene::{load_mesh, BuiltinObject};

#[test]
fn flow_exr_round_trips_bit_exact_with_nan() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("B.exr");
    let (w, h) = (37, 23);
    let data: Vec<[f32; 2]> = (0..w * h)
        .map(|i| {
            if i % 5 == 0 {
                [f32::NAN; 2]
            } else {
                [i as f32 * 0.37 - 100.0, -(i as f32) / 7.0]
            }
        })
        .collect();
    let flow = FlowImage {
        width: w,
        height: h,
        data,
    };
    write_flow_exr(&p, &flow).unwrap();
    let back = read_flow_exr(&p).unwrap();
    assert_eq!((back.width, back.height), (w, h));
    for (a, b) in flow.data.iter().zip(&back.data) {
        assert!(a[0].to_bits() == b[0].to_bits() || (a[0].is_nan() && b[0].is_nan()));
        assert!(a[1].to_bits() == b[1].to_bits() || (a[1].is_nan() && b[1].is_nan()));
    }
    let depth: Vec<f32> = (0..w * h).map(|i| 0.5 + i as f32 * 1e-4).collect();
    let pd = dir.path().join("depth.exr");
    write_depth_exr(&pd, w, h, &depth).unwrap();
    assert_eq!(read_depth_exr(&pd).unwrap(), (w, h, depth));
}

#[test]
fn png_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let g = image::GrayImage::from_fn(31, 17, |x, y| image::Luma([(x * 7 + y * 3) as u8]));
    let c = image::RgbImage::from_fn(31, 17, |x, y| image::Rgb([x as u8, y as u8, (x ^ y) as u8]));
    save_png(&dir.path().join("g.png"), &g).unwrap();
    save_png(&dir.path().join("c.png"), &c).unwrap();
    assert_eq!(read_gray_png(&dir.path().join("g.png")).unwrap(), g);
    assert_eq!(read_rgb_png(&dir.path().join("c.png")).unwrap(), c);
    // A colour PNG is refused where mono8 is expected, naming the file.
    let e = read_gray_png(&dir.path().join("c.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("c.png") && e.contains("mono8"), "{e}");
}

#[test]
fn meshes_re_read_equal() {
    let dir = tempfile::tempdir().unwrap();
    let m = BuiltinObject::Box.mesh(0);
    for (name, fmt) in [
        ("a.ply", MeshFormat::PlyBinary),
        ("b.ply", MeshFormat::PlyAscii),
        ("c.stl", MeshFormat::Stl),
        ("d.obj", MeshFormat::Obj),
    ] {
        let p = dir.path().join(name);
        write_mesh(&p, &m, fmt).unwrap();
        let back = load_mesh(&p, 1.0).unwrap();
        assert_eq!(back.triangles.len(), m.triangles.len(), "{name}");
        // STL stores triangle soups; compare triangle corner positions (f32 precision).
        for (ta, tb) in m.triangles.iter().zip(&back.triangles) {
            for k in 0..3 {
                let a = m.vertices_m[ta[k] as usize];
                let b = back.vertices_m[tb[k] as usize];
                assert!((a - b).norm() < 1e-6, "{name}: {a} vs {b}");
            }
        }
    }
}
