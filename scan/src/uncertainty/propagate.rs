//! From a pixel's flow uncertainty to its point's uncertainty in metres.
//!
//! A flow error moves the matched right pixel along the epipolar line, which on
//! this rig is the image row. The point then moves along the left pixel's ray by
//! `|∂X/∂u| · σ_u`, where `u` is the right pixel's column. The derivative is taken
//! by a central difference through the same midpoint triangulation that makes the
//! cloud ([`crate::recon::triangulate_flow`]), so it holds for any rig the cloud
//! does, distortion included.

use rayon::prelude::*;

use crate::io::FlowImage;
use crate::matching::UndistortMap;
use crate::recon::PointCloud;
use crate::rig::Rig;
use crate::{Error, Result};

/// Half step of the central difference, px: small against the flow's curvature,
/// large against f64 rounding.
const STEP_PX: f64 = 0.25;

/// Per-pixel standard uncertainty of the triangulated point, metres (k = 1): NaN
/// where the flow, its σ or the triangulation is not finite.
pub fn point_sigma_m(
    rig: &Rig,
    flow: &FlowImage,
    sigma_px: &[f32],
    left_map: Option<&UndistortMap>,
) -> Result<Vec<f32>> {
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    if flow.width != w || flow.height != h || sigma_px.len() != w * h {
        return Err(Error::invalid(
            "flow uncertainty",
            format!(
                "flow is {}x{} with {} σ values, the rig's left camera {w}x{h}",
                flow.width,
                flow.height,
                sigma_px.len()
            ),
        ));
    }
    let map = UndistortMap::given_or_new(left_map, &rig.left);
    let map = map.as_ref();
    let stereo = rig.stereo();
    Ok((0..h)
        .into_par_iter()
        .flat_map_iter(|y| {
            let stereo = &stereo;
            (0..w).map(move |x| {
                let i = y * w + x;
                let (f, s) = (flow.data[i], sigma_px[i]);
                if !(f[0].is_finite() && f[1].is_finite() && s.is_finite()) {
                    return f32::NAN;
                }
                let at = |du: f64| {
                    let p = nalgebra::Point2::new(
                        x as f64 + f64::from(f[0]) + du,
                        y as f64 + f64::from(f[1]),
                    );
                    let nr = rig.right.normalised_from_pixel(p)?;
                    stereo.triangulate_normalised_midpoint(map.at(x, y), nr)
                };
                match (at(-STEP_PX), at(STEP_PX)) {
                    (Some(a), Some(b)) => ((b - a).norm() / (2.0 * STEP_PX) * f64::from(s)) as f32,
                    _ => f32::NAN,
                }
            })
        })
        .collect())
}

/// Removes the points whose uncertainty is above `max_m` or unknown (NaN): they
/// become NaN, as pixels with no point are. Returns how many were removed.
///
/// ```
/// use scan::recon::PointCloud;
/// use scan::uncertainty::drop_uncertain;
/// let mut c = PointCloud { width: 3, height: 1, points_m: vec![[0.0, 0.0, 0.7]; 3] };
/// let removed = drop_uncertain(&mut c, &[1e-5, 5e-4, f32::NAN], 1e-4).unwrap();
/// assert_eq!(removed, 2);
/// assert!(c.points_m[0][0].is_finite() && c.points_m[1][0].is_nan() && c.points_m[2][0].is_nan());
/// ```
pub fn drop_uncertain(cloud: &mut PointCloud, sigma_m: &[f32], max_m: f32) -> Result<usize> {
    if sigma_m.len() != cloud.points_m.len() {
        return Err(Error::invalid(
            "point uncertainty",
            format!(
                "{} σ values for a cloud of {} pixels",
                sigma_m.len(),
                cloud.points_m.len()
            ),
        ));
    }
    let mut removed = 0;
    for (p, &s) in cloud.points_m.iter_mut().zip(sigma_m) {
        if p[0].is_finite() && (s.is_nan() || s > max_m) {
            *p = [f32::NAN; 3];
            removed += 1;
        }
    }
    Ok(removed)
}

/// What [`bound_flow`] gives: the flow without its uncertain pixels, and the σ
/// of the points it keeps.
#[derive(Clone, Debug)]
pub struct Bounded {
    /// The flow with the pixels whose point σ is above the bound or unknown set
    /// to NaN.
    pub flow: FlowImage,
    /// Standard uncertainty of each kept pixel's point, metres (NaN elsewhere).
    pub sigma_m: Vec<f32>,
    /// Pixels removed: σ above the bound, or unknown.
    pub removed: usize,
}

/// The step a publisher runs before triangulating: the local scatter of
/// `scatter_of` (the rough flow, or `flow` itself: the model says which it was
/// fitted for), σ by `model`, σ in metres through the triangulation of `flow`,
/// and the pixels above `max_m` or of unknown σ removed from `flow`. Everything
/// after it (cloud, mesh, metrics) then sees only the points the bound keeps.
/// `left_map` may be passed in to share the left grid's undistortion with the
/// triangulation that follows.
pub fn bound_flow(
    rig: &Rig,
    flow: &FlowImage,
    scatter_of: &FlowImage,
    model: &super::UncertaintyModel,
    max_m: f32,
    left_map: Option<&UndistortMap>,
) -> Result<Bounded> {
    if (scatter_of.width, scatter_of.height) != (flow.width, flow.height) {
        return Err(Error::invalid(
            "flow uncertainty",
            format!(
                "the flow is {}x{}, the flow whose scatter gives its σ {}x{}",
                flow.width, flow.height, scatter_of.width, scatter_of.height
            ),
        ));
    }
    let scatter = super::local_scatter_px(scatter_of, &super::LocalScatterParams::default());
    let mut sigma_m = point_sigma_m(rig, flow, &model.sigma_image_px(&scatter), left_map)?;
    let mut out = flow.clone();
    let mut removed = 0;
    for (f, s) in out.data.iter_mut().zip(sigma_m.iter_mut()) {
        if !(f[0].is_finite() && f[1].is_finite()) {
            *s = f32::NAN;
            continue;
        }
        if s.is_nan() || *s > max_m {
            *f = [f32::NAN; 2];
            *s = f32::NAN;
            removed += 1;
        }
    }
    Ok(Bounded {
        flow: out,
        sigma_m,
        removed,
    })
}
