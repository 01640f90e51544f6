//! `sensor_msgs`: `Image`, `CompressedImage`, `CameraInfo`, `RegionOfInterest`,
//! `PointCloud2`, `PointField`.

use serde::{Deserialize, Serialize};

use crate::ros_message;
use crate::std_msgs::Header;

/// Image encodings used here (the names of `sensor_msgs/image_encodings.hpp`).
pub mod encodings {
    pub const MONO8: &str = "mono8";
    pub const RGB8: &str = "rgb8";
    pub const BGR8: &str = "bgr8";
    pub const TYPE_8UC1: &str = "8UC1";
    pub const TYPE_32FC2: &str = "32FC2";
}

/// Distortion model names of `sensor_msgs/distortion_models.hpp`.
pub mod distortion_models {
    pub const PLUMB_BOB: &str = "plumb_bob";
    pub const RATIONAL_POLYNOMIAL: &str = "rational_polynomial";
    pub const EQUIDISTANT: &str = "equidistant";
}

/// `sensor_msgs/msg/Image`: an uncompressed image, `step` bytes per row.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Image {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub encoding: String,
    pub is_bigendian: u8,
    pub step: u32,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/CompressedImage` (used by `Marker.texture`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CompressedImage {
    pub header: Header,
    pub format: String,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
}

/// `sensor_msgs/msg/RegionOfInterest`; all zero means the full image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionOfInterest {
    pub x_offset: u32,
    pub y_offset: u32,
    pub height: u32,
    pub width: u32,
    pub do_rectify: bool,
}

/// `sensor_msgs/msg/CameraInfo`: calibration of one camera. `k`, `r` are 3×3 and
/// `p` 3×4, row-major.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub distortion_model: String,
    pub d: Vec<f64>,
    pub k: [f64; 9],
    pub r: [f64; 9],
    pub p: [f64; 12],
    pub binning_x: u32,
    pub binning_y: u32,
    pub roi: RegionOfInterest,
}

/// `sensor_msgs/msg/PointField`: one field of a `PointCloud2` point.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PointField {
    pub name: String,
    pub offset: u32,
    pub datatype: u8,
    pub count: u32,
}

impl PointField {
    pub const INT8: u8 = 1;
    pub const UINT8: u8 = 2;
    pub const INT16: u8 = 3;
    pub const UINT16: u8 = 4;
    pub const INT32: u8 = 5;
    pub const UINT32: u8 = 6;
    pub const FLOAT32: u8 = 7;
    pub const FLOAT64: u8 = 8;

    pub fn new(name: impl Into<String>, offset: u32, datatype: u8, count: u32) -> PointField {
        PointField {
            name: name.into(),
            offset,
            datatype,
            count,
        }
    }

    /// Size in bytes of one element of `datatype`; `None` for an unknown datatype.
    pub fn datatype_size(datatype: u8) -> Option<u32> {
        match datatype {
            Self::INT8 | Self::UINT8 => Some(1),
            Self::INT16 | Self::UINT16 => Some(2),
            Self::INT32 | Self::UINT32 | Self::FLOAT32 => Some(4),
            Self::FLOAT64 => Some(8),
            _ => None,
        }
    }
}

/// `sensor_msgs/msg/PointCloud2`: `height` rows of `width` points, `point_step`
/// bytes per point and `row_step` per row.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCloud2 {
    pub header: Header,
    pub height: u32,
    pub width: u32,
    pub fields: Vec<PointField>,
    pub is_bigendian: bool,
    pub point_step: u32,
    pub row_step: u32,
    #[serde(with = "serde_bytes")]
    pub data: Vec<u8>,
    pub is_dense: bool,
}

ros_message!(
    Image,
    "sensor_msgs",
    "msg",
    "Image",
    "std_msgs/Header header\n\
     uint32 height\n\
     uint32 width\n\
     string encoding\n\
     uint8 is_bigendian\n\
     uint32 step\n\
     uint8[] data\n",
    [Header]
);
ros_message!(
    CompressedImage,
    "sensor_msgs",
    "msg",
    "CompressedImage",
    "std_msgs/Header header\nstring format\nuint8[] data\n",
    [Header]
);
ros_message!(
    RegionOfInterest,
    "sensor_msgs",
    "msg",
    "RegionOfInterest",
    "uint32 x_offset\n\
     uint32 y_offset\n\
     uint32 height\n\
     uint32 width\n\
     bool do_rectify\n",
    []
);
ros_message!(
    CameraInfo,
    "sensor_msgs",
    "msg",
    "CameraInfo",
    "std_msgs/Header header\n\
     uint32 height\n\
     uint32 width\n\
     string distortion_model\n\
     float64[] d\n\
     float64[9] k\n\
     float64[9] r\n\
     float64[12] p\n\
     uint32 binning_x\n\
     uint32 binning_y\n\
     RegionOfInterest roi\n",
    [Header, RegionOfInterest]
);
ros_message!(
    PointField,
    "sensor_msgs",
    "msg",
    "PointField",
    "uint8 INT8    = 1\n\
     uint8 UINT8   = 2\n\
     uint8 INT16   = 3\n\
     uint8 UINT16  = 4\n\
     uint8 INT32   = 5\n\
     uint8 UINT32  = 6\n\
     uint8 FLOAT32 = 7\n\
     uint8 FLOAT64 = 8\n\
     string name\n\
     uint32 offset\n\
     uint8  datatype\n\
     uint32 count\n",
    []
);
ros_message!(
    PointCloud2,
    "sensor_msgs",
    "msg",
    "PointCloud2",
    "std_msgs/Header header\n\
     uint32 height\n\
     uint32 width\n\
     PointField[] fields\n\
     bool    is_bigendian\n\
     uint32  point_step\n\
     uint32  row_step\n\
     uint8[] data\n\
     bool is_dense\n",
    [Header, PointField]
);
