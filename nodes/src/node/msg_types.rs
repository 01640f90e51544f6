//! The message types of [`msgs`] by their full names (`sensor_msgs/msg/Image`),
//! for topics whose type is named at run time (the recorder, the player, the
//! bags): one dispatch, [`with_type!`], from a name to a generic call. Pure: no
//! DDS here ([`super::raw`] makes subscriptions and publishers with it).

use msgs::RosMessage;

/// Calls `$f::<T>($args…)` with the type whose full name is `$name`, or evaluates
/// `$unknown` when no type of msgs has that name.
macro_rules! with_type {
    ($name:expr, $f:ident, ($($args:expr),*), $unknown:expr) => {{
        use msgs::*;
        let n: &str = $name;
        if n == <sensor_msgs::Image as RosMessage>::TYPE_NAME { $f::<sensor_msgs::Image>($($args),*) }
        else if n == <sensor_msgs::CameraInfo as RosMessage>::TYPE_NAME { $f::<sensor_msgs::CameraInfo>($($args),*) }
        else if n == <sensor_msgs::CompressedImage as RosMessage>::TYPE_NAME { $f::<sensor_msgs::CompressedImage>($($args),*) }
        else if n == <sensor_msgs::PointCloud2 as RosMessage>::TYPE_NAME { $f::<sensor_msgs::PointCloud2>($($args),*) }
        else if n == <sensor_msgs::RegionOfInterest as RosMessage>::TYPE_NAME { $f::<sensor_msgs::RegionOfInterest>($($args),*) }
        else if n == <sensor_msgs::PointField as RosMessage>::TYPE_NAME { $f::<sensor_msgs::PointField>($($args),*) }
        else if n == <tf2_msgs::TFMessage as RosMessage>::TYPE_NAME { $f::<tf2_msgs::TFMessage>($($args),*) }
        else if n == <shape_msgs::Mesh as RosMessage>::TYPE_NAME { $f::<shape_msgs::Mesh>($($args),*) }
        else if n == <shape_msgs::MeshTriangle as RosMessage>::TYPE_NAME { $f::<shape_msgs::MeshTriangle>($($args),*) }
        else if n == <visualization_msgs::Marker as RosMessage>::TYPE_NAME { $f::<visualization_msgs::Marker>($($args),*) }
        else if n == <visualization_msgs::MeshFile as RosMessage>::TYPE_NAME { $f::<visualization_msgs::MeshFile>($($args),*) }
        else if n == <visualization_msgs::UVCoordinate as RosMessage>::TYPE_NAME { $f::<visualization_msgs::UVCoordinate>($($args),*) }
        else if n == <diagnostic_msgs::DiagnosticArray as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::DiagnosticArray>($($args),*) }
        else if n == <diagnostic_msgs::DiagnosticStatus as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::DiagnosticStatus>($($args),*) }
        else if n == <diagnostic_msgs::KeyValue as RosMessage>::TYPE_NAME { $f::<diagnostic_msgs::KeyValue>($($args),*) }
        else if n == <linematch_msgs::ScanEvent as RosMessage>::TYPE_NAME { $f::<linematch_msgs::ScanEvent>($($args),*) }
        else if n == <linematch_msgs::FrameInfo as RosMessage>::TYPE_NAME { $f::<linematch_msgs::FrameInfo>($($args),*) }
        else if n == <linematch_msgs::InspectionVerdict as RosMessage>::TYPE_NAME { $f::<linematch_msgs::InspectionVerdict>($($args),*) }
        else if n == <linematch_msgs::Metric as RosMessage>::TYPE_NAME { $f::<linematch_msgs::Metric>($($args),*) }
        else if n == <std_msgs::Header as RosMessage>::TYPE_NAME { $f::<std_msgs::Header>($($args),*) }
        else if n == <std_msgs::ColorRGBA as RosMessage>::TYPE_NAME { $f::<std_msgs::ColorRGBA>($($args),*) }
        else if n == <geometry_msgs::Point as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Point>($($args),*) }
        else if n == <geometry_msgs::Vector3 as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Vector3>($($args),*) }
        else if n == <geometry_msgs::Quaternion as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Quaternion>($($args),*) }
        else if n == <geometry_msgs::Pose as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Pose>($($args),*) }
        else if n == <geometry_msgs::Transform as RosMessage>::TYPE_NAME { $f::<geometry_msgs::Transform>($($args),*) }
        else if n == <geometry_msgs::TransformStamped as RosMessage>::TYPE_NAME { $f::<geometry_msgs::TransformStamped>($($args),*) }
        else if n == <builtin_interfaces::Time as RosMessage>::TYPE_NAME { $f::<builtin_interfaces::Time>($($args),*) }
        else if n == <builtin_interfaces::Duration as RosMessage>::TYPE_NAME { $f::<builtin_interfaces::Duration>($($args),*) }
        else { $unknown }
    }};
}

/// Whether `type_name` is one of msgs' types.
pub fn known_type(type_name: &str) -> bool {
    fn yes<M: RosMessage>() -> bool {
        !M::TYPE_NAME.is_empty()
    }
    with_type!(type_name, yes, (), false)
}
