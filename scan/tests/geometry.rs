#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Rig geometry: round-trips, epipolar constraint, flow ↔ depth.

use nalgebra::{Point2, Point3, Vector2};
use scan::rig::{depth_from_flow, flow_from_depth, Rig};
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, SimParams};

fn grid_pixels(w: u32, h: u32) -> Vec<Point2<f64>> {
    let mut v = Vec::new();
    for j in 0..=10 {
        for i in 0..=10 {
            v.push(Point2::new(
                -0.5 + f64::from(w) * f64::from(i) / 10.0 * 0.999,
                -0.5 + f64::from(h) * f64::from(j) / 10.0 * 0.999,
            ));
        }
    }
    v
}

#[test]
fn project_unproject_round_trip_with_distortion() {
    let rig = Rig::table1();
    for cam in [&rig.left, &rig.right, &rig.projector] {
        for px in grid_pixels(cam.width_px, cam.height_px) {
            for z in [0.4, 0.7, 1.1] {
                let p = cam.unproject_camera(px, z).unwrap();
                let back = cam.project_camera(&p).unwrap();
                let rel = (back - px).norm() / px.coords.norm().max(1.0);
                assert!(rel <= 1e-9, "{} {px} -> {back} (rel {rel:e})", cam.name);
                // Through the rig frame too.
                let (o, d) = cam.ray_rig(px).unwrap();
                let q = o + d.into_inner() * z;
                let back = cam.project_rig(&q).unwrap();
                assert!((back - px).norm() / px.coords.norm().max(1.0) <= 1e-9);
            }
        }
    }
}

#[test]
fn distortion_is_not_identity_in_the_default_rig() {
    // Guards the round-trip test above from passing trivially.
    let rig = Rig::table1();
    let n = Vector2::new(0.25, 0.2);
    let d = rig.left.distortion.distort(n);
    assert!((d - n).norm() > 1e-3);
}

#[test]
fn triangulate_project_round_trip() {
    let rig = Rig::table1();
    let stereo = rig.stereo();
    let left_from_rig = rig.left_from_rig();
    for x in [-0.12, 0.0, 0.1] {
        for y in [-0.1, 0.05] {
            for z in [0.55, 0.7, 0.85] {
                let p_rig = Point3::new(x, y, z);
                let p_left = left_from_rig.transform_point(&p_rig);
                let l = rig.left.project_rig(&p_rig).unwrap();
                let r = rig.right.project_rig(&p_rig).unwrap();
                for q in [
                    stereo.triangulate_midpoint(l, r).unwrap(),
                    stereo.triangulate_linear(l, r).unwrap(),
                ] {
                    let rel = (q - p_left).norm() / p_left.coords.norm();
                    assert!(rel <= 1e-9, "{p_left} vs {q}: rel {rel:e}");
                }
            }
        }
    }
}

#[test]
fn baseline_and_convergence_match_table1() {
    let rig = Rig::table1();
    assert!((rig.stereo().baseline_m() - 0.3).abs() < 1e-12);
    // Both optical axes pass through (0, 0, 0.7) in the rig frame.
    for cam in [&rig.left, &rig.right] {
        let px = cam.project_rig(&Point3::new(0.0, 0.0, 0.7)).unwrap();
        assert!((px.x - cam.cx_px).abs() < 1e-6 && (px.y - cam.cy_px).abs() < 1e-6);
    }
    // Field of view at 700 mm is about 400 × 300 mm.
    let w_mm = 0.7 * f64::from(rig.left.width_px) / rig.left.fx_px * 1e3;
    assert!((380.0..440.0).contains(&w_mm), "{w_mm}");
}

#[test]
fn fundamental_matrix_agrees_with_essential() {
    let rig = Rig::table1();
    let st = rig.stereo();
    let f = st.fundamental().unwrap();
    let p = Point3::new(0.03, -0.02, 0.72);
    let nl = rig.left.project_rig(&p).unwrap();
    let nr = rig.right.project_rig(&p).unwrap();
    // Undistorted pixel coordinates.
    let ul = rig.left.normalised_from_pixel(nl).unwrap();
    let ur = rig.right.normalised_from_pixel(nr).unwrap();
    let ul = rig.left.k() * nalgebra::Vector3::new(ul.x, ul.y, 1.0);
    let ur = rig.right.k() * nalgebra::Vector3::new(ur.x, ur.y, 1.0);
    let r = ur.transpose() * f * ul;
    assert!(r[0].abs() < 1e-9, "{}", r[0]);
}

fn small_scan(object: BuiltinObject) -> Scan {
    let rig = Rig::table1().scaled(0.2);
    let params = SimParams {
        noise: false,
        ..SimParams::default()
    };
    Scan::render(&rig, &Scene::builtin(object, 3), &params).unwrap()
}

#[test]
fn epipolar_constraint_holds_on_ground_truth_flow() {
    let scan = small_scan(BuiltinObject::Gnome);
    let st = scan.rig.stereo();
    let gt = &scan.ground_truth;
    let mut checked = 0;
    for j in 0..gt.height {
        for i in 0..gt.width {
            let f = gt.flow_px[j * gt.width + i];
            if !f[0].is_finite() {
                continue;
            }
            let l = Point2::new(i as f64, j as f64);
            let r = l + Vector2::new(f64::from(f[0]), f64::from(f[1]));
            let res = st.epipolar_residual(l, r).unwrap();
            // f32 storage of the flow: ~1e-5 px → ~1e-8 normalised units.
            assert!(res < 1e-6, "pixel ({i},{j}) residual {res:e}");
            checked += 1;
        }
    }
    assert!(checked > 1000, "only {checked} valid pixels");
}

#[test]
fn flow_and_depth_are_consistent() {
    let scan = small_scan(BuiltinObject::Sphere);
    let st = scan.rig.stereo();
    let gt = &scan.ground_truth;
    let mut checked = 0;
    for idx in (0..gt.flow_px.len()).step_by(7) {
        let f = gt.flow_px[idx];
        if !f[0].is_finite() {
            continue;
        }
        let l = Point2::new((idx % gt.width) as f64, (idx / gt.width) as f64);
        let z = depth_from_flow(&st, l, Vector2::new(f64::from(f[0]), f64::from(f[1]))).unwrap();
        let z_gt = f64::from(gt.depth_m[idx]);
        assert!((z - z_gt).abs() < 2e-5 * z_gt, "{z} vs {z_gt}");
        let back = flow_from_depth(&st, l, z).unwrap();
        assert!((back.x - f64::from(f[0])).abs() < 1e-3);
        checked += 1;
    }
    assert!(checked > 100);
    // And exact in f64: depth → flow → depth.
    let l = Point2::new(30.5, 20.25);
    let fl = flow_from_depth(&st, l, 0.73).unwrap();
    assert!((depth_from_flow(&st, l, fl).unwrap() - 0.73).abs() < 1e-9);
}
