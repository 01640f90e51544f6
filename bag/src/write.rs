//! [`BagWriter`]: MCAP in the rosbag2 profile.
//!
//! Chunks are written straight to the file (no user-space buffer in between), so
//! once a chunk is finished it is on disk: a recorder killed mid-scan leaves a file
//! whose finished chunks a linear reader (and `linematch bag recover`) reads; only
//! the chunk in progress is lost. [`BagWriter::flush`] finishes the chunk early
//! (the recorder does it at the end of each scan).

use std::collections::{BTreeMap, HashMap};
use std::fs::{File, OpenOptions};
use std::path::{Path, PathBuf};
use std::str::FromStr;

use crate::{
    definition, BagError, QosDesc, MESSAGE_ENCODING, PROFILE, QOS_KEY, SCHEMA_ENCODING,
    TYPE_HASH_KEY,
};

/// Chunk compression.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compression {
    None,
    Lz4,
    #[default]
    Zstd,
}

impl FromStr for Compression {
    type Err = BagError;
    fn from_str(s: &str) -> Result<Self, BagError> {
        match s {
            "none" => Ok(Compression::None),
            "lz4" => Ok(Compression::Lz4),
            "zstd" => Ok(Compression::Zstd),
            o => Err(BagError::Invalid(format!(
                "compression `{o}`: expected none, lz4 or zstd"
            ))),
        }
    }
}

impl Compression {
    fn mcap(self) -> Option<mcap::Compression> {
        match self {
            Compression::None => None,
            Compression::Lz4 => Some(mcap::Compression::Lz4),
            Compression::Zstd => Some(mcap::Compression::Zstd),
        }
    }
}

/// How a bag is written.
#[derive(Clone, Debug, PartialEq)]
pub struct WriteOptions {
    pub compression: Compression,
    /// Target uncompressed chunk size; a chunk is finished when it grows past it.
    pub chunk_size_bytes: u64,
    /// Start a new file when the message data of the current one passes this (0 = never).
    pub split_size_bytes: u64,
    /// Start a new file when its messages span this much log time (0 = never).
    pub split_duration_ns: u64,
    /// Replace an existing file instead of refusing to.
    pub overwrite: bool,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions {
            compression: Compression::Zstd,
            chunk_size_bytes: 4 << 20,
            split_size_bytes: 0,
            split_duration_ns: 0,
            overwrite: false,
        }
    }
}

/// A topic of the bag (index into [`BagWriter`]'s topics, stable across split files).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct TopicId(usize);

struct TopicSpec {
    topic: String,
    type_name: String,
    schema: String,
    metadata: BTreeMap<String, String>,
}

struct OpenFile {
    path: PathBuf,
    writer: mcap::Writer<File>,
    channels: HashMap<usize, u16>,
    first_log_ns: Option<u64>,
    data_bytes: u64,
}

/// Writes a bag, possibly split over several files.
pub struct BagWriter {
    base: PathBuf,
    options: WriteOptions,
    topics: Vec<TopicSpec>,
    sequence: Vec<u32>,
    file: Option<OpenFile>,
    files: Vec<PathBuf>,
    failed: Option<String>,
    messages: u64,
}

impl BagWriter {
    /// Creates the first file. With a split option the files are `STEM_0.mcap`,
    /// `STEM_1.mcap`, … beside `path`; without, `path` itself. An existing file is an
    /// error unless `overwrite`.
    pub fn create(path: &Path, options: WriteOptions) -> Result<BagWriter, BagError> {
        if options.chunk_size_bytes == 0 {
            return Err(BagError::Invalid("chunk size must be > 0".into()));
        }
        let mut w = BagWriter {
            base: path.to_path_buf(),
            options,
            topics: Vec::new(),
            sequence: Vec::new(),
            file: None,
            files: Vec::new(),
            failed: None,
            messages: 0,
        };
        w.open_next()?;
        Ok(w)
    }

    fn split(&self) -> bool {
        self.options.split_size_bytes > 0 || self.options.split_duration_ns > 0
    }

    fn next_path(&self) -> PathBuf {
        if !self.split() {
            return self.base.clone();
        }
        let stem = self
            .base
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        self.base
            .with_file_name(format!("{stem}_{}.mcap", self.files.len()))
    }

    fn open_next(&mut self) -> Result<(), BagError> {
        let path = self.next_path();
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            std::fs::create_dir_all(parent).map_err(|e| BagError::io(parent, e))?;
        }
        let mut oo = OpenOptions::new();
        oo.write(true).read(true);
        if self.options.overwrite {
            oo.create(true).truncate(true);
        } else {
            oo.create_new(true);
        }
        let file = oo.open(&path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                BagError::Invalid(format!("{}: exists (refusing to overwrite a recording; choose another name or remove it)", path.display()))
            } else {
                BagError::io(&path, e)
            }
        })?;
        let opts = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(concat!("linematch-bag ", env!("CARGO_PKG_VERSION")))
            .compression(self.options.compression.mcap())
            .chunk_size(Some(self.options.chunk_size_bytes));
        let writer = opts.create(file).map_err(|e| BagError::Write {
            path: path.clone(),
            reason: e.to_string(),
        })?;
        let mut f = OpenFile {
            path: path.clone(),
            writer,
            channels: HashMap::new(),
            first_log_ns: None,
            data_bytes: 0,
        };
        for (i, t) in self.topics.iter().enumerate() {
            let id = add_channel(&mut f, t)?;
            f.channels.insert(i, id);
        }
        self.files.push(path);
        self.file = Some(f);
        Ok(())
    }

    /// Adds a topic of a type [`msgs`] knows, with the QoS its publisher offers.
    /// Its channel's metadata holds `offered_qos_profiles` and, as rosbag2 (Jazzy
    /// and later) writes it, `topic_type_hash`: the type's RIHS01 hash
    /// ([`msgs::type_hash`]).
    pub fn add_topic(
        &mut self,
        topic: &str,
        type_name: &str,
        qos: &QosDesc,
    ) -> Result<TopicId, BagError> {
        if let Some(i) = self.topics.iter().position(|t| t.topic == topic) {
            return if self.topics[i].type_name == type_name {
                Ok(TopicId(i))
            } else {
                Err(BagError::Topic {
                    topic: topic.into(),
                    reason: format!(
                        "already recorded as {}, not {type_name}",
                        self.topics[i].type_name
                    ),
                })
            };
        }
        let def = definition(type_name).ok_or_else(|| BagError::UnknownType(type_name.into()))?;
        let hash = msgs::type_hash::type_hash(def).map_err(|e| BagError::Topic {
            topic: topic.into(),
            reason: e.to_string(),
        })?;
        let mut metadata = BTreeMap::new();
        metadata.insert(
            QOS_KEY.to_string(),
            QosDesc::to_yaml(std::slice::from_ref(qos))?,
        );
        metadata.insert(TYPE_HASH_KEY.to_string(), hash.to_string());
        let spec = TopicSpec {
            topic: topic.into(),
            type_name: type_name.into(),
            schema: msgs::ros2msg_schema(def),
            metadata,
        };
        let f = self
            .file
            .as_mut()
            .ok_or_else(|| BagError::Invalid("bag already finished".into()))?;
        let id = add_channel(f, &spec)?;
        let i = self.topics.len();
        f.channels.insert(i, id);
        self.topics.push(spec);
        self.sequence.push(0);
        Ok(TopicId(i))
    }

    /// Writes one message: `cdr` is the wire payload (encapsulation header + CDR),
    /// times in nanoseconds since the epoch (log: when received; publish: the
    /// publisher's source time).
    pub fn write(
        &mut self,
        topic: TopicId,
        log_time_ns: u64,
        publish_time_ns: u64,
        cdr: &[u8],
    ) -> Result<(), BagError> {
        if let Some(reason) = &self.failed {
            return Err(BagError::Write {
                path: self.current_path(),
                reason: reason.clone(),
            });
        }
        if topic.0 >= self.topics.len() {
            return Err(BagError::Invalid(format!("unknown topic id {}", topic.0)));
        }
        if let Some(f) = &self.file {
            let too_big =
                self.options.split_size_bytes > 0 && f.data_bytes >= self.options.split_size_bytes;
            let too_long = self.options.split_duration_ns > 0
                && f.first_log_ns.is_some_and(|t0| {
                    log_time_ns.saturating_sub(t0) >= self.options.split_duration_ns
                });
            if too_big || too_long {
                self.close_current()?;
                self.open_next()?;
            }
        }
        let seq = self.sequence[topic.0];
        self.sequence[topic.0] = seq.wrapping_add(1);
        let f = self
            .file
            .as_mut()
            .ok_or_else(|| BagError::Invalid("bag already finished".into()))?;
        let channel_id = *f
            .channels
            .get(&topic.0)
            .ok_or_else(|| BagError::Invalid("topic without channel".into()))?;
        let header = mcap::records::MessageHeader {
            channel_id,
            sequence: seq,
            log_time: log_time_ns,
            publish_time: publish_time_ns,
        };
        if let Err(e) = f.writer.write_to_known_channel(&header, cdr) {
            let reason = e.to_string();
            self.failed = Some(reason.clone());
            return Err(BagError::Write {
                path: f.path.clone(),
                reason,
            });
        }
        f.first_log_ns.get_or_insert(log_time_ns);
        f.data_bytes += cdr.len() as u64;
        self.messages += 1;
        Ok(())
    }

    /// Finishes the chunk in progress so everything written so far is on disk.
    pub fn flush(&mut self) -> Result<(), BagError> {
        if self.failed.is_some() {
            return Ok(());
        }
        if let Some(f) = self.file.as_mut() {
            if let Err(e) = f.writer.flush() {
                self.failed = Some(e.to_string());
                return Err(BagError::Write {
                    path: f.path.clone(),
                    reason: e.to_string(),
                });
            }
        }
        Ok(())
    }

    fn close_current(&mut self) -> Result<(), BagError> {
        if let Some(mut f) = self.file.take() {
            f.writer.finish().map_err(|e| BagError::Write {
                path: f.path.clone(),
                reason: e.to_string(),
            })?;
        }
        Ok(())
    }

    fn current_path(&self) -> PathBuf {
        self.file
            .as_ref()
            .map_or_else(|| self.base.clone(), |f| f.path.clone())
    }

    /// Messages written.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// The files written so far.
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// Writes an MCAP Metadata record (`name`, string pairs) into the current file,
    /// e.g. the recorder's per-scan account of what it received.
    pub fn write_metadata(
        &mut self,
        name: &str,
        values: BTreeMap<String, String>,
    ) -> Result<(), BagError> {
        if self.failed.is_some() {
            return Ok(());
        }
        let Some(f) = self.file.as_mut() else {
            return Ok(());
        };
        let record = mcap::records::Metadata {
            name: name.to_string(),
            metadata: values,
        };
        f.writer
            .write_metadata(&record)
            .map_err(|e| BagError::Write {
                path: f.path.clone(),
                reason: e.to_string(),
            })
    }

    /// Writes the summary and closes the (last) file; returns every file.
    pub fn finish(mut self) -> Result<Vec<PathBuf>, BagError> {
        if let Some(reason) = self.failed.take() {
            return Err(BagError::Write {
                path: self.current_path(),
                reason,
            });
        }
        self.close_current()?;
        Ok(std::mem::take(&mut self.files))
    }
}

fn add_channel(f: &mut OpenFile, t: &TopicSpec) -> Result<u16, BagError> {
    let w = |e: mcap::McapError| BagError::Write {
        path: f.path.clone(),
        reason: e.to_string(),
    };
    let schema = f
        .writer
        .add_schema(&t.type_name, SCHEMA_ENCODING, t.schema.as_bytes())
        .map_err(w)?;
    let w = |e: mcap::McapError| BagError::Write {
        path: f.path.clone(),
        reason: e.to_string(),
    };
    f.writer
        .add_channel(schema, &t.topic, MESSAGE_ENCODING, &t.metadata)
        .map_err(w)
}
