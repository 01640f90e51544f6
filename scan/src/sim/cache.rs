//! Per-camera geometry cache: every supersample ray is cast once per scan; what a
//! frame needs (projector column, line radiance, blur kernel) is kept so the N line
//! frames can be synthesised one at a time without casting again.

use nalgebra::{Point2, Unit, Vector3};
use rayon::prelude::*;

use crate::rig::{Camera, Optics, Rig};
use crate::scene::{luminance, Scene, Tracer};

use super::blur::{blur_sigma_px, KernelTable};
use super::SimParams;

/// A lit supersample: what it contributes to line frames.
#[derive(Clone, Copy, Debug)]
pub struct LineSample {
    /// Projector column (continuous, pixel-centre convention) the sample sees.
    pub u_proj: f32,
    /// Signal (DN) the sample adds when fully inside the line, before blur.
    pub line_dn: f32,
    /// Pixel index `row · width + col`.
    pub pixel: u32,
    /// Blur of the line profile at this sample, projector pixels (sigma).
    pub sigma_proj: f32,
    /// Blur level of the kernel table.
    pub level: u16,
    /// Supersample offset index `b · S + a`.
    pub offset: u16,
    /// Blur of the line's multiply scattered light, projector pixels (sigma; 0
    /// unless subsurface scattering is simulated).
    pub lateral_sigma_proj: f32,
    /// Change of `u_proj` per metre deeper along the camera ray (0 unless subsurface
    /// scattering or motion is simulated).
    pub depth_rate_proj_per_m: f32,
    /// Change of `u_proj` per metre the part moves along the motion direction (0
    /// unless motion is simulated).
    pub motion_rate_proj_per_m: f32,
}

/// Largest ratio of the surface's slide along a camera ray to the part's motion;
/// bounds the first-order motion model at grazing view.
const MAX_SLIDE_PER_MOTION: f64 = 10.0;

/// Everything one camera needs to synthesise frames.
pub struct CameraCache {
    pub width: usize,
    pub height: usize,
    /// Lit samples sorted by `u_proj`.
    pub samples: Vec<LineSample>,
    /// Largest `sigma_proj` of any sample.
    pub max_sigma_proj: f64,
    /// Largest |`depth_rate_proj_per_m`| of any sample.
    pub max_depth_rate_proj_per_m: f64,
    /// Largest |`motion_rate_proj_per_m`| of any sample.
    pub max_motion_rate_proj_per_m: f64,
    /// Light of the line reaching each pixel by one interreflection, sorted by the
    /// projector column that lights it (empty unless simulated).
    pub indirect: Vec<super::interreflection::IndirectSample>,
    /// Largest `sigma_proj` of any indirect sample.
    pub max_indirect_sigma_proj: f64,
    /// Ambient-only image (DN, noiseless, blurred): the line-off ("black") frame.
    pub ambient_dn: Vec<f32>,
    /// Mono image under full projector illumination plus ambient ("white" frame).
    pub white_dn: Vec<f32>,
    /// Colour image under full projector illumination plus ambient (texture S).
    pub texture_dn: Vec<[f32; 3]>,
    pub kernels: KernelTable,
    pub supersample: usize,
}

#[derive(Clone, Copy, Default)]
struct Sub {
    u_proj: f32,
    sigma_proj: f32,
    line_dn: f32,
    ambient_dn: f32,
    /// Albedo (linear RGB).
    albedo: [f32; 3],
    /// Projector irradiance times gloss gain, in DN for albedo 1.
    light_dn: f32,
    level: u16,
    hit: bool,
    lit: bool,
    lateral_sigma: f32,
    depth_rate: f32,
    motion_rate: f32,
}

/// Projector visibility of a rig-frame point: `(u, v)` projector pixel and the
/// irradiance factor `cos θ · (r₀ / r)²`, or `None` when the point is not lit.
pub fn projector_light(
    rig: &Rig,
    tracer: &Tracer,
    point: &nalgebra::Point3<f64>,
    normal: &Vector3<f64>,
    reference_distance_m: f64,
) -> Option<(Point2<f64>, f64, Vector3<f64>)> {
    let proj = &rig.projector;
    let px = proj.project_rig(point)?;
    if !proj.contains(px) {
        return None;
    }
    let to_proj = proj.centre_rig() - point;
    let r = to_proj.norm();
    let l = to_proj / r;
    let cos = normal.dot(&l);
    if cos <= 0.0 || tracer.occluded(&proj.centre_rig(), point) {
        return None;
    }
    Some((px, cos * (reference_distance_m / r).powi(2), l))
}

/// Albedo (linear RGB) of the scene's surface at rig-frame `point` on `triangle`,
/// with the material's texture coordinates where the mesh has them.
pub(crate) fn surface_albedo(
    scene: &Scene,
    object_from_rig: &nalgebra::Isometry3<f64>,
    point: &nalgebra::Point3<f64>,
    triangle: u32,
) -> [f64; 3] {
    let mesh = &scene.mesh_object;
    let p_obj = object_from_rig.transform_point(point);
    let uv = mesh
        .uvs
        .as_ref()
        .map(|uv| barycentric_uv(&mesh.vertices_m, &mesh.triangles, uv, triangle, &p_obj));
    scene.material.albedo_rgb(&p_obj, uv)
}

/// Depth of a rig-frame `point` along the projector axis, metres (what the line's
/// defocus depends on).
pub(crate) fn projector_depth_m(rig: &Rig, point: &nalgebra::Point3<f64>) -> f64 {
    rig.projector
        .rig_from_camera
        .inverse_transform_point(point)
        .z
}

impl CameraCache {
    /// Casts every supersample ray of `camera` and builds the cache.
    pub fn build(
        rig: &Rig,
        camera: &Camera,
        scene: &Scene,
        tracer: &Tracer,
        params: &SimParams,
        max_sigma_px: f64,
    ) -> CameraCache {
        let (w, h) = (camera.width_px as usize, camera.height_px as usize);
        let ss = params.supersample as usize;
        let kernels = KernelTable::new(max_sigma_px, params.supersample);
        let object_from_rig = scene.rig_from_object().inverse();
        let camera_from_rig = camera.rig_from_camera.inverse();
        let material = &scene.material;
        let peak = params.line_peak_dn;
        let ambient = params.ambient_fraction * peak;
        let optics: &Optics = &rig.optics;
        let centre = camera.centre_rig();
        let subsurface_m = params.subsurface_mm * 1e-3;
        let motion = params.vibration_mm != 0.0 || params.drift_mm_per_s != 0.0;
        let rates = subsurface_m > 0.0 || motion;
        let motion_unit = params.motion_unit_rig();
        // Dense grid of supersamples, row-major at S× resolution.
        let sw = w * ss;
        let kernels_ref = &kernels;
        let subs: Vec<Sub> = (0..h * ss)
            .into_par_iter()
            .flat_map_iter(|sy| {
                let y = (sy as f64 + 0.5) / ss as f64 - 0.5;
                (0..sw).map(move |sx| {
                    let x = (sx as f64 + 0.5) / ss as f64 - 0.5;
                    let mut s = Sub::default();
                    let Some((o, d)) = camera.ray_rig(Point2::new(x, y)) else {
                        return s;
                    };
                    let Some(hit) = tracer.cast(&o, &d, 100.0) else {
                        return s;
                    };
                    s.hit = true;
                    let rgb = surface_albedo(scene, &object_from_rig, &hit.point, hit.triangle);
                    let gray = luminance(rgb);
                    let depth = camera_from_rig.transform_point(&hit.point).z;
                    s.level = kernels_ref.level(blur_sigma_px(optics, depth, params.extra_blur_px));
                    s.ambient_dn = (ambient * gray) as f32;
                    s.albedo = rgb.map(|c| c as f32);
                    if let Some((pp, irr, to_light)) = projector_light(
                        rig,
                        tracer,
                        &hit.point,
                        &hit.normal,
                        params.reference_distance_m,
                    ) {
                        let to_cam = Unit::new_normalize(centre - hit.point);
                        let gain = 1.0 + material.gloss(&hit.normal, &to_light, &to_cam);
                        s.lit = true;
                        s.u_proj = pp.x as f32;
                        let z_proj = projector_depth_m(rig, &hit.point);
                        let sigma = params.projector_sigma_px(z_proj, rig.projector.fx_px);
                        s.sigma_proj = sigma as f32;
                        if subsurface_m > 0.0 {
                            // Lateral spread of multiply scattered light: one mean free
                            // path on the surface, in projector pixels.
                            s.lateral_sigma =
                                sigma.hypot(subsurface_m * rig.projector.fx_px / z_proj) as f32;
                        }
                        if rates {
                            let eps_m = 1e-4;
                            if let Some(deeper) = rig
                                .projector
                                .project_rig(&(hit.point + d.into_inner() * eps_m))
                            {
                                let g = (deeper.x - pp.x) / eps_m;
                                s.depth_rate = g as f32;
                                let slide =
                                    hit.normal.dot(&motion_unit) / hit.normal.dot(&d.into_inner());
                                if motion && slide.is_finite() {
                                    s.motion_rate = (g * slide
                                        .clamp(-MAX_SLIDE_PER_MOTION, MAX_SLIDE_PER_MOTION))
                                        as f32;
                                }
                            }
                        }
                        s.light_dn = (peak * irr * gain) as f32;
                        s.line_dn = (peak * irr * gray * gain) as f32;
                    }
                    s
                })
            })
            .collect();

        let gather = |f: &(dyn Fn(&Sub) -> f32 + Sync)| -> Vec<f32> {
            gather_blur(&subs, w, h, ss, &kernels, f)
        };
        let ambient_dn = gather(&|s| s.ambient_dn);
        let mut white_dn = gather(&|s| s.ambient_dn + s.line_dn);
        let ambient = ambient as f32;
        let lit_colour = |s: &Sub, c: usize| (ambient + s.light_dn) * s.albedo[c];
        let r = gather(&|s| lit_colour(s, 0));
        let g = gather(&|s| lit_colour(s, 1));
        let b = gather(&|s| lit_colour(s, 2));
        let mut texture_dn: Vec<[f32; 3]> = (0..w * h).map(|i| [r[i], g[i], b[i]]).collect();

        let mut samples: Vec<LineSample> = subs
            .iter()
            .enumerate()
            .filter(|(_, s)| s.lit && s.line_dn > 0.0)
            .map(|(i, s)| {
                let (sy, sx) = (i / sw, i % sw);
                LineSample {
                    u_proj: s.u_proj,
                    sigma_proj: s.sigma_proj,
                    line_dn: s.line_dn,
                    pixel: ((sy / ss) * w + sx / ss) as u32,
                    level: s.level,
                    offset: ((sy % ss) * ss + sx % ss) as u16,
                    lateral_sigma_proj: s.lateral_sigma,
                    depth_rate_proj_per_m: s.depth_rate,
                    motion_rate_proj_per_m: s.motion_rate,
                }
            })
            .collect();
        samples.par_sort_unstable_by(|a, b| a.u_proj.total_cmp(&b.u_proj));
        let max_sigma_proj = samples
            .iter()
            .map(|s| f64::from(s.sigma_proj.max(s.lateral_sigma_proj)))
            .fold(0.0, f64::max);
        let max_abs = |f: &dyn Fn(&LineSample) -> f32| {
            samples
                .iter()
                .map(|s| f64::from(f(s)).abs())
                .fold(0.0, f64::max)
        };
        let max_depth_rate_proj_per_m = max_abs(&|s| s.depth_rate_proj_per_m);
        let max_motion_rate_proj_per_m = max_abs(&|s| s.motion_rate_proj_per_m);
        let indirect = if params.interreflection_rays > 0 {
            let built = super::interreflection::build(rig, camera, scene, tracer, params);
            for (i, rgb) in built.full_light_rgb_dn.iter().enumerate() {
                white_dn[i] += luminance([rgb[0].into(), rgb[1].into(), rgb[2].into()]) as f32;
                for c in 0..3 {
                    texture_dn[i][c] += rgb[c];
                }
            }
            built.samples
        } else {
            Vec::new()
        };
        let max_indirect_sigma_proj = indirect
            .iter()
            .map(|s| f64::from(s.sigma_proj))
            .fold(0.0, f64::max);
        CameraCache {
            max_depth_rate_proj_per_m,
            max_motion_rate_proj_per_m,
            indirect,
            max_indirect_sigma_proj,
            max_sigma_proj,
            width: w,
            height: h,
            samples,
            ambient_dn,
            white_dn,
            texture_dn,
            kernels,
            supersample: ss,
        }
    }
}

/// Blurs supersample values into the pixel grid (each output row in parallel).
fn gather_blur(
    subs: &[Sub],
    w: usize,
    h: usize,
    ss: usize,
    kernels: &KernelTable,
    value: &(dyn Fn(&Sub) -> f32 + Sync),
) -> Vec<f32> {
    let r = kernels.radius as isize;
    let sw = w * ss;
    let norm = 1.0 / (ss * ss) as f32;
    let mut out = vec![0f32; w * h];
    out.par_chunks_mut(w).enumerate().for_each(|(j, row)| {
        for dj in -r..=r {
            let jj = j as isize - dj; // source pixel row
            if jj < 0 || jj >= h as isize {
                continue;
            }
            for b in 0..ss {
                let sy = jj as usize * ss + b;
                for ii in 0..w {
                    for a in 0..ss {
                        let s = &subs[sy * sw + ii * ss + a];
                        if !s.hit {
                            continue;
                        }
                        let v = value(s);
                        if v == 0.0 {
                            continue;
                        }
                        let wy = kernels.weights(s.level, b)[(dj + r) as usize];
                        let wx = kernels.weights(s.level, a);
                        let vy = v * wy * norm;
                        let lo = (ii as isize - r).max(0) as usize;
                        let hi = (ii as isize + r).min(w as isize - 1) as usize;
                        for (i, o) in row.iter_mut().enumerate().take(hi + 1).skip(lo) {
                            *o += vy * wx[(i as isize - ii as isize + r) as usize];
                        }
                    }
                }
            }
        }
    });
    out
}

pub(crate) fn barycentric_uv(
    verts: &[nalgebra::Point3<f64>],
    tris: &[[u32; 3]],
    uvs: &[[f64; 2]],
    triangle: u32,
    p: &nalgebra::Point3<f64>,
) -> [f64; 2] {
    let Some(t) = tris.get(triangle as usize) else {
        return [0.0, 0.0];
    };
    let [a, b, c] = t.map(|i| verts[i as usize]);
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(&v0), v0.dot(&v1), v1.dot(&v1));
    let (d20, d21) = (v2.dot(&v0), v2.dot(&v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-30 {
        return uvs[t[0] as usize];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let wgt = (d00 * d21 - d01 * d20) / den;
    let u = 1.0 - v - wgt;
    let [ua, ub, uc] = t.map(|i| uvs[i as usize]);
    [
        u * ua[0] + v * ub[0] + wgt * uc[0],
        u * ua[1] + v * ub[1] + wgt * uc[1],
    ]
}
