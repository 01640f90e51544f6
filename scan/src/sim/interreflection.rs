//! One bounce of interreflection: line light that reaches a pixel's surface point
//! after one diffuse reflection elsewhere on the part, as in concavities and at
//! inside corners.
//!
//! Each camera pixel's surface point X casts `interreflection_rays` rays into its
//! hemisphere, cosine-weighted. Where a ray hits the part at Y, and the projector
//! lights Y, X receives Y's diffusely reflected light whenever the line crosses Y.
//! With cosine-weighted rays, the irradiance at X is the mean of ρ_Y E_Y over the
//! rays, so X adds ρ_X ρ_Y E_Y / K (in the DN units of the direct line) with the
//! line profile at Y's projector column. Both surfaces are treated as Lambertian
//! (gloss is ignored on the bounce), ambient light is not interreflected, and the
//! bounce ignores the part's motion (`SimParams::vibration_mm`).

use nalgebra::{Point2, Unit, Vector3};
use rayon::prelude::*;

use super::cache::{projector_depth_m, projector_light, surface_albedo};
use super::SimParams;
use crate::rig::{Camera, Rig};
use crate::scene::{hash64, luminance, Scene, Tracer};

/// Line light reaching one pixel by one bounce off a point the projector lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IndirectSample {
    /// Projector column lighting the bounce point.
    pub u_proj: f32,
    /// Signal (DN) added to the pixel when the bounce point is fully inside the line.
    pub line_dn: f32,
    /// Blur of the line at the bounce point, projector pixels (sigma).
    pub sigma_proj: f32,
    /// Pixel index `row · width + col`.
    pub pixel: u32,
}

/// What [`build`] returns for one camera.
pub struct Interreflection {
    /// Sorted by `u_proj`.
    pub samples: Vec<IndirectSample>,
    /// Per pixel, the interreflected light with the whole projector on (DN, linear
    /// RGB): what the white frame and the texture gain.
    pub full_light_rgb_dn: Vec<[f32; 3]>,
}

/// Casts the bounce rays of every pixel of `camera`.
pub fn build(
    rig: &Rig,
    camera: &Camera,
    scene: &Scene,
    tracer: &Tracer,
    params: &SimParams,
) -> Interreflection {
    let (w, h) = (camera.width_px as usize, camera.height_px as usize);
    let k_rays = params.interreflection_rays.max(1);
    let object_from_rig = scene.rig_from_object().inverse();
    let albedo =
        |p: &nalgebra::Point3<f64>, tri: u32| surface_albedo(scene, &object_from_rig, p, tri);
    let peak = params.line_peak_dn;
    let per_pixel: Vec<(Vec<IndirectSample>, [f32; 3])> = (0..w * h)
        .into_par_iter()
        .map(|pixel| {
            let mut out = Vec::new();
            let mut full = [0f32; 3];
            let (i, j) = (pixel % w, pixel / w);
            let Some((o, d)) = camera.ray_rig(Point2::new(i as f64, j as f64)) else {
                return (out, full);
            };
            let Some(x) = tracer.cast(&o, &d, 100.0) else {
                return (out, full);
            };
            let rho_x = albedo(&x.point, x.triangle);
            let (t1, t2) = tangents(&x.normal);
            let origin = x.point + x.normal * 1e-6;
            for k in 0..k_rays {
                let hk = hash64(((pixel as u64) << 12) ^ u64::from(k) ^ (0x1b0u64 << 52));
                let u1 = ((hk >> 11) & 0xff_ffff) as f64 / f64::from(1u32 << 24);
                let u2 = (hk >> 40) as f64 / f64::from(1u32 << 24);
                let (r, phi) = (u1.sqrt(), std::f64::consts::TAU * u2);
                let dir = Unit::new_normalize(
                    t1 * (r * phi.cos()) + t2 * (r * phi.sin()) + x.normal * (1.0 - u1).sqrt(),
                );
                let Some(y) = tracer.cast(&origin, &dir, 100.0) else {
                    continue;
                };
                let Some((pp, irr, _)) = projector_light(
                    rig,
                    tracer,
                    &y.point,
                    &y.normal,
                    params.reference_distance_m,
                ) else {
                    continue;
                };
                let rho_y = albedo(&y.point, y.triangle);
                let e_y = peak * irr / f64::from(k_rays);
                for c in 0..3 {
                    full[c] += (rho_x[c] * rho_y[c] * e_y) as f32;
                }
                out.push(IndirectSample {
                    u_proj: pp.x as f32,
                    line_dn: (luminance(rho_x) * luminance(rho_y) * e_y) as f32,
                    sigma_proj: params
                        .projector_sigma_px(projector_depth_m(rig, &y.point), rig.projector.fx_px)
                        as f32,
                    pixel: pixel as u32,
                });
            }
            (out, full)
        })
        .collect();
    let mut full_light_rgb_dn = Vec::with_capacity(w * h);
    let mut samples = Vec::new();
    for (s, f) in per_pixel {
        samples.extend(s);
        full_light_rgb_dn.push(f);
    }
    samples.par_sort_unstable_by(|a, b| a.u_proj.total_cmp(&b.u_proj));
    Interreflection {
        samples,
        full_light_rgb_dn,
    }
}

/// Two unit tangents completing `n` to an orthonormal basis.
fn tangents(n: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&a).normalize();
    (t1, n.cross(&t1))
}
