//! `bag_recorder`: records topics into an MCAP bag (rosbag2 profile, see the `bag`
//! crate). The logic here is DDS-free: [`Recorder::on_message`] takes a CDR payload
//! with its times; the executable (`nodes/src/bin/bag_recorder.rs`) subscribes.
//!
//! The bag's chunk in progress is finished at every scan's COMPLETE event, so a
//! recorder killed after a scan has that whole scan on disk; SIGINT/SIGTERM close
//! the file properly.
//!
//! A recording says what it missed ([`super::scan_ledger`]): for each scan that
//! ended, the recorder waits up to `product_wait_s` for that scan's products among
//! the recorded topics (rough and refined flow, cloud, mesh, marker), also when
//! asked to stop, and then writes an MCAP Metadata record `linematch_scans` (per
//! scan: `ok`, or the products it never received and the per-frame topics it
//! has fewer of than the scan's frame pairs) and says the same on stderr and
//! `/diagnostics`. It never stops silently short.

use std::path::PathBuf;

use msgs::linematch_msgs::ScanEvent;
use msgs::RosMessage;
use serde::{Deserialize, Serialize};

use super::msg_types::known_type;
use super::params::{NodeParams, ParamSpec, Range};
use super::qos::qos_desc_for;
use super::scan_ledger::{header_stamp_ns, FrameTopic, Missing, Product, ScanLedger};
use super::{topics, NodeError};

/// Parameters of `bag_recorder`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecorderParams {
    pub output: String,
    pub topics: String,
    pub compression: String,
    pub chunk_size_kib: f64,
    pub split_size_mib: f64,
    pub split_duration_s: f64,
    pub overwrite: bool,
    pub scans: u32,
    pub linger_s: f64,
    pub product_wait_s: f64,
}

impl Default for RecorderParams {
    fn default() -> Self {
        RecorderParams {
            output: "out/bags/scan.mcap".into(),
            topics: String::new(),
            compression: "zstd".into(),
            chunk_size_kib: 4096.0,
            split_size_mib: 0.0,
            split_duration_s: 0.0,
            overwrite: false,
            scans: 0,
            linger_s: 0.5,
            product_wait_s: 30.0,
        }
    }
}

impl NodeParams for RecorderParams {
    const NODE: &'static str = "bag_recorder";
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "output", description: "MCAP file to write (with a split option: OUTPUT_0.mcap, OUTPUT_1.mcap, … beside it); an existing file is refused unless overwrite", unit: "path", range: Range::Any },
            ParamSpec { name: "topics", description: "comma-separated topics to record (relative to the namespace or absolute; a topic outside the suite as NAME=pkg/msg/Type); empty = everything the suite publishes except the ground truth (ground_truth/flow, ground_truth/mesh: name them to record them)", unit: "-", range: Range::Any },
            ParamSpec { name: "compression", description: "chunk compression", unit: "-", range: Range::Choice(&["none", "lz4", "zstd"]) },
            ParamSpec { name: "chunk_size_kib", description: "target uncompressed chunk size; a chunk is also finished at each scan's COMPLETE", unit: "KiB", range: Range::Num(1.0, 1048576.0) },
            ParamSpec { name: "split_size_mib", description: "start a new file after this much message data, 0 = never", unit: "MiB", range: Range::Num(0.0, 1e7) },
            ParamSpec { name: "split_duration_s", description: "start a new file after this much log time, 0 = never", unit: "s", range: Range::Num(0.0, 1e7) },
            ParamSpec { name: "overwrite", description: "replace an existing output file", unit: "bool", range: Range::Any },
            ParamSpec { name: "scans", description: "stop after this many scans have ended on scan_events (COMPLETE, or line_matcher's ABORT) and their products are recorded, 0 = record until SIGINT", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "linger_s", description: "keep recording this long after the last scan (late messages such as the mesh)", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "product_wait_s", description: "after a scan ends (and when asked to stop), longest wait for its products (flows, cloud, mesh, marker) among the recorded topics; what has not come by then is reported missing in the bag's metadata, on stderr and /diagnostics", unit: "s", range: Range::Num(0.0, 3600.0) },
        ];
        S
    }
}

/// What the suite publishes (relative names in its namespace, or absolute) and the
/// types: the recorder's default topic list.
pub const SUITE_TOPICS: &[(&str, &str)] = &[
    (topics::TF_STATIC, msgs::tf2_msgs::TFMessage::TYPE_NAME),
    (topics::LEFT_INFO, msgs::sensor_msgs::CameraInfo::TYPE_NAME),
    (topics::RIGHT_INFO, msgs::sensor_msgs::CameraInfo::TYPE_NAME),
    (
        topics::PROJECTOR_INFO,
        msgs::sensor_msgs::CameraInfo::TYPE_NAME,
    ),
    (topics::SCAN_EVENTS, ScanEvent::TYPE_NAME),
    (topics::LEFT_TEXTURE, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::RIGHT_TEXTURE, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::LEFT_IMAGE, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::RIGHT_IMAGE, msgs::sensor_msgs::Image::TYPE_NAME),
    (
        topics::FRAME_INFO,
        msgs::linematch_msgs::FrameInfo::TYPE_NAME,
    ),
    (topics::FLOW_ROUGH, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::FLOW_REFINED, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::POINTS, msgs::sensor_msgs::PointCloud2::TYPE_NAME),
    (
        topics::VERDICT,
        msgs::linematch_msgs::InspectionVerdict::TYPE_NAME,
    ),
    (topics::DEVIATION, msgs::sensor_msgs::PointCloud2::TYPE_NAME),
    (topics::MESH, msgs::shape_msgs::Mesh::TYPE_NAME),
    (
        topics::MESH_MARKER,
        msgs::visualization_msgs::Marker::TYPE_NAME,
    ),
    (
        topics::DIAGNOSTICS,
        msgs::diagnostic_msgs::DiagnosticArray::TYPE_NAME,
    ),
];

/// Topics of the suite recorded only when `topics` names them: a scan's ground
/// truth (per scan 11.1 MB of flow at full size, and the reference mesh as three
/// points per triangle: 10.6 MB for the gnome's 146,688 triangles at any scale;
/// about the frames of 8 line positions at full size).
pub const GROUND_TRUTH_TOPICS: &[(&str, &str)] = &[
    (topics::GT_FLOW, msgs::sensor_msgs::Image::TYPE_NAME),
    (topics::GT_MESH, msgs::visualization_msgs::Marker::TYPE_NAME),
];

/// One recorded topic: absolute name, type, the QoS to subscribe and record with.
#[derive(Clone, Debug, PartialEq)]
pub struct RecordedTopic {
    pub name: String,
    pub type_name: String,
    pub qos: bag::QosDesc,
}

/// The topics `params.topics` names, resolved by `resolve` (the node's namespace
/// and remappings).
pub fn recorded_topics(
    params: &RecorderParams,
    resolve: impl Fn(&str) -> String,
) -> Result<Vec<RecordedTopic>, NodeError> {
    let entries: Vec<String> = if params.topics.trim().is_empty() {
        SUITE_TOPICS.iter().map(|(t, _)| t.to_string()).collect()
    } else {
        params
            .topics
            .split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect()
    };
    let mut out: Vec<RecordedTopic> = Vec::new();
    for e in entries {
        let (name, given_type) = match e.split_once('=') {
            Some((n, t)) => (n.trim().to_string(), Some(t.trim().to_string())),
            None => (e.clone(), None),
        };
        let full = resolve(&name);
        let suite = SUITE_TOPICS
            .iter()
            .chain(GROUND_TRUTH_TOPICS)
            .find(|(t, _)| resolve(t) == full);
        let type_name = match (given_type, suite) {
            (Some(t), _) => t,
            (None, Some((_, t))) => t.to_string(),
            (None, None) => {
                return Err(NodeError::param(
                    "topics",
                    format!(
                    "`{name}` is not a topic of the suite: give its type as {name}=pkg/msg/Type"
                ),
                ))
            }
        };
        if !known_type(&type_name) {
            return Err(NodeError::param(
                "topics",
                format!("`{name}`: type `{type_name}` is not among linematch-msgs' types"),
            ));
        }
        let qos = suite.map_or_else(|| bag::QosDesc::reliable(64), |(t, _)| qos_desc_for(t));
        if out.iter().any(|t| t.name == full) {
            continue;
        }
        out.push(RecordedTopic {
            name: full,
            type_name,
            qos,
        });
    }
    Ok(out)
}

/// The recorder's logic.
pub struct Recorder {
    pub params: RecorderParams,
    writer: Option<bag::BagWriter>,
    ids: Vec<bag::TopicId>,
    scan_events: Option<usize>,
    /// The product each recorded topic carries, if any.
    products: Vec<Option<Product>>,
    /// The per-frame topic each recorded topic is, if any.
    frames: Vec<Option<FrameTopic>>,
    topics: Vec<RecordedTopic>,
    ledger: ScanLedger,
    /// Recording stopped by a write error (the file keeps every finished chunk).
    pub failed: Option<String>,
}

impl Recorder {
    /// Creates the bag and its channels.
    pub fn new(params: RecorderParams, topics: Vec<RecordedTopic>) -> Result<Recorder, NodeError> {
        let compression: bag::Compression = params
            .compression
            .parse()
            .map_err(|e: bag::BagError| NodeError::param("compression", e.to_string()))?;
        let opts = bag::WriteOptions {
            compression,
            chunk_size_bytes: (params.chunk_size_kib * 1024.0) as u64,
            split_size_bytes: (params.split_size_mib * 1024.0 * 1024.0) as u64,
            split_duration_ns: (params.split_duration_s * 1e9) as u64,
            overwrite: params.overwrite,
        };
        if params.output.is_empty() {
            return Err(NodeError::param("output", "no output file"));
        }
        let mut writer = bag::BagWriter::create(std::path::Path::new(&params.output), opts)
            .map_err(|e| NodeError::param("output", e.to_string()))?;
        let mut ids = Vec::new();
        for t in &topics {
            ids.push(
                writer
                    .add_topic(&t.name, &t.type_name, &t.qos)
                    .map_err(|e| NodeError::param("topics", e.to_string()))?,
            );
        }
        let scan_events = topics.iter().position(|t| {
            t.type_name == ScanEvent::TYPE_NAME && t.name.ends_with(topics::SCAN_EVENTS)
        });
        let products: Vec<Option<Product>> =
            topics.iter().map(|t| Product::of_topic(&t.name)).collect();
        let mut expected: Vec<Product> = products.iter().flatten().copied().collect();
        expected.sort();
        expected.dedup();
        let frames: Vec<Option<FrameTopic>> = topics
            .iter()
            .map(|t| FrameTopic::of_topic(&t.name))
            .collect();
        let mut frame_topics: Vec<FrameTopic> = frames.iter().flatten().copied().collect();
        frame_topics.sort();
        frame_topics.dedup();
        Ok(Recorder {
            params,
            writer: Some(writer),
            ids,
            scan_events,
            products,
            frames,
            topics,
            ledger: ScanLedger::new(expected).with_frames(frame_topics),
            failed: None,
        })
    }

    /// The recorded topics (index = the `topic` argument of [`Recorder::on_message`]).
    pub fn topics(&self) -> &[RecordedTopic] {
        &self.topics
    }

    /// Records one message of topic `topic` received at `log_time_ns`, published at
    /// `publish_time_ns`. A write error stops the recording (returned once; the file
    /// keeps what was written before).
    pub fn on_message(
        &mut self,
        topic: usize,
        cdr: &[u8],
        log_time_ns: u64,
        publish_time_ns: u64,
    ) -> Result<(), NodeError> {
        if self.failed.is_some() {
            return Ok(());
        }
        let (Some(w), Some(&id)) = (self.writer.as_mut(), self.ids.get(topic)) else {
            return Ok(());
        };
        if let Err(e) = w.write(id, log_time_ns, publish_time_ns, cdr) {
            self.failed = Some(e.to_string());
            return Err(NodeError::other("recording", e.to_string()));
        }
        if let Some(p) = self.products.get(topic).copied().flatten() {
            self.ledger.on_product(p, header_stamp_ns(cdr));
        }
        if let Some(f) = self.frames.get(topic).copied().flatten() {
            self.ledger.on_frame(f, header_stamp_ns(cdr));
        }
        if Some(topic) == self.scan_events {
            if let Ok(ev) = msgs::from_cdr_payload::<ScanEvent>(cdr) {
                let stamp = ev.header.stamp.to_nanos();
                match ev.event {
                    ScanEvent::START => self.ledger.on_start(&ev.scan_id, stamp),
                    ScanEvent::COMPLETE => {
                        self.ledger.on_frames_announced(&ev.scan_id, ev.frame_count);
                        self.ledger.on_complete(&ev.scan_id, log_time_ns);
                        if let Err(e) = w.flush() {
                            self.failed = Some(e.to_string());
                            return Err(NodeError::other("recording", e.to_string()));
                        }
                    }
                    ScanEvent::ABORT => self.ledger.on_abort(&ev.scan_id, stamp, log_time_ns),
                    _ => {}
                }
            }
        }
        Ok(())
    }

    /// Finishes the chunk in progress, so that everything recorded so far is
    /// on disk in finished chunks (as at a scan's COMPLETE; a deactivated
    /// managed recorder). The bag is closed only by [`Recorder::close`].
    pub fn flush(&mut self) -> Result<(), NodeError> {
        if self.failed.is_some() {
            return Ok(());
        }
        if let Some(w) = self.writer.as_mut() {
            if let Err(e) = w.flush() {
                self.failed = Some(e.to_string());
                return Err(NodeError::other("recording", e.to_string()));
            }
        }
        Ok(())
    }

    /// Scans ended on `scan_events` (COMPLETE, or line_matcher's ABORT), each once.
    pub fn scans_complete(&self) -> u32 {
        self.ledger.scans_ended()
    }

    /// The ended scans whose products have not all been recorded yet.
    pub fn missing(&self) -> Vec<Missing> {
        self.ledger.missing()
    }

    /// Whether the wait for the ended scans' products is over at `now_ns` (the
    /// clock of `log_time_ns`): every product is in, or `product_wait_s` has passed
    /// since the last scan ended. (Frames a scan is short of do not hold it up:
    /// they are reported, [`Missing::frames`].)
    pub fn products_settled(&self, now_ns: u64) -> bool {
        let waited = self
            .ledger
            .last_end_ns()
            .is_none_or(|t| now_ns.saturating_sub(t) as f64 >= self.params.product_wait_s * 1e9);
        waited || self.ledger.missing().iter().all(|m| m.products.is_empty())
    }

    /// Whether `scans` scans are recorded (never with `scans` 0): ended, and
    /// their products in or waited for.
    pub fn done(&self, now_ns: u64) -> bool {
        self.params.scans > 0
            && self.ledger.scans_ended() >= self.params.scans
            && self.products_settled(now_ns)
    }

    /// Writes the per-scan account (`linematch_scans` metadata: scan id → `ok` or
    /// the missing products) into the bag; returns the missing ones.
    pub fn write_account(&mut self) -> Result<Vec<Missing>, NodeError> {
        let missing = self.ledger.missing();
        let mut values = std::collections::BTreeMap::new();
        for id in self.ledger.ended_ids() {
            let v = missing
                .iter()
                .find(|m| m.scan_id == id)
                .map_or_else(|| "ok".to_string(), |m| m.to_string());
            values.insert(id, v);
        }
        values.insert(
            "scans_aborted".into(),
            self.ledger.scans_aborted().to_string(),
        );
        if let Some(w) = self.writer.as_mut() {
            w.write_metadata("linematch_scans", values)
                .map_err(|e| NodeError::other("recording", e.to_string()))?;
        }
        Ok(missing)
    }

    /// Messages recorded.
    pub fn messages(&self) -> u64 {
        self.writer.as_ref().map_or(0, |w| w.messages())
    }

    /// Ends the recording as a node does: the per-scan account into the bag (a
    /// failure to write it is warned about and the bag still closed), a warning
    /// per scan short of a product, the bag closed, one summary line; `name` is
    /// the node's, for the log. Returns the messages written and what is missing.
    pub fn close(&mut self, name: &str) -> Result<(u64, Vec<Missing>), NodeError> {
        let n = self.messages();
        let missing = match self.write_account() {
            Ok(missing) => missing,
            Err(e) => {
                eprintln!("[{name}] warning: the per-scan account was not written: {e}");
                self.missing()
            }
        };
        for m in &missing {
            if m.products.is_empty() {
                eprintln!("[{name}] warning: the bag misses frames of {m}");
            } else {
                eprintln!(
                    "[{name}] warning: the bag misses products of {m} (waited {} s; product_wait_s)",
                    self.params.product_wait_s
                );
            }
        }
        let files = self.finish()?;
        let names: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
        eprintln!(
            "[{name}] wrote {n} messages ({} scans) to {}",
            self.scans_complete(),
            names.join(", ")
        );
        Ok((n, missing))
    }

    /// Closes the bag (summary, footer); returns its files.
    pub fn finish(&mut self) -> Result<Vec<PathBuf>, NodeError> {
        match self.writer.take() {
            Some(w) => {
                let files = w.files().to_vec();
                if self.failed.is_some() {
                    drop(w);
                    return Ok(files);
                }
                w.finish()
                    .map_err(|e| NodeError::other("closing the bag", e.to_string()))
            }
            None => Ok(Vec::new()),
        }
    }
}
