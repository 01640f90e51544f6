//! `scanner_container`: the four nodes of the suite (and, optionally, the bag
//! recorder) composed in one process, as ROS 2's component container and
//! image_pipeline / Isaac ROS compose image nodes.
//!
//! - The capture runs its usual loop ([`super::capture_loop::run_capture`]) on
//!   the main thread; its messages are **moved** to the chain thread through a
//!   bounded channel: no serialisation, no copy.
//! - The chain thread runs `line_matcher`, `gan_refiner` and `mesh_publisher`
//!   ([`super::chain::Chain`], the same step functions as the separate
//!   executables) and, when `record` names a file, hands every message to the
//!   recorder thread, which writes the bag in-process.
//! - Every topic is still published over DDS with its QoS and bytes whenever an
//!   outside reader is matched (a viewer, `ros2 topic echo`, an outside
//!   recorder), as rclcpp's intra-process plus inter-process delivery does: the
//!   small bookkeeping topics (`scan_events`, `frame_info`, `camera_info`,
//!   `/tf_static`) always, the large ones (frames, flows, cloud, mesh) only while
//!   a reader is matched, then with one copy. Each hosted node has its own ROS
//!   node (name, parameter services, `/diagnostics`).
//! - Managed (`--managed`), each hosted node but the recorder is a lifecycle
//!   node of its own that starts unconfigured (`hosted.rs`); the chain thread
//!   answers the lifecycle services of its nodes (`hosted_chain.rs`), the main
//!   thread the capture's, and an inactive node gets nothing.
//! - A hosted node subscribes to nothing over DDS: the container hosts every
//!   producer of what its nodes consume. The matcher's scan ends go back to the
//!   capture (its `~/scan` goals) through a channel of their own.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;
use serde::{Deserialize, Serialize};

use super::bag_recorder::{recorded_topics, Recorder, RecorderParams};
use super::capture_loop::CaptureSink;
use super::gan_refiner::RefinerParams;
use super::hosted::Hosted;
use super::hosted_chain::HostedChain;
use super::inspector::InspectorParams;
use super::line_matcher::MatcherParams;
use super::mesh_publisher::MeshParamsNode;
use super::node_args::NodeArgs;
use super::params::{NodeParams, ParamSpec, Range};
use super::ros::RosNode;
use super::wake::IDLE_WAIT;
use super::{topics, Msg, NodeError, Out};

/// Parameters of `scanner_container` itself (the hosted nodes' own come from
/// their sections of the same parameter files and `-p NODE.NAME:=VALUE`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ContainerParams {
    pub record: String,
    pub channel_depth: u32,
    pub inspect: bool,
}

impl Default for ContainerParams {
    fn default() -> Self {
        ContainerParams {
            record: String::new(),
            channel_depth: 1024,
            inspect: false,
        }
    }
}

impl NodeParams for ContainerParams {
    const NODE: &'static str = "scanner_container";
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "record", description: "MCAP file the in-process bag_recorder writes every message of the hosted nodes to (its other parameters from its bag_recorder section); empty = no recording", unit: "path", range: Range::Any },
            ParamSpec { name: "inspect", description: "also host the inspector (its parameters from its inspector section; `reference` required): every scan's points against the part's CAD, a verdict on inspection/verdict", unit: "bool", range: Range::Any },
            ParamSpec { name: "channel_depth", description: "capture steps held between the capture and the in-process nodes before the capture waits for them", unit: "1", range: Range::Num(1.0, 100000.0) },
        ];
        S
    }
}

/// The nodes a container hosts (and the recorder), by their parameter-section names.
pub const HOSTED: &[&str] = &[
    "stereo_capture",
    "line_matcher",
    "gan_refiner",
    "mesh_publisher",
    "inspector",
    "bag_recorder",
];

/// Small topics published over DDS whether or not a reader is matched (late
/// joiners and tools: transient local or bookkeeping; the verdict a cell
/// controller waits for).
fn always_published(topic: &str) -> bool {
    matches!(
        topic,
        topics::SCAN_EVENTS
            | topics::SCAN_ENDS
            | topics::FRAME_INFO
            | topics::LEFT_INFO
            | topics::RIGHT_INFO
            | topics::PROJECTOR_INFO
            | topics::TF_STATIC
            | topics::VERDICT
    )
}

/// Publishes over DDS what an outside reader wants (see the module doc); returns
/// how many failed.
fn publish_external(ros: &mut RosNode, outs: &[Out]) -> Result<usize, NodeError> {
    let wanted: Vec<Out> = outs
        .iter()
        .filter(|o| always_published(o.topic) || ros.subscription_count(o.topic) > 0)
        .cloned()
        .collect();
    if wanted.is_empty() {
        return Ok(0);
    }
    ros.publish(wanted)
}

/// The capture's side: messages to the chain thread, and to DDS readers; the
/// in-process matcher's scan ends back.
pub struct ContainerSink {
    tx: SyncSender<Vec<Out>>,
    ends: Receiver<ScanEvent>,
    chain_gone: bool,
    readers: Arc<LocalReaders>,
}

/// Which in-process readers of the capture's topics process what they get (the
/// chain thread sets it: always both unmanaged, managed while each is active).
#[derive(Debug, Default)]
pub struct LocalReaders {
    matcher: AtomicBool,
    mesh: AtomicBool,
}

impl LocalReaders {
    fn set(&self, matcher: bool, mesh: bool) {
        self.matcher.store(matcher, Ordering::Relaxed);
        self.mesh.store(mesh, Ordering::Relaxed);
    }
    fn matcher(&self) -> bool {
        self.matcher.load(Ordering::Relaxed)
    }
    fn mesh(&self) -> bool {
        self.mesh.load(Ordering::Relaxed)
    }
}

impl CaptureSink for ContainerSink {
    fn publish(&mut self, ros: &mut RosNode, outs: Vec<Out>) -> Result<usize, NodeError> {
        let failed = publish_external(ros, &outs)?;
        self.tx
            .send(outs)
            .map_err(|_| NodeError::other("scanner_container", "the in-process nodes stopped"))?;
        Ok(failed)
    }
    fn scan_ends(&mut self, _ros: &RosNode) -> Vec<ScanEvent> {
        let mut out = Vec::new();
        loop {
            match self.ends.try_recv() {
                Ok(ev) => out.push(ev),
                Err(mpsc::TryRecvError::Empty) => return out,
                Err(mpsc::TryRecvError::Disconnected) => {
                    self.chain_gone = true;
                    return out;
                }
            }
        }
    }
    fn matcher_present(&self, _ros: &RosNode) -> bool {
        // The chain thread hosts the matcher until it has done its scans
        // (managed: while it is active).
        !self.chain_gone && self.readers.matcher()
    }
    fn local_subscribers(&self, topic: &str) -> usize {
        let (m, mesh) = (
            usize::from(self.readers.matcher()),
            usize::from(self.readers.mesh()),
        );
        match topic {
            // line_matcher and mesh_publisher.
            topics::SCAN_EVENTS => m + mesh,
            topics::LEFT_IMAGE | topics::RIGHT_IMAGE | topics::FRAME_INFO => m,
            _ => 0,
        }
    }
}

/// The command line of hosted node `node`: the same files, namespace and
/// remaps, the overrides `node.NAME:=VALUE` as `NAME:=VALUE`.
pub fn hosted_args(args: &NodeArgs, node: &str) -> NodeArgs {
    let prefix = format!("{node}.");
    NodeArgs {
        params_file: args.params_file.clone(),
        param: args
            .param
            .iter()
            .filter_map(|o| o.strip_prefix(&prefix).map(str::to_string))
            .collect(),
        namespace: args.namespace.clone(),
        name: Some(node.to_string()),
        remap: args.remap.clone(),
        print_params: false,
    }
}

/// The container's own overrides: those without a hosted node's prefix.
pub fn own_args(args: &NodeArgs) -> Result<NodeArgs, NodeError> {
    let mut own = hosted_args(args, ContainerParams::NODE);
    for o in &args.param {
        let node = o.split_once(":=").map_or(o.as_str(), |(k, _)| k);
        match node.split_once('.') {
            Some((n, _)) if HOSTED.contains(&n) || n == ContainerParams::NODE => {}
            Some((n, _)) => {
                return Err(NodeError::param(
                    o.clone(),
                    format!(
                        "`{n}` is not a node of the container ({})",
                        HOSTED.join(", ")
                    ),
                ))
            }
            None => own.param.push(o.clone()),
        }
    }
    Ok(own)
}

/// Loads hosted node `P`'s parameters from `args`.
pub fn load_hosted<P: NodeParams>(args: &NodeArgs) -> Result<(NodeArgs, P), NodeError> {
    let a = hosted_args(args, P::NODE);
    let p = super::node_args::load_params::<P>(&a)?;
    Ok((a, p))
}

/// The chain's ends of the channels with the capture: its messages in, the
/// matcher's scan ends back (for the capture's `~/scan` goals).
pub struct ChainPorts {
    pub rx: Receiver<Vec<Out>>,
    pub ends: Sender<ScanEvent>,
    pub readers: Arc<LocalReaders>,
}

/// A channel from the capture to the chain and one back, and the capture's
/// sink of them.
pub fn channel(depth: u32) -> (ContainerSink, ChainPorts) {
    let (tx, rx) = mpsc::sync_channel(depth.max(1) as usize);
    let (ends_tx, ends_rx) = mpsc::channel();
    let readers = Arc::new(LocalReaders::default());
    (
        ContainerSink {
            tx,
            ends: ends_rx,
            chain_gone: false,
            readers: Arc::clone(&readers),
        },
        ChainPorts {
            rx,
            ends: ends_tx,
            readers,
        },
    )
}

/// What the chain thread did.
#[derive(Debug, Default)]
pub struct ChainSummary {
    pub scans: u32,
    pub frames_lost: u32,
    pub recorded: Option<(u64, Vec<String>)>,
}

/// The chain thread: matcher, refiner, mesh publisher (and the recorder) until
/// each has done its `scans`, or the capture has ended and no scan is open, or a
/// signal comes. `managed`: each hosted node is a lifecycle node that starts
/// unconfigured (`hosted.rs`).
pub fn run_chain(
    args: &NodeArgs,
    ports: ChainPorts,
    cp: &ContainerParams,
    managed: bool,
) -> Result<ChainSummary, NodeError> {
    let ChainPorts { rx, ends, readers } = ports;
    let record = cp.record.as_str();
    let (am, pm) = load_hosted::<MatcherParams>(args)?;
    let (ar, pr) = load_hosted::<RefinerParams>(args)?;
    let (amesh, pmesh) = load_hosted::<MeshParamsNode>(args)?;
    let mut ros_m = RosNode::new(&am, &pm)?;
    let mut ros_r = RosNode::new(&ar, &pr)?;
    let mut ros_mesh = RosNode::new(&amesh, &pmesh)?;
    ros_m.advertise(topics::FLOW_ROUGH, &Msg::Image(Default::default()))?;
    ros_m.advertise(topics::SCAN_EVENTS, &Msg::ScanEvent(Default::default()))?;
    ros_m.advertise(topics::SCAN_ENDS, &Msg::ScanEvent(Default::default()))?;
    ros_r.advertise(topics::FLOW_REFINED, &Msg::Image(Default::default()))?;
    ros_mesh.advertise(topics::POINTS, &Msg::Cloud(Default::default()))?;
    ros_mesh.advertise(topics::MESH, &Msg::Mesh(Default::default()))?;
    ros_mesh.advertise(topics::MESH_MARKER, &Msg::Marker(Default::default()))?;
    let inspector = if cp.inspect {
        let (ai, pi) = load_hosted::<InspectorParams>(args)?;
        let mut ros_i = RosNode::new(&ai, &pi)?;
        ros_i.advertise(topics::VERDICT, &Msg::Verdict(Default::default()))?;
        ros_i.advertise(topics::DEVIATION, &Msg::Cloud(Default::default()))?;
        Some(Hosted::start(ros_i, pi, managed)?)
    } else {
        None
    };
    let mut hosted = HostedChain {
        matcher: Hosted::start(ros_m, pm.clone(), managed)?,
        refiner: Hosted::start(ros_r, pr.clone(), managed)?,
        mesh: Hosted::start(ros_mesh, pmesh.clone(), managed)?,
        inspector,
    };
    readers.set(hosted.matcher.is_active(), hosted.mesh.is_active());
    // The recorder, on its own thread: it serialises and writes what it is handed.
    let recorder = if record.is_empty() {
        None
    } else {
        let (_, mut pb) = load_hosted::<RecorderParams>(args)?;
        pb.output = record.to_string();
        let ros_m = &hosted.matcher.ros;
        let list = recorded_topics(&pb, |t| ros_m.resolve(t))?;
        let index: Vec<(&'static str, usize)> = ALL_TOPICS
            .iter()
            .filter_map(|t| {
                let full = ros_m.resolve(t);
                list.iter().position(|r| r.name == full).map(|i| (*t, i))
            })
            .collect();
        let rec = Recorder::new(pb, list)?;
        // Bounded: a recorder slower than the scans holds the chain back (and so
        // the capture, through its channel) instead of queueing without end.
        let (tx, rx) = mpsc::sync_channel::<Vec<Out>>(RECORDER_DEPTH);
        let handle = std::thread::spawn(move || record_thread(rec, rx, index));
        eprintln!("[bag_recorder] recording in-process to {record}");
        Some((tx, handle))
    };
    let record_outs = |outs: &[Out]| {
        if let Some((tx, _)) = &recorder {
            let _ = tx.send(outs.to_vec());
        }
    };
    let mut capture_done = false;
    let mut capture_scan = CaptureScan::default();
    let mut reported = 0usize;
    let mut scans_meshed = 0u32;
    let mut frames_lost = 0u32;
    loop {
        if hosted.matcher.ros.stopping() {
            break;
        }
        if hosted.serve() {
            readers.set(hosted.matcher.is_active(), hosted.mesh.is_active());
        }
        let mut produced = Vec::new();
        // Woken by the capture's next batch; at most IDLE_WAIT for the
        // matcher's timeouts (complete_wait_s, idle_timeout_s), lifecycle
        // requests and signals.
        let received = rx.recv_timeout(IDLE_WAIT);
        let now = std::time::Instant::now();
        match received {
            Ok(batch) => {
                capture_scan.see(&batch);
                record_outs(&batch);
                produced.extend(hosted.feed(batch, now));
                // Whatever else is already waiting, without blocking.
                while let Ok(batch) = rx.try_recv() {
                    capture_scan.see(&batch);
                    record_outs(&batch);
                    produced.extend(hosted.feed(batch, now));
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => capture_done = true,
        }
        produced.extend(hosted.tick(now));
        let ticked = hosted
            .matcher
            .active()
            .map(|m| m.node.tick(Time::now()))
            .unwrap_or_default();
        if !ticked.is_empty() {
            produced.extend(ticked.iter().cloned());
            // The chain only: the inspector gets the matcher's ends with the
            // rest of `produced` below, once.
            produced.extend(hosted.route(ticked, now));
        }
        if let Some(insp) = hosted.inspector.as_mut().and_then(Hosted::active) {
            let verdicts = insp.node.feed(&produced, now);
            produced.extend(verdicts);
        }
        if !produced.is_empty() {
            for o in &produced {
                if let (topics::SCAN_ENDS, Msg::ScanEvent(ev)) = (o.topic, &o.msg) {
                    // The capture may have ended already: nobody to tell.
                    let _ = ends.send(ev.clone());
                }
            }
            record_outs(&produced);
            let (m, r, mesh, verdicts) = split4(produced);
            if let Some(i) = &mut hosted.inspector {
                publish_external(&mut i.ros, &verdicts)?;
            }
            publish_external(&mut hosted.matcher.ros, &m)?;
            publish_external(&mut hosted.refiner.ros, &r)?;
            publish_external(&mut hosted.mesh.ros, &mesh)?;
            // The mesh publisher's files and metrics once its products are out.
            if let Some(mesh) = hosted.mesh.node_mut() {
                mesh.node.finish_pending();
                scans_meshed = scans_meshed.max(mesh.node.scans_done());
            }
        }
        match hosted.matcher.node() {
            Some(m) => {
                for r in m.node.reports.get(reported..).unwrap_or_default() {
                    eprintln!("[line_matcher] {r}");
                    frames_lost += r.frames_lost;
                }
                reported = m.node.reports.len();
            }
            // Cleaned up: a new configure starts its reports afresh.
            None => reported = 0,
        }
        hosted.diagnostics();
        let in_scan = hosted.matcher.node().is_some_and(|m| m.node.in_scan());
        if hosted.all_done() || (capture_done && !in_scan) {
            break;
        }
    }
    // The chain's nodes may be done before the capture has ended its scan (its
    // COMPLETE follows the last pair by a frame period): the recording gets the
    // capture's messages up to that end.
    if !hosted.matcher.ros.stopping() && !capture_done && capture_scan.open.is_some() {
        let deadline = Instant::now() + CAPTURE_END_WAIT;
        while capture_scan.open.is_some() && !hosted.matcher.ros.stopping() {
            let left = deadline.saturating_duration_since(Instant::now());
            match rx.recv_timeout(left.min(Duration::from_millis(50))) {
                Ok(batch) => {
                    capture_scan.see(&batch);
                    record_outs(&batch);
                }
                Err(RecvTimeoutError::Disconnected) => break,
                Err(RecvTimeoutError::Timeout) if left.is_zero() => {
                    eprintln!(
                        "[scanner_container] gave up after {} s waiting for the capture to end scan {}: the recording lacks its COMPLETE",
                        CAPTURE_END_WAIT.as_secs(),
                        capture_scan.open.as_deref().unwrap_or("?")
                    );
                    break;
                }
                Err(RecvTimeoutError::Timeout) => {}
            }
        }
    }
    // No in-process reader any more: the capture stops waiting for this
    // matcher's scan ends.
    readers.set(false, false);
    let cleaned = hosted.cleanup();
    let recorded = match recorder {
        None => None,
        Some((tx, handle)) => {
            drop(tx);
            match handle.join() {
                Ok(r) => Some(r?),
                Err(_) => {
                    return Err(NodeError::other(
                        "bag_recorder",
                        "the recorder thread panicked",
                    ))
                }
            }
        }
    };
    // One deadline for every hosted writer: their repairs run side by side, so
    // waiting for each in turn with its own full wait would only add up.
    let ack_wait = super::dds::EXIT_ACK_WAIT;
    let ack_end = Instant::now() + ack_wait;
    for ros in [&hosted.matcher.ros, &hosted.refiner.ros, &hosted.mesh.ros] {
        ros.wait_acknowledged_until(ack_end, ack_wait);
    }
    if let Some(i) = &hosted.inspector {
        i.ros.wait_acknowledged_until(ack_end, ack_wait);
    }
    let linger = pm.linger_s.max(pr.linger_s).max(pmesh.linger_s);
    // Managed nodes answer `~/get_state` while the chain lingers; no
    // transition is available any more.
    let end = Instant::now() + Duration::from_secs_f64(linger.max(0.0));
    while Instant::now() < end && !hosted.matcher.ros.stopping() {
        hosted.refuse_transitions();
        std::thread::sleep(Duration::from_millis(10));
    }
    cleaned?;
    Ok(ChainSummary {
        scans: scans_meshed,
        frames_lost,
        recorded,
    })
}

/// Batches held for the in-process recorder before the chain waits for it: a
/// batch is at most one capture step (a full-size frame pair is 2.8 MB, so about
/// 0.7 GB at most) or one round of the chain's products. Unbounded, a recorder
/// slower than the scans would queue without end (docs/nodes.md, "Back to back").
const RECORDER_DEPTH: usize = 256;

/// The longest the chain waits, once its nodes are done, for the capture to end
/// its scan: one frame period at the slowest `rate_hz` allowed (0.1 Hz), plus 2 s.
const CAPTURE_END_WAIT: Duration = Duration::from_secs(12);

/// The capture's scan as its messages show it: the id of a scan started
/// (START) and not yet ended (COMPLETE or ABORT).
#[derive(Debug, Default)]
struct CaptureScan {
    open: Option<String>,
}

impl CaptureScan {
    fn see(&mut self, batch: &[Out]) {
        for o in batch {
            if let (topics::SCAN_EVENTS, Msg::ScanEvent(ev)) = (o.topic, &o.msg) {
                match ev.event {
                    ScanEvent::START => self.open = Some(ev.scan_id.clone()),
                    ScanEvent::COMPLETE | ScanEvent::ABORT => self.open = None,
                    _ => {}
                }
            }
        }
    }
}

/// Every topic a hosted node publishes (for the recorder's index).
const ALL_TOPICS: &[&str] = &[
    topics::LEFT_IMAGE,
    topics::RIGHT_IMAGE,
    topics::LEFT_PREVIEW,
    topics::RIGHT_PREVIEW,
    topics::LEFT_TEXTURE,
    topics::RIGHT_TEXTURE,
    topics::LEFT_INFO,
    topics::RIGHT_INFO,
    topics::PROJECTOR_INFO,
    topics::FRAME_INFO,
    topics::SCAN_EVENTS,
    topics::FLOW_ROUGH,
    topics::FLOW_REFINED,
    topics::POINTS,
    topics::MESH,
    topics::MESH_MARKER,
    topics::VERDICT,
    topics::DEVIATION,
    topics::TF_STATIC,
    topics::GT_FLOW,
    topics::GT_MESH,
];

/// The chain's output by the node that published it (matcher, refiner, mesh
/// publisher, inspector).
fn split4(outs: Vec<Out>) -> (Vec<Out>, Vec<Out>, Vec<Out>, Vec<Out>) {
    let (mut m, mut r, mut mesh, mut insp) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for o in outs {
        match o.topic {
            topics::FLOW_ROUGH | topics::SCAN_EVENTS | topics::SCAN_ENDS => m.push(o),
            topics::FLOW_REFINED => r.push(o),
            topics::VERDICT | topics::DEVIATION => insp.push(o),
            _ => mesh.push(o),
        }
    }
    (m, r, mesh, insp)
}

/// The in-process recorder: every message it is handed, in order, into the bag;
/// returns (messages, scans short of a product).
fn record_thread(
    mut rec: Recorder,
    rx: Receiver<Vec<Out>>,
    index: Vec<(&'static str, usize)>,
) -> Result<(u64, Vec<String>), NodeError> {
    let now_ns = || u64::try_from(Time::now().to_nanos()).unwrap_or(0);
    for batch in rx {
        for o in batch {
            let Some(&(_, i)) = index.iter().find(|(t, _)| *t == o.topic) else {
                continue;
            };
            let cdr = o
                .msg
                .to_cdr()
                .map_err(|e| NodeError::other("bag_recorder", format!("{}: {e}", o.topic)))?;
            let t = now_ns();
            rec.on_message(i, &cdr, t, t)?;
        }
    }
    let (n, missing) = rec.close("bag_recorder")?;
    Ok((n, missing.iter().map(ToString::to_string).collect()))
}
