//! Restricting a refiner's output to the rough flow's pixels: what the CLI and the
//! nodes publish unless completion is asked for (`--complete-holes`,
//! `complete_holes: true`).
//!
//! A refiner that completes holes (LineMatchGAN, the plane fit) also estimates
//! pixels where the rough flow has none: around silhouettes, on grazing surfaces
//! and in holes. Those completed points are far less accurate than the refined
//! ones (the shipped model's error over all pixels is 11–17× its error where the
//! rough flow is valid, at full size; models/README.md), and they make the form
//! and flatness figures of VDI/VDE 2634-2 worse than the rough scan's. The
//! restriction keeps the refinement and drops the completion.
//!
//! ```
//! use scan::io::FlowImage;
//! use scan::refine::restrict_to_rough;
//! let rough = FlowImage { width: 2, height: 1, data: vec![[1.0, 0.0], [f32::NAN; 2]] };
//! let refined = FlowImage { width: 2, height: 1, data: vec![[1.1, 0.0], [2.0, 0.0]] };
//! let r = restrict_to_rough(&refined, &rough).unwrap();
//! assert_eq!(r.data[0], [1.1, 0.0]); // refined where the rough flow is valid
//! assert!(r.data[1][0].is_nan()); // the completed pixel is dropped
//! ```

use crate::io::FlowImage;
use crate::{Error, Result};

use super::{Refined, RefinerOutput};

/// A refined flow and its rough input must be the same image size.
fn same_size(flow: &FlowImage, rough: &FlowImage) -> Result<()> {
    if (flow.width, flow.height) != (rough.width, rough.height)
        || flow.data.len() != rough.data.len()
    {
        return Err(Error::invalid(
            "refined flow",
            format!(
                "is {}x{} px, its rough input {}x{} px",
                flow.width, flow.height, rough.width, rough.height
            ),
        ));
    }
    Ok(())
}

/// `flow` where `rough` is valid (both components finite), NaN elsewhere. A pixel
/// that `flow` has no estimate for stays NaN, so the result's valid pixels are the
/// intersection of both. Images of different sizes are an error.
pub fn restrict_to_rough(flow: &FlowImage, rough: &FlowImage) -> Result<FlowImage> {
    same_size(flow, rough)?;
    let data = flow
        .data
        .iter()
        .zip(&rough.data)
        .map(|(f, r)| {
            if r[0].is_finite() && r[1].is_finite() {
                *f
            } else {
                [f32::NAN; 2]
            }
        })
        .collect();
    Ok(FlowImage {
        width: flow.width,
        height: flow.height,
        data,
    })
}

/// A refinement bounded to the correction the rough measurement's own error can
/// explain: on each pixel where `rough` is valid, `flow` where it stays within
/// `max_px` (Euclidean, px) of `rough`, else `rough` (also where `flow` has no
/// estimate there). Elsewhere (a completion, or nothing) `flow` is kept as it is:
/// restrict first ([`restrict_to_rough`]) to publish no completion. So a refiner
/// off its training distribution (a CAD face at grazing view, a sharp concave
/// edge) cannot move a measured point by more than `max_px`.
///
/// ```
/// use scan::io::FlowImage;
/// use scan::refine::restrict::bounded_to_rough;
/// let rough = FlowImage { width: 3, height: 1, data: vec![[1.0, 0.0], [5.0, 0.0], [f32::NAN; 2]] };
/// let refined = FlowImage { width: 3, height: 1, data: vec![[1.02, 0.0], [5.3, 0.0], [2.0, 0.0]] };
/// let r = bounded_to_rough(&refined, &rough, 0.05).unwrap();
/// assert_eq!(r.data[0], [1.02, 0.0]); // a small correction is kept
/// assert_eq!(r.data[1], [5.0, 0.0]); // 0.3 px > 0.05 px: the rough value
/// assert_eq!(r.data[2], [2.0, 0.0]); // not a rough pixel: the flow as it is
/// ```
pub fn bounded_to_rough(flow: &FlowImage, rough: &FlowImage, max_px: f32) -> Result<FlowImage> {
    if !(max_px.is_finite() && max_px >= 0.0) {
        return Err(Error::invalid(
            "max correction",
            format!("must be a finite number of px ≥ 0, got {max_px}"),
        ));
    }
    same_size(flow, rough)?;
    let data = flow
        .data
        .iter()
        .zip(&rough.data)
        .map(|(f, r)| {
            if !(r[0].is_finite() && r[1].is_finite()) {
                return *f;
            }
            let d = ((f[0] - r[0]).powi(2) + (f[1] - r[1]).powi(2)).sqrt();
            // Farther, or NaN (no estimate): the rough measurement.
            if d <= max_px {
                *f
            } else {
                *r
            }
        })
        .collect();
    Ok(FlowImage {
        width: flow.width,
        height: flow.height,
        data,
    })
}

/// What of a refiner's output is published: the defaults of the nodes and the
/// CLI are `complete_holes: false` (the rough flow's pixels only) and no bound.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PublishRule {
    /// Keep the model's completion of pixels the rough flow lacks.
    pub complete_holes: bool,
    /// Bound each rough pixel's correction to this, px ([`bounded_to_rough`]).
    pub max_correction_px: Option<f32>,
}

impl RefinerOutput {
    /// The output as `rule` publishes it: restricted to `rough`'s valid pixels
    /// unless `complete_holes`, then bounded when `max_correction_px` is given.
    /// The one sequence the refiner node, `scan`, `metrology` and `bench
    /// detection` all run.
    pub fn published(self, rough: &FlowImage, rule: PublishRule) -> Result<RefinerOutput> {
        let o = if rule.complete_holes {
            self
        } else {
            self.restricted_to(rough)?
        };
        match rule.max_correction_px {
            Some(b) => Ok(RefinerOutput {
                flow: bounded_to_rough(&o.flow, rough, b)?,
                unmasked: o.unmasked,
            }),
            None => Ok(o),
        }
    }

    /// The output with its masked flow restricted to `rough`'s valid pixels
    /// ([`restrict_to_rough`]); the unmasked output is kept as it is.
    pub fn restricted_to(self, rough: &FlowImage) -> Result<RefinerOutput> {
        Ok(RefinerOutput {
            flow: restrict_to_rough(&self.flow, rough)?,
            unmasked: self.unmasked,
        })
    }
}

impl Refined {
    /// The model's result with its masked flow restricted to `rough`'s valid
    /// pixels ([`restrict_to_rough`]); the unmasked output and the validity logit
    /// are kept as they are.
    pub fn restricted_to(self, rough: &FlowImage) -> Result<Refined> {
        Ok(Refined {
            flow: restrict_to_rough(&self.flow, rough)?,
            unmasked: self.unmasked,
            valid_logit: self.valid_logit,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn image(data: Vec<[f32; 2]>) -> FlowImage {
        FlowImage {
            width: data.len(),
            height: 1,
            data,
        }
    }

    #[test]
    fn keeps_exactly_the_pixels_valid_in_both() {
        let n = f32::NAN;
        let rough = image(vec![[1.0, 0.0], [n, n], [1.0, n], [2.0, 0.5]]);
        let refined = image(vec![[1.5, 0.1], [3.0, 0.0], [4.0, 0.0], [n, n]]);
        let r = restrict_to_rough(&refined, &rough).unwrap();
        assert_eq!(r.data[0], [1.5, 0.1]);
        // completed (rough NaN), rough half-valid, refined invalid: all NaN
        for i in 1..4 {
            assert!(r.data[i][0].is_nan() && r.data[i][1].is_nan(), "pixel {i}");
        }
    }

    #[test]
    fn refiner_output_keeps_its_unmasked_output() {
        let rough = image(vec![[f32::NAN; 2], [1.0, 0.0]]);
        let unmasked = image(vec![[7.0, 0.0], [1.2, 0.0]]);
        let o = RefinerOutput {
            flow: unmasked.clone(),
            unmasked: Some(unmasked.clone()),
        }
        .restricted_to(&rough)
        .unwrap();
        assert!(o.flow.data[0][0].is_nan());
        assert_eq!(o.flow.data[1], [1.2, 0.0]);
        assert_eq!(o.unmasked.unwrap().data, unmasked.data);
    }

    #[test]
    fn a_bounded_refinement_keeps_small_corrections_and_the_rough_value_beyond() {
        let n = f32::NAN;
        let rough = image(vec![[1.0, 0.0], [1.0, 0.0], [1.0, 0.0], [n, n], [1.0, 0.0]]);
        // Corrections of 0.05 px (on the bound), 0.06 px diagonal, 1 px, a completion, no estimate.
        let refined = image(vec![
            [1.05, 0.0],
            [1.0424, 0.0424],
            [2.0, 0.0],
            [3.0, 0.0],
            [n, n],
        ]);
        let r = bounded_to_rough(&refined, &rough, 0.05).unwrap();
        assert_eq!(r.data[0], [1.05, 0.0]);
        assert_eq!(r.data[1], [1.0, 0.0]);
        assert_eq!(r.data[2], [1.0, 0.0]);
        assert_eq!(r.data[3], [3.0, 0.0]);
        assert_eq!(r.data[4], [1.0, 0.0]);
        // Restricted first: no completion.
        let rr =
            bounded_to_rough(&restrict_to_rough(&refined, &rough).unwrap(), &rough, 0.05).unwrap();
        assert!(rr.data[3][0].is_nan() && rr.data[3][1].is_nan());
        assert_eq!(rr.data[0], [1.05, 0.0]);
        assert!(bounded_to_rough(&refined, &rough, f32::NAN).is_err());
        assert!(bounded_to_rough(&refined, &rough, -1.0).is_err());
        assert!(bounded_to_rough(&image(vec![[0.0; 2]; 3]), &rough, 0.05).is_err());
        // Bound 0 on a restricted flow gives the rough flow back exactly.
        let z =
            bounded_to_rough(&restrict_to_rough(&refined, &rough).unwrap(), &rough, 0.0).unwrap();
        for (a, b) in z.data.iter().zip(&rough.data) {
            assert!(a[0].to_bits() == b[0].to_bits() && a[1].to_bits() == b[1].to_bits());
        }
    }

    #[test]
    fn different_sizes_are_an_error() {
        let e = restrict_to_rough(&image(vec![[0.0; 2]; 3]), &image(vec![[0.0; 2]; 2]));
        assert!(matches!(e, Err(Error::Invalid { .. })));
    }
}
