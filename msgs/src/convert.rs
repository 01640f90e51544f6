//! Conversions between messages and the core types of `scan` — the one place
//! where the wire meets the algorithms.
//!
//! | core type | message | notes |
//! |---|---|---|
//! | `image::GrayImage` | `sensor_msgs/Image` `mono8` | frames Q_l, Q_r; `8UC1` is read too |
//! | `image::RgbImage` | `sensor_msgs/Image` `rgb8` | textures S_l, S_r; `bgr8` is read too |
//! | [`FlowImage`] | `sensor_msgs/Image` `32FC2` | flow u, v in px, NaN = invalid |
//! | [`PointCloud`] (+ colours) | organised `sensor_msgs/PointCloud2` | fields x y z rgb (float32), NaN = no point |
//! | [`scan::scene::Mesh`] | `shape_msgs/Mesh`, `visualization_msgs/Marker` | TRIANGLE_LIST for RViz |
//! | [`Camera`] | `sensor_msgs/CameraInfo` | `plumb_bob`, K, D, R = I, P = [K 0] (raw images) |
//! | [`Rig`] | `tf2_msgs/TFMessage` | rig → left, right, projector (for `/tf_static`) |
//! | `nalgebra::Isometry3` | `geometry_msgs/Transform`, `Pose` | |
//!
//! Conversions *from* messages validate everything they read and return a
//! [`ConvertError`] naming the message type, the field and the cause; they never
//! panic. Conversions *to* messages take the header (stamp and frame) from the caller.

use image::{GrayImage, RgbImage};
use nalgebra::{Isometry3, Point3, Quaternion as NaQuaternion, Translation3, UnitQuaternion};
use scan::io::FlowImage;
use scan::recon::PointCloud;
use scan::rig::{Camera, Distortion, Optics, Rig};
use scan::scene::Mesh as CoreMesh;

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{Point, Pose, Quaternion, Transform, TransformStamped, Vector3};
use crate::sensor_msgs::{
    distortion_models, encodings, CameraInfo, Image, PointCloud2, PointField, RegionOfInterest,
};
use crate::shape_msgs::{Mesh, MeshTriangle};
use crate::std_msgs::{ColorRGBA, Header};
use crate::tf2_msgs::TFMessage;
use crate::visualization_msgs::Marker;
use crate::RosMessage;

/// A message (or core value) that cannot be converted: which type, which field, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    #[error("{what}: field `{field}`: {reason}")]
    Field {
        /// Message type (`sensor_msgs/msg/Image`) or core type (`scan::io::FlowImage`).
        what: &'static str,
        /// Field, with an index where it helps: `data`, `k[1]`, `vertices[7].x`.
        field: String,
        reason: String,
    },
}

impl ConvertError {
    pub(crate) fn new(what: &'static str, field: impl Into<String>, reason: impl Into<String>) -> Self {
        ConvertError::Field {
            what,
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// The field the error is about.
    pub fn field(&self) -> &str {
        match self {
            ConvertError::Field { field, .. } => field,
        }
    }
}

type Result<T> = std::result::Result<T, ConvertError>;

const FLOW_WHAT: &str = "scan::io::FlowImage";
const CLOUD_WHAT: &str = "scan::recon::PointCloud";

// ---------------------------------------------------------------------------
// Images
// ---------------------------------------------------------------------------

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
fn packed_rows(data: &[u8], step: usize, row_bytes: usize) -> Vec<u8> {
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

fn read_f32(bytes: &[u8], big_endian: bool) -> f32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&bytes[..4]);
    if big_endian {
        f32::from_be_bytes(b)
    } else {
        f32::from_le_bytes(b)
    }
}

fn read_u32(bytes: &[u8], big_endian: bool) -> u32 {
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

// ---------------------------------------------------------------------------
// Point clouds
// ---------------------------------------------------------------------------

/// Bytes per point of the clouds written here: x, y, z, rgb as float32.
pub const POINT_STEP: u32 = 16;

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
    let width = u32::try_from(w)
        .map_err(|_| ConvertError::new(CLOUD_WHAT, "width", "does not fit in uint32"))?;
    let height = u32::try_from(h)
        .map_err(|_| ConvertError::new(CLOUD_WHAT, "height", "does not fit in uint32"))?;
    let row_step = width
        .checked_mul(POINT_STEP)
        .ok_or_else(|| ConvertError::new(CLOUD_WHAT, "width", "row size overflows uint32"))?;
    let white = pack_rgb(255, 255, 255);
    let colour_raw = colours.map(|c| c.as_raw().as_slice());
    let mut data = Vec::with_capacity(cloud.points_m.len() * POINT_STEP as usize);
    for (i, p) in cloud.points_m.iter().enumerate() {
        let rgb = match colour_raw {
            Some(raw) => pack_rgb(raw[3 * i], raw[3 * i + 1], raw[3 * i + 2]),
            None => white,
        };
        for v in [p[0], p[1], p[2], rgb] {
            data.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(PointCloud2 {
        header,
        height,
        width,
        fields: xyz_rgb_fields(),
        is_bigendian: false,
        point_step: POINT_STEP,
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

// ---------------------------------------------------------------------------
// Meshes
// ---------------------------------------------------------------------------

/// A core mesh as `shape_msgs/Mesh` (texture coordinates are not carried).
pub fn mesh_to_msg(mesh: &CoreMesh) -> Mesh {
    Mesh {
        triangles: mesh
            .triangles
            .iter()
            .map(|t| MeshTriangle { vertex_indices: *t })
            .collect(),
        vertices: mesh.vertices_m.iter().map(point_to_msg).collect(),
    }
}

/// A `shape_msgs/Mesh` as a core mesh: vertices must be finite and every index
/// must name a vertex. An empty mesh is allowed (a scan that saw nothing).
pub fn mesh_from_msg(msg: &Mesh) -> Result<CoreMesh> {
    let what = Mesh::TYPE_NAME;
    let mut vertices_m = Vec::with_capacity(msg.vertices.len());
    for (i, v) in msg.vertices.iter().enumerate() {
        for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
            if !val.is_finite() {
                return Err(ConvertError::new(
                    what,
                    format!("vertices[{i}].{c}"),
                    format!("is {val}, must be finite"),
                ));
            }
        }
        vertices_m.push(Point3::new(v.x, v.y, v.z));
    }
    let n = msg.vertices.len();
    let mut triangles = Vec::with_capacity(msg.triangles.len());
    for (i, t) in msg.triangles.iter().enumerate() {
        if let Some(k) = t.vertex_indices.iter().position(|&ix| ix as usize >= n) {
            return Err(ConvertError::new(
                what,
                format!("triangles[{i}].vertex_indices[{k}]"),
                format!("is {}, but there are {n} vertices", t.vertex_indices[k]),
            ));
        }
        triangles.push(t.vertex_indices);
    }
    Ok(CoreMesh {
        vertices_m,
        triangles,
        uvs: None,
    })
}

/// A core mesh as an RViz `TRIANGLE_LIST` marker (three points per triangle,
/// identity pose, unit scale). Triangles with an index out of range are skipped.
pub fn mesh_to_marker(
    mesh: &CoreMesh,
    header: Header,
    ns: impl Into<String>,
    id: i32,
    color: ColorRGBA,
) -> Marker {
    let mut points = Vec::with_capacity(mesh.triangles.len() * 3);
    for t in &mesh.triangles {
        let vs = t.map(|i| mesh.vertices_m.get(i as usize));
        if let [Some(a), Some(b), Some(c)] = vs {
            points.extend([point_to_msg(a), point_to_msg(b), point_to_msg(c)]);
        }
    }
    Marker {
        header,
        ns: ns.into(),
        id,
        type_: Marker::TRIANGLE_LIST,
        action: Marker::ADD,
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color,
        points,
        ..Marker::default()
    }
}

// ---------------------------------------------------------------------------
// Geometry
// ---------------------------------------------------------------------------

pub fn point_to_msg(p: &Point3<f64>) -> Point {
    Point {
        x: p.x,
        y: p.y,
        z: p.z,
    }
}

pub fn point_from_msg(p: &Point) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

fn quaternion_to_msg(q: &UnitQuaternion<f64>) -> Quaternion {
    Quaternion {
        x: q.i,
        y: q.j,
        z: q.k,
        w: q.w,
    }
}

/// A unit quaternion from a message: finite, and of norm 1 within 1e-3
/// (normalised; kept bit for bit when already unit to rounding).
fn quaternion_from_msg(
    q: &Quaternion,
    what: &'static str,
    field: &str,
) -> Result<UnitQuaternion<f64>> {
    for (c, v) in [("x", q.x), ("y", q.y), ("z", q.z), ("w", q.w)] {
        if !v.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("{field}.{c}"),
                format!("is {v}, must be finite"),
            ));
        }
    }
    let nq = NaQuaternion::new(q.w, q.x, q.y, q.z);
    let norm2 = nq.norm_squared();
    if (norm2.sqrt() - 1.0).abs() > 1e-3 {
        return Err(ConvertError::new(
            what,
            field.to_string(),
            format!("has norm {}, expected a unit quaternion", norm2.sqrt()),
        ));
    }
    if (norm2 - 1.0).abs() <= 4.0 * f64::EPSILON {
        Ok(UnitQuaternion::new_unchecked(nq))
    } else {
        Ok(UnitQuaternion::new_normalize(nq))
    }
}

/// An isometry (child → parent) as a `Transform`.
pub fn transform_from_isometry(iso: &Isometry3<f64>) -> Transform {
    let t = iso.translation.vector;
    Transform {
        translation: Vector3 {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        rotation: quaternion_to_msg(&iso.rotation),
    }
}

/// A `Transform` as an isometry; the rotation must be a finite unit quaternion.
pub fn isometry_from_transform(t: &Transform) -> Result<Isometry3<f64>> {
    let what = Transform::TYPE_NAME;
    let v = &t.translation;
    for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
        if !val.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("translation.{c}"),
                format!("is {val}, must be finite"),
            ));
        }
    }
    let r = quaternion_from_msg(&t.rotation, what, "rotation")?;
    Ok(Isometry3::from_parts(Translation3::new(v.x, v.y, v.z), r))
}

/// An isometry as a `Pose`.
pub fn pose_from_isometry(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    Pose {
        position: Point {
            x: t.x,
            y: t.y,
            z: t.z,
        },
        orientation: quaternion_to_msg(&iso.rotation),
    }
}

/// A `Pose` as an isometry; the orientation must be a finite unit quaternion.
pub fn isometry_from_pose(p: &Pose) -> Result<Isometry3<f64>> {
    let what = Pose::TYPE_NAME;
    let v = &p.position;
    for (c, val) in [("x", v.x), ("y", v.y), ("z", v.z)] {
        if !val.is_finite() {
            return Err(ConvertError::new(
                what,
                format!("position.{c}"),
                format!("is {val}, must be finite"),
            ));
        }
    }
    let r = quaternion_from_msg(&p.orientation, what, "orientation")?;
    Ok(Isometry3::from_parts(Translation3::new(v.x, v.y, v.z), r))
}

// ---------------------------------------------------------------------------
// Cameras and the rig
// ---------------------------------------------------------------------------

/// A camera's calibration as `CameraInfo` for its raw (distorted, unrectified)
/// images: `plumb_bob` with D = `[k1, k2, p1, p2, k3]`, K, R = identity,
/// P = `[K | 0]`, no binning, full-image ROI.
pub fn camera_info_from_camera(cam: &Camera, header: Header) -> CameraInfo {
    let (fx, fy, cx, cy) = (cam.fx_px, cam.fy_px, cam.cx_px, cam.cy_px);
    CameraInfo {
        header,
        height: cam.height_px,
        width: cam.width_px,
        distortion_model: distortion_models::PLUMB_BOB.to_string(),
        d: cam.distortion.to_opencv().to_vec(),
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest::default(),
    }
}

/// A camera from its `CameraInfo` plus its pose in the rig (which CameraInfo does
/// not carry; see [`lookup_transform`]). Accepted: `plumb_bob` with 5
/// coefficients, K = `[fx 0 cx; 0 fy cy; 0 0 1]` with fx, fy > 0, no binning, no
/// ROI (or one covering the whole image). R and P describe rectification, which
/// the core does not use; they must only be finite.
pub fn camera_from_camera_info(
    info: &CameraInfo,
    name: impl Into<String>,
    rig_from_camera: Isometry3<f64>,
) -> Result<Camera> {
    let what = CameraInfo::TYPE_NAME;
    if info.width == 0 {
        return Err(ConvertError::new(what, "width", "is zero"));
    }
    if info.height == 0 {
        return Err(ConvertError::new(what, "height", "is zero"));
    }
    if info.distortion_model != distortion_models::PLUMB_BOB {
        return Err(ConvertError::new(
            what,
            "distortion_model",
            format!(
                "`{}` is not supported (expected plumb_bob)",
                info.distortion_model
            ),
        ));
    }
    if info.d.len() != 5 {
        return Err(ConvertError::new(
            what,
            "d",
            format!(
                "has {} coefficients, plumb_bob needs 5 (k1 k2 p1 p2 k3)",
                info.d.len()
            ),
        ));
    }
    let finite = |field: &str, vals: &[f64]| -> Result<()> {
        match vals.iter().position(|v| !v.is_finite()) {
            Some(i) => Err(ConvertError::new(
                what,
                format!("{field}[{i}]"),
                format!("is {}, must be finite", vals[i]),
            )),
            None => Ok(()),
        }
    };
    finite("d", &info.d)?;
    finite("k", &info.k)?;
    finite("r", &info.r)?;
    finite("p", &info.p)?;
    let k = &info.k;
    if k[0] == 0.0 {
        return Err(ConvertError::new(
            what,
            "k[0]",
            "is 0: the camera is uncalibrated",
        ));
    }
    if k[0] < 0.0 || k[4] <= 0.0 {
        let (i, v) = if k[0] < 0.0 { (0, k[0]) } else { (4, k[4]) };
        return Err(ConvertError::new(
            what,
            format!("k[{i}]"),
            format!("focal length {v} must be positive"),
        ));
    }
    for (i, expected) in [(1, 0.0), (3, 0.0), (6, 0.0), (7, 0.0), (8, 1.0)] {
        if k[i] != expected {
            return Err(ConvertError::new(
                what,
                format!("k[{i}]"),
                format!(
                    "is {}, expected {expected} (K = [fx 0 cx; 0 fy cy; 0 0 1]{})",
                    k[i],
                    if i == 1 {
                        "; skew is not supported"
                    } else {
                        ""
                    }
                ),
            ));
        }
    }
    for (field, b) in [("binning_x", info.binning_x), ("binning_y", info.binning_y)] {
        if b > 1 {
            return Err(ConvertError::new(
                what,
                field,
                format!("is {b}; binned images are not supported"),
            ));
        }
    }
    let roi = &info.roi;
    let full = *roi == RegionOfInterest::default()
        || (roi.x_offset == 0
            && roi.y_offset == 0
            && roi.width == info.width
            && roi.height == info.height);
    if !full {
        return Err(ConvertError::new(
            what,
            "roi",
            "a region of interest smaller than the image is not supported",
        ));
    }
    let d = &info.d;
    Ok(Camera {
        name: name.into(),
        width_px: info.width,
        height_px: info.height,
        fx_px: k[0],
        fy_px: k[4],
        cx_px: k[2],
        cy_px: k[5],
        distortion: Distortion::from_opencv([d[0], d[1], d[2], d[3], d[4]]),
        rig_from_camera,
    })
}

/// TF frame names of the rig. Point clouds and meshes are in the `left` frame.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RigFrames {
    /// The rig frame: origin at the baseline midpoint, x towards the right camera,
    /// y down, z towards the object.
    pub rig: String,
    /// Optical frames (x right, y down, z forward) of the devices.
    pub left: String,
    pub right: String,
    pub projector: String,
}

impl Default for RigFrames {
    fn default() -> RigFrames {
        RigFrames {
            rig: "scanner_rig".to_string(),
            left: "scanner_left_optical".to_string(),
            right: "scanner_right_optical".to_string(),
            projector: "scanner_projector_optical".to_string(),
        }
    }
}

/// The rig's static transforms (rig → left, rig → right, rig → projector), each
/// the device's pose in the rig frame: what `/tf_static` carries.
pub fn rig_to_tf(rig: &Rig, frames: &RigFrames, stamp: Time) -> TFMessage {
    let tf = |child: &str, cam: &Camera| TransformStamped {
        header: Header::new(stamp, frames.rig.clone()),
        child_frame_id: child.to_string(),
        transform: transform_from_isometry(&cam.rig_from_camera),
    };
    TFMessage {
        transforms: vec![
            tf(&frames.left, &rig.left),
            tf(&frames.right, &rig.right),
            tf(&frames.projector, &rig.projector),
        ],
    }
}

/// The transform `parent` → `child` (the child's pose in the parent frame) found
/// directly in `tf`, or its inverse when `tf` holds `child` → `parent`.
pub fn lookup_transform(tf: &TFMessage, parent: &str, child: &str) -> Result<Isometry3<f64>> {
    let what = TFMessage::TYPE_NAME;
    for (i, t) in tf.transforms.iter().enumerate() {
        let forward = t.header.frame_id == parent && t.child_frame_id == child;
        let backward = t.header.frame_id == child && t.child_frame_id == parent;
        if forward || backward {
            let iso = isometry_from_transform(&t.transform).map_err(|e| match e {
                ConvertError::Field { field, reason, .. } => {
                    ConvertError::new(what, format!("transforms[{i}].transform.{field}"), reason)
                }
            })?;
            return Ok(if forward { iso } else { iso.inverse() });
        }
    }
    Err(ConvertError::new(
        what,
        "transforms",
        format!("no transform between `{parent}` and `{child}`"),
    ))
}

/// Rebuilds a rig from the three devices' `CameraInfo` and the rig's transforms
/// (as [`rig_to_tf`] writes them); `optics` is not on the wire.
pub fn rig_from_msgs(
    left: &CameraInfo,
    right: &CameraInfo,
    projector: &CameraInfo,
    tf: &TFMessage,
    frames: &RigFrames,
    optics: Optics,
) -> Result<Rig> {
    let device = |info: &CameraInfo, name: &str, frame: &str| -> Result<Camera> {
        let pose = lookup_transform(tf, &frames.rig, frame)?;
        camera_from_camera_info(info, name, pose)
    };
    Ok(Rig {
        left: device(left, "left", &frames.left)?,
        right: device(right, "right", &frames.right)?,
        projector: device(projector, "projector", &frames.projector)?,
        optics,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rgb_packing_follows_the_pcl_convention() {
        let f = pack_rgb(0x12, 0x34, 0x56);
        assert_eq!(f.to_bits(), 0x0012_3456);
        // Little-endian bytes of the float: b, g, r, 0.
        assert_eq!(f.to_le_bytes(), [0x56, 0x34, 0x12, 0x00]);
        assert_eq!(unpack_rgb(f), [0x12, 0x34, 0x56]);
    }

    #[test]
    fn padded_rows_are_packed() {
        let data = [1, 2, 0, 3, 4, 0];
        assert_eq!(packed_rows(&data, 3, 2), vec![1, 2, 3, 4]);
    }
}
