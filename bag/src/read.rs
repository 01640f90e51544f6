//! [`Bag`]: one linear pass over an MCAP file to its messages.
//!
//! The pass reads what the file holds up to its end or to the first damaged
//! record: a bag whose recorder was killed mid-chunk opens with every finished
//! chunk's messages and [`Bag::damage`] saying where reading stopped.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;
use msgs::RosMessage;

use crate::{definition, BagError, QosDesc, MESSAGE_ENCODING, QOS_KEY, SCHEMA_ENCODING};

/// One topic (MCAP channel) of a bag.
#[derive(Clone, Debug, PartialEq)]
pub struct Topic {
    pub name: String,
    /// Full type name (the schema's name), e.g. `sensor_msgs/msg/Image`.
    pub type_name: String,
    /// The schema text the bag carries (`ros2msg` in rosbag2 bags).
    pub schema_text: String,
    /// The schema's encoding as written (`ros2msg`).
    pub schema_encoding: String,
    /// The channel's message encoding as written (`cdr`).
    pub message_encoding: String,
    /// The channel's metadata as written (`offered_qos_profiles`, …).
    pub metadata: std::collections::BTreeMap<String, String>,
    /// The publishers' QoS (`offered_qos_profiles`; empty when the bag has none).
    pub qos: Vec<QosDesc>,
    /// Messages read.
    pub count: u64,
    /// Why messages of this topic cannot be decoded with linematch-msgs' types
    /// (unknown type, another encoding, a schema that disagrees); `None` when they can.
    pub unusable: Option<String>,
}

/// One message.
#[derive(Clone, Debug, PartialEq)]
pub struct BagMessage {
    /// Index into [`Bag::topics`].
    pub topic: usize,
    pub sequence: u32,
    pub log_time_ns: u64,
    pub publish_time_ns: u64,
    /// The CDR payload (encapsulation header + little-endian CDR).
    pub data: Vec<u8>,
}

/// A bag read into memory.
#[derive(Clone, Debug)]
pub struct Bag {
    pub path: PathBuf,
    pub profile: String,
    pub library: String,
    pub topics: Vec<Topic>,
    /// In file order (log-time order for bags written by a recorder).
    pub messages: Vec<BagMessage>,
    /// Where and why reading stopped before the end of a complete file.
    pub damage: Option<String>,
    /// File size.
    pub size_bytes: u64,
}

/// The MCAP magic that starts (and ends) a file.
pub const MAGIC: &[u8] = b"\x89MCAP0\r\n";

impl Bag {
    /// Reads `path`. Errors: unreadable, or not MCAP at all. A damaged tail is not an
    /// error: see [`Bag::damage`].
    pub fn open(path: &Path) -> Result<Bag, BagError> {
        let bytes = std::fs::read(path).map_err(|e| BagError::io(path, e))?;
        Bag::from_bytes(path, &bytes)
    }

    /// Like [`Bag::open`], but a bag without messages is an error.
    pub fn open_nonempty(path: &Path) -> Result<Bag, BagError> {
        let b = Bag::open(path)?;
        if b.messages.is_empty() {
            return Err(match b.damage {
                Some(d) => BagError::Format {
                    path: path.into(),
                    reason: format!("no readable message ({d})"),
                },
                None => BagError::Empty { path: path.into() },
            });
        }
        Ok(b)
    }

    /// Reads a bag held in memory (`path` names it in messages).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Bag, BagError> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            let reason = if bytes.is_empty() {
                "the file is empty".to_string()
            } else {
                "it does not start with the MCAP magic".to_string()
            };
            return Err(BagError::NotMcap {
                path: path.into(),
                reason,
            });
        }
        let mut bag = Bag {
            path: path.into(),
            profile: String::new(),
            library: String::new(),
            topics: Vec::new(),
            messages: Vec::new(),
            damage: None,
            size_bytes: bytes.len() as u64,
        };
        let reader = ChunkFlattener::new_with_options(bytes, Options::IgnoreEndMagic.into())
            .map_err(|e| BagError::NotMcap {
                path: path.into(),
                reason: e.to_string(),
            })?;
        let mut schemas: HashMap<u16, (String, String, String)> = HashMap::new();
        let mut channels: HashMap<u16, usize> = HashMap::new();
        let mut records = 0u64;
        for rec in reader {
            let rec = match rec {
                Ok(r) => r,
                Err(e) => {
                    bag.damage = Some(format!(
                        "reading stopped after {records} records and {} messages: {e}",
                        bag.messages.len()
                    ));
                    break;
                }
            };
            records += 1;
            match rec {
                Record::Header(h) => {
                    bag.profile = h.profile;
                    bag.library = h.library;
                }
                Record::Schema { header, data } => {
                    schemas.insert(
                        header.id,
                        (
                            header.name,
                            header.encoding,
                            String::from_utf8_lossy(&data).into_owned(),
                        ),
                    );
                }
                Record::Channel(c) => {
                    if channels.contains_key(&c.id) {
                        continue;
                    }
                    let (type_name, schema_encoding, schema_text) =
                        schemas.get(&c.schema_id).cloned().unwrap_or_default();
                    let qos = c
                        .metadata
                        .get(QOS_KEY)
                        .map(|y| QosDesc::from_yaml(y))
                        .transpose();
                    let (qos, qos_err) = match qos {
                        Ok(q) => (q.unwrap_or_default(), None),
                        Err(e) => (Vec::new(), Some(e.to_string())),
                    };
                    let unusable = if c.schema_id == 0 || type_name.is_empty() {
                        Some("the channel has no schema".to_string())
                    } else if schema_encoding != SCHEMA_ENCODING {
                        Some(format!(
                            "schema encoding `{schema_encoding}`, not {SCHEMA_ENCODING}"
                        ))
                    } else if c.message_encoding != MESSAGE_ENCODING {
                        Some(format!(
                            "message encoding `{}`, not {MESSAGE_ENCODING}",
                            c.message_encoding
                        ))
                    } else {
                        match definition(&type_name) {
                            None => Some(format!("unknown message type `{type_name}`")),
                            Some(def) => schema_difference(
                                &schema_text,
                                &msgs::ros2msg_schema(def),
                                &type_name,
                            )
                            .map(|d| {
                                format!(
                                    "its schema disagrees with linematch-msgs' {type_name}: {d}"
                                )
                            }),
                        }
                    }
                    .or(qos_err.map(|e| format!("bad QoS metadata: {e}")));
                    let i = bag.topics.len();
                    bag.topics.push(Topic {
                        name: c.topic,
                        type_name,
                        schema_text,
                        schema_encoding,
                        message_encoding: c.message_encoding,
                        metadata: c.metadata,
                        qos,
                        count: 0,
                        unusable,
                    });
                    channels.insert(c.id, i);
                }
                Record::Message { header, data } => {
                    let Some(&i) = channels.get(&header.channel_id) else {
                        bag.damage = Some(format!(
                            "message on unknown channel {} (record {records})",
                            header.channel_id
                        ));
                        break;
                    };
                    bag.topics[i].count += 1;
                    bag.messages.push(BagMessage {
                        topic: i,
                        sequence: header.sequence,
                        log_time_ns: header.log_time,
                        publish_time_ns: header.publish_time,
                        data: data.into_owned(),
                    });
                }
                _ => {}
            }
        }
        Ok(bag)
    }

    /// The topic a message is on.
    pub fn topic_of(&self, m: &BagMessage) -> &Topic {
        &self.topics[m.topic]
    }

    /// The topic named `name`.
    pub fn topic(&self, name: &str) -> Option<&Topic> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// Decodes a message as `M`: an error when the topic is of another type, its
    /// schema disagrees, or the payload does not decode.
    pub fn decode<M: RosMessage>(&self, m: &BagMessage) -> Result<M, BagError> {
        let t = self.topic_of(m);
        if t.type_name != M::TYPE_NAME {
            return Err(BagError::Topic {
                topic: t.name.clone(),
                reason: format!("holds {}, not {}", t.type_name, M::TYPE_NAME),
            });
        }
        if let Some(u) = &t.unusable {
            return Err(BagError::Topic {
                topic: t.name.clone(),
                reason: u.clone(),
            });
        }
        msgs::from_cdr_payload::<M>(&m.data).map_err(|e| BagError::Topic {
            topic: t.name.clone(),
            reason: format!(
                "message {} does not decode as {}: {e}",
                m.sequence,
                M::TYPE_NAME
            ),
        })
    }

    /// Log time of the first and last message.
    pub fn time_range_ns(&self) -> Option<(u64, u64)> {
        let lo = self.messages.iter().map(|m| m.log_time_ns).min()?;
        let hi = self.messages.iter().map(|m| m.log_time_ns).max()?;
        Some((lo, hi))
    }
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
];

/// A field's type with its package: `Vector3` in `geometry_msgs` is
/// `geometry_msgs/Vector3`, `pkg/msg/T` is `pkg/T`; primitives (with their array
/// and bound suffixes) stay as they are.
fn qualify(ty: &str, package: &str) -> String {
    let ty = ty.replace("/msg/", "/");
    let base_end = ty.find(['[', '<']).unwrap_or(ty.len());
    let (base, suffix) = ty.split_at(base_end);
    if base.contains('/') || PRIMITIVES.contains(&base) || package.is_empty() {
        ty.clone()
    } else {
        format!("{package}/{base}{suffix}")
    }
}

/// The definitions of a `ros2msg` schema, normalised: per type (`""` for the main
/// one, of package `package`), its field and constant lines without comments and
/// extra spaces, field types qualified with their package.
fn normalise(schema: &str, package: &str) -> HashMap<String, Vec<String>> {
    let mut out: HashMap<String, Vec<String>> = HashMap::new();
    let mut current = String::new();
    let mut pkg = package.to_string();
    for line in schema.lines() {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        if l.len() >= 8 && l.chars().all(|c| c == '=') {
            continue;
        }
        if let Some(name) = l.strip_prefix("MSG:") {
            current = name.trim().replace("/msg/", "/");
            pkg = current.split('/').next().unwrap_or("").to_string();
            out.entry(current.clone()).or_default();
            continue;
        }
        // Constants `uint8 OK = 0` and `uint8 OK=0` are the same.
        let norm = match l.split_once('=') {
            Some((lhs, rhs)) => format!(
                "{}={}",
                lhs.split_whitespace().collect::<Vec<_>>().join(" "),
                rhs.trim()
            ),
            None => {
                // `type name [default]`: a default value is not on the wire.
                let mut w = l.split_whitespace();
                let ty = w.next().unwrap_or("");
                format!("{} {}", qualify(ty, &pkg), w.next().unwrap_or(""))
            }
        };
        out.entry(current.clone()).or_default().push(norm);
    }
    out
}

/// Where schema `a` (from a bag) and `b` (ours) differ, or `None` when they define
/// the same fields and constants (comments, blank lines, spacing and the order of
/// dependencies aside, default values aside, and `Vector3` = `geometry_msgs/Vector3`
/// inside `geometry_msgs`) of type `type_name`. Dependencies that `a` does not carry are not a difference
/// (a reader may know them from a type store).
pub fn schema_difference(a: &str, b: &str, type_name: &str) -> Option<String> {
    let package = type_name.split('/').next().unwrap_or("");
    let (na, nb) = (normalise(a, package), normalise(b, package));
    let main_a = na.get("").cloned().unwrap_or_default();
    let main_b = nb.get("").cloned().unwrap_or_default();
    if main_a != main_b {
        return Some(first_difference("the message", &main_a, &main_b));
    }
    for (name, lines) in &na {
        if name.is_empty() {
            continue;
        }
        match nb.get(name) {
            Some(ours) if ours != lines => return Some(first_difference(name, lines, ours)),
            _ => {}
        }
    }
    None
}

fn first_difference(what: &str, a: &[String], b: &[String]) -> String {
    for i in 0..a.len().max(b.len()) {
        let (x, y) = (a.get(i), b.get(i));
        if x != y {
            return format!(
                "{what}, line {}: bag has `{}`, ours `{}`",
                i + 1,
                x.map_or("(nothing)", |s| s.as_str()),
                y.map_or("(nothing)", |s| s.as_str())
            );
        }
    }
    format!("{what} differs")
}
