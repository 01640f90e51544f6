//! Images: frames (mono8), textures (rgb8), flow (32FC2) as `sensor_msgs/Image`.

use image::{GrayImage, RgbImage};
use scan::io::FlowImage;

use crate::sensor_msgs::{encodings, Image};
use crate::std_msgs::Header;
use crate::RosMessage;

use super::{ConvertError, Result, FLOW_WHAT};

/// Checks an image's encoding, size, step and data length; returns
/// `(width, height, step, big_endian)`.
fn check_image(
    img: &Image,
    accepted: &[&str],
    bytes_per_pixel: usize,
) -> Result<(usize, usize, usize, bool)> {
    let what = Image::TYPE_NAME;
    if !accepted.contains(&img.encoding.as_str()) {
        return Err(ConvertError::new(
            what,
            "encoding",
            format!("expected {}, got `{}`", accepted.join(" or "), img.encoding),
        ));
    }
    if img.width == 0 {
        return Err(ConvertError::new(what, "width", "is zero"));
    }
    if img.height == 0 {
        return Err(ConvertError::new(what, "height", "is zero"));
    }
    let big_endian = match img.is_bigendian {
        0 => false,
        1 => true,
        v => {
            return Err(ConvertError::new(
                what,
                "is_bigendian",
                format!("is {v}, expected 0 or 1"),
            ))
        }
    };
    let (w, h, step) = (img.width as usize, img.height as usize, img.step as usize);
    let min_step = w
        .checked_mul(bytes_per_pixel)
        .ok_or_else(|| ConvertError::new(what, "width", "row size overflows"))?;
    if step < min_step {
        return Err(ConvertError::new(
            what,
            "step",
            format!(
                "{step} is less than width {w} × {bytes_per_pixel} byte(s) per {} pixel = {min_step}",
                img.encoding
            ),
        ));
    }
    let expected = step
        .checked_mul(h)
        .ok_or_else(|| ConvertError::new(what, "step", "step × height overflows"))?;
    if img.data.len() != expected {
        return Err(ConvertError::new(
            what,
            "data",
            format!(
                "length {} but step × height = {step} × {h} = {expected}",
                img.data.len()
            ),
        ));
    }
    Ok((w, h, step, big_endian))
}

/// Copies the pixel bytes of every row (dropping row padding beyond `row_bytes`).
pub(crate) fn packed_rows(data: &[u8], step: usize, row_bytes: usize) -> Vec<u8> {
    if step == row_bytes {
        return data.to_vec();
    }
    let mut out = Vec::with_capacity(row_bytes * (data.len() / step.max(1)));
    for row in data.chunks_exact(step) {
        out.extend_from_slice(&row[..row_bytes]);
    }
    out
}

/// A mono8 frame as an `Image` (no copy: the buffer moves into the message).
pub fn gray_to_image(img: GrayImage, header: Header) -> Image {
    let (width, height) = img.dimensions();
    Image {
        header,
        height,
        width,
        encoding: encodings::MONO8.to_string(),
        is_bigendian: 0,
        step: width,
        data: img.into_raw(),
    }
}

/// A `mono8` (or `8UC1`) image as a `GrayImage`; row padding is dropped.
pub fn image_to_gray(img: &Image) -> Result<GrayImage> {
    let (w, h, step, _) = check_image(img, &[encodings::MONO8, encodings::TYPE_8UC1], 1)?;
    let data = packed_rows(&img.data, step, w);
    GrayImage::from_raw(w as u32, h as u32, data)
        .ok_or_else(|| ConvertError::new(Image::TYPE_NAME, "data", "buffer does not fit the size"))
}

/// An rgb8 texture as an `Image` (no copy).
pub fn rgb_to_image(img: RgbImage, header: Header) -> Image {
    let (width, height) = img.dimensions();
    Image {
        header,
        height,
        width,
        encoding: encodings::RGB8.to_string(),
        is_bigendian: 0,
        step: width.saturating_mul(3),
        data: img.into_raw(),
    }
}

/// An `rgb8` (or `bgr8`, reordered) image as an `RgbImage`.
pub fn image_to_rgb(img: &Image) -> Result<RgbImage> {
    let (w, h, step, _) = check_image(img, &[encodings::RGB8, encodings::BGR8], 3)?;
    let mut data = packed_rows(&img.data, step, w * 3);
    if img.encoding == encodings::BGR8 {
        for px in data.chunks_exact_mut(3) {
            px.swap(0, 2);
        }
    }
    RgbImage::from_raw(w as u32, h as u32, data)
        .ok_or_else(|| ConvertError::new(Image::TYPE_NAME, "data", "buffer does not fit the size"))
}

/// Flow (u, v in px, NaN = invalid) as a `32FC2` image, little endian.
pub fn flow_to_image(flow: &FlowImage, header: Header) -> Result<Image> {
    check_flow(flow)?;
    let width = u32::try_from(flow.width)
        .map_err(|_| ConvertError::new(FLOW_WHAT, "width", "does not fit in uint32"))?;
    let height = u32::try_from(flow.height)
        .map_err(|_| ConvertError::new(FLOW_WHAT, "height", "does not fit in uint32"))?;
    let step = width
        .checked_mul(8)
        .ok_or_else(|| ConvertError::new(FLOW_WHAT, "width", "row size overflows uint32"))?;
    let mut data = Vec::with_capacity(flow.data.len() * 8);
    for [u, v] in &flow.data {
        data.extend_from_slice(&u.to_le_bytes());
        data.extend_from_slice(&v.to_le_bytes());
    }
    Ok(Image {
        header,
        height,
        width,
        encoding: encodings::TYPE_32FC2.to_string(),
        is_bigendian: 0,
        step,
        data,
    })
}

fn check_flow(flow: &FlowImage) -> Result<()> {
    if flow.width == 0 || flow.height == 0 {
        return Err(ConvertError::new(
            FLOW_WHAT,
            if flow.width == 0 { "width" } else { "height" },
            "is zero",
        ));
    }
    let n = flow.width.checked_mul(flow.height);
    if n != Some(flow.data.len()) {
        return Err(ConvertError::new(
            FLOW_WHAT,
            "data",
            format!(
                "length {} but width × height = {} × {}",
                flow.data.len(),
                flow.width,
                flow.height
            ),
        ));
    }
    Ok(())
}

pub(crate) fn read_f32(bytes: &[u8], big_endian: bool) -> f32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[..4]);
    if big_endian {
        f32::from_be_bytes(b)
    } else {
        f32::from_le_bytes(b)
    }
}

pub(crate) fn read_u32(bytes: &[u8], big_endian: bool) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[..4]);
    if big_endian {
        u32::from_be_bytes(b)
    } else {
        u32::from_le_bytes(b)
    }
}

/// A `32FC2` image (either byte order) as flow. NaN marks invalid pixels; an
/// infinite component is an error.
pub fn image_to_flow(img: &Image) -> Result<FlowImage> {
    let (w, h, step, big_endian) = check_image(img, &[encodings::TYPE_32FC2], 8)?;
    let mut data = Vec::with_capacity(w * h);
    for (y, row) in img.data.chunks_exact(step).enumerate() {
        for (x, px) in row[..w * 8].chunks_exact(8).enumerate() {
            let u = read_f32(&px[0..4], big_endian);
            let v = read_f32(&px[4..8], big_endian);
            if u.is_infinite() || v.is_infinite() {
                return Err(ConvertError::new(
                    Image::TYPE_NAME,
                    format!("data[pixel ({x}, {y})]"),
                    format!("flow ({u}, {v}) is infinite; invalid pixels must be NaN"),
                ));
            }
            data.push([u, v]);
        }
    }
    Ok(FlowImage {
        width: w,
        height: h,
        data,
    })
}
