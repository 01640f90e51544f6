//! `rerun_bridge` node: logs the scanner's topics to a rerun recording (see
//! `linematch_rerun`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::dds::{exit_code, take_all};
use linematch_nodes::node::node_args::parse_args;
use linematch_nodes::node::ros::RosNode;
use linematch_nodes::node::wake::{Wake, IDLE_WAIT};
use linematch_nodes::node::{topics, NodeError};
use linematch_rerun::{log_bag, open_recording, BridgeParams, FlowKind, RerunBridge, NODE};
use msgs::diagnostic_msgs::KeyValue;
use msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use ros2_client::dds::rustdds::mio1::event::Source;
use ros2_client::Subscription;

struct Subs {
    infos: [Subscription<CameraInfo>; 3],
    tf: Subscription<msgs::tf2_msgs::TFMessage>,
    events: Subscription<msgs::linematch_msgs::ScanEvent>,
    frame_info: Subscription<msgs::linematch_msgs::FrameInfo>,
    raw: [Subscription<Image>; 2],
    textures: [Subscription<Image>; 2],
    rough: Subscription<Image>,
    refined: Subscription<Image>,
    points: Subscription<PointCloud2>,
    mesh: Subscription<msgs::shape_msgs::Mesh>,
    deviation: Subscription<PointCloud2>,
    verdict: Subscription<msgs::linematch_msgs::InspectionVerdict>,
    truth_flow: Subscription<Image>,
    truth_mesh: Subscription<msgs::visualization_msgs::Marker>,
}

impl Subs {
    /// Every subscription, for the idle wait ([`Wake`]).
    fn sources(&mut self) -> Vec<&mut dyn Source> {
        let [i0, i1, i2] = &mut self.infos;
        let [r0, r1] = &mut self.raw;
        let [t0, t1] = &mut self.textures;
        vec![
            i0,
            i1,
            i2,
            &mut self.tf,
            &mut self.events,
            &mut self.frame_info,
            r0,
            r1,
            t0,
            t1,
            &mut self.rough,
            &mut self.refined,
            &mut self.points,
            &mut self.mesh,
            &mut self.deviation,
            &mut self.verdict,
            &mut self.truth_flow,
            &mut self.truth_mesh,
        ]
    }
}

/// Takes every waiting message into the bridge; whether there was any.
fn poll(s: &Subs, b: &mut RerunBridge, start: Instant, bad: &mut u64) -> bool {
    let now = || start.elapsed().as_secs_f64();
    let mut busy = false;
    for (i, sub) in s.infos.iter().enumerate() {
        for info in take_all(sub, bad) {
            b.on_camera_info(i, info);
        }
    }
    for t in take_all(&s.tf, bad) {
        b.on_tf(t);
    }
    // Events before frames and products, so a START is known when its data comes.
    for ev in take_all(&s.events, bad) {
        busy = true;
        b.on_scan_event(ev, now());
    }
    for fi in take_all(&s.frame_info, bad) {
        busy = true;
        b.on_frame_info(fi);
    }
    for (side, sub) in s.raw.iter().enumerate() {
        for img in take_all(sub, bad) {
            busy = true;
            b.on_image_raw(side, img);
        }
    }
    for (side, sub) in s.textures.iter().enumerate() {
        for img in take_all(sub, bad) {
            busy = true;
            b.on_texture(side, img);
        }
    }
    for img in take_all(&s.rough, bad) {
        busy = true;
        b.on_flow(FlowKind::Rough, img);
    }
    for img in take_all(&s.refined, bad) {
        busy = true;
        b.on_flow(FlowKind::Refined, img);
    }
    for pc in take_all(&s.points, bad) {
        busy = true;
        b.on_points(pc, now());
    }
    for m in take_all(&s.mesh, bad) {
        busy = true;
        b.on_mesh(m, now());
    }
    for pc in take_all(&s.deviation, bad) {
        busy = true;
        b.on_deviation(pc);
    }
    for v in take_all(&s.verdict, bad) {
        busy = true;
        b.on_verdict(v);
    }
    for img in take_all(&s.truth_flow, bad) {
        busy = true;
        b.on_ground_truth_flow(img);
    }
    for m in take_all(&s.truth_mesh, bad) {
        busy = true;
        b.on_ground_truth_mesh(m);
    }
    b.tick(now());
    busy
}

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<BridgeParams>("rerun bridge: logs frames, textures, flows, points, mesh and the rig to a rerun recording (.rrd file or viewer)")? else {
        return Ok(());
    };
    if !p.bag.is_empty() {
        return from_bag(p);
    }
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let rec = open_recording(&p)?;
    match p.sink.as_str() {
        "rrd" => eprintln!("[{name}] recording to {}", p.rrd_path),
        "connect" => eprintln!("[{name}] streaming to the viewer at {}", p.url),
        _ => eprintln!("[{name}] streaming to a spawned viewer"),
    }
    let mut b = RerunBridge::new(p.clone(), rec)?;
    let mut subs = Subs {
        infos: [
            ros.subscribe(topics::LEFT_INFO)?,
            ros.subscribe(topics::RIGHT_INFO)?,
            ros.subscribe(topics::PROJECTOR_INFO)?,
        ],
        tf: ros.subscribe(topics::TF_STATIC)?,
        events: ros.subscribe(topics::SCAN_EVENTS)?,
        frame_info: ros.subscribe(topics::FRAME_INFO)?,
        raw: if p.frames == "raw" {
            [
                ros.subscribe(topics::LEFT_IMAGE)?,
                ros.subscribe(topics::RIGHT_IMAGE)?,
            ]
        } else {
            [
                ros.subscribe(topics::LEFT_PREVIEW)?,
                ros.subscribe(topics::RIGHT_PREVIEW)?,
            ]
        },
        textures: [
            ros.subscribe(topics::LEFT_TEXTURE)?,
            ros.subscribe(topics::RIGHT_TEXTURE)?,
        ],
        rough: ros.subscribe(topics::FLOW_ROUGH)?,
        refined: ros.subscribe(topics::FLOW_REFINED)?,
        points: ros.subscribe(topics::POINTS)?,
        mesh: ros.subscribe(topics::MESH)?,
        deviation: ros.subscribe(topics::DEVIATION)?,
        verdict: ros.subscribe(topics::VERDICT)?,
        truth_flow: ros.subscribe(topics::GT_FLOW)?,
        truth_mesh: ros.subscribe(topics::GT_MESH)?,
    };
    // Idle rounds wait for the next sample instead of polling.
    let mut wake = Wake::new(&name, subs.sources());
    let start = Instant::now();
    let mut bad = 0u64;
    while !ros.stopping() && !b.finished() {
        let busy = poll(&subs, &mut b, start, &mut bad);
        let (done, st) = (b.scans_done(), b.stats.clone());
        ros.diagnostics(|| {
            b.drops.status(
                &name,
                vec![
                    KeyValue::new("scans logged", done.to_string()),
                    KeyValue::new(
                        "frames logged",
                        format!("{} + {}", st.frames_logged[0], st.frames_logged[1]),
                    ),
                    KeyValue::new("undecodable samples", bad.to_string()),
                ],
            )
        });
        if !busy {
            wake.wait(IDLE_WAIT);
        }
    }
    // Keep logging what is still in flight, then close the recording.
    let end = Instant::now() + Duration::from_secs_f64(p.linger_s.max(0.0));
    while Instant::now() < end && !ros.stopping() {
        if !poll(&subs, &mut b, start, &mut bad) {
            wake.wait(IDLE_WAIT.min(end.saturating_duration_since(Instant::now())));
        }
    }
    b.flush()?;
    report(&name, &b);
    Ok(())
}

/// The bridge over a recorded bag (`-p bag:=FILE`): no DDS.
fn from_bag(p: BridgeParams) -> Result<(), NodeError> {
    let name = NODE;
    let path = std::path::PathBuf::from(&p.bag);
    eprintln!("[{name}] reading {}…", path.display());
    let bag = bag::Bag::open_nonempty(&path)
        .map_err(|e| NodeError::other(name, format!("{}: {e}", path.display())))?;
    if let Some(why) = &bag.damage {
        eprintln!(
            "[{name}] warning: {}: {why}; logging what was read",
            path.display()
        );
    }
    let rec = open_recording(&p)?;
    if p.sink == "rrd" {
        eprintln!("[{name}] recording to {}", p.rrd_path);
    }
    let mut b = RerunBridge::new(p, rec)?;
    let logged = log_bag(&bag, &mut b, |done, total| {
        eprintln!("[{name}] {done}/{total} messages");
    })?;
    b.flush()?;
    eprintln!(
        "[{name}] from the bag: {} messages logged, {} of topics not logged, {} undecodable",
        logged.logged, logged.skipped, logged.undecodable
    );
    report(name, &b);
    Ok(())
}

fn report(name: &str, b: &RerunBridge) {
    let st = &b.stats;
    eprintln!(
        "[{name}] done: {} scan(s); frames {} + {}, textures {}, flows {} + {}, clouds {}, meshes {}; {} message(s) dropped",
        b.scans_done(),
        st.frames_logged[0],
        st.frames_logged[1],
        st.textures_logged,
        st.flows_logged[0],
        st.flows_logged[1],
        st.clouds_logged,
        st.meshes_logged,
        b.drops.total()
    );
}

fn main() -> ExitCode {
    exit_code(run(), BridgeParams::NODE)
}
