//! The suite's nodes: pure step functions, and the DDS runtime that runs them.
//!
//! **Steps** (no DDS: tests drive them directly): `stereo_capture`,
//! `line_matcher`, `gan_refiner`, `mesh_publisher`, `inspector`, `calibrator`,
//! `bag_recorder`, `bag_player`, with `chain` (the container's in-process
//! hand-off), `ground_truth`, `input_deadlines`, `lifecycle`, `scan_ledger`,
//! `sim_scene`; and what they share: each node's parameters ([`params`]: the
//! struct, YAML, `--help`), outgoing messages ([`Out`], [`Msg`]), topic names
//! ([`topics`]), their QoS table ([`qos`]), the message types by name
//! ([`msg_types`]), the executables' command line ([`node_args`]), drop
//! counters ([`Drops`]).
//! A step's inputs are `on_*` calls with a message (and, where it stamps
//! anything, the current time); its outputs are [`Out`] values.
//!
//! **DDS runtime** (ros2-client): [`dds`] (names, QoS, typed topics, service
//! mappings: the base, importing no other runtime module), [`ros`] (a running
//! node: participant, typed publishers, services), [`raw`] (topics of run-time
//! types), [`param_services`] and
//! [`param_table`], [`lifecycle_services`], [`managed`], [`scan_action`],
//! [`matcher_end`], [`capture_loop`], [`container`], [`hosted`], [`hosted_chain`], [`clock`], [`diagnostics`],
//! [`ground_truth_subs`], [`rig_subs`], [`wake`].
//! Imports run one way: the runtime uses the steps, never the reverse; and
//! inside the runtime no two modules import each other, even by way of others.

/// The message types the nodes publish, written once: each `Variant(Type)` of
/// [`Msg`]. `suite_messages!(m)` hands the list to the macro `m`; [`Msg`] with
/// its CDR encoding (here) and the typed publishers of [`ros`] are made from it,
/// so a new type is one line. (Defined before the modules so they can use it.)
macro_rules! suite_messages {
    ($m:ident) => {
        $m! {
            Image(msgs::sensor_msgs::Image),
            CameraInfo(msgs::sensor_msgs::CameraInfo),
            Tf(msgs::tf2_msgs::TFMessage),
            ScanEvent(msgs::linematch_msgs::ScanEvent),
            FrameInfo(msgs::linematch_msgs::FrameInfo),
            Cloud(msgs::sensor_msgs::PointCloud2),
            Mesh(msgs::shape_msgs::Mesh),
            Marker(msgs::visualization_msgs::Marker),
            Verdict(msgs::linematch_msgs::InspectionVerdict),
        }
    };
}

pub mod bag_player;
pub mod bag_recorder;
pub mod calibrator;
pub mod capture_loop;
pub mod chain;
pub mod clock;
pub mod container;
pub mod dds;
pub mod diagnostics;
pub mod gan_refiner;
pub mod hosted;
pub mod hosted_chain;
pub mod ground_truth;
pub mod ground_truth_subs;
pub mod input_deadlines;
pub mod inspector;
pub mod lifecycle;
pub mod lifecycle_services;
pub mod line_matcher;
pub mod managed;
pub mod matcher_end;
pub mod mesh_publisher;
pub mod node_args;
pub mod rig_subs;
#[macro_use]
pub mod msg_types;
pub mod param_services;
pub mod param_table;
pub mod params;
pub mod qos;
pub mod raw;
pub mod ros;
pub mod scan_action;
pub mod scan_ledger;
pub mod sim_scene;
pub mod stereo_capture;
pub mod wake;

use std::collections::BTreeMap;

use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};
use msgs::sensor_msgs::CameraInfo;
use msgs::tf2_msgs::TFMessage;

/// Topic names, relative to the node's namespace (default `/scanner`) unless absolute.
pub mod topics {
    pub const LEFT_IMAGE: &str = "left/image_raw";
    pub const RIGHT_IMAGE: &str = "right/image_raw";
    /// Every `preview_decimation`th frame pair again, best effort, for viewers.
    pub const LEFT_PREVIEW: &str = "left/image_preview";
    pub const RIGHT_PREVIEW: &str = "right/image_preview";
    pub const LEFT_TEXTURE: &str = "left/texture";
    pub const RIGHT_TEXTURE: &str = "right/texture";
    pub const LEFT_INFO: &str = "left/camera_info";
    pub const RIGHT_INFO: &str = "right/camera_info";
    pub const PROJECTOR_INFO: &str = "projector/camera_info";
    pub const FRAME_INFO: &str = "frame_info";
    pub const SCAN_EVENTS: &str = "scan_events";
    /// `line_matcher`'s end of every scan (`ScanEvent` COMPLETE or ABORT under
    /// the START stamp), which the capture's `~/scan` goals wait for.
    pub const SCAN_ENDS: &str = "scan_ends";
    pub const FLOW_ROUGH: &str = "flow/rough";
    pub const FLOW_REFINED: &str = "flow/refined";
    pub const POINTS: &str = "points";
    pub const MESH: &str = "mesh";
    pub const MESH_MARKER: &str = "mesh_marker";
    pub const VERDICT: &str = "inspection/verdict";
    pub const DEVIATION: &str = "inspection/deviation";
    /// A scan's true flow (`32FC2`, the scan's START stamp), from the capture in sim.
    pub const GT_FLOW: &str = "ground_truth/flow";
    /// A scan's reference surface (Marker TRIANGLE_LIST, the scan's START stamp).
    pub const GT_MESH: &str = "ground_truth/mesh";
    pub const TF_STATIC: &str = "/tf_static";
    pub const DIAGNOSTICS: &str = "/diagnostics";
    /// The ROS time source (rosgraph_msgs/Clock) of nodes with `use_sim_time`.
    pub const CLOCK: &str = "/clock";
}

/// Errors of node construction and parameters (messages that cannot be used are
/// not errors: they are dropped and counted, see [`Drops`]).
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error("parameter `{name}`: {reason}")]
    Param { name: String, reason: String },
    #[error("{0}")]
    Scan(#[from] scan::Error),
    #[error("{0}")]
    Convert(#[from] msgs::ConvertError),
    #[error("{what}: {reason}")]
    Other { what: String, reason: String },
}

impl NodeError {
    pub fn param(name: impl Into<String>, reason: impl Into<String>) -> NodeError {
        NodeError::Param {
            name: name.into(),
            reason: reason.into(),
        }
    }
    pub fn other(what: impl Into<String>, reason: impl Into<String>) -> NodeError {
        NodeError::Other {
            what: what.into(),
            reason: reason.into(),
        }
    }
}

/// [`Msg`] and its CDR encoding, from [`suite_messages!`]'s list.
macro_rules! define_msg {
    ($($variant:ident($ty:ty),)*) => {
        /// A message to publish: one of the suite's types ([`suite_messages!`]).
        #[derive(Clone, Debug)]
        pub enum Msg {
            $($variant($ty),)*
        }

        impl Msg {
            /// The message as a CDR payload (encapsulation header + little-endian
            /// CDR), as DDS and the bags carry it.
            pub fn to_cdr(&self) -> Result<Vec<u8>, msgs::CdrError> {
                match self {
                    $(Msg::$variant(m) => msgs::to_cdr_payload(m),)*
                }
            }
        }
    };
}

suite_messages!(define_msg);

/// A message and the topic (see [`topics`]) it goes to.
#[derive(Clone, Debug)]
pub struct Out {
    pub topic: &'static str,
    pub msg: Msg,
}

impl Out {
    pub fn new(topic: &'static str, msg: Msg) -> Out {
        Out { topic, msg }
    }
}

/// Counts of dropped messages by reason, with rate-limited warnings on stderr
/// (the first 3 of each reason, then every 100th).
#[derive(Debug, Default)]
pub struct Drops {
    counts: BTreeMap<&'static str, u64>,
    last: Option<String>,
    /// Print warnings (off in tests that only look at the counts).
    pub quiet: bool,
}

impl Drops {
    /// Counts one dropped message and maybe warns.
    pub fn drop(&mut self, node: &str, reason: &'static str, detail: impl std::fmt::Display) {
        let n = self.counts.entry(reason).or_insert(0);
        *n += 1;
        let text = format!("{reason}: {detail}");
        if !self.quiet && (*n <= 3 || n.is_multiple_of(100)) {
            eprintln!("[{node}] warning: dropped a message ({text}; {n} so far)");
        }
        self.last = Some(text);
    }

    /// Dropped messages of one reason.
    pub fn count(&self, reason: &str) -> u64 {
        self.counts.get(reason).copied().unwrap_or(0)
    }

    /// All dropped messages.
    pub fn total(&self) -> u64 {
        self.counts.values().sum()
    }

    /// The counts, for diagnostics.
    pub fn counts(&self) -> &BTreeMap<&'static str, u64> {
        &self.counts
    }

    /// A diagnostics entry: OK without drops, WARN with them, naming the last one.
    pub fn status(&self, name: &str, mut values: Vec<KeyValue>) -> DiagnosticStatus {
        for (k, v) in &self.counts {
            values.push(KeyValue::new(format!("dropped: {k}"), v.to_string()));
        }
        let (level, message) = match &self.last {
            None => (DiagnosticStatus::OK, "ok".to_string()),
            Some(l) => (
                DiagnosticStatus::WARN,
                format!("{} message(s) dropped; last: {l}", self.total()),
            ),
        };
        DiagnosticStatus {
            level,
            name: name.to_string(),
            message,
            hardware_id: "linematch".to_string(),
            values,
        }
    }
}

/// Nanoseconds of a stamp, the key that pairs messages of one frame or scan.
pub fn stamp_key(t: &Time) -> i64 {
    t.to_nanos()
}

/// Inserts into a map bounded to `cap` entries, evicting (and returning) the
/// oldest keys.
pub(crate) fn bounded_insert<V>(
    map: &mut BTreeMap<i64, V>,
    key: i64,
    value: V,
    cap: usize,
) -> usize {
    map.insert(key, value);
    let mut evicted = 0;
    while map.len() > cap.max(1) {
        map.pop_first();
        evicted += 1;
    }
    evicted
}

/// The rig a node uses: from a rig file when given, else assembled from the three
/// `camera_info` topics and `/tf_static` as they arrive.
#[derive(Default)]
pub struct RigSource {
    pub fixed: Option<scan::rig::Rig>,
    infos: [Option<CameraInfo>; 3],
    tf: Option<TFMessage>,
    built: Option<scan::rig::Rig>,
}

impl RigSource {
    /// `rig_file` empty: wait for the messages.
    pub fn new(rig_file: &str) -> Result<RigSource, NodeError> {
        let fixed = if rig_file.is_empty() {
            None
        } else {
            Some(scan::rig::load_rig(std::path::Path::new(rig_file))?)
        };
        Ok(RigSource {
            fixed,
            ..RigSource::default()
        })
    }

    /// Index 0 left, 1 right, 2 projector.
    /// A camera_info that differs from the last one only in its header (it comes
    /// with every frame) keeps the rig built from it. Returns whether the
    /// calibration changed.
    pub fn on_camera_info(&mut self, which: usize, info: CameraInfo) -> bool {
        let Some(slot) = self.infos.get_mut(which) else {
            return false;
        };
        let same = slot.as_ref().is_some_and(|old| {
            let mut a = old.clone();
            a.header = info.header.clone();
            a == info
        });
        *slot = Some(info);
        if !same {
            self.built = None;
        }
        !same
    }

    /// Transforms are merged (several `/tf_static` publishers each send theirs).
    pub fn on_tf(&mut self, tf: TFMessage) {
        let merged = self.tf.get_or_insert_with(TFMessage::default);
        for t in tf.transforms {
            merged
                .transforms
                .retain(|o| o.child_frame_id != t.child_frame_id);
            merged.transforms.push(t);
        }
        self.built = None;
    }

    /// The rig, or why there is none yet.
    pub fn rig(&mut self) -> Result<&scan::rig::Rig, String> {
        if let Some(r) = &self.fixed {
            return Ok(r);
        }
        if self.built.is_none() {
            let [Some(l), Some(r), Some(p)] = &self.infos else {
                return Err("camera_info of left, right and projector not received yet".into());
            };
            let Some(tf) = &self.tf else {
                return Err("/tf_static not received yet".into());
            };
            let rig = msgs::convert::rig_from_msgs(
                l,
                r,
                p,
                tf,
                &msgs::convert::RigFrames::default(),
                scan::rig::Rig::table1().optics,
            )
            .map_err(|e| e.to_string())?;
            self.built = Some(rig);
        }
        self.built.as_ref().ok_or_else(|| "no rig".to_string())
    }
}

/// `dir`, or when it exists already (a capture restarted without an output
/// folder reuses its ids) the first free `dir_2`, `dir_3`, …: an output is never
/// overwritten.
pub fn free_dir(dir: &std::path::Path, node: &str) -> std::path::PathBuf {
    if !dir.exists() {
        return dir.to_path_buf();
    }
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let mut k = 2u32;
    loop {
        let d = dir.with_file_name(format!("{name}_{k}"));
        if !d.exists() {
            eprintln!(
                "[{node}] {} exists: writing {} (nothing is overwritten)",
                dir.display(),
                d.display()
            );
            return d;
        }
        k += 1;
    }
}

#[cfg(test)]
mod layering {
    /// The step modules (the module doc's **Steps**).
    const STEPS: &[&str] = &[
        "bag_player",
        "bag_recorder",
        "calibrator",
        "chain",
        "gan_refiner",
        "ground_truth",
        "input_deadlines",
        "inspector",
        "lifecycle",
        "line_matcher",
        "mesh_publisher",
        "msg_types",
        "node_args",
        "params",
        "qos",
        "scan_ledger",
        "sim_scene",
        "stereo_capture",
    ];

    /// The DDS runtime's modules (the module doc's **DDS runtime**).
    const RUNTIME: &[&str] = &[
        "dds",
        "ros",
        "raw",
        "param_services",
        "param_table",
        "lifecycle_services",
        "managed",
        "scan_action",
        "matcher_end",
        "capture_loop",
        "container",
        "hosted",
        "hosted_chain",
        "clock",
        "diagnostics",
        "ground_truth_subs",
        "rig_subs",
        "wake",
    ];

    /// Issue 19 ("the pure bag_recorder.rs imports raw"): no step module, and not
    /// this file, names ros2-client, RustDDS or a runtime module in its code
    /// (comments aside: a doc link to the runtime is no import). Every module
    /// file is one of the two lists, so a new one must be placed.
    #[test]
    fn the_steps_import_nothing_of_the_dds_runtime() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/node");
        let mut files: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter_map(|n| n.strip_suffix(".rs").map(str::to_string))
            .filter(|n| n != "mod")
            .collect();
        files.sort();
        for f in &files {
            assert!(
                STEPS.contains(&f.as_str()) ^ RUNTIME.contains(&f.as_str()),
                "src/node/{f}.rs is in neither or both of STEPS and RUNTIME"
            );
        }
        let mut forbidden: Vec<String> = vec!["ros2_client".into(), "rustdds".into()];
        for m in RUNTIME {
            forbidden.extend([format!("super::{m}::"), format!("node::{m}::")]);
        }
        for f in STEPS.iter().copied().chain(["mod"]) {
            let text = std::fs::read_to_string(dir.join(format!("{f}.rs"))).unwrap();
            // The code before this test module (mod.rs declares every module).
            let text = text
                .split("#[cfg(test)]\nmod layering")
                .next()
                .unwrap_or("");
            for (i, line) in text.lines().enumerate() {
                let code = line.split("//").next().unwrap_or("");
                if code.trim_start().starts_with("pub mod ") || code.trim_start().starts_with("#[")
                {
                    continue;
                }
                for w in &forbidden {
                    assert!(
                        !code.contains(w.as_str()),
                        "src/node/{f}.rs:{}: a step names `{w}`: {line}",
                        i + 1
                    );
                }
            }
        }
    }

    /// The runtime modules a runtime module's code names (`super::m…`,
    /// `node::m…`, and each item of a `super::{…}` group; comments and its own
    /// test module aside).
    fn runtime_imports(dir: &std::path::Path, module: &str) -> Vec<&'static str> {
        let text = std::fs::read_to_string(dir.join(format!("{module}.rs"))).unwrap();
        let text = text.split("#[cfg(test)]\nmod ").next().unwrap_or("");
        let code: String = text
            .lines()
            .map(|l| l.split("//").next().unwrap_or(""))
            .collect::<Vec<_>>()
            .join("\n");
        let mut named: Vec<String> = Vec::new();
        for prefix in ["super::", "node::"] {
            for (at, _) in code.match_indices(prefix) {
                let rest = &code[at + prefix.len()..];
                if let Some(group) = rest.strip_prefix('{') {
                    let group = &group[..group.find('}').unwrap_or(group.len())];
                    named.extend(group.split(',').map(|s| s.trim().to_string()));
                } else {
                    named.push(rest.to_string());
                }
            }
        }
        RUNTIME
            .iter()
            .copied()
            .filter(|m| *m != module)
            .filter(|m| {
                named.iter().any(|n| {
                    n.strip_prefix(m)
                        .is_some_and(|r| !r.starts_with(|c: char| c.is_alphanumeric() || c == '_'))
                })
            })
            .collect()
    }

    /// Issue 19 ("`ros.rs` ↔ `raw.rs` ↔ `param_services.rs` import each other in
    /// a circle"): the runtime's modules import each other without a cycle, so
    /// each can be read (and replaced) standing on the ones below it.
    #[test]
    fn the_runtime_modules_import_each_other_without_a_cycle() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("src/node");
        let edges: Vec<(&str, Vec<&str>)> = RUNTIME
            .iter()
            .map(|m| (*m, runtime_imports(&dir, m)))
            .collect();
        assert!(
            edges.iter().any(|(m, to)| *m == "raw" && to.contains(&"ros")),
            "the import scan must see raw's `use super::ros::RosNode`: {edges:?}"
        );
        // Depth-first search; a module met again on the current path is a cycle.
        fn visit<'a>(
            m: &'a str,
            edges: &[(&'a str, Vec<&'a str>)],
            path: &mut Vec<&'a str>,
            done: &mut Vec<&'a str>,
        ) {
            if done.contains(&m) {
                return;
            }
            if let Some(at) = path.iter().position(|p| *p == m) {
                panic!("runtime import cycle: {} -> {m}", path[at..].join(" -> "));
            }
            path.push(m);
            for to in edges.iter().find(|(n, _)| *n == m).map_or(&[][..], |(_, t)| t) {
                visit(to, edges, path, done);
            }
            path.pop();
            done.push(m);
        }
        let mut done = Vec::new();
        for (m, _) in &edges {
            visit(m, &edges, &mut Vec::new(), &mut done);
        }
        let (_, below_dds) = edges.iter().find(|(m, _)| *m == "dds").unwrap();
        assert!(below_dds.is_empty(), "dds imports {below_dds:?}");
    }
}
