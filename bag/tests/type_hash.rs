//! The `topic_type_hash` channel metadata (RIHS01, REP 2011) that rosbag2's MCAP
//! storage plugin writes since Jazzy: every channel of a written bag carries its
//! type's hash, `linematch bag info` shows it, and it equals the hash rosbags
//! computes from the channel's own schema (and, for the standard types, from
//! rosbags' bundled Jazzy definitions), the metadata read by Foxglove's `mcap`
//! (tests/peers/type_hashes.py `bag`).
//!
//! The Python part needs `LINEMATCH_PEERS_PYTHON` (scripts/test.sh sets it);
//! without it that test prints a SKIPPED line and passes, except under CI (`CI`
//! set), where that is a failure.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

use bag::{Bag, BagInfo, BagWriter, QosDesc, WriteOptions, TYPE_HASH_KEY};
use msgs::diagnostic_msgs::DiagnosticArray;
use msgs::linematch_msgs::{FrameInfo, InspectionVerdict, ScanEvent, ScanFeedback};
use msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use msgs::shape_msgs::Mesh;
use msgs::tf2_msgs::TFMessage;
use msgs::visualization_msgs::Marker;
use msgs::RosMessage;

fn add<T: RosMessage>(w: &mut BagWriter, topic: &str, t_ns: u64) {
    let id = w
        .add_topic(topic, T::TYPE_NAME, &QosDesc::reliable(10))
        .unwrap();
    w.write(
        id,
        t_ns,
        t_ns,
        &msgs::to_cdr_payload(&T::default()).unwrap(),
    )
    .unwrap();
}

/// A bag with one message on a topic of each type the suite publishes.
fn write_bag(path: &Path) -> Vec<(&'static str, &'static str)> {
    let mut w = BagWriter::create(path, WriteOptions::default()).unwrap();
    add::<Image>(&mut w, "/scanner/left/image_raw", 1);
    add::<CameraInfo>(&mut w, "/scanner/left/camera_info", 2);
    add::<FrameInfo>(&mut w, "/scanner/frame_info", 3);
    add::<ScanEvent>(&mut w, "/scanner/scan_event", 4);
    add::<PointCloud2>(&mut w, "/scanner/points", 5);
    add::<Mesh>(&mut w, "/scanner/mesh", 6);
    add::<Marker>(&mut w, "/scanner/mesh_marker", 7);
    add::<TFMessage>(&mut w, "/tf_static", 8);
    add::<DiagnosticArray>(&mut w, "/diagnostics", 9);
    add::<InspectionVerdict>(&mut w, "/scanner/verdict", 10);
    add::<ScanFeedback>(&mut w, "/scanner/feedback", 11);
    w.finish().unwrap();
    vec![
        ("/scanner/left/image_raw", Image::TYPE_NAME),
        ("/scanner/left/camera_info", CameraInfo::TYPE_NAME),
        ("/scanner/frame_info", FrameInfo::TYPE_NAME),
        ("/scanner/scan_event", ScanEvent::TYPE_NAME),
        ("/scanner/points", PointCloud2::TYPE_NAME),
        ("/scanner/mesh", Mesh::TYPE_NAME),
        ("/scanner/mesh_marker", Marker::TYPE_NAME),
        ("/tf_static", TFMessage::TYPE_NAME),
        ("/diagnostics", DiagnosticArray::TYPE_NAME),
        ("/scanner/verdict", InspectionVerdict::TYPE_NAME),
        ("/scanner/feedback", ScanFeedback::TYPE_NAME),
    ]
}

#[test]
fn every_channel_carries_its_type_hash_and_bag_info_shows_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("h.mcap");
    let topics = write_bag(&path);
    let bag = Bag::open(&path).unwrap();
    assert_eq!(bag.topics.len(), topics.len());
    let info = BagInfo::read(&path).unwrap();
    let text = info.to_string();
    for (topic, type_name) in topics {
        let t = bag.topics.iter().find(|t| t.name == topic).unwrap();
        let def = bag::definition(type_name).unwrap();
        let want = msgs::type_hash::type_hash(def).unwrap().to_string();
        assert_eq!(t.metadata.get(TYPE_HASH_KEY), Some(&want), "{topic}");
        let i = info.topics.iter().find(|i| i.topic == topic).unwrap();
        assert_eq!(i.type_hash.as_ref(), Some(&want));
        assert!(
            text.contains(&format!("Topic: {topic} | Type: {type_name} | Count: 1 | Serialization Format: cdr | Type hash: {want}")),
            "{text}"
        );
    }
}

fn peers_python() -> Option<std::path::PathBuf> {
    testenv::peer_python(testenv::PEERS, "the bag's type hashes are not compared with rosbags")
}

#[test]
fn the_channel_hashes_equal_those_rosbags_computes() {
    let Some(py) = peers_python() else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("h.mcap");
    let topics = write_bag(&path);
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/peers/type_hashes.py");
    let o = Command::new(&py)
        .arg(script)
        .arg("bag")
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", py.display()));
    assert!(
        o.status.success(),
        "type_hashes.py bag: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let out = String::from_utf8(o.stdout).unwrap();
    let mut seen = 0;
    for line in out.lines() {
        let c: Vec<&str> = line.split('\t').collect();
        assert_eq!(c.len(), 5, "line `{line}`");
        let (topic, type_name, meta, from_schema, from_jazzy) = (c[0], c[1], c[2], c[3], c[4]);
        assert!(topics.contains(&(topic, type_name)), "{topic} {type_name}");
        assert!(meta.starts_with("RIHS01_"), "{topic}: metadata `{meta}`");
        assert_eq!(
            meta, from_schema,
            "{topic}: rosbags on the channel's schema"
        );
        if type_name.starts_with("linematch_msgs/") {
            assert_eq!(from_jazzy, "-", "{type_name}");
        } else {
            assert_eq!(meta, from_jazzy, "{topic}: rosbags' Jazzy store");
        }
        seen += 1;
    }
    assert_eq!(seen, topics.len(), "{out}");
}
