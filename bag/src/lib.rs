//! MCAP bags in the rosbag2 profile, without DDS: what `bag_recorder`,
//! `bag_player`, `stereo_capture` (source `bag`) and `linematch bag` share.
//!
//! | module | concept |
//! |---|---|
//! | [`write`] | [`BagWriter`]: `ros2` profile, `ros2msg` schemas with dependencies, `cdr` messages, `offered_qos_profiles`, `topic_type_hash`; compression, chunk size, split by size or duration |
//! | [`read`] | [`Bag`]: one linear pass over a file, complete or truncated, to messages with their topic, type, schema and QoS |
//! | [`info`] | [`BagInfo`]: topics, types, counts, duration, size (`linematch bag info`) |
//! | [`recover`] | [`recover()`]: rewrite what a truncated or damaged file holds into a valid bag |
//! | [`qos`] | [`QosDesc`]: the rosbag2 `offered_qos_profiles` YAML |
//! | [`play`] | [`Schedule`]: when each message of a replay is due (original timing, rate factor, loop) |
//!
//! A message's payload is the CDR the wire carries (`00 01 00 00` and little-endian
//! CDR, see [`msgs::cdr`]); the schema of a type comes from [`msgs`]' definitions.
//!
//! ```
//! use bag::{BagWriter, WriteOptions, QosDesc, Bag};
//! use msgs::{RosMessage, std_msgs::Header, builtin_interfaces::Time};
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("t.mcap");
//! let mut w = BagWriter::create(&path, WriteOptions::default()).unwrap();
//! let t = w.add_topic("/h", Header::TYPE_NAME, &QosDesc::reliable(4)).unwrap();
//! let h = Header::new(Time { sec: 1, nanosec: 2 }, "f");
//! w.write(t, 1_000, 1_000, &msgs::to_cdr_payload(&h).unwrap()).unwrap();
//! w.finish().unwrap();
//! let bag = Bag::open(&path).unwrap();
//! assert_eq!(bag.messages.len(), 1);
//! assert_eq!(bag.decode::<Header>(&bag.messages[0]).unwrap(), h);
//! ```

pub mod error;
pub mod info;
pub mod play;
pub mod qos;
pub mod read;
pub mod recover;
pub mod write;

pub use error::BagError;
pub use info::{BagInfo, TopicInfo};
pub use play::{Pace, Schedule};
pub use qos::QosDesc;
pub use read::{Bag, BagMessage, Topic};
pub use recover::{recover, RecoverReport};
pub use write::{BagWriter, Compression, TopicId, WriteOptions};

/// The MCAP header profile of rosbag2.
pub const PROFILE: &str = "ros2";
/// Schema encoding of rosbag2.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// Message encoding of rosbag2.
pub const MESSAGE_ENCODING: &str = "cdr";
/// The channel metadata key of the publishers' QoS.
pub const QOS_KEY: &str = "offered_qos_profiles";
/// The channel metadata key of the type's RIHS01 hash (REP 2011), as rosbag2's
/// MCAP storage plugin writes it since Jazzy (`rosbag2_storage_mcap`,
/// `MCAPStorage::create_topic`: `channel.metadata.emplace("topic_type_hash",
/// topic.type_description_hash)`).
pub const TYPE_HASH_KEY: &str = "topic_type_hash";

/// The definition of a message type by its full name (`sensor_msgs/msg/Image`), among
/// the types [`msgs`] knows.
pub fn definition(type_name: &str) -> Option<&'static msgs::MessageDefinition> {
    msgs::all_definitions()
        .into_iter()
        .find(|d| d.type_name == type_name)
}
