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
}

/// Everything one camera needs to synthesise frames.
pub struct CameraCache {
    pub width: usize,
    pub height: usize,
    /// Lit samples sorted by `u_proj`.
    pub samples: Vec<LineSample>,
    /// Largest `sigma_proj` of any sample.
    pub max_sigma_proj: f64,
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
        let uvs = scene.mesh_object.uvs.as_ref();
        let tris = &scene.mesh_object.triangles;
        let verts = &scene.mesh_object.vertices_m;
        let centre = camera.centre_rig();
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
                    let p_obj = object_from_rig.transform_point(&hit.point);
                    let uv = uvs.map(|uv| barycentric_uv(verts, tris, uv, hit.triangle, &p_obj));
                    let rgb = material.albedo_rgb(&p_obj, uv);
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
                        let z_proj = rig
                            .projector
                            .rig_from_camera
                            .inverse_transform_point(&hit.point)
                            .z;
                        s.sigma_proj =
                            params.projector_sigma_px(z_proj, rig.projector.fx_px) as f32;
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
        let white_dn = gather(&|s| s.ambient_dn + s.line_dn);
        let ambient = ambient as f32;
        let lit_colour = |s: &Sub, c: usize| (ambient + s.light_dn) * s.albedo[c];
        let r = gather(&|s| lit_colour(s, 0));
        let g = gather(&|s| lit_colour(s, 1));
        let b = gather(&|s| lit_colour(s, 2));
        let texture_dn = (0..w * h).map(|i| [r[i], g[i], b[i]]).collect();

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
                }
            })
            .collect();
        samples.par_sort_unstable_by(|a, b| a.u_proj.total_cmp(&b.u_proj));
        let max_sigma_proj = samples
            .iter()
            .map(|s| f64::from(s.sigma_proj))
            .fold(0.0, f64::max);
        CameraCache {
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
