//! Sample messages with every field set to a non-default value.
#![allow(dead_code)]

use msgs::builtin_interfaces::{Duration, Time};
use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use msgs::geometry_msgs::{Point, Pose, Quaternion, Transform, TransformStamped, Vector3};
use msgs::linematch_msgs::{
    FrameInfo, InspectionVerdict, Metric, ScanEvent, ScanFeedback, ScanGoal, ScanResult,
};
use msgs::sensor_msgs::{
    CameraInfo, CompressedImage, Image, PointCloud2, PointField, RegionOfInterest,
};
use msgs::shape_msgs::{Mesh, MeshTriangle};
use msgs::std_msgs::{ColorRGBA, Header};
use msgs::std_srvs::{TriggerRequest, TriggerResponse};
use msgs::tf2_msgs::TFMessage;
use msgs::visualization_msgs::{Marker, MeshFile, UVCoordinate};

pub fn time() -> Time {
    Time::new(1_700_000_123, 456_789_012)
}
pub fn duration() -> Duration {
    Duration::new(-3, 250_000_000)
}
pub fn header() -> Header {
    Header::new(time(), "scanner_left_optical")
}
pub fn color() -> ColorRGBA {
    ColorRGBA::new(0.25, 0.5, 0.75, 1.0)
}
pub fn point() -> Point {
    Point {
        x: 0.1,
        y: -0.2,
        z: 0.7,
    }
}
pub fn vector3() -> Vector3 {
    Vector3 {
        x: -0.15,
        y: 0.0,
        z: 1e-9,
    }
}
pub fn quaternion() -> Quaternion {
    Quaternion {
        x: 0.0,
        y: 0.2120941,
        z: 0.0,
        w: 0.9772497,
    }
}
pub fn pose() -> Pose {
    Pose {
        position: point(),
        orientation: quaternion(),
    }
}
pub fn transform() -> Transform {
    Transform {
        translation: vector3(),
        rotation: quaternion(),
    }
}
pub fn transform_stamped() -> TransformStamped {
    TransformStamped {
        header: Header::new(time(), "scanner_rig"),
        child_frame_id: "scanner_left_optical".into(),
        transform: transform(),
    }
}
pub fn tf_message() -> TFMessage {
    let mut second = transform_stamped();
    second.child_frame_id = "scanner_right_optical".into();
    second.transform.translation.x = 0.15;
    TFMessage {
        transforms: vec![transform_stamped(), second],
    }
}
pub fn image() -> Image {
    Image {
        header: header(),
        height: 2,
        width: 3,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: 4,
        data: vec![1, 2, 3, 0, 4, 5, 6, 0],
    }
}
pub fn compressed_image() -> CompressedImage {
    CompressedImage {
        header: header(),
        format: "png".into(),
        data: vec![0x89, b'P', b'N', b'G', 13, 10, 26, 10],
    }
}
pub fn roi() -> RegionOfInterest {
    RegionOfInterest {
        x_offset: 1,
        y_offset: 2,
        height: 3,
        width: 4,
        do_rectify: true,
    }
}
pub fn camera_info() -> CameraInfo {
    CameraInfo {
        header: header(),
        height: 1048,
        width: 1328,
        distortion_model: "plumb_bob".into(),
        d: vec![-0.045, 0.08, 2e-4, -1e-4, 0.0],
        k: [2203.8, 0.0, 663.5, 0.0, 2203.8, 523.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            2203.8, 0.0, 663.5, -330.0, 0.0, 2203.8, 523.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 1,
        binning_y: 2,
        roi: roi(),
    }
}
pub fn point_field() -> PointField {
    PointField::new("rgb", 12, PointField::FLOAT32, 1)
}
pub fn point_cloud2() -> PointCloud2 {
    PointCloud2 {
        header: header(),
        height: 1,
        width: 2,
        fields: vec![
            PointField::new("x", 0, PointField::FLOAT32, 1),
            PointField::new("y", 4, PointField::FLOAT32, 1),
            PointField::new("z", 8, PointField::FLOAT32, 1),
        ],
        is_bigendian: false,
        point_step: 12,
        row_step: 24,
        data: (0..24).collect(),
        is_dense: true,
    }
}
pub fn mesh_triangle() -> MeshTriangle {
    MeshTriangle {
        vertex_indices: [0, 2, 1],
    }
}
pub fn mesh() -> Mesh {
    Mesh {
        triangles: vec![
            mesh_triangle(),
            MeshTriangle {
                vertex_indices: [1, 2, 3],
            },
        ],
        vertices: vec![
            point(),
            Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            },
            Point {
                x: -1.0,
                y: 0.5,
                z: 0.25,
            },
            Point {
                x: 4.0,
                y: 5.0,
                z: 6.0,
            },
        ],
    }
}
pub fn uv() -> UVCoordinate {
    UVCoordinate { u: 0.125, v: 0.875 }
}
pub fn mesh_file() -> MeshFile {
    MeshFile {
        filename: "part.stl".into(),
        data: b"solid part".to_vec(),
    }
}
pub fn marker() -> Marker {
    Marker {
        header: header(),
        ns: "scan".into(),
        id: 7,
        type_: Marker::TRIANGLE_LIST,
        action: Marker::ADD,
        pose: pose(),
        scale: Vector3 {
            x: 1.0,
            y: 1.0,
            z: 1.0,
        },
        color: color(),
        lifetime: duration(),
        frame_locked: true,
        points: vec![point(), point(), point()],
        colors: vec![color(), ColorRGBA::new(1.0, 0.0, 0.0, 0.5)],
        texture_resource: "embedded://tex".into(),
        texture: compressed_image(),
        uv_coordinates: vec![uv(), uv()],
        text: "hello".into(),
        mesh_resource: "embedded://mesh".into(),
        mesh_file: mesh_file(),
        mesh_use_embedded_materials: true,
    }
}
pub fn key_value() -> KeyValue {
    KeyValue::new("epe_mean_px", "0.037")
}
pub fn diagnostic_status() -> DiagnosticStatus {
    DiagnosticStatus {
        level: DiagnosticStatus::WARN,
        name: "line_matcher".into(),
        message: "coverage low".into(),
        hardware_id: "rig0".into(),
        values: vec![key_value(), KeyValue::new("coverage", "0.61")],
    }
}
pub fn diagnostic_array() -> DiagnosticArray {
    DiagnosticArray {
        header: header(),
        status: vec![diagnostic_status(), DiagnosticStatus::default()],
    }
}
pub fn clock() -> msgs::rosgraph_msgs::Clock {
    msgs::rosgraph_msgs::Clock { clock: time() }
}
pub fn trigger_request() -> TriggerRequest {
    TriggerRequest::default()
}
pub fn trigger_response() -> TriggerResponse {
    TriggerResponse {
        success: true,
        message: "scan started".into(),
    }
}
pub fn scan_event() -> ScanEvent {
    ScanEvent {
        header: header(),
        scan_id: "scan-0042".into(),
        event: ScanEvent::ABORT,
        frame_count: 311,
        line_positions: 640,
        message: "right camera timed out".into(),
    }
}
pub fn frame_info() -> FrameInfo {
    FrameInfo {
        header: header(),
        scan_id: "scan-0042".into(),
        kind: FrameInfo::LINE,
        frame_index: 17,
        projector_column: 123.5,
    }
}
pub fn metric() -> Metric {
    Metric {
        name: "surface_distance_mean".into(),
        value: 0.0188,
        unit: "mm".into(),
    }
}
pub fn inspection_verdict() -> InspectionVerdict {
    InspectionVerdict {
        header: header(),
        scan_id: "scan-0042".into(),
        pass: true,
        metrics: vec![
            metric(),
            Metric {
                name: "coverage".into(),
                value: 0.818,
                unit: "1".into(),
            },
        ],
        summary: "within tolerance".into(),
        verdict: InspectionVerdict::PASS,
        defect_centres: vec![msgs::geometry_msgs::Point {
            x: 0.01,
            y: -0.02,
            z: 0.03,
        }],
        defect_peaks_mm: vec![-0.47],
        defect_areas_mm2: vec![102.0],
        reference_from_scan: vec![
            1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
        ],
        report_path: "out/scan-0042/inspection".into(),
    }
}
pub fn scan_goal() -> ScanGoal {
    ScanGoal {
        object: "gnome".into(),
    }
}
pub fn scan_result() -> ScanResult {
    ScanResult {
        scan_id: "scan-0042".into(),
        frame_count: 640,
        dropped_frames: 2,
        message: "2 frame pairs not published".into(),
    }
}
pub fn scan_feedback() -> ScanFeedback {
    ScanFeedback {
        frames_captured: 100,
        frames_expected: 644,
    }
}

pub fn lifecycle_state() -> msgs::lifecycle_msgs::State {
    msgs::lifecycle_msgs::State {
        id: msgs::lifecycle_msgs::State::PRIMARY_STATE_INACTIVE,
        label: "inactive".into(),
    }
}
pub fn lifecycle_transition() -> msgs::lifecycle_msgs::Transition {
    msgs::lifecycle_msgs::Transition {
        id: msgs::lifecycle_msgs::Transition::TRANSITION_CONFIGURE,
        label: "configure".into(),
    }
}
pub fn transition_description() -> msgs::lifecycle_msgs::TransitionDescription {
    msgs::lifecycle_msgs::TransitionDescription {
        transition: lifecycle_transition(),
        start_state: msgs::lifecycle_msgs::State {
            id: 1,
            label: "unconfigured".into(),
        },
        goal_state: msgs::lifecycle_msgs::State {
            id: 10,
            label: "configuring".into(),
        },
    }
}
pub fn transition_event() -> msgs::lifecycle_msgs::TransitionEvent {
    let d = transition_description();
    msgs::lifecycle_msgs::TransitionEvent {
        timestamp: 1_766_000_000_123_456_789,
        transition: d.transition,
        start_state: d.start_state,
        goal_state: d.goal_state,
    }
}
pub fn change_state_request() -> msgs::lifecycle_msgs::ChangeStateRequest {
    msgs::lifecycle_msgs::ChangeStateRequest {
        transition: lifecycle_transition(),
    }
}
pub fn change_state_response() -> msgs::lifecycle_msgs::ChangeStateResponse {
    msgs::lifecycle_msgs::ChangeStateResponse { success: true }
}
pub fn get_state_request() -> msgs::lifecycle_msgs::GetStateRequest {
    msgs::lifecycle_msgs::GetStateRequest::default()
}
pub fn get_state_response() -> msgs::lifecycle_msgs::GetStateResponse {
    msgs::lifecycle_msgs::GetStateResponse {
        current_state: lifecycle_state(),
    }
}
pub fn get_available_states_request() -> msgs::lifecycle_msgs::GetAvailableStatesRequest {
    msgs::lifecycle_msgs::GetAvailableStatesRequest::default()
}
pub fn get_available_states_response() -> msgs::lifecycle_msgs::GetAvailableStatesResponse {
    msgs::lifecycle_msgs::GetAvailableStatesResponse {
        available_states: vec![lifecycle_state(), Default::default()],
    }
}
pub fn get_available_transitions_request() -> msgs::lifecycle_msgs::GetAvailableTransitionsRequest {
    msgs::lifecycle_msgs::GetAvailableTransitionsRequest::default()
}
pub fn get_available_transitions_response() -> msgs::lifecycle_msgs::GetAvailableTransitionsResponse
{
    msgs::lifecycle_msgs::GetAvailableTransitionsResponse {
        available_transitions: vec![transition_description()],
    }
}

/// Calls `$f(args.., sample)` for a sample of every message type of the crate.
#[macro_export]
macro_rules! for_each_sample {
    ($f:path $(, $arg:expr)*) => {{
        use $crate::common as c;
        $f($($arg,)* c::time());
        $f($($arg,)* c::duration());
        $f($($arg,)* c::header());
        $f($($arg,)* c::color());
        $f($($arg,)* c::point());
        $f($($arg,)* c::vector3());
        $f($($arg,)* c::quaternion());
        $f($($arg,)* c::pose());
        $f($($arg,)* c::transform());
        $f($($arg,)* c::transform_stamped());
        $f($($arg,)* c::image());
        $f($($arg,)* c::compressed_image());
        $f($($arg,)* c::roi());
        $f($($arg,)* c::camera_info());
        $f($($arg,)* c::point_field());
        $f($($arg,)* c::point_cloud2());
        $f($($arg,)* c::mesh_triangle());
        $f($($arg,)* c::mesh());
        $f($($arg,)* c::tf_message());
        $f($($arg,)* c::uv());
        $f($($arg,)* c::mesh_file());
        $f($($arg,)* c::marker());
        $f($($arg,)* c::key_value());
        $f($($arg,)* c::diagnostic_status());
        $f($($arg,)* c::diagnostic_array());
        $f($($arg,)* c::clock());
        $f($($arg,)* c::trigger_request());
        $f($($arg,)* c::trigger_response());
        $f($($arg,)* c::scan_event());
        $f($($arg,)* c::frame_info());
        $f($($arg,)* c::metric());
        $f($($arg,)* c::inspection_verdict());
        $f($($arg,)* c::scan_goal());
        $f($($arg,)* c::scan_result());
        $f($($arg,)* c::scan_feedback());
        $f($($arg,)* c::lifecycle_state());
        $f($($arg,)* c::lifecycle_transition());
        $f($($arg,)* c::transition_description());
        $f($($arg,)* c::transition_event());
        $f($($arg,)* c::change_state_request());
        $f($($arg,)* c::change_state_response());
        $f($($arg,)* c::get_state_request());
        $f($($arg,)* c::get_state_response());
        $f($($arg,)* c::get_available_states_request());
        $f($($arg,)* c::get_available_states_response());
        $f($($arg,)* c::get_available_transitions_request());
        $f($($arg,)* c::get_available_transitions_response());
    }};
}
