#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Line matching, reconstruction and metrics against the simulator's ground truth.

use nalgebra::{Point2, Point3, Vector3};
use scan::io::FlowImage;
use scan::matching::{MatchParams, MatchResult, Matcher, Method};
use scan::metrics::{epe, surface_distance};
use scan::pipeline::match_scan;
use scan::recon::{grid_mesh, triangulate_flow, MeshParams, PointCloud};
use scan::rig::Rig;
use scan::scene::{BuiltinObject, Material, Pattern, Scene, Tracer};
use scan::sim::{Scan, Side, SimParams};

fn plane_scan(scale: f64, material: Material) -> Scan {
    let rig = Rig::table1().scaled(scale);
    let mut scene = Scene::builtin(BuiltinObject::Plane, 1);
    scene.material = material;
    Scan::render(&rig, &scene, &SimParams::default()).unwrap()
}

fn truth(scan: &Scan) -> FlowImage {
    FlowImage {
        width: scan.ground_truth.width,
        height: scan.ground_truth.height,
        data: scan.ground_truth.flow_px.clone(),
    }
}

fn run(scan: &Scan, method: Method) -> MatchResult {
    match_scan(scan, method, &MatchParams::default(), false, &mut || {}).unwrap()
}

#[test]
fn untextured_plane_both_methods_under_0_02_px() {
    let scan = plane_scan(0.25, Material::matte(Pattern::Uniform, 1));
    let gt = truth(&scan);
    for m in Method::ALL {
        let e = epe(&run(&scan, m).flow, &gt).unwrap();
        assert!(e.mean_px < 0.02, "{}: mean EPE {}", m.name(), e.mean_px);
        assert!(e.coverage > 0.95, "{}: coverage {}", m.name(), e.coverage);
    }
}

/// Mean EPE over pixels whose surface point lies at object |x| within `[lo_m, hi_m)`
/// (the `edge` pattern switches albedo at x = 0).
fn band_epe(scan: &Scan, flow: &FlowImage, lo_m: f64, hi_m: f64) -> (f64, usize) {
    let (mean, _, n) = band_epe_stats(scan, flow, lo_m, hi_m);
    (mean, n)
}

/// Mean, standard error of the mean and count of the EPE in the band (see
/// [`band_epe`]).
fn band_epe_stats(scan: &Scan, flow: &FlowImage, lo_m: f64, hi_m: f64) -> (f64, f64, usize) {
    let gt = &scan.ground_truth;
    let object_from_left = scan.scene.rig_from_object().inverse() * scan.rig.left.rig_from_camera;
    let (mut sum, mut sum2, mut n) = (0.0, 0.0, 0usize);
    for j in 0..gt.height {
        for i in 0..gt.width {
            let k = j * gt.width + i;
            let (t, e) = (gt.flow_px[k], flow.data[k]);
            if !(t[0].is_finite() && e[0].is_finite()) {
                continue;
            }
            let p = scan
                .rig
                .left
                .unproject_camera(Point2::new(i as f64, j as f64), f64::from(gt.depth_m[k]))
                .unwrap();
            let x = object_from_left.transform_point(&p).x.abs();
            if x < lo_m || x >= hi_m {
                continue;
            }
            let err = f64::from(e[0] - t[0]).hypot(f64::from(e[1] - t[1]));
            sum += err;
            sum2 += err * err;
            n += 1;
        }
    }
    let nf = n.max(1) as f64;
    let mean = sum / nf;
    let var = (sum2 / nf - mean * mean).max(0.0);
    (mean, (var / nf).sqrt(), n)
}

/// Full-size scan of a plane turned `yaw_deg` with one sharp albedo edge (ink 0.15
/// on white 0.85) at its centre; 80 line positions of `stripe_columns` width around it.
fn edge_plane_scan(yaw_deg: f64, stripe_columns: f64) -> Scan {
    let mut scene = Scene::builtin(BuiltinObject::Plane, 1);
    scene.material = Material {
        dark: 0.15,
        ..Material::matte(Pattern::Edge, 1)
    };
    scene.pose.yaw_deg = yaw_deg;
    let params = SimParams {
        line_positions: 80,
        stripe_width_proj_px: stripe_columns,
        ..SimParams::default()
    };
    Scan::render(&Rig::table1(), &scene, &params).unwrap()
}

#[test]
fn albedo_edge_biases_the_paper_method() {
    // Full size (the line spans ~2–3 pixels, as in the real rig), 80 line positions
    // around the centre where the edge is, ink albedo 0.15 on white 0.85. The plane
    // is turned 40° so the two cameras see the line foreshortened differently: on a
    // fronto-parallel plane both line centres shift alike and the bias cancels.
    for yaw in [40.0, -40.0] {
        let scan = edge_plane_scan(yaw, 1.0);
        let paper = run(&scan, Method::Paper);
        let (near, n_near) = band_epe(&scan, &paper.flow, 0.0, 0.0005);
        let (far, n_far) = band_epe(&scan, &paper.flow, 0.005, 1.0);
        eprintln!("yaw {yaw}: paper EPE within 0.5 mm of the edge {near:.4} px (n {n_near}), beyond 5 mm {far:.4} px (n {n_far})");
        assert!(n_near > 200 && n_far > 1000);
        assert!(
            near > 0.08,
            "the paper method should show the albedo bias: {near}"
        );
        assert!(
            near > 2.5 * far,
            "bias near the edge {near} vs {far} away from it"
        );
    }
}

#[test]
fn wide_line_albedo_edge_spacetime_biased_less_than_paper() {
    // Curless & Levoy's regime: a line much wider than the camera blur (5 projector
    // columns ≈ 7 camera pixels), matchers' windows sized to it, centroid peaks. The
    // paper method's centre follows the albedo across the whole line width; the
    // spacetime time of a pixel only sees albedo through the camera blur.
    for yaw in [40.0, -40.0] {
        let scan = edge_plane_scan(yaw, 5.0);
        let mut mp = MatchParams::default();
        mp.detect.window_half_px = 5;
        mp.detect.guard_px = 7;
        mp.temporal_half_window = 4;
        mp.temporal_peak = scan::matching::TemporalPeak::Centroid;
        let near = |m: Method| {
            let r = match_scan(&scan, m, &mp, false, &mut || {}).unwrap();
            band_epe_stats(&scan, &r.flow, 0.0, 0.0005)
        };
        let ((p, sep, np), (s, ses, ns)) = (near(Method::Paper), near(Method::Spacetime));
        eprintln!("yaw {yaw}: within 0.5 mm of the edge paper {p:.4} ± {sep:.4} px (n {np}), spacetime {s:.4} ± {ses:.4} px (n {ns})");
        assert!(np > 1000 && ns > 1000);
        assert!(p > 0.15, "paper bias at the edge {p}");
        // The claim is the ordering. Tolerance: the difference of the two means must
        // exceed 3 standard errors of that difference (pixels treated as independent,
        // so this is a lower bound on the true uncertainty; it is stated, not tuned).
        let se = sep.hypot(ses);
        assert!(
            p - s > 3.0 * se,
            "spacetime {s} vs paper {p}: difference within 3 standard errors ({se})"
        );
    }
}

#[test]
fn spacetime_is_less_sensitive_to_texture_than_the_paper_method() {
    // The bust's printed strokes are the densest albedo edges among the built-ins.
    let rig = Rig::table1().scaled(0.5);
    let scan = Scan::render(
        &rig,
        &Scene::builtin(BuiltinObject::Bust, 1),
        &SimParams::default(),
    )
    .unwrap();
    let gt = truth(&scan);
    let p = epe(&run(&scan, Method::Paper).flow, &gt).unwrap();
    let s = epe(&run(&scan, Method::Spacetime).flow, &gt).unwrap();
    eprintln!(
        "bust at half size: paper {:.4} px, spacetime {:.4} px",
        p.mean_px, s.mean_px
    );
    assert!(p.mean_px > 0.04, "paper {}", p.mean_px);
    assert!(
        s.mean_px < 0.6 * p.mean_px,
        "spacetime {} vs paper {}",
        s.mean_px,
        p.mean_px
    );
    assert!(
        p.p95_px > 2.0 * s.p95_px,
        "ridge errors show in the tail: paper p95 {} spacetime p95 {}",
        p.p95_px,
        s.p95_px
    );
}

#[test]
fn triangulated_ground_truth_lies_on_the_mesh() {
    let rig = Rig::table1().scaled(0.25);
    let scan = Scan::render(
        &rig,
        &Scene::builtin(BuiltinObject::Gnome, 2),
        &SimParams::default(),
    )
    .unwrap();
    let cloud = triangulate_flow(&rig, &truth(&scan), None).unwrap();
    let tracer = Tracer::new(&scan.mesh_left).unwrap();
    let (sd, _) = surface_distance(&cloud.points_m, &tracer);
    assert!(sd.count > 1000);
    assert!(sd.mean_mm < 0.001 && sd.p95_mm < 0.001, "{sd:?}");
}

#[test]
fn plane_reconstructed_0_1_mm_off_gives_sd_0_1_mm() {
    let scan = plane_scan(0.25, Material::matte(Pattern::Uniform, 1));
    let rig = &scan.rig;
    let cloud = triangulate_flow(rig, &truth(&scan), None).unwrap();
    // The plane's normal in the left-camera frame.
    let left_from_object = rig.left_from_rig() * scan.scene.rig_from_object();
    let n: Vector3<f64> = left_from_object.rotation * Vector3::z();
    let shifted = PointCloud {
        points_m: cloud
            .points_m
            .iter()
            .map(|p| {
                let q = Point3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2])) + n * 1e-4;
                [q.x as f32, q.y as f32, q.z as f32]
            })
            .collect(),
        ..cloud
    };
    let tracer = Tracer::new(&scan.mesh_left).unwrap();
    let (sd, _) = surface_distance(&shifted.points_m, &tracer);
    assert!((sd.mean_mm - 0.1).abs() < 1e-3, "{sd:?}");
    assert!((sd.rms_mm - 0.1).abs() < 1e-3, "{sd:?}");
}

#[test]
fn reconstructed_mesh_files_re_read_equal() {
    let scan = plane_scan(0.2, Material::matte(Pattern::Uniform, 1));
    let cloud = triangulate_flow(&scan.rig, &truth(&scan), None).unwrap();
    let mesh = grid_mesh(&cloud, scan.rig.left.fx_px, &MeshParams::default());
    assert!(mesh.triangles.len() > 1000);
    let dir = tempfile::tempdir().unwrap();
    for (name, fmt) in [
        ("m.ply", scan::io::MeshFormat::PlyBinary),
        ("a.ply", scan::io::MeshFormat::PlyAscii),
        ("m.obj", scan::io::MeshFormat::Obj),
    ] {
        let p = dir.path().join(name);
        scan::io::write_mesh(&p, &mesh, fmt).unwrap();
        let back = scan::scene::load_mesh(&p, 1.0).unwrap();
        assert_eq!(back.triangles.len(), mesh.triangles.len(), "{name}");
        // Compare triangle corners (OBJ readers may renumber vertices).
        for (ta, tb) in mesh.triangles.iter().zip(&back.triangles) {
            for k in 0..3 {
                let (a, b) = (
                    mesh.vertices_m[ta[k] as usize],
                    back.vertices_m[tb[k] as usize],
                );
                assert!((a - b).norm() < 1e-6, "{name}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn meshing_drops_triangles_across_depth_discontinuities() {
    // Two planes 50 mm apart side by side: no triangle may bridge them.
    let (w, h) = (40, 20);
    let f = 500.0;
    let points_m = (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f64, (i / w) as f64);
            let z = if x < 20.0 { 0.7 } else { 0.75 };
            [
                ((x - 20.0) * z / f) as f32,
                ((y - 10.0) * z / f) as f32,
                z as f32,
            ]
        })
        .collect();
    let mesh = grid_mesh(
        &PointCloud {
            width: w,
            height: h,
            points_m,
        },
        f,
        &MeshParams::default(),
    );
    for t in &mesh.triangles {
        let zs: Vec<f64> = t.iter().map(|&k| mesh.vertices_m[k as usize].z).collect();
        assert!(
            zs.iter().all(|z| (z - zs[0]).abs() < 1e-9),
            "triangle bridges the step: {zs:?}"
        );
    }
    assert_eq!(mesh.triangles.len(), 2 * (w - 2) * (h - 1));
}

#[test]
fn wrong_frame_size_and_missing_frames_are_errors() {
    let rig = Rig::table1().scaled(0.1);
    let n = (rig.left.width_px * rig.left.height_px) as usize;
    for method in Method::ALL {
        let mut m = Matcher::new(method, &rig, 3, &MatchParams::default()).unwrap();
        let e = m
            .push(&vec![0u8; n - 1], &vec![0u8; n])
            .unwrap_err()
            .to_string();
        assert!(e.contains("left frame 0") && e.contains("mono8"), "{e}");
        m.push(&vec![0u8; n], &vec![0u8; n]).unwrap();
        let e = m.finish().unwrap_err().to_string();
        assert!(e.contains("got 1 frame pairs, expected 3"), "{e}");
    }
}

#[test]
fn dark_and_saturated_frames_give_invalid_pixels_not_panics() {
    let rig = Rig::table1().scaled(0.1);
    let n = (rig.left.width_px * rig.left.height_px) as usize;
    for value in [0u8, 255u8] {
        for method in Method::ALL {
            let mut m = Matcher::new(method, &rig, 8, &MatchParams::default()).unwrap();
            for _ in 0..8 {
                m.push(&vec![value; n], &vec![value; n]).unwrap();
            }
            let r = m.finish().unwrap();
            assert_eq!(r.valid_count(), 0, "{} on constant {value}", method.name());
        }
    }
}

#[test]
fn rig_and_flow_size_mismatches_are_errors() {
    let mut rig = Rig::table1().scaled(0.1);
    rig.right.width_px += 2;
    let e = Matcher::new(Method::Paper, &rig, 4, &MatchParams::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("same image size"), "{e}");
    let rig = Rig::table1().scaled(0.1);
    let flow = FlowImage::new_invalid(10, 10);
    let e = triangulate_flow(&rig, &flow, None).unwrap_err().to_string();
    assert!(e.contains("10x10"), "{e}");
}

#[test]
fn nan_and_infinite_flow_give_no_points() {
    let rig = Rig::table1().scaled(0.1);
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let mut flow = FlowImage::new_invalid(w, h);
    flow.data[5] = [f32::INFINITY, 0.0];
    flow.data[6] = [-20.0, f32::NAN];
    flow.data[7] = [-25.0, 1.0];
    let cloud = triangulate_flow(&rig, &flow, None).unwrap();
    assert_eq!(cloud.valid_count(), 1);
}

#[test]
fn streaming_equals_whole_sequence_and_is_deterministic() {
    let rig = Rig::table1().scaled(0.15);
    let scan = Scan::render(
        &rig,
        &Scene::builtin(BuiltinObject::Vase, 1),
        &SimParams::default(),
    )
    .unwrap();
    let frames: Vec<(Vec<u8>, Vec<u8>)> = (0..scan.num_frames())
        .map(|k| {
            (
                scan.frame(Side::Left, k).into_raw(),
                scan.frame(Side::Right, k).into_raw(),
            )
        })
        .collect();
    for method in Method::ALL {
        let whole =
            Matcher::match_sequence(method, &rig, &frames, &MatchParams::default()).unwrap();
        let streamed = run(&scan, method);
        let same = whole
            .flow
            .data
            .iter()
            .zip(&streamed.flow.data)
            .all(|(a, b)| a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits());
        assert!(same, "{}", method.name());
        assert!(whole.valid_count() > 500);
    }
}

#[test]
fn reflectance_normalisation_runs_and_stays_accurate() {
    let scan = plane_scan(0.25, Material::matte(Pattern::Checkers, 1));
    let gt = truth(&scan);
    let r = match_scan(
        &scan,
        Method::Paper,
        &MatchParams::default(),
        true,
        &mut || {},
    )
    .unwrap();
    let e = epe(&r.flow, &gt).unwrap();
    assert!(e.coverage > 0.5 && e.mean_px < 0.2, "{e:?}");
}

#[test]
fn regression_mesher_never_emits_overlapping_triangles_in_a_quad() {
    // a–b–d and a–c–b are both short enough but d–c is not: the mesher used to emit
    // both a-d-b and a-c-b for the same grid quad.
    let f = 8.0; // max edge = 8 · z / f = 1.0 at z = 1
    let a = [0.0f32, 0.0, 1.0];
    let b = [1.0, 0.0, 1.0];
    let d = [0.5, 0.8, 1.0];
    let c = [0.5, -0.8, 1.0];
    let cloud = PointCloud {
        width: 2,
        height: 2,
        points_m: vec![a, b, d, c],
    };
    let mesh = grid_mesh(&cloud, f, &MeshParams::default());
    assert_eq!(mesh.triangles.len(), 1, "{:?}", mesh.triangles);
}
