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

/// `flow` where `rough` is valid (both components finite), NaN elsewhere. A pixel
/// that `flow` has no estimate for stays NaN, so the result's valid pixels are the
/// intersection of both. Images of different sizes are an error.
pub fn restrict_to_rough(flow: &FlowImage, rough: &FlowImage) -> Result<FlowImage> {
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

impl RefinerOutput {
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
    fn different_sizes_are_an_error() {
        let e = restrict_to_rough(&image(vec![[0.0; 2]; 3]), &image(vec![[0.0; 2]; 2]));
        assert!(matches!(e, Err(Error::Invalid { .. })));
    }
}
