//! Flow and depth as OpenEXR (32-bit float channels, NaN = invalid).
//!
//! Flow files have channels `u` (x displacement, px) and `v` (y displacement, px);
//! depth files one channel `Z` (metres).

use std::path::Path;

use exr::prelude::*;

use crate::{Error, Result};

/// A two-channel float image (row-major).
#[derive(Clone, Debug, PartialEq)]
pub struct FlowImage {
    pub width: usize,
    pub height: usize,
    pub data: Vec<[f32; 2]>,
}

impl FlowImage {
    pub fn new_invalid(width: usize, height: usize) -> FlowImage {
        FlowImage {
            width,
            height,
            data: vec![[f32::NAN; 2]; width * height],
        }
    }

    #[inline]
    pub fn get(&self, x: usize, y: usize) -> [f32; 2] {
        self.data[y * self.width + x]
    }
}

fn exr_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        reason: format!("OpenEXR: {e}"),
    }
}

/// Writes flow to `path`.
pub fn write_flow_exr(path: &Path, flow: &FlowImage) -> Result<()> {
    if flow.data.len() != flow.width * flow.height {
        return Err(Error::invalid(
            "flow image",
            "data length disagrees with its size",
        ));
    }
    let w = flow.width;
    let pixels = SpecificChannels::build()
        .with_channel("u")
        .with_channel("v")
        .with_pixel_fn(|p: Vec2<usize>| {
            let f = flow.data[p.y() * w + p.x()];
            (f[0], f[1])
        });
    Image::from_channels((flow.width, flow.height), pixels)
        .write()
        .to_file(path)
        .map_err(|e| Error::write_failed(path, e))
}

/// Reads flow written by [`write_flow_exr`] (channels `u`, `v`).
pub fn read_flow_exr(path: &Path) -> Result<FlowImage> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("u")
        .required("v")
        .collect_pixels(
            |res, _| FlowImage::new_invalid(res.width(), res.height()),
            |img: &mut FlowImage, p, (u, v): (f32, f32)| {
                let w = img.width;
                img.data[p.y() * w + p.x()] = [u, v];
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_err(path, e))?;
    Ok(image.layer_data.channel_data.pixels)
}

/// Writes depth (metres) to `path` as channel `Z`.
pub fn write_depth_exr(path: &Path, width: usize, height: usize, depth_m: &[f32]) -> Result<()> {
    write_scalar_exr(path, "Z", width, height, depth_m)
}

/// Writes one float channel named `channel`.
pub fn write_scalar_exr(
    path: &Path,
    channel: &str,
    width: usize,
    height: usize,
    data: &[f32],
) -> Result<()> {
    if data.len() != width * height {
        return Err(Error::invalid(
            "float image",
            "data length disagrees with its size",
        ));
    }
    let pixels = SpecificChannels::build()
        .with_channel(channel)
        .with_pixel_fn(|p: Vec2<usize>| (data[p.y() * width + p.x()],));
    Image::from_channels((width, height), pixels)
        .write()
        .to_file(path)
        .map_err(|e| Error::write_failed(path, e))
}

/// Reads depth written by [`write_depth_exr`]: `(width, height, data)`.
pub fn read_depth_exr(path: &Path) -> Result<(usize, usize, Vec<f32>)> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .specific_channels()
        .required("Z")
        .collect_pixels(
            |res, _| {
                (
                    res.width(),
                    res.height(),
                    vec![f32::NAN; res.width() * res.height()],
                )
            },
            |img: &mut (usize, usize, Vec<f32>), p, (z,): (f32,)| {
                let w = img.0;
                img.2[p.y() * w + p.x()] = z;
            },
        )
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .map_err(|e| exr_err(path, e))?;
    Ok(image.layer_data.channel_data.pixels)
}
