//! `mesh_publisher`: triangulates `flow/refined` (or, by parameter, `flow/rough`)
//! with the rig, publishes the organised `points` (PointCloud2, x y z rgb, coloured
//! by the left texture of the same scan when it arrived), `mesh`
//! (shape_msgs/Mesh) and `mesh_marker` (RViz TRIANGLE_LIST), and with
//! `output_dir` writes per scan `<output_dir>/<scan_id>/`: the mesh files,
//! `metrics.json` and `report.md`. Metrics (EPE, surface distance) are measured
//! when the scan has ground truth: on `ground_truth/flow` and
//! `ground_truth/mesh` under the scan's START stamp (`stereo_capture`'s
//! default, any host), or in a folder its START event names (`B.exr`,
//! `mesh.ply`; a shared file system). See [`super::ground_truth`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use image::RgbImage;
use msgs::convert::{
    image_to_flow, image_to_rgb, mesh_to_marker, mesh_to_msg, point_cloud_to_msg_with_uncertainty,
};
use msgs::linematch_msgs::ScanEvent;
use msgs::sensor_msgs::{CameraInfo, Image};
use msgs::std_msgs::ColorRGBA;
use msgs::tf2_msgs::TFMessage;
use msgs::visualization_msgs::Marker;
use scan::io::MeshFormat;
use scan::matching::CachedUndistortMap;
use scan::pipeline::{measure, write_mesh_formats_with_uncertainty, Evaluation};
use scan::recon::{grid_mesh, triangulate_flow, vertex_values, MeshParams, PointCloud};
use scan::uncertainty::{bound_flow, UncertaintyModel};
use serde::{Deserialize, Serialize};

use super::ground_truth::{self, GroundTruth, GroundTruthBook};

use super::input_deadlines::InputDeadlines;
use super::params::{NodeParams, ParamSpec, Range};
use super::{bounded_insert, free_dir, stamp_key, topics, Drops, Msg, NodeError, Out, RigSource};

/// Parameters of `mesh_publisher`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshParamsNode {
    pub input: String,
    pub rig_file: String,
    pub output_dir: String,
    pub mesh_formats: String,
    pub max_edge_factor: f64,
    pub scans: u32,
    pub linger_s: f64,
    pub max_uncertainty_mm: f64,
    pub input_timeout_s: f64,
}

impl Default for MeshParamsNode {
    fn default() -> Self {
        MeshParamsNode {
            input: "refined".into(),
            rig_file: String::new(),
            output_dir: String::new(),
            mesh_formats: "ply,stl".into(),
            max_edge_factor: 8.0,
            scans: 0,
            linger_s: 1.0,
            max_uncertainty_mm: 0.0,
            input_timeout_s: 30.0,
        }
    }
}

impl NodeParams for MeshParamsNode {
    const NODE: &'static str = "mesh_publisher";
    /// Applied from the next scan ([`MeshPublisher::set_params`]).
    const WRITABLE: &'static [&'static str] = &[
        "output_dir",
        "max_edge_factor",
        "max_uncertainty_mm",
        "input_timeout_s",
    ];
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "input", description: "which flow to triangulate: flow/refined or flow/rough", unit: "-", range: Range::Choice(&["refined", "rough"]) },
            ParamSpec { name: "rig_file", description: "rig calibration YAML; empty = from the camera_info topics and /tf_static", unit: "path", range: Range::Any },
            ParamSpec { name: "output_dir", description: "folder for per-scan outputs <output_dir>/<scan_id>/ (meshes, metrics.json, report.md); empty = publish only", unit: "path", range: Range::Any },
            ParamSpec { name: "mesh_formats", description: "mesh files written per scan, comma separated: ply, ply-ascii, stl, obj", unit: "-", range: Range::Any },
            ParamSpec { name: "max_edge_factor", description: "longest triangle edge as a multiple of the pixel footprint z/f", unit: "1", range: Range::Num(1.0, 100.0) },
            ParamSpec { name: "scans", description: "scans to publish before exiting, 0 = run until stopped", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last scan so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "max_uncertainty_mm", description: "publish only points whose standard uncertainty (k = 1, from the flow's local scatter) is known and at most this; the cloud then carries an `uncertainty` field (m), and the PLY files an `uncertainty` vertex property (m) that `linematch inspect` reads; 0 = off", unit: "mm", range: Range::Num(0.0, 1000.0) },
            ParamSpec { name: "input_timeout_s", description: "after line_matcher announces a scan's end (scan_ends), wait at most this for the scan's flow (the refiner's time included); then the scan is given up: logged, counted toward `scans` and in /diagnostics (`scans given up`), so a lost sample never leaves the node waiting", unit: "s", range: Range::Num(0.1, 3600.0) },
        ];
        S
    }
}

/// What one published scan gave.
#[derive(Clone, Debug, Serialize)]
pub struct MeshReport {
    pub scan_id: String,
    pub points: usize,
    pub triangles: usize,
    /// Metrics against ground truth, when the scan had it.
    pub evaluation: Option<Evaluation>,
    /// Where the outputs went.
    pub output_dir: Option<PathBuf>,
}

/// The mesh publisher's logic.
pub struct MeshPublisher {
    pub params: MeshParamsNode,
    formats: Vec<MeshFormat>,
    pub rig: RigSource,
    scans: BTreeMap<i64, ScanEvent>,
    textures: BTreeMap<i64, RgbImage>,
    /// Rough flows by stamp, kept when the bound needs their scatter
    /// ([`MeshPublisher::wants_rough_flow`]).
    rough_flows: BTreeMap<i64, scan::io::FlowImage>,
    /// Ground truth received on the topics, by START stamp.
    truth: GroundTruthBook,
    pub drops: Drops,
    pub reports: Vec<MeshReport>,
    /// Scans that ended here without a mesh: aborted upstream, or an empty flow.
    pub aborted: u32,
    /// Scans published whose files and metrics are still to be made
    /// ([`MeshPublisher::finish_pending`]).
    pending: Vec<PendingScan>,
    /// When to give up the scans whose end `line_matcher` announced.
    deadlines: InputDeadlines,
    /// Scans given up ([`MeshPublisher::tick`]).
    pub given_up: u32,
    /// The left camera's undistortion, kept while the rig stays the same.
    left_map: CachedUndistortMap,
}

/// A published scan's after-work: metrics against ground truth and the files,
/// done after its products went out so they do not wait for the disk.
struct PendingScan {
    report: MeshReport,
    mesh: scan::scene::Mesh,
    flow: scan::io::FlowImage,
    /// The cloud the mesh was made from (measured as it is, not triangulated again).
    cloud: PointCloud,
    /// Each mesh vertex's standard uncertainty (m, k = 1), with
    /// `max_uncertainty_mm`: mesh.ply carries it as the vertex property `uncertainty`.
    vertex_sigma_m: Option<Vec<f32>>,
    ground_truth: Option<GroundTruth>,
}

const NODE: &str = "mesh_publisher";

fn parse_formats(s: &str) -> Result<Vec<MeshFormat>, NodeError> {
    s.split(',')
        .map(str::trim)
        .filter(|f| !f.is_empty())
        .map(|f| match f {
            "ply" => Ok(MeshFormat::PlyBinary),
            "ply-ascii" => Ok(MeshFormat::PlyAscii),
            "stl" => Ok(MeshFormat::Stl),
            "obj" => Ok(MeshFormat::Obj),
            other => Err(NodeError::param(
                "mesh_formats",
                format!("unknown format `{other}` (ply, ply-ascii, stl, obj)"),
            )),
        })
        .collect()
}

impl MeshPublisher {
    /// New values of the writable parameters (`output_dir`,
    /// `max_edge_factor`), used from the next scan's flow on (a scan is meshed
    /// at once when its flow comes); the other fields of `p` are ignored.
    pub fn set_params(&mut self, p: MeshParamsNode) {
        self.params.output_dir = p.output_dir;
        self.params.max_edge_factor = p.max_edge_factor;
        self.params.max_uncertainty_mm = p.max_uncertainty_mm;
        self.params.input_timeout_s = p.input_timeout_s;
    }

    /// `line_matcher`'s end of a scan (`scan_ends`, under its START stamp), heard
    /// at `now`: unless the scan has ended here already, it is given up
    /// `input_timeout_s` later if its flow has not come by then. A scan whose
    /// START was lost is opened from it, so its flow still finds it.
    pub fn on_scan_end(&mut self, ev: &ScanEvent, now: Instant) {
        let key = stamp_key(&ev.header.stamp);
        if !self
            .deadlines
            .arm(key, ev.scan_id.as_str(), now, self.params.input_timeout_s)
        {
            return;
        }
        if !self.scans.contains_key(&key) {
            let start = ScanEvent {
                event: ScanEvent::START,
                message: String::new(),
                ..ev.clone()
            };
            bounded_insert(&mut self.scans, key, start, 16);
        }
    }

    /// Gives up the scans whose flow did not come (or could not be meshed) within
    /// `input_timeout_s` of their end: what came of them is dropped, the scan
    /// counts toward `scans`, and the log and [`MeshPublisher::given_up`] say so.
    pub fn tick(&mut self, now: Instant) {
        for (key, id) in self.deadlines.due(now) {
            let why = if self.scans.remove(&key).is_some() {
                format!("no {} flow came", self.params.input)
            } else {
                "its flow could not be meshed (see the drops)".into()
            };
            self.textures.remove(&key);
            self.rough_flows.remove(&key);
            self.truth.remove(key);
            eprintln!(
                "[{NODE}] warning: scan {id} given up, no mesh: {why} within {} s of line_matcher's end (input_timeout_s)",
                self.params.input_timeout_s
            );
            self.given_up += 1;
        }
    }

    pub fn new(params: MeshParamsNode) -> Result<MeshPublisher, NodeError> {
        Ok(MeshPublisher {
            formats: parse_formats(&params.mesh_formats)?,
            rig: RigSource::new(&params.rig_file)?,
            params,
            scans: BTreeMap::new(),
            textures: BTreeMap::new(),
            rough_flows: BTreeMap::new(),
            truth: GroundTruthBook::default(),
            drops: Drops::default(),
            reports: Vec::new(),
            aborted: 0,
            pending: Vec::new(),
            deadlines: InputDeadlines::default(),
            given_up: 0,
            left_map: CachedUndistortMap::default(),
        })
    }

    /// The flow topic this node listens to.
    pub fn input_topic(&self) -> &'static str {
        if self.params.input == "rough" {
            topics::FLOW_ROUGH
        } else {
            topics::FLOW_REFINED
        }
    }

    /// Scans ended: meshes published (their files and metrics made or still
    /// pending), and scans that ended without one (aborted or given up).
    pub fn scans_done(&self) -> u32 {
        (self.reports.len() + self.pending.len()) as u32 + self.aborted + self.given_up
    }

    /// Makes the metrics and files of the scans published since the last call
    /// (the runtime calls it right after publishing what [`MeshPublisher::on_flow`]
    /// returned, so the products reach their readers before the disk is written).
    pub fn finish_pending(&mut self) {
        for job in std::mem::take(&mut self.pending) {
            let r = self.finish(job);
            self.reports.push(r);
        }
    }

    fn finish(&mut self, job: PendingScan) -> MeshReport {
        let PendingScan {
            mut report,
            mesh,
            flow,
            cloud,
            vertex_sigma_m,
            ground_truth,
        } = job;
        if let Some(gt) = ground_truth {
            let from = gt.source();
            match evaluate(gt, &flow, &cloud, &mesh) {
                Ok(e) => report.evaluation = Some(e),
                Err(e) => eprintln!(
                    "[{NODE}] scan {}: no metrics (ground truth from {from}): {e}",
                    report.scan_id
                ),
            }
        }
        if !self.params.output_dir.is_empty() {
            let dir = free_dir(
                &Path::new(&self.params.output_dir).join(&report.scan_id),
                NODE,
            );
            match write_outputs(
                &dir,
                &mesh,
                vertex_sigma_m.as_deref(),
                &report,
                &self.formats,
                &self.params.input,
            ) {
                Ok(()) => report.output_dir = Some(dir),
                Err(e) => self.drops.drop(NODE, "write error", e),
            }
        }
        match &report.evaluation {
            Some(e) => eprintln!(
                "[{NODE}] scan {}: {} points, {} triangles; EPE {:.4} px (coverage {:.1} %), SD {:.4} mm",
                report.scan_id, report.points, report.triangles, e.epe.mean_px, 100.0 * e.epe.coverage, e.surface.mean_mm
            ),
            None => eprintln!("[{NODE}] scan {}: {} points, {} triangles", report.scan_id, report.points, report.triangles),
        }
        report
    }

    pub fn finished(&self) -> bool {
        self.params.scans > 0 && self.scans_done() >= self.params.scans
    }

    pub fn on_camera_info(&mut self, which: usize, info: CameraInfo) {
        self.rig.on_camera_info(which, info);
    }

    pub fn on_tf(&mut self, tf: TFMessage) {
        self.rig.on_tf(tf);
    }

    /// A `scan_events` message: START is kept for the scan's flow; an ABORT
    /// stamped with a pending scan's START stamp (a per-scan product, as
    /// `line_matcher` sends for a scan it ended below its coverage) ends that
    /// scan here, counted toward `scans` without a mesh.
    pub fn on_scan_event(&mut self, ev: ScanEvent) {
        let key = stamp_key(&ev.header.stamp);
        match ev.event {
            ScanEvent::START => {
                bounded_insert(&mut self.scans, key, ev, 16);
            }
            ScanEvent::ABORT => {
                if let Some(start) = self.scans.remove(&key) {
                    eprintln!(
                        "[{NODE}] scan {}: aborted upstream ({}), no mesh",
                        start.scan_id, ev.message
                    );
                    self.textures.remove(&key);
                    self.truth.remove(key);
                    self.aborted += 1;
                    self.deadlines.done(key);
                }
            }
            _ => {}
        }
    }

    /// A `ground_truth/flow` message (the true flow of the scan of its stamp).
    pub fn on_ground_truth_flow(&mut self, img: Image) {
        if let Err(e) = self.truth.on_flow(&img) {
            self.drops.drop(NODE, "malformed ground truth", e);
        }
    }

    /// A `ground_truth/mesh` message (the reference surface of the scan of its stamp).
    pub fn on_ground_truth_mesh(&mut self, m: Marker) {
        if let Err(e) = self.truth.on_mesh(&m) {
            self.drops.drop(NODE, "malformed ground truth", e);
        }
    }

    /// Whether the rough flow is wanted as well: the bound is on and the input
    /// is the refined flow, whose σ comes from the rough flow's scatter.
    pub fn wants_rough_flow(&self) -> bool {
        self.params.max_uncertainty_mm > 0.0 && self.params.input != "rough"
    }

    /// A rough flow (`flow/rough`), kept by stamp for the refined flow of the same
    /// scan when [`MeshPublisher::wants_rough_flow`]; ignored otherwise.
    pub fn on_rough_flow(&mut self, img: &Image) {
        if !self.wants_rough_flow() {
            return;
        }
        match image_to_flow(img) {
            Ok(f) => {
                bounded_insert(&mut self.rough_flows, stamp_key(&img.header.stamp), f, 4);
            }
            Err(e) => self.drops.drop(NODE, "malformed rough flow", e.to_string()),
        }
    }

    pub fn on_left_texture(&mut self, img: Image) {
        match image_to_rgb(&img) {
            Ok(t) => {
                bounded_insert(&mut self.textures, stamp_key(&img.header.stamp), t, 4);
            }
            Err(e) => self.drops.drop(NODE, "malformed texture", e),
        }
    }

    /// A flow (of the `input` topic): triangulate, mesh, publish, write.
    pub fn on_flow(&mut self, img: Image) -> Vec<Out> {
        match self.handle_flow(img) {
            Ok(out) => out,
            Err((reason, detail)) => {
                self.drops.drop(NODE, reason, detail);
                Vec::new()
            }
        }
    }

    fn handle_flow(&mut self, img: Image) -> Result<Vec<Out>, (&'static str, String)> {
        let flow = image_to_flow(&img).map_err(|e| ("malformed flow", e.to_string()))?;
        if !flow
            .data
            .iter()
            .any(|f| f[0].is_finite() && f[1].is_finite())
        {
            // The scan has ended all the same: no mesh to make.
            let key = stamp_key(&img.header.stamp);
            if self.scans.remove(&key).is_some() {
                self.textures.remove(&key);
                self.rough_flows.remove(&key);
                self.truth.remove(key);
                self.aborted += 1;
                self.deadlines.done(key);
            }
            return Err(("empty flow", "every pixel is NaN".to_string()));
        }
        let key = stamp_key(&img.header.stamp);
        let Some(event) = self.scans.remove(&key) else {
            return Err((
                "unknown scan id",
                format!("flow stamped {key} ns matches no START event"),
            ));
        };
        let rig = self.rig.rig().map_err(|why| ("no rig", why))?.clone();
        let started = std::time::Instant::now();
        let rough = self.rough_flows.remove(&key);
        // The left grid's undistortion, for the bound and the triangulation:
        // built once per rig, not per scan.
        let left_map = self.left_map.get(&rig.left);
        let (flow, uncertainty) = if self.params.max_uncertainty_mm > 0.0 {
            // σ from the rough flow's scatter (the models are fitted that way);
            // the refined flow's own scatter when its rough flow did not come.
            let (model, scatter_of) = match (self.params.input == "rough", &rough) {
                (true, _) => (UncertaintyModel::SPACETIME_ROUGH, &flow),
                (false, Some(r)) => (UncertaintyModel::SHIPPED_REFINED, r),
                (false, None) => {
                    eprintln!(
                        "[{NODE}] scan {}: no rough flow of this stamp; the refined flow's σ comes from its own scatter (less well calibrated)",
                        event.scan_id
                    );
                    (UncertaintyModel::SHIPPED_REFINED_FROM_OWN_SCATTER, &flow)
                }
            };
            let b = bound_flow(
                &rig,
                &flow,
                scatter_of,
                &model,
                (self.params.max_uncertainty_mm * 1e-3) as f32,
                Some(left_map),
            )
            .map_err(|e| ("size mismatch", e.to_string()))?;
            eprintln!(
                "[{NODE}] scan {}: {} points above max_uncertainty_mm {} or of unknown uncertainty not published",
                event.scan_id, b.removed, self.params.max_uncertainty_mm
            );
            (b.flow, Some(b.sigma_m))
        } else {
            (flow, None)
        };
        let cloud = triangulate_flow(&rig, &flow, Some(left_map))
            .map_err(|e| ("size mismatch", e.to_string()))?;
        let mesh_params = MeshParams {
            max_edge_factor: self.params.max_edge_factor,
        };
        let mesh = grid_mesh(&cloud, rig.left.fx_px, &mesh_params);
        let texture = self
            .textures
            .remove(&key)
            .filter(|t| (t.width() as usize, t.height() as usize) == (cloud.width, cloud.height));
        let header = img.header.clone();
        let points = point_cloud_to_msg_with_uncertainty(
            &cloud,
            texture.as_ref(),
            uncertainty.as_deref(),
            header.clone(),
        )
        .map_err(|e| ("triangulation", e.to_string()))?;
        let marker = mesh_to_marker(
            &mesh,
            header.clone(),
            "linematch",
            0,
            ColorRGBA {
                r: 0.8,
                g: 0.8,
                b: 0.8,
                a: 1.0,
            },
        );
        let report = MeshReport {
            scan_id: event.scan_id.clone(),
            points: cloud.valid_count(),
            triangles: mesh.triangles.len(),
            evaluation: None,
            output_dir: None,
        };
        // Ground truth: the folder the START event names, or the topics'.
        let truth = ground_truth::for_scan(&mut self.truth, key, &event.message);
        let mesh_msg = mesh_to_msg(&mesh);
        eprintln!(
            "[{NODE}] scan {}: cloud and mesh made in {:.2} s",
            event.scan_id,
            started.elapsed().as_secs_f64()
        );
        self.deadlines.done(key);
        // Each mesh vertex's σ. The bound keeps only points of known σ; should one
        // be unknown all the same, the files go out without σ rather than not at all.
        let vertex_sigma_m = uncertainty
            .map(|u| vertex_values(&cloud, &u))
            .filter(|s| {
                let known = s.iter().all(|v| v.is_finite() && *v >= 0.0);
                if !known {
                    eprintln!(
                        "[{NODE}] scan {}: a published point has no σ; mesh files written without the uncertainty property",
                        event.scan_id
                    );
                }
                known
            });
        self.pending.push(PendingScan {
            report,
            mesh,
            flow,
            cloud,
            vertex_sigma_m,
            ground_truth: truth,
        });
        Ok(vec![
            Out::new(topics::POINTS, Msg::Cloud(points)),
            Out::new(topics::MESH, Msg::Mesh(mesh_msg)),
            Out::new(topics::MESH_MARKER, Msg::Marker(marker)),
        ])
    }
}

/// The scan's metrics against its ground truth, on the cloud and mesh published.
fn evaluate(
    gt: GroundTruth,
    flow: &scan::io::FlowImage,
    cloud: &PointCloud,
    mesh: &scan::scene::Mesh,
) -> scan::Result<Evaluation> {
    let (truth, reference) = gt.load()?;
    Ok(measure("nodes", flow, &truth, cloud, mesh, &reference)?.0)
}

fn write_outputs(
    dir: &Path,
    mesh: &scan::scene::Mesh,
    vertex_sigma_m: Option<&[f32]>,
    r: &MeshReport,
    formats: &[MeshFormat],
    input: &str,
) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    write_mesh_formats_with_uncertainty(dir, mesh, formats, vertex_sigma_m)
        .map_err(|e| e.to_string())?;
    let json = serde_json::to_string_pretty(r).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("metrics.json"), json).map_err(|e| e.to_string())?;
    let mut md = format!(
        "# Scan `{}`\n\nFlow: `flow/{input}`. Points: {}. Triangles: {}.\n\n",
        r.scan_id, r.points, r.triangles
    );
    match &r.evaluation {
        Some(e) => {
            md += "| metric | value |\n|---|---|\n";
            md += &format!("| EPE mean (px) | {:.4} |\n| EPE median (px) | {:.4} |\n| EPE p95 (px) | {:.4} |\n| coverage | {:.1} % |\n", e.epe.mean_px, e.epe.median_px, e.epe.p95_px, 100.0 * e.epe.coverage);
            md += &format!(
                "| SD mean (mm) | {:.4} |\n| SD rms (mm) | {:.4} |\n| SD p95 (mm) | {:.4} |\n",
                e.surface.mean_mm, e.surface.rms_mm, e.surface.p95_mm
            );
        }
        None => md += "No ground truth for this scan: no metrics.\n",
    }
    std::fs::write(dir.join("report.md"), md).map_err(|e| e.to_string())
}
