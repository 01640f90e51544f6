#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Definitions: the schema text rosbag2 writes, and consistency of every type's
//! `.msg` text with its Rust struct (field names and order) and its dependencies.

mod common;

use msgs::linematch_msgs::Scan;
use msgs::sensor_msgs::{CameraInfo, Image};
use msgs::std_msgs::Header;
use msgs::std_srvs::Trigger;
use msgs::visualization_msgs::Marker;
use msgs::{all_definitions, ros2msg_schema, RosAction, RosMessage, RosService};
use serde::de::{self, Visitor};

const SEP: &str =
    "================================================================================";

#[test]
fn separator_is_80_equals() {
    assert_eq!(SEP.len(), 80);
    assert_eq!(msgs::SCHEMA_SEPARATOR, SEP);
}

#[test]
fn header_and_image_schemas() {
    assert_eq!(Header::TYPE_NAME, "std_msgs/msg/Header");
    assert_eq!(
        Header::schema_text(),
        format!(
            "builtin_interfaces/Time stamp\nstring frame_id\n{SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        )
    );
    assert_eq!(Image::TYPE_NAME, "sensor_msgs/msg/Image");
    assert_eq!(
        Image::schema_text(),
        format!(
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n\
             {SEP}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
             {SEP}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
        )
    );
    assert_eq!(
        Image::dependencies(),
        vec![
            ("std_msgs/Header", Header::MSG_TEXT),
            ("builtin_interfaces/Time", "int32 sec\nuint32 nanosec\n"),
        ]
    );
}

#[test]
fn marker_dependencies_depth_first_once_each() {
    let names: Vec<&str> = Marker::dependencies().into_iter().map(|(n, _)| n).collect();
    assert_eq!(
        names,
        [
            "std_msgs/Header",
            "builtin_interfaces/Time",
            "geometry_msgs/Pose",
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "builtin_interfaces/Duration",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ]
    );
    let s = Marker::schema_text();
    assert_eq!(s.matches(SEP).count(), names.len());
    assert_eq!(s.matches("MSG: std_msgs/Header\n").count(), 1);
    let camera = CameraInfo::schema_text();
    assert!(camera.contains(&format!(
        "{SEP}\nMSG: sensor_msgs/RegionOfInterest\nuint32 x_offset\n"
    )));
}

/// The `.msg` field lines of a definition as (type, name); constants skipped.
fn msg_fields(text: &str) -> Vec<(String, String)> {
    text.lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty() && !l.contains('='))
        .map(|l| {
            let mut it = l.split_whitespace();
            (
                it.next().unwrap().to_string(),
                it.next().unwrap().to_string(),
            )
        })
        .collect()
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "wstring",
];

/// Message types a definition's fields use, as `pkg/Name`, in order, once each.
fn referenced_types(package: &str, text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for (ty, _) in msg_fields(text) {
        let base = ty.split('[').next().unwrap();
        let base = base.split("<=").next().unwrap();
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let full = if base.contains('/') {
            base.to_string()
        } else {
            format!("{package}/{base}")
        };
        if !out.contains(&full) {
            out.push(full);
        }
    }
    out
}

#[test]
fn dependencies_match_the_field_types() {
    for def in all_definitions() {
        let listed: Vec<String> = def
            .dependencies
            .iter()
            .map(|d| d.schema_name.to_string())
            .collect();
        let mut unique = Vec::new();
        for l in listed {
            if !unique.contains(&l) {
                unique.push(l);
            }
        }
        assert_eq!(
            unique,
            referenced_types(def.package, def.text),
            "{}",
            def.type_name
        );
        assert_eq!(
            def.type_name,
            format!("{}/{}/{}", def.package, def.interface, def.name)
        );
        assert!(
            def.text.is_empty() || def.text.ends_with('\n'),
            "{}",
            def.type_name
        );
        assert!(
            !def.text.contains('#'),
            "{}: comments are stripped",
            def.type_name
        );
    }
}

/// A deserializer that only records the field names serde derive passes to
/// `deserialize_struct` (in declaration order, after renames).
struct FieldNames<'a>(&'a mut Option<&'static [&'static str]>);

impl<'de> de::Deserializer<'de> for FieldNames<'_> {
    type Error = de::value::Error;
    fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Self::Error> {
        Err(de::Error::custom("not a struct"))
    }
    fn deserialize_struct<V: Visitor<'de>>(
        self,
        _name: &'static str,
        fields: &'static [&'static str],
        _: V,
    ) -> Result<V::Value, Self::Error> {
        *self.0 = Some(fields);
        Err(de::Error::custom("recorded"))
    }
    serde::forward_to_deserialize_any! {
        bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes byte_buf
        option unit unit_struct newtype_struct seq tuple tuple_struct map enum identifier
        ignored_any
    }
}

fn struct_fields<M: RosMessage>() -> Vec<&'static str> {
    let mut names = None;
    let _ = M::deserialize(FieldNames(&mut names));
    names
        .unwrap_or_else(|| panic!("{} is not a struct", M::TYPE_NAME))
        .to_vec()
}

fn fields_match_text<M: RosMessage>(_: M) {
    let from_text: Vec<String> = msg_fields(M::MSG_TEXT)
        .into_iter()
        .map(|(_, n)| n)
        .collect();
    let mut from_struct: Vec<&str> = struct_fields::<M>();
    if from_text.is_empty() {
        // rosidl gives an empty structure one placeholder member.
        assert_eq!(
            from_struct,
            ["structure_needs_at_least_one_member"],
            "{}",
            M::TYPE_NAME
        );
        from_struct.clear();
    }
    assert_eq!(from_struct, from_text, "{}", M::TYPE_NAME);
}

#[test]
fn struct_fields_are_the_msg_fields_in_order() {
    crate::for_each_sample!(fields_match_text);
}

#[test]
fn every_type_is_listed_once() {
    let defs = all_definitions();
    let mut names: Vec<&str> = defs.iter().map(|d| d.type_name).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), defs.len());
    // 35 before the 12 lifecycle_msgs types (managed nodes, issue 16).
    assert_eq!(names.len(), 47);
}

#[test]
fn service_and_action_texts_join_their_parts() {
    type Req = <Trigger as RosService>::Request;
    type Resp = <Trigger as RosService>::Response;
    assert_eq!(
        Trigger::SRV_TEXT,
        format!("{}---\n{}", Req::MSG_TEXT, Resp::MSG_TEXT)
    );
    assert_eq!(Req::TYPE_NAME, "std_srvs/srv/Trigger_Request");
    type G = <Scan as RosAction>::Goal;
    type R = <Scan as RosAction>::Result;
    type F = <Scan as RosAction>::Feedback;
    assert_eq!(
        Scan::ACTION_TEXT,
        format!("{}---\n{}---\n{}", G::MSG_TEXT, R::MSG_TEXT, F::MSG_TEXT)
    );
    assert_eq!(G::TYPE_NAME, "linematch_msgs/action/Scan_Goal");
    assert_eq!(Scan::TYPE_NAME, "linematch_msgs/action/Scan");
}

#[test]
fn schema_of_a_message_without_dependencies_is_its_text() {
    use msgs::geometry_msgs::Point;
    assert_eq!(ros2msg_schema(Point::DEFINITION), Point::MSG_TEXT);
}

#[cfg(feature = "ros2-client")]
#[test]
fn ros2_client_type_names() {
    use msgs::tf2_msgs::TFMessage;
    assert_eq!(Image::type_name_parts(), ("sensor_msgs", "Image"));
    let n = Image::message_type_name();
    assert_eq!(n.package_name(), "sensor_msgs");
    assert_eq!(n.type_name(), "Image");
    assert_eq!(n.dds_msg_type(), "sensor_msgs::msg::dds_::Image_");
    assert_eq!(
        TFMessage::message_type_name().dds_msg_type(),
        "tf2_msgs::msg::dds_::TFMessage_"
    );
    let s = Trigger::service_type_name();
    assert_eq!((s.package_name(), s.type_name()), ("std_srvs", "Trigger"));
    let a = Scan::action_type_name();
    assert_eq!(
        (a.package_name(), a.type_name()),
        ("linematch_msgs", "Scan")
    );
}

/// Every type is a `ros2_client::Message`, so nodes can publish, serve and act with it.
#[cfg(feature = "ros2-client")]
#[test]
fn types_are_ros2_client_messages() {
    fn is_message<M: ros2_client::Message + Clone + 'static>(_: M) {}
    crate::for_each_sample!(is_message);
}
