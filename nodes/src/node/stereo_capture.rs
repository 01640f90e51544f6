//! `stereo_capture`: renders (source `sim`) or reads (source `dataset`, or `bag`: the
//! scans an MCAP bag holds, replayed with new stamps) a scan and
//! emits it as messages: `/tf_static` and the three `camera_info` once (left and
//! right again with every frame, under its stamp); per scan
//! a `ScanEvent` START, the scan's ground truth (`ground_truth`: on
//! `ground_truth/flow` and `ground_truth/mesh` under the START stamp, or the
//! folder holding it named in START's `message`; see [`super::ground_truth`]),
//! the two textures (rgb8, stamped with the scan's
//! stamp), one frame pair per step (mono8, identical stamps, plus a `FrameInfo`
//! with the projector column), and a `ScanEvent` COMPLETE.

use std::path::{Path, PathBuf};

use image::{GrayImage, RgbImage};
use msgs::builtin_interfaces::Time;
use msgs::convert::{
    camera_info_from_camera, gray_to_image, image_to_rgb, rgb_to_image, rig_to_tf, RigFrames,
};
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use scan::io::{read_gray_png, read_rgb_png};
use scan::rig::{load_rig, Rig};
use scan::scene::BuiltinObject;
use scan::sim::{Effect, FrameScratch, Scan, Side, SimParams};
use serde::{Deserialize, Serialize};

use super::ground_truth::{self, GroundTruthMode};
use super::params::{NodeParams, ParamSpec, Range};
use super::{topics, Msg, NodeError, Out};

/// Parameters of `stereo_capture`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CaptureParams {
    pub source: String,
    pub object: String,
    pub mesh: String,
    pub mesh_scale: f64,
    pub defect: String,
    pub pose: String,
    pub scale: f64,
    pub line_positions: u32,
    pub supersample: u32,
    pub seed: u64,
    pub physics: String,
    pub effects: String,
    pub rig_file: String,
    pub calibration_file: String,
    pub dataset_dir: String,
    pub bag_file: String,
    pub rate_hz: f64,
    pub scans: u32,
    pub start: String,
    pub output_dir: String,
    pub ground_truth: String,
    pub scan_id_prefix: String,
    pub wait_for_subscribers: u32,
    pub wait_timeout_s: f64,
    pub start_delay_s: f64,
    pub linger_s: f64,
    pub matcher_wait_s: f64,
    pub prerender: bool,
    pub preview_decimation: u32,
}

impl Default for CaptureParams {
    fn default() -> Self {
        CaptureParams {
            source: "sim".into(),
            object: "gnome".into(),
            mesh: String::new(),
            mesh_scale: 1.0,
            defect: String::new(),
            pose: String::new(),
            scale: 1.0,
            line_positions: 0,
            supersample: 2,
            seed: 1,
            physics: "default".into(),
            effects: String::new(),
            rig_file: String::new(),
            calibration_file: String::new(),
            dataset_dir: String::new(),
            bag_file: String::new(),
            rate_hz: 120.0,
            scans: 1,
            start: "auto".into(),
            output_dir: String::new(),
            ground_truth: "topics".into(),
            scan_id_prefix: "scan_".into(),
            wait_for_subscribers: 0,
            wait_timeout_s: 30.0,
            start_delay_s: 0.5,
            linger_s: 1.0,
            matcher_wait_s: 10.0,
            prerender: false,
            preview_decimation: 8,
        }
    }
}

/// The simulator's parameters from the capture's (`source: sim`): the preset,
/// then each of `effects`, with motion timed at the capture's frame rate.
pub fn sim_params(params: &CaptureParams) -> Result<SimParams, NodeError> {
    let mut sim = SimParams::preset(&params.physics)
        .map_err(|e| NodeError::param("physics", e.to_string()))?;
    sim.supersample = params.supersample;
    sim.line_positions = params.line_positions;
    sim.seed = params.seed;
    sim.frame_rate_hz = params.rate_hz;
    for item in params.effects.split(',').map(str::trim).filter(|t| !t.is_empty()) {
        let (effect, magnitude) =
            Effect::parse(item).map_err(|e| NodeError::param("effects", e.to_string()))?;
        effect.apply(&mut sim, magnitude);
    }
    sim.validate()
        .map_err(|e| NodeError::param("effects", e.to_string()))?;
    Ok(sim)
}

impl NodeParams for CaptureParams {
    const NODE: &'static str = "stereo_capture";
    /// The pace of the next scan's frames (capture_loop.rs applies it).
    const WRITABLE: &'static [&'static str] = &["rate_hz"];
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "source", description: "where frames come from: the built-in simulator, a sample folder with frames/, or the scans recorded in an MCAP bag", unit: "-", range: Range::Choice(&["sim", "dataset", "bag"]) },
            ParamSpec { name: "object", description: "simulated object (source sim): test-field, gnome, bust, relief, vase, blob, plane, sphere, box", unit: "-", range: Range::Any },
            ParamSpec { name: "mesh", description: "a part's mesh file (.stl, .ply, .obj) to simulate instead of `object`, e.g. its CAD; source sim", unit: "path", range: Range::Any },
            ParamSpec { name: "mesh_scale", description: "metres per unit of the mesh file (0.001 for millimetres)", unit: "m", range: Range::Num(1e-9, 1e9) },
            ParamSpec { name: "defect", description: "simulated defect pressed into `mesh` before rendering, \"dent|bump:centre=x,y,z|centre_mm=x,y,z,radius_mm=R,depth_mm=D\", the whole part scaled, \"scale:percent=P[,centre_mm=x,y,z]\" (shrinkage; about the bounding box's centre by default), a hole capped, \"missing_hole:centre_mm=x,y,z,diameter_mm=D[,axis=ax,ay,az]\", or a flange bent, \"bend:hinge_mm=x,y,z,axis=ax,ay,az,side=sx,sy,sz,angle_deg=A\" (the mesh's frame after mesh_scale; the reference to inspect against stays nominal); empty = none", unit: "-", range: Range::Any },
            ParamSpec { name: "pose", description: "object pose \"x,y,z,yaw,pitch,roll\" in the rig frame (metres, degrees; linematch sim --pose); empty = the object's own, 0.7 m ahead", unit: "-", range: Range::Any },
            ParamSpec { name: "scale", description: "image scale of cameras and projector (1 = 1328x1048 px); source sim", unit: "1", range: Range::Num(0.05, 2.0) },
            ParamSpec { name: "line_positions", description: "line positions (frame pairs) per scan, 0 = half the projector width; source sim", unit: "1", range: Range::Num(0.0, 4096.0) },
            ParamSpec { name: "supersample", description: "camera supersampling per pixel axis; source sim", unit: "1", range: Range::Num(1.0, 4.0) },
            ParamSpec { name: "seed", description: "sensor noise and texture seed; source sim", unit: "1", range: Range::Num(0.0, 1e15) },
            ParamSpec { name: "physics", description: "simulator physics preset: default, or field (every effect at its field value: subsurface scattering, interreflection, speckle, fixed pattern, black level, vibration; docs/simulator.md); source sim", unit: "-", range: Range::Choice(&["default", "field"]) },
            ParamSpec { name: "effects", description: "effects of a real scanner added after the preset, comma-separated NAME[=MAGNITUDE]: subsurface (mean free path, mm), interreflection (rays per pixel), speckle (contrast), fixed-pattern (PRNU fraction), black-level (DN), motion (vibration amplitude, mm; timed at rate_hz); empty = none; source sim", unit: "-", range: Range::Any },
            ParamSpec { name: "rig_file", description: "rig calibration YAML (empty = the built-in Table 1 rig, scaled); source sim", unit: "path", range: Range::Any },
            ParamSpec { name: "calibration_file", description: "rig calibration the cameras announce (camera_info, /tf_static), e.g. `linematch calibrate solve`'s est.yaml, while the simulator renders with rig_file, the true rig: the nodes downstream then match and triangulate with calibration error, as a real cell does; for the rendered image size (calibrate at the same scale); empty = rig_file; source sim", unit: "path", range: Range::Any },
            ParamSpec { name: "dataset_dir", description: "sample folder with S_l.png, S_r.png, rig.yaml, frames/left_NNNN.png …; source dataset", unit: "path", range: Range::Any },
            ParamSpec { name: "bag_file", description: "MCAP bag recorded from the suite (bag_recorder): its camera_info, /tf_static, textures, frames and scan events; scans repeat in turn; source bag", unit: "path", range: Range::Any },
            ParamSpec { name: "rate_hz", description: "camera frame rate the frame pairs are paced at", unit: "Hz", range: Range::Num(0.1, 10000.0) },
            ParamSpec { name: "scans", description: "scans to capture before exiting, 0 = continuous", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "start", description: "auto: each scan starts on its own (after wait_for_subscribers); trigger: each scan starts on a call of the std_srvs/Trigger service ~/capture or a goal of the linematch_msgs/action/Scan action ~/scan", unit: "-", range: Range::Choice(&["auto", "trigger"]) },
            ParamSpec { name: "output_dir", description: "folder where each simulated scan's ground truth is written, <output_dir>/<scan_id>/ in the sample layout; empty = none", unit: "path", range: Range::Any },
            ParamSpec { name: "ground_truth", description: "how a scan's ground truth reaches the nodes that measure: topics = on ground_truth/flow (32FC2) and ground_truth/mesh (Marker TRIANGLE_LIST) under the scan's START stamp, any host (sim: the simulator's; dataset: the folder's B.exr, mesh.ply; bag: the recorded ones), and a folder holding it, if any, still named in ScanEvent.message (the measuring nodes take the topics first); folder = only the folder named in ScanEvent.message, for a file system shared by every node (sim: output_dir's, required; dataset: dataset_dir; bag: the recorded message); none = neither", unit: "-", range: Range::Choice(&["topics", "folder", "none"]) },
            ParamSpec { name: "scan_id_prefix", description: "scan ids are this prefix plus, with output_dir, a 4-digit counter that continues after the highest id already there, or, without it, the capture's start time (UTC, ms) and a 4-digit counter: PREFIXyyyymmddThhmmss.mmmZ_NNNN; a restarted capture never reuses an id", unit: "-", range: Range::Any },
            ParamSpec { name: "wait_for_subscribers", description: "before each scan, wait until scan_events has this many subscribers", unit: "1", range: Range::Num(0.0, 1000.0) },
            ParamSpec { name: "wait_timeout_s", description: "longest wait for subscribers before scanning anyway", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "start_delay_s", description: "pause after the static messages and before the first scan", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last scan so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "matcher_wait_s", description: "a ~/scan goal ends when line_matcher says on scan_ends how it ended the goal's scan; after the capture's COMPLETE, the longest wait for that (line_matcher's idle_timeout_s, complete_wait_s and the time to finish the flow, with margin) before the result says it gave up; no wait when no line_matcher publishes scan_ends", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "prerender", description: "source sim: synthesise the whole sweep into memory once (2 x width x height bytes per line position: 1.78 GB at full size, 640 positions) so the frames go out at the camera rate even when synthesis alone is slower than that", unit: "bool", range: Range::Any },
            ParamSpec { name: "preview_decimation", description: "every Nth frame pair (frame index divisible by N) also goes out on left/image_preview and right/image_preview, best effort, for viewers (the rerun bridge); 0 = no preview", unit: "1", range: Range::Num(0.0, 100000.0) },
        ];
        S
    }
}

enum Source {
    Sim {
        scan: Box<Scan>,
        scratch: Box<[FrameScratch; 2]>,
        frames: [Vec<u8>; 2],
        /// The whole sweep, synthesised once (`prerender`).
        sweep: Option<Vec<[Vec<u8>; 2]>>,
    },
    Dataset {
        dir: PathBuf,
        rig: Box<Rig>,
        columns: Vec<f64>,
    },
    Bag {
        rig: Box<Rig>,
        scans: Vec<BagScan>,
        current: usize,
    },
}

/// One scan read from a bag.
struct BagScan {
    /// The START event's message (the recorded scan's ground-truth folder, if any).
    sample_dir: String,
    /// The recorded scan's ground-truth messages (`ground_truth/*`), if any.
    truth: Vec<Out>,
    textures: [Image; 2],
    /// Left image, right image, projector column, in frame order.
    frames: Vec<(Image, Image, f64)>,
}

/// Frames of a scan being read from a bag, by stamp: left, right, frame_info.
type PendingFrames =
    std::collections::BTreeMap<i64, (Option<Image>, Option<Image>, Option<FrameInfo>)>;
/// A scan being read from a bag: the scan, its textures so far, its frames so far.
type OpenScan = (BagScan, [Option<Image>; 2], PendingFrames);

/// Reads the scans of a bag recorded from the suite: topics are recognised by
/// their names relative to any namespace (`…/left/image_raw`, `/tf_static`, …).
fn read_bag_scans(path: &Path) -> Result<(Rig, Vec<BagScan>), NodeError> {
    let bad = |r: String| NodeError::param("bag_file", format!("{}: {r}", path.display()));
    let bag =
        bag::Bag::open_nonempty(path).map_err(|e| NodeError::param("bag_file", e.to_string()))?;
    if let Some(d) = &bag.damage {
        eprintln!(
            "[stereo_capture] warning: {}: {d}; using the readable part",
            path.display()
        );
    }
    let ends = |name: &str, t: &str| name == t || name.ends_with(&format!("/{t}"));
    let mut rig_source = super::RigSource::default();
    let mut scans: Vec<BagScan> = Vec::new();
    let mut open: Option<OpenScan> = None;
    let close = |o: OpenScan, scans: &mut Vec<BagScan>| {
        let (mut s, tex, frames) = o;
        let [Some(tl), Some(tr)] = tex else { return };
        s.textures = [tl, tr];
        let mut f: Vec<(u32, Image, Image, f64)> = frames
            .into_values()
            .filter_map(|(l, r, i)| Some((i.as_ref()?.frame_index, l?, r?, i?.projector_column)))
            .collect();
        f.sort_by_key(|x| x.0);
        s.frames = f.into_iter().map(|(_, l, r, c)| (l, r, c)).collect();
        if !s.frames.is_empty() {
            scans.push(s);
        }
    };
    for m in &bag.messages {
        let name = bag.topic_of(m).name.clone();
        let d = |e: bag::BagError| bad(e.to_string());
        if ends(&name, topics::TF_STATIC) {
            rig_source.on_tf(bag.decode(m).map_err(d)?);
        } else if let Some(i) = [
            topics::LEFT_INFO,
            topics::RIGHT_INFO,
            topics::PROJECTOR_INFO,
        ]
        .iter()
        .position(|t| ends(&name, t))
        {
            rig_source.on_camera_info(i, bag.decode(m).map_err(d)?);
        } else if ends(&name, topics::SCAN_EVENTS) {
            let ev: ScanEvent = bag.decode(m).map_err(d)?;
            if ev.event == ScanEvent::START {
                if let Some(o) = open.take() {
                    close(o, &mut scans);
                }
                let s = BagScan {
                    sample_dir: ev.message,
                    truth: Vec::new(),
                    textures: Default::default(),
                    frames: Vec::new(),
                };
                open = Some((s, [None, None], PendingFrames::new()));
            } else if ev.event == ScanEvent::COMPLETE {
                if let Some(o) = open.take() {
                    close(o, &mut scans);
                }
            }
        } else if let Some((s, tex, frames)) = open.as_mut() {
            if ends(&name, topics::GT_FLOW) {
                s.truth
                    .push(Out::new(topics::GT_FLOW, Msg::Image(bag.decode(m).map_err(d)?)));
            } else if ends(&name, topics::GT_MESH) {
                s.truth
                    .push(Out::new(topics::GT_MESH, Msg::Marker(bag.decode(m).map_err(d)?)));
            } else if let Some(i) = [topics::LEFT_TEXTURE, topics::RIGHT_TEXTURE]
                .iter()
                .position(|t| ends(&name, t))
            {
                tex[i] = Some(bag.decode(m).map_err(d)?);
            } else if ends(&name, topics::LEFT_IMAGE) || ends(&name, topics::RIGHT_IMAGE) {
                let img: Image = bag.decode(m).map_err(d)?;
                let e = frames
                    .entry(super::stamp_key(&img.header.stamp))
                    .or_default();
                if ends(&name, topics::LEFT_IMAGE) {
                    e.0 = Some(img)
                } else {
                    e.1 = Some(img)
                }
            } else if ends(&name, topics::FRAME_INFO) {
                let fi: FrameInfo = bag.decode(m).map_err(d)?;
                let key = super::stamp_key(&fi.header.stamp);
                frames.entry(key).or_default().2 = Some(fi);
            }
        }
    }
    if let Some(o) = open.take() {
        eprintln!(
            "[stereo_capture] warning: {}: the last scan has no COMPLETE event; using its frames",
            path.display()
        );
        close(o, &mut scans);
    }
    let rig = rig_source
        .rig()
        .map_err(|e| {
            bad(format!(
                "no rig from the bag's camera_info and /tf_static: {e}"
            ))
        })?
        .clone();
    if scans.is_empty() {
        return Err(bad("the bag holds no complete scan (START, both textures, frame pairs with their frame_info)".into()));
    }
    Ok((rig, scans))
}

struct Running {
    id: String,
    next: usize,
    sample_dir: String,
}

/// The capture node's logic.
pub struct Capture {
    pub params: CaptureParams,
    source: Source,
    frames: RigFrames,
    /// The counter of the first scan of this process (past the ids already in
    /// `output_dir`, so a restarted capture's ids are new and nothing is overwritten).
    first_id: u32,
    /// Without `output_dir`: this capture's start time, part of every scan id
    /// (a restarted capture's ids are new though the counter starts again at 0).
    run_id: Option<String>,
    ground_truth: GroundTruthMode,
    scans_started: u32,
    scans_done: u32,
    running: Option<Running>,
    triggered: bool,
    /// `calibration_file`'s rig: what the cameras announce instead of the
    /// rendering rig (source sim).
    announced: Option<Box<Rig>>,
}

fn header(stamp: Time, frame: &str) -> Header {
    Header::new(stamp, frame.to_string())
}

impl Capture {
    /// Renders the simulated scan (the expensive part, once) or opens the dataset.
    pub fn new(params: CaptureParams) -> Result<Capture, NodeError> {
        let source = match params.source.as_str() {
            "sim" => {
                let base = if params.rig_file.is_empty() {
                    Rig::table1()
                } else {
                    load_rig(Path::new(&params.rig_file))?
                };
                let rig = if params.scale == 1.0 {
                    base
                } else {
                    base.scaled(params.scale)
                };
                let scene = super::sim_scene::sim_scene(&params)?;
                let sim = sim_params(&params)?;
                let scan = Scan::render(&rig, &scene, &sim)?;
                let n = scan.cameras[0].width * scan.cameras[0].height;
                let mut scratch = Box::new([scan.scratch(Side::Left), scan.scratch(Side::Right)]);
                let sweep = params.prerender.then(|| {
                    let started = std::time::Instant::now();
                    let sweep: Vec<[Vec<u8>; 2]> = (0..scan.num_frames())
                        .map(|k| {
                            let mut f = [vec![0; n], vec![0; n]];
                            scan.frame_pair(k, &mut scratch, &mut f);
                            f
                        })
                        .collect();
                    eprintln!(
                        "[stereo_capture] prerender: {} frame pairs synthesised in {:.2} s ({:.0} MiB)",
                        sweep.len(),
                        started.elapsed().as_secs_f64(),
                        (2 * n * sweep.len()) as f64 / (1024.0 * 1024.0)
                    );
                    sweep
                });
                Source::Sim {
                    scan: Box::new(scan),
                    scratch,
                    frames: [vec![0; n], vec![0; n]],
                    sweep,
                }
            }
            "dataset" => {
                let dir = PathBuf::from(&params.dataset_dir);
                if params.dataset_dir.is_empty() {
                    return Err(NodeError::param(
                        "dataset_dir",
                        "source `dataset` needs a sample folder",
                    ));
                }
                let rig = load_rig(&dir.join("rig.yaml"))?;
                let meta: serde_json::Value = std::fs::read(dir.join("meta.json"))
                    .ok()
                    .and_then(|b| serde_json::from_slice(&b).ok())
                    .unwrap_or_default();
                let n = match meta
                    .get("line_positions")
                    .and_then(serde_json::Value::as_u64)
                {
                    Some(n) => n as usize,
                    None => (0..)
                        .take_while(|k| dir.join(format!("frames/left_{k:04}.png")).is_file())
                        .count(),
                };
                if n == 0 {
                    return Err(NodeError::param(
                        "dataset_dir",
                        format!("{}: no frames/left_0000.png", dir.display()),
                    ));
                }
                let step = meta
                    .pointer("/params/line_step_proj_px")
                    .and_then(serde_json::Value::as_f64)
                    .unwrap_or(1.0);
                let first = rig.projector.cx_px - (n as f64 - 1.0) / 2.0 * step;
                let columns = (0..n).map(|k| first + k as f64 * step).collect();
                Source::Dataset {
                    dir,
                    rig: Box::new(rig),
                    columns,
                }
            }
            "bag" => {
                if params.bag_file.is_empty() {
                    return Err(NodeError::param(
                        "bag_file",
                        "source `bag` needs a bag file",
                    ));
                }
                let (rig, scans) = read_bag_scans(Path::new(&params.bag_file))?;
                Source::Bag {
                    rig: Box::new(rig),
                    scans,
                    current: 0,
                }
            }
            other => {
                return Err(NodeError::param(
                    "source",
                    format!("unknown source `{other}` (sim, dataset, bag)"),
                ))
            }
        };
        let announced = match (params.calibration_file.as_str(), &source) {
            ("", _) => None,
            (file, Source::Sim { scan, .. }) => {
                let est = load_rig(Path::new(file))?;
                if let Some(why) = est.image_size_mismatch(&scan.rig) {
                    return Err(NodeError::param(
                        "calibration_file",
                        format!("{file} is {why}: calibrate at the same scale"),
                    ));
                }
                Some(Box::new(est))
            }
            (_, _) => return Err(NodeError::param(
                "calibration_file",
                format!(
                    "applies to source sim; source {} announces the rig its frames were taken with",
                    params.source
                ),
            )),
        };
        let ground_truth = GroundTruthMode::parse(&params.ground_truth)?;
        if ground_truth == GroundTruthMode::Folder
            && params.source == "sim"
            && params.output_dir.is_empty()
        {
            return Err(NodeError::param(
                "ground_truth",
                "`folder` with source sim writes the ground truth to output_dir: set output_dir (or use topics)",
            ));
        }
        let first_id = next_free_id(&params.output_dir, &params.scan_id_prefix);
        let run_id = params.output_dir.is_empty().then(|| run_id(chrono::Utc::now()));
        Ok(Capture {
            params,
            source,
            frames: RigFrames::default(),
            first_id,
            run_id,
            ground_truth,
            scans_started: first_id,
            scans_done: 0,
            running: None,
            triggered: false,
            announced,
        })
    }

    /// The rig the cameras announce on camera_info and /tf_static: the
    /// calibration (`calibration_file`) where one is given, else the rig the
    /// frames are taken with.
    pub fn rig(&self) -> &Rig {
        if let Some(r) = &self.announced {
            return r;
        }
        match &self.source {
            Source::Sim { scan, .. } => &scan.rig,
            Source::Dataset { rig, .. } | Source::Bag { rig, .. } => rig,
        }
    }

    /// The simulated scan (source `sim`).
    pub fn sim_scan(&self) -> Option<&Scan> {
        match &self.source {
            Source::Sim { scan, .. } => Some(scan),
            Source::Dataset { .. } | Source::Bag { .. } => None,
        }
    }

    /// Frame pairs per scan.
    pub fn num_frames(&self) -> usize {
        match &self.source {
            Source::Sim { scan, .. } => scan.num_frames(),
            Source::Dataset { columns, .. } => columns.len(),
            Source::Bag { scans, current, .. } => scans.get(*current).map_or(0, |s| s.frames.len()),
        }
    }

    /// Scans completed so far.
    pub fn scans_done(&self) -> u32 {
        self.scans_done
    }

    /// Whether every requested scan is done (never with `scans` 0).
    pub fn finished(&self) -> bool {
        self.params.scans > 0 && self.scans_done >= self.params.scans
    }

    /// Whether a requested scan (a `~/capture` call or a `~/scan` goal) may be
    /// taken now: `start` is `trigger`, no scan runs or waits, scans remain.
    pub fn can_request(&self) -> Result<(), String> {
        if self.params.start != "trigger" {
            return Err("start is `auto`: scans start on their own (set start: trigger to start them with ~/capture or ~/scan)".into());
        }
        if self.finished() {
            return Err(format!("all {} scans are done", self.params.scans));
        }
        if self.running.is_some() || self.triggered {
            return Err("a scan is in progress".into());
        }
        Ok(())
    }

    /// Whether a `~/scan` goal's object can be scanned: empty (the configured
    /// one) or, with source `sim`, a built-in object's name.
    pub fn check_object(&self, object: &str) -> Result<(), String> {
        if object.is_empty() || object == self.params.object && self.params.source == "sim" {
            return Ok(());
        }
        if self.params.source != "sim" {
            return Err(format!(
                "source `{}` scans what it holds; the goal's object must be empty (got `{object}`)",
                self.params.source
            ));
        }
        BuiltinObject::from_name(object).map(|_| ()).ok_or_else(|| {
            format!(
                "unknown object `{object}` (known: {})",
                BuiltinObject::names()
            )
        })
    }

    /// Marks a requested scan to start at the next [`Capture::take_trigger`]
    /// (after [`Capture::can_request`] said yes).
    pub fn request_scan(&mut self) {
        self.triggered = true;
    }

    /// Withdraws a requested scan that has not started (its goal was canceled).
    pub fn clear_request(&mut self) {
        self.triggered = false;
    }

    /// Switches the simulated object (source `sim`), rendering its scan; nothing
    /// for an empty name or the current object.
    pub fn set_object(&mut self, object: &str) -> Result<(), NodeError> {
        if object.is_empty() || object == self.params.object && self.params.mesh.is_empty() {
            return Ok(());
        }
        self.check_object(object)
            .map_err(|r| NodeError::param("object", r))?;
        let mut p = self.params.clone();
        p.object = object.to_string();
        // A goal's built-in object replaces a configured part mesh (and its defect, pose).
        p.mesh.clear();
        p.defect.clear();
        p.pose.clear();
        let fresh = Capture::new(p)?;
        self.params = fresh.params;
        self.source = fresh.source;
        Ok(())
    }

    /// A call of `~/capture` (std_srvs/Trigger): accepted when
    /// [`Capture::can_request`]; the scan then starts at the next
    /// [`Capture::take_trigger`].
    pub fn on_trigger(&mut self) -> msgs::std_srvs::TriggerResponse {
        if let Err(m) = self.can_request() {
            return msgs::std_srvs::TriggerResponse {
                success: false,
                message: m,
            };
        }
        self.request_scan();
        msgs::std_srvs::TriggerResponse {
            success: true,
            message: format!(
                "{} starts ({} frame pairs)",
                self.next_scan_id(),
                self.num_frames()
            ),
        }
    }

    /// The id the next scan gets: the prefix, the run (without `output_dir`)
    /// and the counter, e.g. `scan_0003` or `scan_20261218T172037.123Z_0000`.
    pub fn next_scan_id(&self) -> String {
        scan_id(
            &self.params.scan_id_prefix,
            self.run_id.as_deref(),
            self.scans_started,
        )
    }

    /// The running scan's id.
    pub fn scan_id(&self) -> Option<&str> {
        self.running.as_ref().map(|r| r.id.as_str())
    }

    /// Frame pairs of the running scan emitted so far.
    pub fn frames_sent(&self) -> Option<usize> {
        self.running.as_ref().map(|r| r.next.min(self.num_frames()))
    }

    /// Stops the running scan stamped `now`: a `ScanEvent` ABORT with the frame
    /// pairs sent (the matcher discards the scan). The scan does not count as done.
    pub fn abort(&mut self, now: Time, why: &str) -> Vec<Out> {
        let Some(run) = self.running.take() else {
            return Vec::new();
        };
        let event = ScanEvent {
            header: header(now, &self.frames.rig),
            scan_id: run.id,
            event: ScanEvent::ABORT,
            frame_count: run.next as u32,
            line_positions: self.num_frames() as u32,
            message: why.to_string(),
        };
        vec![Out::new(topics::SCAN_EVENTS, Msg::ScanEvent(event))]
    }

    /// Whether the next scan may start now: always with `start: auto`, after an
    /// accepted `~/capture` call with `start: trigger` (consumed).
    pub fn take_trigger(&mut self) -> bool {
        if self.params.start != "trigger" {
            return true;
        }
        std::mem::take(&mut self.triggered)
    }

    /// Whether a scan is in progress.
    pub fn scanning(&self) -> bool {
        self.running.is_some()
    }

    /// `/tf_static` and the three `camera_info` (transient local, for late
    /// joiners; [`Capture::step`] sends the left and right ones again with each
    /// frame under its stamp).
    pub fn static_messages(&self, now: Time) -> Vec<Out> {
        let rig = self.rig();
        let f = &self.frames;
        vec![
            Out::new(topics::TF_STATIC, Msg::Tf(rig_to_tf(rig, f, now))),
            Out::new(
                topics::LEFT_INFO,
                Msg::CameraInfo(camera_info_from_camera(&rig.left, header(now, &f.left))),
            ),
            Out::new(
                topics::RIGHT_INFO,
                Msg::CameraInfo(camera_info_from_camera(&rig.right, header(now, &f.right))),
            ),
            Out::new(
                topics::PROJECTOR_INFO,
                Msg::CameraInfo(camera_info_from_camera(
                    &rig.projector,
                    header(now, &f.projector),
                )),
            ),
        ]
    }

    /// Starts a scan stamped `now`: writes its ground truth (source `sim`, with
    /// `output_dir`), emits START, the ground truth (`ground_truth: topics`,
    /// where the source has it) and the two textures.
    pub fn start_scan(&mut self, now: Time) -> Result<Vec<Out>, NodeError> {
        let id = self.next_scan_id();
        self.scans_started += 1;
        let mode = self.ground_truth;
        let gt_header = header(now, &self.frames.left);
        let (textures, sample_dir, truth) = match &mut self.source {
            Source::Sim { scan, .. } => {
                let dir = if self.params.output_dir.is_empty() {
                    String::new()
                } else {
                    let d = Path::new(&self.params.output_dir).join(&id);
                    std::fs::create_dir_all(&d)
                        .map_err(|e| NodeError::other(d.display().to_string(), e.to_string()))?;
                    scan::dataset::write_sample(&d, scan, None, false, &mut || {})?;
                    d.display().to_string()
                };
                let truth = match mode {
                    GroundTruthMode::Topics => ground_truth::sim_messages(scan, gt_header)?,
                    _ => Vec::new(),
                };
                ([scan.texture(Side::Left), scan.texture(Side::Right)], dir, truth)
            }
            Source::Dataset { dir, .. } => {
                let t: [RgbImage; 2] = [
                    read_rgb_png(&dir.join("S_l.png"))?,
                    read_rgb_png(&dir.join("S_r.png"))?,
                ];
                let truth = match mode {
                    GroundTruthMode::Topics => ground_truth::folder_messages(dir, gt_header)?,
                    _ => Vec::new(),
                };
                (t, dir.display().to_string(), truth)
            }
            Source::Bag { scans, current, .. } => {
                *current = (self.scans_started - self.first_id - 1) as usize % scans.len().max(1);
                let s = &scans[*current];
                let t = [image_to_rgb(&s.textures[0])?, image_to_rgb(&s.textures[1])?];
                // What the bag has, under the new START stamp.
                let truth = match mode {
                    GroundTruthMode::None | GroundTruthMode::Folder => Vec::new(),
                    _ => s
                        .truth
                        .iter()
                        .cloned()
                        .map(|mut o| {
                            match &mut o.msg {
                                Msg::Image(i) => i.header.stamp = now,
                                Msg::Marker(m) => m.header.stamp = now,
                                _ => {}
                            }
                            o
                        })
                        .collect(),
                };
                (t, s.sample_dir.clone(), truth)
            }
        };
        // The folder (sim: written to output_dir; dataset: its own; bag: the
        // recorded message) is named in START unless told none; with topics the
        // nodes that measure take the topics first.
        let sample_dir = match mode {
            GroundTruthMode::None => String::new(),
            _ => sample_dir,
        };
        let n = self.num_frames() as u32;
        let event = ScanEvent {
            header: header(now, &self.frames.rig),
            scan_id: id.clone(),
            event: ScanEvent::START,
            frame_count: 0,
            line_positions: n,
            message: sample_dir.clone(),
        };
        let [tl, tr] = textures;
        let mut out = vec![Out::new(topics::SCAN_EVENTS, Msg::ScanEvent(event))];
        out.extend(truth);
        out.extend([
            Out::new(
                topics::LEFT_TEXTURE,
                Msg::Image(rgb_to_image(tl, header(now, &self.frames.left))),
            ),
            Out::new(
                topics::RIGHT_TEXTURE,
                Msg::Image(rgb_to_image(tr, header(now, &self.frames.right))),
            ),
        ]);
        self.running = Some(Running {
            id,
            next: 0,
            sample_dir,
        });
        Ok(out)
    }

    /// One step of a running scan stamped `now`: the next frame pair, or COMPLETE
    /// after the last one. Nothing when no scan runs.
    pub fn step(&mut self, now: Time) -> Result<Vec<Out>, NodeError> {
        let n = self.num_frames();
        let Some(run) = self.running.as_mut() else {
            return Ok(Vec::new());
        };
        if run.next >= n {
            let event = ScanEvent {
                header: header(now, &self.frames.rig),
                scan_id: run.id.clone(),
                event: ScanEvent::COMPLETE,
                frame_count: n as u32,
                line_positions: n as u32,
                message: run.sample_dir.clone(),
            };
            self.running = None;
            self.scans_done += 1;
            return Ok(vec![Out::new(topics::SCAN_EVENTS, Msg::ScanEvent(event))]);
        }
        let k = run.next;
        run.next += 1;
        let id = run.id.clone();
        let (left, right, column) = match &mut self.source {
            Source::Sim {
                scan,
                scratch,
                frames,
                sweep,
            } => {
                // The prerendered pair, or one synthesised now into the scratch frames.
                let [fl, fr] = match sweep.as_ref().and_then(|s| s.get(k)) {
                    Some(pair) => pair,
                    None => {
                        scan.frame_pair(k, scratch, frames);
                        &*frames
                    }
                };
                let (w, h) = (scan.cameras[0].width as u32, scan.cameras[0].height as u32);
                let l = GrayImage::from_raw(w, h, fl.clone());
                let r = GrayImage::from_raw(w, h, fr.clone());
                match (l, r) {
                    (Some(l), Some(r)) => (
                        gray_to_image(l, header(now, &self.frames.left)),
                        gray_to_image(r, header(now, &self.frames.right)),
                        scan.line_columns[k],
                    ),
                    _ => return Err(NodeError::other("frame", "size mismatch")),
                }
            }
            Source::Dataset { dir, columns, .. } => (
                gray_to_image(
                    read_gray_png(&dir.join(format!("frames/left_{k:04}.png")))?,
                    header(now, &self.frames.left),
                ),
                gray_to_image(
                    read_gray_png(&dir.join(format!("frames/right_{k:04}.png")))?,
                    header(now, &self.frames.right),
                ),
                columns[k],
            ),
            Source::Bag { scans, current, .. } => {
                let (l, r, c) = &scans[*current].frames[k];
                let (mut l, mut r) = (l.clone(), r.clone());
                l.header = header(now, &self.frames.left);
                r.header = header(now, &self.frames.right);
                (l, r, *c)
            }
        };
        let info = FrameInfo {
            header: header(now, &self.frames.left),
            scan_id: id,
            kind: FrameInfo::LINE,
            frame_index: k as u32,
            projector_column: column,
        };
        // camera_info with every frame under the frame's stamp, as image_transport's
        // CameraSubscriber, image_proc and RViz's Camera display pair them.
        let rig = self.rig();
        let infos = [
            camera_info_from_camera(&rig.left, left.header.clone()),
            camera_info_from_camera(&rig.right, right.header.clone()),
        ];
        let [info_l, info_r] = infos;
        let d = self.params.preview_decimation as usize;
        let preview = (d > 0 && k % d == 0).then(|| {
            [
                Out::new(topics::LEFT_PREVIEW, Msg::Image(left.clone())),
                Out::new(topics::RIGHT_PREVIEW, Msg::Image(right.clone())),
            ]
        });
        let mut out = vec![
            Out::new(topics::LEFT_IMAGE, Msg::Image(left)),
            Out::new(topics::LEFT_INFO, Msg::CameraInfo(info_l)),
            Out::new(topics::RIGHT_IMAGE, Msg::Image(right)),
            Out::new(topics::RIGHT_INFO, Msg::CameraInfo(info_r)),
            Out::new(topics::FRAME_INFO, Msg::FrameInfo(info)),
        ];
        out.extend(preview.into_iter().flatten());
        Ok(out)
    }
}

/// The counter after the highest `PREFIXNNNN` entry of `output_dir` (0 when it is
/// empty, absent or unset): scan ids persist across restarts through the folders
/// the capture writes.
fn next_free_id(output_dir: &str, prefix: &str) -> u32 {
    if output_dir.is_empty() {
        return 0;
    }
    let Ok(entries) = std::fs::read_dir(output_dir) else {
        return 0;
    };
    entries
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().into_string().ok()?;
            name.strip_prefix(prefix)?.parse::<u32>().ok()
        })
        .max()
        .map_or(0, |n| n.saturating_add(1))
}

/// A run id: the capture's start time, UTC to the millisecond
/// (`20261218T172037.123Z`): sortable, readable, new at every start.
pub fn run_id(t: chrono::DateTime<chrono::Utc>) -> String {
    t.format("%Y%m%dT%H%M%S%.3fZ").to_string()
}

/// A scan id: `PREFIXNNNN`, or with a run `PREFIXRUN_NNNN`.
pub fn scan_id(prefix: &str, run: Option<&str>, counter: u32) -> String {
    match run {
        Some(r) => format!("{prefix}{r}_{counter:04}"),
        None => format!("{prefix}{counter:04}"),
    }
}
