#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The simulator's effects of a real scanner (`scan::sim::Effect`): each one does
//! what its physics says, and nothing when it is off.

use nalgebra::Point3;
use scan::io::FlowImage;
use scan::matching::{MatchParams, Method};
use scan::metrics::epe;
use scan::pipeline::match_scan;
use scan::recon::triangulate_flow;
use scan::rig::Rig;
use scan::scene::{BuiltinObject, Material, Mesh, Pattern, Pose, Scene};
use scan::sim::{Effect, Scan, Side, SimParams};

fn plane(scale: f64, params: &SimParams) -> Scan {
    let mut scene = Scene::builtin(BuiltinObject::Plane, 1);
    scene.material = Material::matte(Pattern::Uniform, 1);
    Scan::render(&Rig::table1().scaled(scale), &scene, params).unwrap()
}

fn truth(scan: &Scan) -> FlowImage {
    FlowImage {
        width: scan.ground_truth.width,
        height: scan.ground_truth.height,
        data: scan.ground_truth.flow_px.clone(),
    }
}

fn flow(scan: &Scan, method: Method) -> FlowImage {
    match_scan(scan, method, &MatchParams::default(), false, &mut || {})
        .unwrap()
        .flow
}

fn epe_px(scan: &Scan, method: Method) -> f64 {
    epe(&flow(scan, method), &truth(scan)).unwrap().mean_px
}

#[test]
fn black_level_adds_its_pedestal_to_every_image() {
    let base = SimParams {
        line_positions: 12,
        line_step_proj_px: 20.0,
        noise: false,
        ..SimParams::default()
    };
    let a = plane(0.2, &base);
    let b = plane(
        0.2,
        &SimParams {
            black_level_dn: 8.0,
            ..base.clone()
        },
    );
    let (fa, fb) = (a.frame(Side::Left, 5), b.frame(Side::Left, 5));
    let ((ka, wa), (kb, wb)) = (
        a.reference_frames(Side::Right),
        b.reference_frames(Side::Right),
    );
    for (x, y) in [(&fa, &fb), (&ka, &kb), (&wa, &wb)] {
        for (p, q) in x.as_raw().iter().zip(y.as_raw()) {
            // Without noise a pedestal of whole DN adds exactly itself, up to 255.
            assert_eq!(u16::from(*q), (u16::from(*p) + 8).min(255));
        }
    }
}

#[test]
fn a_per_pixel_gain_moves_the_spatial_peak_and_not_the_temporal_one() {
    // PRNU multiplies every frame of a pixel by the same gain: the peak of a
    // pixel's temporal profile (spacetime) stays where it was, up to the noise and
    // quantisation of the scaled signal, while the spatial peak across pixels of
    // different gains (Algorithm 1) moves.
    let base = SimParams::default();
    let prnu = SimParams {
        prnu_fraction: 0.05,
        ..base.clone()
    };
    let (a, b) = (plane(0.25, &base), plane(0.25, &prnu));
    let (st_a, st_b) = (epe_px(&a, Method::Spacetime), epe_px(&b, Method::Spacetime));
    let (p_a, p_b) = (epe_px(&a, Method::Paper), epe_px(&b, Method::Paper));
    assert!(
        (st_b - st_a).abs() < 0.1 * st_a,
        "spacetime EPE {st_a:.4} → {st_b:.4} px with 5 % PRNU"
    );
    assert!(
        p_b - p_a > 3.0 * (st_b - st_a).abs(),
        "Algorithm 1 EPE {p_a:.4} → {p_b:.4} px, spacetime {st_a:.4} → {st_b:.4}"
    );
}

/// Mean of triangulated minus true depth over pixels with both, millimetres.
fn depth_bias_mm(scan: &Scan) -> f64 {
    let cloud = triangulate_flow(&scan.rig, &flow(scan, Method::Spacetime), None).unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    for (p, z) in cloud.points_m.iter().zip(&scan.ground_truth.depth_m) {
        if p[2].is_finite() && z.is_finite() {
            sum += f64::from(p[2] - z);
            n += 1;
        }
    }
    assert!(n > 1000, "{n} pixels with depth");
    sum / n as f64 * 1e3
}

#[test]
fn multiply_scattered_light_keeps_stereo_unbiased_and_singly_scattered_light_lies_deeper() {
    // Light scattered many times leaves the surface around where it entered, the
    // same for both cameras: the line only widens (its lower peak costs precision),
    // and stereo stays unbiased: within a tenth of the single-scattering shift
    // below of the opaque surface's mean depth. Light scattered once
    // leaves from an exponential depth of mean ℓ/2 along each camera's ray, so the
    // stereo pair triangulates about ℓ/2 deeper: 0.5 mm for ℓ = 1 mm, less the
    // part of the shift that the line's blur absorbs into its width (the peak of a
    // blurred line convolved with a short exponential moves by about the
    // exponential's mean), so between half and all of it.
    let base = SimParams {
        subsurface_mm: 1.0,
        ..SimParams::default()
    };
    let multiple = plane(
        0.25,
        &SimParams {
            subsurface_single_fraction: 0.0,
            ..base.clone()
        },
    );
    let opaque_bias = depth_bias_mm(&plane(0.25, &SimParams::default()));
    let widened = depth_bias_mm(&multiple) - opaque_bias;
    assert!(
        widened.abs() < 0.05,
        "multiple scattering only: the surface moves {widened:.3} mm"
    );
    let single = plane(
        0.25,
        &SimParams {
            subsurface_single_fraction: 1.0,
            ..base
        },
    );
    let bias = depth_bias_mm(&single) - opaque_bias;
    eprintln!("depth bias vs opaque: multiple {widened:.4} mm, single {bias:.4} mm");
    assert!(
        (0.25..=0.5).contains(&bias),
        "single scattering, ℓ = 1 mm: the surface is {bias:.3} mm deeper than the opaque one"
    );
}

#[test]
fn a_vibrating_part_renders_each_frame_as_the_part_moved_by_that_frame_s_displacement() {
    // The motion model slides the surface along each camera ray to first order. For a
    // plane moved along the rig's z axis that is exact but for the change of
    // irradiance (1/r², 0.3 % over 1 mm at 0.7 m, 0.6 DN at the line's 200 DN), so
    // each frame matches a still render of the plane at that frame's pose to 1 DN
    // plus rounding.
    let params = SimParams {
        line_positions: 40,
        line_step_proj_px: 2.0,
        vibration_mm: 1.0,
        vibration_hz: 7.0,
        noise: false,
        ..SimParams::default()
    };
    let moving = plane(0.2, &params);
    let mut moved_any = false;
    for k in [3, 11, 20, 33] {
        let dz_m = moving.motion_m(k);
        let mut scene = moving.scene.clone();
        scene.pose.z_m += dz_m;
        let still = Scan::render(
            &moving.rig,
            &scene,
            &SimParams {
                vibration_mm: 0.0,
                ..params.clone()
            },
        )
        .unwrap();
        let rest = plane(
            0.2,
            &SimParams {
                vibration_mm: 0.0,
                ..params.clone()
            },
        );
        let (w, h) = (moving.ground_truth.width, moving.ground_truth.height);
        let (fm, fs, fr) = (
            moving.frame(Side::Left, k),
            still.frame(Side::Left, k),
            rest.frame(Side::Left, k),
        );
        let mut worst = 0i32;
        let mut moved = 0i32;
        // The plane's centre, away from its silhouette (which moves too).
        for j in h / 4..3 * h / 4 {
            for i in w / 4..3 * w / 4 {
                let (m, s, r) = (
                    i32::from(fm.get_pixel(i as u32, j as u32)[0]),
                    i32::from(fs.get_pixel(i as u32, j as u32)[0]),
                    i32::from(fr.get_pixel(i as u32, j as u32)[0]),
                );
                worst = worst.max((m - s).abs());
                moved = moved.max((m - r).abs());
            }
        }
        assert!(
            worst <= 2,
            "frame {k} (dz {:.3} mm): off by {worst} DN",
            dz_m * 1e3
        );
        moved_any |= moved > 2;
    }
    assert!(moved_any, "a 1 mm vibration must change the frames");
}

/// An inside corner: two 60 × 60 mm faces meeting at 90° along the y axis, open
/// towards the rig.
fn corner() -> Scene {
    let s = 0.06 / std::f64::consts::SQRT_2;
    let v = |x: f64, y: f64, z: f64| Point3::new(x, y, z);
    let mesh = Mesh {
        vertices_m: vec![
            v(-s, -0.03, -s),
            v(0.0, -0.03, 0.0),
            v(0.0, 0.03, 0.0),
            v(-s, 0.03, -s),
            v(s, -0.03, -s),
            v(s, 0.03, -s),
        ],
        triangles: vec![[0, 1, 2], [0, 2, 3], [1, 4, 5], [1, 5, 2]],
        uvs: None,
    };
    let mut scene = Scene::from_mesh("corner", mesh, Material::matte(Pattern::Uniform, 1));
    scene.pose = Pose::at_distance(0.7);
    scene
}

#[test]
fn interreflection_lights_an_inside_corner_and_not_a_plane() {
    let params = SimParams {
        line_positions: 8,
        line_step_proj_px: 30.0,
        interreflection_rays: 16,
        noise: false,
        ..SimParams::default()
    };
    let rig = Rig::table1().scaled(0.2);
    let flat = plane(0.2, &params);
    assert!(
        flat.cameras[0].indirect.is_empty(),
        "a plane cannot light itself"
    );
    let lit = Scan::render(&rig, &corner(), &params).unwrap();
    let dark = Scan::render(
        &rig,
        &corner(),
        &SimParams {
            interreflection_rays: 0,
            ..params.clone()
        },
    )
    .unwrap();
    assert!(!lit.cameras[0].indirect.is_empty());
    // With the whole projector on, each face receives the other's light. The view
    // factor between the faces of a 90° corner is at most 1/2 (at the crease), and
    // the bounce carries the albedo once more, so the white frame gains more than
    // nothing and less than half the direct light.
    let (direct, with) = (&dark.cameras[0].white_dn, &lit.cameras[0].white_dn);
    let (mut gain, mut base) = (0.0, 0.0);
    for (d, l) in direct.iter().zip(with) {
        if *d > 20.0 {
            gain += f64::from(l - d);
            base += f64::from(*d);
        }
    }
    let ratio = gain / base;
    assert!(
        ratio > 0.01 && ratio < 0.5,
        "interreflected / direct white light {ratio:.3}"
    );
}

#[test]
fn every_effect_off_by_default_and_on_at_its_field_value() {
    let field = SimParams::field();
    for e in Effect::ALL {
        let mut p = SimParams::default();
        e.apply(&mut p, None);
        assert_ne!(p, SimParams::default(), "{} is on", e.name());
        assert!(p.validate().is_ok(), "{}", e.name());
    }
    assert!(field.validate().is_ok());
    assert!(field.subsurface_mm > 0.0 && field.interreflection_rays > 0);
}

#[test]
fn out_of_range_effects_name_their_parameter() {
    let rig = Rig::table1().scaled(0.1);
    let scene = Scene::builtin(BuiltinObject::Plane, 1);
    for (params, name) in [
        (
            SimParams {
                speckle_contrast: 2.0,
                ..SimParams::default()
            },
            "speckle_contrast",
        ),
        (
            SimParams {
                motion_direction_rig: [0.0; 3],
                ..SimParams::default()
            },
            "motion_direction_rig",
        ),
        (
            SimParams {
                subsurface_mm: f64::NAN,
                ..SimParams::default()
            },
            "subsurface_mm",
        ),
        (
            // 5 mm/s over a 64-frame sweep at 120 fps moves the part 1.3 mm.
            SimParams {
                drift_mm_per_s: 5.0,
                line_positions: 64,
                ..SimParams::default()
            },
            "drift_mm_per_s",
        ),
    ] {
        let e = Scan::render(&rig, &scene, &params)
            .err()
            .expect(name)
            .to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
}

#[test]
fn randomised_field_physics_adds_effects_to_the_randomised_draw_and_nothing_else() {
    use scan::dataset::{plan_samples, EffectRanges, Physics, PlanOptions};
    let plan = |physics| {
        plan_samples(
            40,
            7,
            &PlanOptions {
                physics,
                ..PlanOptions::default()
            },
        )
    };
    let (randomised, field) = (plan(Physics::Randomised), plan(Physics::RandomisedField));
    let r = EffectRanges::FIELD;
    let inside = |v: f64, (lo, hi): (f64, f64)| (lo..=hi).contains(&v);
    let mut with_bounce = 0;
    for (a, b) in randomised.iter().zip(&field) {
        // The same scene, the same base physics: only the effects are added, so a
        // randomised dataset's manifest (which carries no effects) is unchanged.
        let (pa, pb) = (a.physics.unwrap(), b.physics.unwrap());
        assert_eq!(
            (&a.object, a.pose, a.pattern, a.specular, a.noise_seed),
            (&b.object, b.pose, b.pattern, b.specular, b.noise_seed)
        );
        assert!(pa.effects.is_none());
        assert_eq!(scan::dataset::PhysicsDraw { effects: None, ..pb }, pa);
        let e = pb.effects.unwrap();
        assert!(inside(e.subsurface_mm, r.subsurface_mm));
        assert!(inside(e.speckle_contrast, r.speckle_contrast));
        assert!(inside(e.prnu_fraction, r.prnu_fraction));
        assert!(inside(e.dsnu_dn, r.dsnu_dn));
        assert!(inside(e.black_level_dn, r.black_level_dn));
        assert!(inside(e.vibration_mm, r.vibration_mm));
        let mut params = SimParams::default();
        pb.apply(&mut params);
        assert!(params.validate().is_ok());
        assert_eq!(params.subsurface_mm, e.subsurface_mm);
        with_bounce += usize::from(e.interreflection_rays > 0);
    }
    // Half of the samples by design: 40 draws put the count within 20 ± 3σ (σ = 3.2).
    assert!((10..=30).contains(&with_bounce), "{with_bounce} of 40 with interreflection");
}
