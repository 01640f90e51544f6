#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Simulator: determinism, physics sanity, streaming.

use scan::rig::Rig;
use scan::scene::{BuiltinObject, Pattern, Scene};
use scan::sim::{Scan, Side, SimParams};

fn render(seed: u64, object: BuiltinObject) -> Scan {
    let rig = Rig::table1().scaled(0.2);
    let params = SimParams {
        seed,
        line_positions: 40,
        line_step_proj_px: 3.0,
        ..SimParams::default()
    };
    Scan::render(&rig, &Scene::builtin(object, 5), &params).unwrap()
}

#[test]
fn renderer_is_deterministic_per_seed() {
    let a = render(11, BuiltinObject::Vase);
    let b = render(11, BuiltinObject::Vase);
    let c = render(12, BuiltinObject::Vase);
    for k in [0, 17, 39] {
        assert_eq!(a.frame(Side::Left, k), b.frame(Side::Left, k));
        assert_eq!(a.frame(Side::Right, k), b.frame(Side::Right, k));
    }
    assert_eq!(a.texture(Side::Left), b.texture(Side::Left));
    assert_ne!(
        a.frame(Side::Left, 17),
        c.frame(Side::Left, 17),
        "noise must depend on the seed"
    );
    assert_eq!(a.ground_truth.flow_px.len(), b.ground_truth.flow_px.len());
    let same_gt = a
        .ground_truth
        .flow_px
        .iter()
        .zip(&b.ground_truth.flow_px)
        .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits());
    assert!(same_gt);
}

#[test]
fn streamed_pairs_equal_single_frames() {
    let s = render(3, BuiltinObject::Gnome);
    let n = s.cameras[0].width * s.cameras[0].height;
    let mut scratch = [s.scratch(Side::Left), s.scratch(Side::Right)];
    let mut out = [vec![0u8; n], vec![0u8; n]];
    for k in 0..s.num_frames() {
        s.frame_pair(k, &mut scratch, &mut out);
        assert_eq!(
            out[0].as_slice(),
            s.frame(Side::Left, k).as_raw().as_slice(),
            "frame {k}"
        );
        assert_eq!(
            out[1].as_slice(),
            s.frame(Side::Right, k).as_raw().as_slice(),
            "frame {k}"
        );
    }
}

#[test]
fn the_line_lights_pixels_near_its_ground_truth_column() {
    // Noise-free plane: in every row, the brightest pixel of a frame lies where the
    // projector column of the surface equals the line's column (within a pixel).
    let rig = Rig::table1().scaled(0.25);
    let mut scene = Scene::builtin(BuiltinObject::Plane, 1);
    scene.material = scan::scene::Material::matte(Pattern::Uniform, 1);
    let params = SimParams {
        noise: false,
        ..SimParams::default()
    };
    let s = Scan::render(&rig, &scene, &params).unwrap();
    let k = s.num_frames() / 2;
    let img = s.frame(Side::Left, k);
    let (w, h) = (img.width() as usize, img.height() as usize);
    let col = s.line_columns[k];
    let mut rows = 0;
    for j in (h / 4..3 * h / 4).step_by(5) {
        let row = &img.as_raw()[j * w..(j + 1) * w];
        let (imax, vmax) = row.iter().enumerate().max_by_key(|(_, v)| **v).unwrap();
        if *vmax < 50 {
            continue;
        }
        // Where does pixel imax look at in the projector? Its surface point from the
        // ground-truth depth, projected into the projector.
        let px = nalgebra::Point2::new(imax as f64, j as f64);
        let z = f64::from(s.ground_truth.depth_m[j * w + imax]);
        let p_left = s.rig.left.unproject_camera(px, z).unwrap();
        let p_rig = s.rig.left.rig_from_camera.transform_point(&p_left);
        let pp = s.rig.projector.project_rig(&p_rig).unwrap();
        assert!(
            (pp.x - col).abs() < 1.5,
            "row {j}: projector column {} vs line {col}",
            pp.x
        );
        rows += 1;
    }
    assert!(rows > 10, "line seen in only {rows} rows");
}

#[test]
fn albedo_edges_change_the_texture_not_the_geometry() {
    let rig = Rig::table1().scaled(0.2);
    let mut a = Scene::builtin(BuiltinObject::Plane, 1);
    a.material = scan::scene::Material::matte(Pattern::Uniform, 1);
    let mut b = a.clone();
    b.material = scan::scene::Material::matte(Pattern::Checkers, 1);
    let p = SimParams::default();
    let sa = Scan::render(&rig, &a, &p).unwrap();
    let sb = Scan::render(&rig, &b, &p).unwrap();
    assert_eq!(sa.ground_truth.valid_count(), sb.ground_truth.valid_count());
    assert_ne!(sa.texture(Side::Left), sb.texture(Side::Left));
}

#[test]
fn default_sweep_covers_the_central_half_of_the_projector() {
    // Paper Table 1: a 1280×720 projector.
    assert_eq!(
        (
            Rig::table1().projector.width_px,
            Rig::table1().projector.height_px
        ),
        (1280, 720)
    );
    // The default sweep (line_positions 0): one position per projector column over
    // the central half, in capture order, centred on the projector's principal point.
    let rig = Rig::table1().scaled(0.1);
    let s = Scan::render(
        &rig,
        &Scene::builtin(BuiltinObject::Sphere, 1),
        &SimParams::default(),
    )
    .unwrap();
    let n = (rig.projector.width_px / 2) as usize;
    assert_eq!(s.num_frames(), n);
    for pair in s.line_columns.windows(2) {
        assert!((pair[1] - pair[0] - 1.0).abs() < 1e-12, "step {pair:?}");
    }
    let mean = s.line_columns.iter().sum::<f64>() / n as f64;
    assert!(
        (mean - rig.projector.cx_px).abs() < 1e-9,
        "centre {mean} vs cx {}",
        rig.projector.cx_px
    );
}
