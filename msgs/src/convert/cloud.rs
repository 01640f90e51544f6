//! Organised `sensor_msgs/PointCloud2` (x y z rgb float32, optionally a fifth
//! float32 `uncertainty`: the point's standard uncertainty in metres, k = 1) to
//! and from the core point cloud.

use image::RgbImage;
use scan::recon::PointCloud;

use crate::sensor_msgs::{PointCloud2, PointField};
use crate::std_msgs::Header;
use crate::RosMessage;

use super::*;
use super::{ConvertError, Result, CLOUD_WHAT};

/// Bytes per point of the clouds written here: x, y, z, rgb as float32.
pub const POINT_STEP: u32 = 16;
/// Bytes per point with the `uncertainty` field after rgb.
pub const POINT_STEP_WITH_UNCERTAINTY: u32 = 20;
/// Name of the per-point uncertainty field: standard uncertainty (k = 1), metres,
/// NaN where unknown.
pub const UNCERTAINTY_FIELD: &str = "uncertainty";

/// Packs a colour the ROS/PCL way: `0x00RRGGBB` reinterpreted as a float32.
pub fn pack_rgb(r: u8, g: u8, b: u8) -> f32 {
    f32::from_bits((u32::from(r) << 16) | (u32::from(g) << 8) | u32::from(b))
}

/// Unpacks a colour packed by [`pack_rgb`] (the alpha byte is ignored).
pub fn unpack_rgb(rgb: f32) -> [u8; 3] {
    let bits = rgb.to_bits();
    [(bits >> 16) as u8, (bits >> 8) as u8, bits as u8]
}

/// The four fields of the clouds written here.
pub fn xyz_rgb_fields() -> Vec<PointField> {
    vec![
        PointField::new("x", 0, PointField::FLOAT32, 1),
        PointField::new("y", 4, PointField::FLOAT32, 1),
        PointField::new("z", 8, PointField::FLOAT32, 1),
        PointField::new("rgb", 12, PointField::FLOAT32, 1),
    ]
}

/// An organised cloud (left-camera frame, metres, NaN = no point) as a
/// `PointCloud2` with fields x y z rgb (float32), `height × width` = the pixel
/// grid, `is_dense` false. `colours`, when given, must have the cloud's size
/// (the left texture); without it every point is white.
pub fn point_cloud_to_msg(
    cloud: &PointCloud,
    colours: Option<&RgbImage>,
    header: Header,
) -> Result<PointCloud2> {
    point_cloud_to_msg_with_uncertainty(cloud, colours, None, header)
}

/// [`point_cloud_to_msg`] with, when `uncertainty_m` is given (one value per
/// pixel of the cloud), a fifth float32 field [`UNCERTAINTY_FIELD`] after rgb.
pub fn point_cloud_to_msg_with_uncertainty(
    cloud: &PointCloud,
    colours: Option<&RgbImage>,
    uncertainty_m: Option<&[f32]>,
    header: Header,
) -> Result<PointCloud2> {
    let (w, h) = (cloud.width, cloud.height);
    if w == 0 || h == 0 {
        return Err(ConvertError::new(
            CLOUD_WHAT,
            if w == 0 { "width" } else { "height" },
            "is zero",
        ));
    }
    if w.checked_mul(h) != Some(cloud.points_m.len()) {
        return Err(ConvertError::new(
            CLOUD_WHAT,
            "points_m",
            format!(
                "length {} but width × height = {w} × {h}",
                cloud.points_m.len()
            ),
        ));
    }
    if let Some(c) = colours {
        if (c.width() as usize, c.height() as usize) != (w, h) {
            return Err(ConvertError::new(
                CLOUD_WHAT,
                "colours",
                format!("image is {}×{}, the cloud {w}×{h}", c.width(), c.height()),
            ));
        }
    }
    if let Some(u) = uncertainty_m {
        if u.len() != cloud.points_m.len() {
            return Err(ConvertError::new(
                CLOUD_WHAT,
                "uncertainty",
                format!("{} values for a cloud of {w} × {h}", u.len()),
            ));
        }
    }
    let point_step = if uncertainty_m.is_some() {
        POINT_STEP_WITH_UNCERTAINTY
    } else {
        POINT_STEP
    };
    let width = u32::try_from(w)
        .map_err(|_| ConvertError::new(CLOUD_WHAT, "width", "does not fit in uint32"))?;
    let height = u32::try_from(h)
        .map_err(|_| ConvertError::new(CLOUD_WHAT, "height", "does not fit in uint32"))?;
    let row_step = width
        .checked_mul(point_step)
        .ok_or_else(|| ConvertError::new(CLOUD_WHAT, "width", "row size overflows uint32"))?;
    let white = pack_rgb(255, 255, 255);
    let colour_raw = colours.map(|c| c.as_raw().as_slice());
    let mut data = Vec::with_capacity(cloud.points_m.len() * point_step as usize);
    for (i, p) in cloud.points_m.iter().enumerate() {
        let rgb = match colour_raw {
            Some(raw) => pack_rgb(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]),
            None => white,
        };
        for v in [p[0], p[1], p[2], rgb] {
            data.extend_from_slice(&v.to_le_bytes());
        }
        if let Some(u) = uncertainty_m {
            data.extend_from_slice(&u[i].to_le_bytes());
        }
    }
    let mut fields = xyz_rgb_fields();
    if uncertainty_m.is_some() {
        fields.push(PointField::new(
            UNCERTAINTY_FIELD,
            16,
            PointField::FLOAT32,
            1,
        ));
    }
    Ok(PointCloud2 {
        header,
        height,
        width,
        fields,
        is_bigendian: false,
        point_step,
        row_step,
        data,
        is_dense: false,
    })
}

/// Finds a float32 (or, for colours, uint32) field of count 1 that fits in a point.
fn find_field<'a>(
    msg: &'a PointCloud2,
    names: &[&str],
    allow_uint32: bool,
) -> Result<Option<(usize, &'a PointField)>> {
    let what = PointCloud2::TYPE_NAME;
    let Some((i, f)) = msg
        .fields
        .iter()
        .enumerate()
        .find(|(_, f)| names.contains(&f.name.as_str()))
    else {
        return Ok(None);
    };
    let ok_type =
        f.datatype == PointField::FLOAT32 || (allow_uint32 && f.datatype == PointField::UINT32);
    if !ok_type {
        return Err(ConvertError::new(
            what,
            format!("fields[{i}].datatype"),
            format!(
                "field `{}` has datatype {}, expected FLOAT32 ({}){}",
                f.name,
                f.datatype,
                PointField::FLOAT32,
                if allow_uint32 { " or UINT32 (6)" } else { "" }
            ),
        ));
    }
    if f.count != 1 {
        return Err(ConvertError::new(
            what,
            format!("fields[{i}].count"),
            format!("field `{}` has count {}, expected 1", f.name, f.count),
        ));
    }
    let end = u64::from(f.offset) + 4;
    if end > u64::from(msg.point_step) {
        return Err(ConvertError::new(
            what,
            format!("fields[{i}].offset"),
            format!(
                "field `{}` at offset {} does not fit in point_step {}",
                f.name, f.offset, msg.point_step
            ),
        ));
    }
    Ok(Some((f.offset as usize, f)))
}

/// An organised (or `height` 1) `PointCloud2` with float32 x, y, z and optionally
/// rgb/rgba as a core cloud plus its colours. Any field order, offsets, padding and
/// byte order are read. NaN in any of x, y, z makes the point invalid (all NaN);
/// infinite coordinates are an error.
pub fn point_cloud_from_msg(msg: &PointCloud2) -> Result<(PointCloud, Option<RgbImage>)> {
    let what = PointCloud2::TYPE_NAME;
    if msg.width == 0 {
        return Err(ConvertError::new(what, "width", "is zero"));
    }
    if msg.height == 0 {
        return Err(ConvertError::new(what, "height", "is zero"));
    }
    let mut offsets = [0usize; 3];
    for (k, name) in ["x", "y", "z"].into_iter().enumerate() {
        offsets[k] = find_field(msg, &[name], false)?
            .ok_or_else(|| ConvertError::new(what, "fields", format!("has no field `{name}`")))?
            .0;
    }
    let rgb_offset = find_field(msg, &["rgb", "rgba"], true)?.map(|(o, _)| o);
    let (w, h) = (msg.width as usize, msg.height as usize);
    let point_step = msg.point_step as usize;
    let row_step = msg.row_step as usize;
    let min_row = w
        .checked_mul(point_step)
        .ok_or_else(|| ConvertError::new(what, "point_step", "width × point_step overflows"))?;
    if row_step < min_row {
        return Err(ConvertError::new(
            what,
            "row_step",
            format!("{row_step} is less than width × point_step = {w} × {point_step} = {min_row}"),
        ));
    }
    let expected = row_step
        .checked_mul(h)
        .ok_or_else(|| ConvertError::new(what, "row_step", "row_step × height overflows"))?;
    if msg.data.len() != expected {
        return Err(ConvertError::new(
            what,
            "data",
            format!(
                "length {} but row_step × height = {row_step} × {h} = {expected}",
                msg.data.len()
            ),
        ));
    }
    let be = msg.is_bigendian;
    let mut points_m = Vec::with_capacity(w * h);
    let mut colours = rgb_offset.map(|_| Vec::with_capacity(w * h * 3));
    for (y, row) in msg.data.chunks_exact(row_step).enumerate() {
        for (x, p) in row[..min_row].chunks_exact(point_step).enumerate() {
            let xyz = offsets.map(|o| read_f32(&p[o..o + 4], be));
            if let Some(k) = xyz.iter().position(|c| c.is_infinite()) {
                return Err(ConvertError::new(
                    what,
                    format!("data[point ({x}, {y})].{}", ["x", "y", "z"][k]),
                    format!("is {}; invalid points must be NaN", xyz[k]),
                ));
            }
            points_m.push(if xyz.iter().any(|c| c.is_nan()) {
                [f32::NAN; 3]
            } else {
                xyz
            });
            if let (Some(o), Some(c)) = (rgb_offset, colours.as_mut()) {
                let bits = read_u32(&p[o..o + 4], be);
                c.extend_from_slice(&[(bits >> 16) as u8, (bits >> 8) as u8, bits as u8]);
            }
        }
    }
    let colours = match colours {
        Some(c) => Some(RgbImage::from_raw(msg.width, msg.height, c).ok_or_else(|| {
            ConvertError::new(what, "data", "colour buffer does not fit the size")
        })?),
        None => None,
    };
    Ok((
        PointCloud {
            width: w,
            height: h,
            points_m,
        },
        colours,
    ))
}

/// The [`UNCERTAINTY_FIELD`] of a cloud, one value per point in row order
/// (metres, NaN where unknown); `None` when the cloud has no such field. The
/// layout checks are [`point_cloud_from_msg`]'s: call it first.
pub fn uncertainty_from_msg(msg: &PointCloud2) -> Result<Option<Vec<f32>>> {
    let Some((o, _)) = find_field(msg, &[UNCERTAINTY_FIELD], false)? else {
        return Ok(None);
    };
    let (w, point_step, row_step) = (
        msg.width as usize,
        msg.point_step as usize,
        msg.row_step as usize,
    );
    let min_row = w.saturating_mul(point_step);
    if row_step < min_row || msg.data.len() != row_step.saturating_mul(msg.height as usize) {
        return Err(ConvertError::new(
            PointCloud2::TYPE_NAME,
            "data",
            "does not fit width, height, point_step and row_step",
        ));
    }
    let be = msg.is_bigendian;
    Ok(Some(
        msg.data
            .chunks_exact(row_step)
            .flat_map(|row| {
                row[..min_row]
                    .chunks_exact(point_step)
                    .map(move |p| read_f32(&p[o..o + 4], be))
            })
            .collect(),
    ))
}
