//! PNG images through the `image` crate, with errors naming the file.

use std::path::Path;

use image::{GrayImage, RgbImage};

use crate::{Error, Result};

fn img_err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        reason: e.to_string(),
    }
}

/// Saves any `image` buffer as PNG.
pub fn save_png<P, C>(path: &Path, img: &image::ImageBuffer<P, C>) -> Result<()>
where
    P: image::PixelWithColorType,
    [P::Subpixel]: image::EncodableLayout,
    C: std::ops::Deref<Target = [P::Subpixel]>,
{
    img.save(path).map_err(|e| Error::write_failed(path, e))
}

/// Writes a validity mask (255 valid, 0 invalid).
pub fn write_mask_png(
    path: &Path,
    width: usize,
    height: usize,
    valid: impl Fn(usize) -> bool,
) -> Result<()> {
    let data = (0..width * height)
        .map(|i| if valid(i) { 255 } else { 0 })
        .collect();
    let img = GrayImage::from_raw(width as u32, height as u32, data)
        .ok_or_else(|| Error::invalid("mask", "size overflow"))?;
    save_png(path, &img)
}

/// Reads an 8-bit grey PNG; colour is refused rather than converted silently.
pub fn read_gray_png(path: &Path) -> Result<GrayImage> {
    match image::open(path).map_err(|e| img_err(path, e))? {
        image::DynamicImage::ImageLuma8(g) => Ok(g),
        other => Err(img_err(
            path,
            format!("expected mono8, got {:?}", other.color()),
        )),
    }
}

/// Reads an 8-bit RGB PNG.
pub fn read_rgb_png(path: &Path) -> Result<RgbImage> {
    match image::open(path).map_err(|e| img_err(path, e))? {
        image::DynamicImage::ImageRgb8(g) => Ok(g),
        other => Err(img_err(
            path,
            format!("expected rgb8, got {:?}", other.color()),
        )),
    }
}
