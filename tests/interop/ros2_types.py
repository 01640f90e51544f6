"""ROS 2 (Jazzy) message types for Eclipse Cyclone DDS's Python binding.

Each struct has the exact field order of the ROS 2 message and the DDS type name
rmw uses (`pkg::msg::dds_::Type_`), so a Cyclone reader or writer matches the
LineMatch nodes (RustDDS via ros2-client) by topic and type name, as rmw_cyclonedds
would. `linematch_msgs` follows msgs/src/linematch_msgs.rs.
"""

from dataclasses import dataclass, field

from cyclonedds.idl import IdlStruct
from cyclonedds.idl.types import array, float64, int32, sequence, uint8, uint32


def _default(f):
    return field(default_factory=f)


# builtin_interfaces
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


# std_msgs
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = _default(Time)
    frame_id: str = ""


# sensor_msgs
@dataclass
class Image(IdlStruct, typename="sensor_msgs::msg::dds_::Image_"):
    header: Header = _default(Header)
    height: uint32 = 0
    width: uint32 = 0
    encoding: str = ""
    is_bigendian: uint8 = 0
    step: uint32 = 0
    data: sequence[uint8] = b""


@dataclass
class RegionOfInterest(IdlStruct, typename="sensor_msgs::msg::dds_::RegionOfInterest_"):
    x_offset: uint32 = 0
    y_offset: uint32 = 0
    height: uint32 = 0
    width: uint32 = 0
    do_rectify: bool = False


@dataclass
class CameraInfo(IdlStruct, typename="sensor_msgs::msg::dds_::CameraInfo_"):
    header: Header = _default(Header)
    height: uint32 = 0
    width: uint32 = 0
    distortion_model: str = ""
    d: sequence[float64] = _default(list)
    k: array[float64, 9] = _default(lambda: [0.0] * 9)
    r: array[float64, 9] = _default(lambda: [0.0] * 9)
    p: array[float64, 12] = _default(lambda: [0.0] * 12)
    binning_x: uint32 = 0
    binning_y: uint32 = 0
    roi: RegionOfInterest = _default(RegionOfInterest)


@dataclass
class PointField(IdlStruct, typename="sensor_msgs::msg::dds_::PointField_"):
    name: str = ""
    offset: uint32 = 0
    datatype: uint8 = 0
    count: uint32 = 0


@dataclass
class PointCloud2(IdlStruct, typename="sensor_msgs::msg::dds_::PointCloud2_"):
    header: Header = _default(Header)
    height: uint32 = 0
    width: uint32 = 0
    fields: sequence[PointField] = _default(list)
    is_bigendian: bool = False
    point_step: uint32 = 0
    row_step: uint32 = 0
    data: sequence[uint8] = b""
    is_dense: bool = False


# geometry_msgs
@dataclass
class Point(IdlStruct, typename="geometry_msgs::msg::dds_::Point_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@dataclass
class Transform(IdlStruct, typename="geometry_msgs::msg::dds_::Transform_"):
    translation: Vector3 = _default(Vector3)
    rotation: Quaternion = _default(Quaternion)


@dataclass
class TransformStamped(IdlStruct, typename="geometry_msgs::msg::dds_::TransformStamped_"):
    header: Header = _default(Header)
    child_frame_id: str = ""
    transform: Transform = _default(Transform)


# tf2_msgs
@dataclass
class TFMessage(IdlStruct, typename="tf2_msgs::msg::dds_::TFMessage_"):
    transforms: sequence[TransformStamped] = _default(list)


# shape_msgs
@dataclass
class MeshTriangle(IdlStruct, typename="shape_msgs::msg::dds_::MeshTriangle_"):
    vertex_indices: array[uint32, 3] = _default(lambda: [0, 0, 0])


@dataclass
class Mesh(IdlStruct, typename="shape_msgs::msg::dds_::Mesh_"):
    triangles: sequence[MeshTriangle] = _default(list)
    vertices: sequence[Point] = _default(list)


# linematch_msgs (msgs/src/linematch_msgs.rs)
@dataclass
class ScanEvent(IdlStruct, typename="linematch_msgs::msg::dds_::ScanEvent_"):
    header: Header = _default(Header)
    scan_id: str = ""
    event: uint8 = 0
    frame_count: uint32 = 0
    line_positions: uint32 = 0
    message: str = ""


@dataclass
class FrameInfo(IdlStruct, typename="linematch_msgs::msg::dds_::FrameInfo_"):
    header: Header = _default(Header)
    scan_id: str = ""
    kind: uint8 = 0
    frame_index: uint32 = 0
    projector_column: float64 = 0.0


@dataclass
class Metric(IdlStruct, typename="linematch_msgs::msg::dds_::Metric_"):
    name: str = ""
    value: float64 = 0.0
    unit: str = ""


@dataclass
class InspectionVerdict(IdlStruct, typename="linematch_msgs::msg::dds_::InspectionVerdict_"):
    header: Header = _default(Header)
    scan_id: str = ""
    pass_: bool = False
    metrics: sequence[Metric] = _default(list)
    summary: str = ""
    verdict: uint8 = 0
    defect_centres: sequence[Point] = _default(list)
    defect_peaks_mm: sequence[float64] = _default(list)
    defect_areas_mm2: sequence[float64] = _default(list)
    reference_from_scan: sequence[float64] = _default(list)
    report_path: str = ""


SCAN_START, SCAN_COMPLETE, SCAN_ABORT = 0, 1, 2
VERDICT_PASS, VERDICT_FAIL, VERDICT_UNCERTAIN = 0, 1, 2
FRAME_LINE = 0
