//! The bridge's logic: a step struct fed messages with the time passed in.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use crate::rr::{self, RecordingStream};
use linematch_nodes::node::{stamp_key, Drops, NodeError, RigSource};
use msgs::builtin_interfaces::Time;
use msgs::convert::{
    image_to_flow, image_to_gray, image_to_rgb, mesh_from_msg, point_cloud_from_msg,
};
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::sensor_msgs::{CameraInfo, Image, PointCloud2};
use msgs::shape_msgs::Mesh;
use msgs::tf2_msgs::TFMessage;
use scan::io::{read_flow_exr, FlowImage};
use scan::scene::{load_mesh, Tracer};

mod inspection;

use crate::convert::{colour_at, f32_bytes, transform_of, vertex_normals};
use crate::recording::rerun_err;
use crate::{paths, timelines, BridgeParams, NODE};

/// Which flow topic.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FlowKind {
    Rough,
    Refined,
}

impl FlowKind {
    pub fn name(self) -> &'static str {
        match self {
            FlowKind::Rough => "rough",
            FlowKind::Refined => "refined",
        }
    }
}

/// What was logged, for tests and `/diagnostics`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BridgeStats {
    /// Frame images logged, per side (left, right).
    pub frames_logged: [u64; 2],
    /// Frame images seen (logged or decimated away), per side.
    pub frames_seen: [u64; 2],
    pub textures_logged: u64,
    /// Flows logged, rough and refined.
    pub flows_logged: [u64; 2],
    /// EPE maps logged, rough and refined.
    pub epe_maps_logged: [u64; 2],
    pub clouds_logged: u64,
    /// Valid (finite) points in the last cloud logged.
    pub last_cloud_points: usize,
    pub sd_maps_logged: u64,
    pub meshes_logged: u64,
    /// Triangles of the last mesh logged.
    pub last_mesh_triangles: usize,
    /// Times the rig (three pinholes and transforms) was logged.
    pub rigs_logged: u64,
    pub events_logged: u64,
    /// Deviation clouds and verdicts of the inspector logged.
    pub deviations_logged: u64,
    pub verdicts_logged: u64,
}

/// A scan's reference surface: a folder's `mesh.ply`, or from `ground_truth/mesh`.
enum TruthMesh {
    File(PathBuf),
    Mesh(scan::scene::Mesh),
}

/// One scan as the bridge knows it.
struct ScanState {
    index: i64,
    id: String,
    /// Frames of the sweep (from COMPLETE, else the highest frame index + 1).
    frames: i64,
    truth: Option<FlowImage>,
    truth_mesh: Option<TruthMesh>,
    /// Seconds (the caller's clock) when COMPLETE or ABORT came.
    completed_at: Option<f64>,
    got_points: bool,
    got_mesh: bool,
    done: bool,
}

/// A frame stamp waiting for its frame_info (or for its second image).
#[derive(Default)]
struct PendingFrame {
    /// (scan index, frame index, whether it is logged).
    info: Option<(i64, i64, bool)>,
    images: Vec<(usize, Image)>,
    seen: [bool; 2],
}

/// The bridge's logic.
pub struct RerunBridge {
    pub params: BridgeParams,
    rec: RecordingStream,
    rig: RigSource,
    rig_logged: bool,
    scans: BTreeMap<i64, ScanState>,
    /// Scan id → START stamp key (the key of `scans`).
    ids: HashMap<String, i64>,
    next_index: i64,
    frames: BTreeMap<i64, PendingFrame>,
    /// The scan of the last cloud (the mesh that follows belongs to it).
    last_points_scan: Option<i64>,
    pub drops: Drops,
    pub stats: BridgeStats,
    done: u32,
}

impl RerunBridge {
    /// A bridge logging into `rec` (see [`open_recording`]).
    pub fn new(params: BridgeParams, rec: RecordingStream) -> Result<RerunBridge, NodeError> {
        let bridge = RerunBridge {
            params,
            rec,
            rig: RigSource::new("")?,
            rig_logged: false,
            scans: BTreeMap::new(),
            ids: HashMap::new(),
            next_index: 0,
            frames: BTreeMap::new(),
            last_points_scan: None,
            drops: Drops::default(),
            stats: BridgeStats::default(),
            done: 0,
        };
        // The rig frame: x towards the right camera, y down, z towards the object.
        let r = bridge
            .rec
            .log_static(paths::WORLD, &rr::ViewCoordinates::RDF());
        bridge.check(r)?;
        Ok(bridge)
    }

    fn check(&self, r: rr::RecordingStreamResult<()>) -> Result<(), NodeError> {
        r.map_err(|e| rerun_err("rerun", e))
    }

    /// Logs one archetype; a failure is counted, not fatal.
    fn log(&mut self, path: &str, what: &impl rr::AsComponents) {
        if let Err(e) = self.rec.log(path, what) {
            self.drops.drop(NODE, "rerun error", e);
        }
    }

    fn log_static(&mut self, path: &str, what: &impl rr::AsComponents) {
        if let Err(e) = self.rec.log_static(path, what) {
            self.drops.drop(NODE, "rerun error", e);
        }
    }

    /// Scans whose products (COMPLETE, then points and mesh, or the timeout) are all in.
    pub fn scans_done(&self) -> u32 {
        self.done
    }

    pub fn finished(&self) -> bool {
        self.params.scans > 0 && self.done >= self.params.scans
    }

    /// Flushes the recording (blocking, at most 60 s for a viewer that does not
    /// answer; an .rrd file is complete afterwards).
    pub fn flush(&self) -> Result<(), NodeError> {
        self.rec
            .flush_with_timeout(std::time::Duration::from_secs(60))
            .map_err(|e| rerun_err("rerun flush", e))
    }

    /// Sets the timelines for the next logs.
    fn set_time(&self, scan: i64, frame: Option<i64>, stamp: &Time) {
        self.rec.reset_time();
        self.rec.set_time_sequence(timelines::SCAN, scan);
        if let Some(f) = frame {
            self.rec.set_time_sequence(timelines::FRAME, f);
        }
        self.rec
            .set_timestamp_nanos_since_epoch(timelines::ROS_TIME, stamp.to_nanos());
    }

    /// The scan of a START stamp or scan id, registering an unseen one (START missed).
    fn scan_key(&mut self, stamp: Option<i64>, id: &str) -> i64 {
        if let Some(k) = stamp.filter(|k| self.scans.contains_key(k)) {
            return k;
        }
        if let Some(k) = self.ids.get(id) {
            return *k;
        }
        let key = stamp.unwrap_or(i64::MIN + self.next_index);
        self.register(key, id);
        key
    }

    fn register(&mut self, key: i64, id: &str) {
        let index = self.next_index;
        self.next_index += 1;
        self.scans.insert(
            key,
            ScanState {
                index,
                id: id.to_string(),
                frames: 0,
                truth: None,
                truth_mesh: None,
                completed_at: None,
                got_points: false,
                got_mesh: false,
                done: false,
            },
        );
        if !id.is_empty() {
            self.ids.insert(id.to_string(), key);
        }
        // Bounded: forget the oldest scans (their late products go to the newest).
        while self.scans.len() > 16 {
            if let Some((_, s)) = self.scans.pop_first() {
                self.ids.remove(&s.id);
            }
        }
    }

    /// The scan a per-scan product (stamped with the START stamp) belongs to: its
    /// scan, else the newest one, else a new one.
    fn product_scan(&mut self, stamp: &Time) -> i64 {
        let k = stamp_key(stamp);
        if self.scans.contains_key(&k) {
            return k;
        }
        if let Some(newest) = self
            .scans
            .iter()
            .max_by_key(|(_, s)| s.index)
            .map(|(k, _)| *k)
        {
            return newest;
        }
        self.register(k, "");
        k
    }

    fn scan_times(&self, key: i64) -> (i64, i64) {
        self.scans.get(&key).map_or((0, 0), |s| (s.index, s.frames))
    }

    // ---------------------------------------------------------------- rig

    /// Index 0 left, 1 right, 2 projector.
    pub fn on_camera_info(&mut self, which: usize, info: CameraInfo) {
        if which > 2 {
            return;
        }
        // camera_info comes with every frame: the rig is logged again only when
        // the calibration changes.
        if self.rig.on_camera_info(which, info) {
            self.rig_logged = false;
            self.try_log_rig();
        }
    }

    pub fn on_tf(&mut self, tf: TFMessage) {
        self.rig.on_tf(tf);
        self.rig_logged = false;
        self.try_log_rig();
    }

    fn try_log_rig(&mut self) {
        if self.rig_logged {
            return;
        }
        let rig = match self.rig.rig() {
            Ok(r) => r.clone(),
            Err(why) => {
                // Incomplete is normal until all four messages are in; a conversion
                // failure of a complete set is a bad message.
                if !why.contains("not received yet") {
                    self.drops.drop(NODE, "bad rig", why);
                }
                return;
            }
        };
        self.rig_logged = true;
        let cams = [
            (paths::LEFT_CAMERA, &rig.left),
            (paths::RIGHT_CAMERA, &rig.right),
            (paths::PROJECTOR, &rig.projector),
        ];
        for (path, cam) in cams {
            let t = transform_of(&cam.rig_from_camera);
            self.log_static(path, &t);
            let (fx, fy, cx, cy) = (
                cam.fx_px as f32,
                cam.fy_px as f32,
                cam.cx_px as f32,
                cam.cy_px as f32,
            );
            let pinhole = rr::Pinhole::new([[fx, 0.0, 0.0], [0.0, fy, 0.0], [cx, cy, 1.0]])
                .with_resolution([cam.width_px as f32, cam.height_px as f32])
                .with_image_plane_distance(0.1_f32);
            self.log_static(path, &pinhole);
        }
        // Points and mesh are in the left optical frame.
        let left = transform_of(&rig.left.rig_from_camera);
        self.log_static(paths::POINTS, &left);
        self.log_static(paths::MESH, &left);
        self.log_static(paths::DEVIATION, &left);
        self.stats.rigs_logged += 1;
    }

    // ---------------------------------------------------------------- scans

    /// A scan event; `now_s` is the caller's clock (seconds, any origin).
    pub fn on_scan_event(&mut self, ev: ScanEvent, now_s: f64) {
        let key = stamp_key(&ev.header.stamp);
        let label = match ev.event {
            ScanEvent::START => "START",
            ScanEvent::COMPLETE => "COMPLETE",
            ScanEvent::ABORT => "ABORT",
            other => {
                self.drops
                    .drop(NODE, "malformed scan event", format!("event {other}"));
                return;
            }
        };
        let skey = if ev.event == ScanEvent::START {
            if !self.scans.contains_key(&key) {
                if let Some(old) = self.ids.get(&ev.scan_id).copied() {
                    // START after a frame_info of the same scan registered it.
                    if let Some(s) = self.scans.remove(&old) {
                        self.scans.insert(key, s);
                        self.ids.insert(ev.scan_id.clone(), key);
                    }
                } else {
                    self.register(key, &ev.scan_id);
                }
            }
            if self.params.ground_truth {
                self.load_truth(key, &ev.message);
            }
            key
        } else {
            let Some(k) = self.ids.get(&ev.scan_id).copied() else {
                self.drops.drop(
                    NODE,
                    "unknown scan",
                    format!("{label} of scan `{}` without START", ev.scan_id),
                );
                return;
            };
            if let Some(s) = self.scans.get_mut(&k) {
                if ev.event == ScanEvent::COMPLETE {
                    s.frames = s.frames.max(i64::from(ev.frame_count));
                } else {
                    // An aborted scan's products never come.
                    s.got_points = true;
                    s.got_mesh = true;
                }
                s.completed_at = Some(now_s);
            }
            k
        };
        let (index, frames) = self.scan_times(skey);
        self.set_time(
            index,
            Some(if ev.event == ScanEvent::START {
                0
            } else {
                frames
            }),
            &ev.header.stamp,
        );
        let mut text = format!(
            "{label} {} ({} of {} line positions)",
            ev.scan_id, ev.frame_count, ev.line_positions
        );
        if !ev.message.is_empty() {
            text += &format!(": {}", ev.message);
        }
        let level = if ev.event == ScanEvent::ABORT {
            rr::TextLogLevel::WARN
        } else {
            rr::TextLogLevel::INFO
        };
        self.log(
            paths::SCAN_EVENTS,
            &rr::TextLog::new(text).with_level(level),
        );
        self.stats.events_logged += 1;
        self.update_done(skey, now_s);
    }

    fn load_truth(&mut self, key: i64, folder: &str) {
        if folder.is_empty() {
            return;
        }
        let dir = Path::new(folder);
        let flow_path = dir.join("B.exr");
        if !flow_path.is_file() {
            return;
        }
        match read_flow_exr(&flow_path) {
            Ok(f) => {
                if let Some(s) = self.scans.get_mut(&key) {
                    s.truth = Some(f);
                    let mesh = dir.join("mesh.ply");
                    s.truth_mesh = mesh.is_file().then_some(TruthMesh::File(mesh));
                }
            }
            Err(e) => self.drops.drop(NODE, "bad ground truth", e),
        }
    }

    /// `ground_truth/flow`: the true flow of the scan of its START stamp (taken
    /// before a folder's).
    pub fn on_ground_truth_flow(&mut self, img: Image) {
        let key = stamp_key(&img.header.stamp);
        match msgs::convert::image_to_flow(&img) {
            Ok(f) => {
                if let Some(s) = self.scans.get_mut(&key) {
                    s.truth = Some(f);
                }
            }
            Err(e) => self.drops.drop(NODE, "bad ground truth", e),
        }
    }

    /// `ground_truth/mesh`: the reference surface of the scan of its START stamp.
    pub fn on_ground_truth_mesh(&mut self, m: msgs::visualization_msgs::Marker) {
        let key = stamp_key(&m.header.stamp);
        match msgs::ground_truth::marker_to_mesh(&m) {
            Ok(mesh) => {
                if let Some(s) = self.scans.get_mut(&key) {
                    s.truth_mesh = Some(TruthMesh::Mesh(mesh));
                }
            }
            Err(e) => self.drops.drop(NODE, "bad ground truth", e),
        }
    }

    /// Counts scans whose products are in (or whose timeout passed).
    fn update_done(&mut self, key: i64, now_s: f64) {
        let timeout = self.params.complete_timeout_s;
        if let Some(s) = self.scans.get_mut(&key) {
            if !s.done {
                if let Some(t) = s.completed_at {
                    if (s.got_points && s.got_mesh) || now_s - t >= timeout {
                        s.done = true;
                        self.done += 1;
                    }
                }
            }
        }
    }

    /// Lets timeouts pass (call regularly with the caller's clock).
    pub fn tick(&mut self, now_s: f64) {
        let keys: Vec<i64> = self.scans.keys().copied().collect();
        for k in keys {
            self.update_done(k, now_s);
        }
    }

    // ---------------------------------------------------------------- frames

    pub fn on_frame_info(&mut self, fi: FrameInfo) {
        let key = stamp_key(&fi.header.stamp);
        let skey = self.scan_key(None, &fi.scan_id);
        let frame = i64::from(fi.frame_index);
        let (index, _) = self.scan_times(skey);
        if let Some(s) = self.scans.get_mut(&skey) {
            s.frames = s.frames.max(frame + 1);
        }
        if fi.kind == FrameInfo::LINE {
            self.set_time(index, Some(frame), &fi.header.stamp);
            self.log(
                paths::PROJECTOR_COLUMN,
                &rr::Scalars::single(fi.projector_column),
            );
        }
        let n = self.params.frame_decimation;
        let logged = n > 0 && fi.kind == FrameInfo::LINE && fi.frame_index.is_multiple_of(n);
        let mut pending = self.frames.remove(&key).unwrap_or_default();
        pending.info = Some((index, frame, logged));
        self.settle(key, pending, &fi.header.stamp);
    }

    /// A raw frame, left (`side` 0) or right (1).
    pub fn on_image_raw(&mut self, side: usize, img: Image) {
        let side = side.min(1);
        if let Err(e) = image_to_gray(&img) {
            self.drops.drop(NODE, "malformed image", e);
            return;
        }
        self.stats.frames_seen[side] += 1;
        let key = stamp_key(&img.header.stamp);
        let stamp = img.header.stamp;
        let mut pending = self.frames.remove(&key).unwrap_or_default();
        pending.seen[side] = true;
        pending.images.push((side, img));
        self.settle(key, pending, &stamp);
    }

    /// Logs the images of a pending frame once its frame_info is known; keeps it
    /// until both images came (so a late one is not mistaken for unpaired).
    fn settle(&mut self, key: i64, mut pending: PendingFrame, stamp: &Time) {
        if let Some((index, frame, logged)) = pending.info {
            let images = std::mem::take(&mut pending.images);
            if logged && !images.is_empty() {
                self.set_time(index, Some(frame), stamp);
                for (side, img) in images {
                    if let Ok(g) = image_to_gray(&img) {
                        let (w, h) = g.dimensions();
                        let path = if side == 0 {
                            paths::LEFT_IMAGE
                        } else {
                            paths::RIGHT_IMAGE
                        };
                        self.log(path, &rr::Image::from_l8(g.into_raw(), [w, h]));
                        self.stats.frames_logged[side] += 1;
                    }
                }
            }
            if pending.seen == [true, true] {
                return;
            }
        }
        self.frames.insert(key, pending);
        while self.frames.len() > self.params.max_unpaired.max(1) as usize {
            if let Some((_, old)) = self.frames.pop_first() {
                if old.info.is_none() {
                    self.drops.drop(
                        NODE,
                        "unpaired image",
                        "a frame image whose frame_info never came",
                    );
                }
            }
        }
    }

    // ---------------------------------------------------------------- products

    /// A texture, left (`side` 0) or right (1).
    pub fn on_texture(&mut self, side: usize, img: Image) {
        let rgb = match image_to_rgb(&img) {
            Ok(t) => t,
            Err(e) => {
                self.drops.drop(NODE, "malformed texture", e);
                return;
            }
        };
        let key = self.product_scan(&img.header.stamp);
        let (index, _) = self.scan_times(key);
        self.set_time(index, Some(0), &img.header.stamp);
        let (w, h) = rgb.dimensions();
        let path = if side == 0 {
            paths::LEFT_TEXTURE
        } else {
            paths::RIGHT_TEXTURE
        };
        self.log(path, &rr::Image::from_rgb24(rgb.into_raw(), [w, h]));
        self.stats.textures_logged += 1;
    }

    /// `flow/rough` or `flow/refined`: the colour-coded flow, its magnitude, and
    /// with ground truth its EPE map and statistics.
    pub fn on_flow(&mut self, kind: FlowKind, img: Image) {
        let flow = match image_to_flow(&img) {
            Ok(f) => f,
            Err(e) => {
                self.drops.drop(NODE, "malformed flow", e);
                return;
            }
        };
        if !flow
            .data
            .iter()
            .any(|f| f[0].is_finite() && f[1].is_finite())
        {
            self.drops.drop(NODE, "empty flow", "every pixel is NaN");
            return;
        }
        let key = self.product_scan(&img.header.stamp);
        let (index, frames) = self.scan_times(key);
        self.set_time(index, Some(frames), &img.header.stamp);
        let (w, h) = (flow.width as u32, flow.height as u32);
        let k = kind.name();
        let picture = scan::viz::flow_picture(&flow);
        self.log(
            &paths::flow(k, "color"),
            &rr::Image::from_rgb24(picture.into_raw(), [w, h]),
        );
        // Magnitude in px; 0 (no data for a depth image) where the flow is invalid.
        let magnitude = f32_bytes(flow.data.iter().map(|f| {
            let m = f[0].hypot(f[1]);
            if m.is_finite() {
                m
            } else {
                0.0
            }
        }));
        let depth =
            rr::DepthImage::from_data_type_and_bytes(magnitude, [w, h], rr::ChannelDatatype::F32)
                .with_meter(1.0_f32)
                .with_colormap(rr::components::Colormap::Turbo);
        self.log(&paths::flow(k, "magnitude"), &depth);
        self.stats.flows_logged[kind as usize] += 1;
        let truth = self
            .scans
            .get(&key)
            .and_then(|s| s.truth.as_ref())
            .map(|t| {
                (
                    t.width,
                    t.height,
                    scan::viz::epe_per_pixel(&flow, t),
                    scan::metrics::epe(&flow, t),
                )
            });
        if let Some((tw, th, per_pixel, stats)) = truth {
            if (tw, th) != (flow.width, flow.height) {
                self.drops.drop(
                    NODE,
                    "ground truth mismatch",
                    format!(
                        "flow {}x{} but ground truth {tw}x{th}",
                        flow.width, flow.height
                    ),
                );
                return;
            }
            let heat =
                scan::viz::heat_map(flow.width, flow.height, &per_pixel, self.params.epe_max_px);
            self.log(
                &paths::flow(k, "epe"),
                &rr::Image::from_rgb24(heat.into_raw(), [w, h]),
            );
            if let Ok(s) = stats {
                if s.count > 0 {
                    self.log(
                        &paths::metric("epe_mean_px", k),
                        &rr::Scalars::single(s.mean_px),
                    );
                }
                self.log(
                    &paths::metric("coverage", k),
                    &rr::Scalars::single(s.coverage),
                );
            }
            self.stats.epe_maps_logged[kind as usize] += 1;
        }
    }

    /// `points`: the organised cloud's valid points, coloured; with ground truth the
    /// surface distance of every point to the true mesh as a map.
    pub fn on_points(&mut self, msg: PointCloud2, now_s: f64) {
        let (cloud, colours) = match point_cloud_from_msg(&msg) {
            Ok(c) => c,
            Err(e) => {
                self.drops.drop(NODE, "malformed cloud", e);
                return;
            }
        };
        let key = self.product_scan(&msg.header.stamp);
        let (index, frames) = self.scan_times(key);
        self.set_time(index, Some(frames), &msg.header.stamp);
        let mut positions = Vec::with_capacity(cloud.points_m.len());
        let mut colors = Vec::with_capacity(cloud.points_m.len());
        for (i, p) in cloud.points_m.iter().enumerate() {
            if p.iter().all(|c| c.is_finite()) {
                positions.push(*p);
                let [r, g, b] = colour_at(colours.as_ref(), i);
                colors.push(rr::Color::from_rgb(r, g, b));
            }
        }
        let n = positions.len();
        let points = rr::Points3D::new(positions)
            .with_colors(colors)
            .with_radii([rr::Radius::new_ui_points(1.5)]);
        self.log(paths::POINTS, &points);
        self.stats.clouds_logged += 1;
        self.stats.last_cloud_points = n;
        let tracer = match self.scans.get(&key).and_then(|s| s.truth_mesh.as_ref()) {
            Some(_) if !self.params.ground_truth => None,
            Some(TruthMesh::File(p)) => Some(load_mesh(p, 1.0).and_then(|m| Tracer::new(&m))),
            Some(TruthMesh::Mesh(m)) => Some(Tracer::new(m)),
            None => None,
        };
        if let Some(tracer) = tracer {
            match tracer {
                Ok(tracer) => {
                    let (stats, sd) = scan::metrics::surface_distance(&cloud.points_m, &tracer);
                    let heat =
                        scan::viz::heat_map(cloud.width, cloud.height, &sd, self.params.sd_max_mm);
                    let (w, h) = heat.dimensions();
                    self.log(
                        paths::POINTS_SD,
                        &rr::Image::from_rgb24(heat.into_raw(), [w, h]),
                    );
                    if stats.count > 0 {
                        self.log(paths::SD_MEAN, &rr::Scalars::single(stats.mean_mm));
                    }
                    self.stats.sd_maps_logged += 1;
                }
                Err(e) => self.drops.drop(NODE, "bad ground truth", e),
            }
        }
        if let Some(s) = self.scans.get_mut(&key) {
            s.got_points = true;
        }
        self.last_points_scan = Some(key);
        self.update_done(key, now_s);
    }

    /// `mesh` (left optical frame, m), with per-vertex normals for shading.
    pub fn on_mesh(&mut self, msg: Mesh, now_s: f64) {
        let mesh = match mesh_from_msg(&msg) {
            Ok(m) => m,
            Err(e) => {
                self.drops.drop(NODE, "malformed mesh", e);
                return;
            }
        };
        // shape_msgs/Mesh has no header: the mesh belongs to the scan whose points
        // came last (mesh_publisher publishes both together), else the newest scan.
        let key = match self
            .last_points_scan
            .filter(|k| self.scans.get(k).is_some_and(|s| !s.got_mesh))
        {
            Some(k) => k,
            None => self.product_scan(&Time::from_nanos(i64::MIN)),
        };
        let (index, frames) = self.scan_times(key);
        let stamp = Time::from_nanos(key);
        self.set_time(index, Some(frames), &stamp);
        let positions: Vec<[f32; 3]> = mesh
            .vertices_m
            .iter()
            .map(|v| [v.x as f32, v.y as f32, v.z as f32])
            .collect();
        let normals = vertex_normals(&positions, &mesh.triangles);
        let m = rr::Mesh3D::new(positions)
            .with_triangle_indices(mesh.triangles.iter().copied())
            .with_vertex_normals(normals)
            .with_albedo_factor(rr::Rgba32::from_rgb(200, 200, 200));
        self.log(paths::MESH, &m);
        self.stats.meshes_logged += 1;
        self.stats.last_mesh_triangles = mesh.triangles.len();
        if let Some(s) = self.scans.get_mut(&key) {
            s.got_mesh = true;
        }
        self.update_done(key, now_s);
    }
}
