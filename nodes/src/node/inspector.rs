//! `inspector`: the verdict a QC cell exists for. Each scan's organised
//! `points` (PointCloud2, stamped with the scan's START stamp) are meshed as
//! `mesh_publisher` meshes them, aligned to the part's CAD and judged against
//! the tolerance spec by the `inspect` crate (as `linematch inspect` does).
//! Publishes `inspection/verdict` (linematch_msgs/InspectionVerdict: PASS,
//! FAIL or UNCERTAIN with the reason, the figures, the defects) and
//! `inspection/deviation` (the cloud coloured by signed deviation: blue below,
//! green nominal, red above, saturating at twice the band; grey not measured),
//! and with `output_dir` writes the per-part report
//! `<output_dir>/<scan_id>/` (inspection.json, deviation.ply, report.md,
//! report.html with deviation_map.png and histogram.svg).
//!
//! A scan that cannot be inspected (aborted upstream, no rig, a cloud that
//! does not align to the CAD) gets an UNCERTAIN verdict saying why: never a
//! silent gap, never a pass.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use image::RgbImage;
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::verdict::Decision;
use inspect::InspectOptions;
use msgs::convert::{point_cloud_from_msg, point_cloud_to_msg, uncertainty_from_msg};
use msgs::geometry_msgs::Point;
use msgs::linematch_msgs::{InspectionVerdict, Metric, ScanEvent};
use msgs::sensor_msgs::{CameraInfo, PointCloud2};
use msgs::std_msgs::Header;
use msgs::tf2_msgs::TFMessage;
use scan::io::AtomicDir;
use scan::recon::{grid_mesh, vertex_values, MeshParams};
use scan::scene::Pose;
use serde::{Deserialize, Serialize};

use super::input_deadlines::InputDeadlines;
use super::params::{NodeParams, ParamSpec, Range};
use super::{bounded_insert, free_dir, stamp_key, topics, Drops, Msg, NodeError, Out, RigSource};

const NODE: &str = "inspector";

/// Parameters of `inspector`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct InspectorParams {
    pub reference: String,
    pub reference_scale: f64,
    pub tolerance_mm: f64,
    pub spec: String,
    pub pose_guess: String,
    pub max_edge_factor: f64,
    pub rig_file: String,
    pub output_dir: String,
    pub db: String,
    pub run_id: String,
    pub scans: u32,
    pub linger_s: f64,
    pub input_timeout_s: f64,
}

impl Default for InspectorParams {
    fn default() -> Self {
        InspectorParams {
            reference: String::new(),
            reference_scale: 0.0,
            tolerance_mm: 0.1,
            spec: String::new(),
            pose_guess: String::new(),
            max_edge_factor: 8.0,
            rig_file: String::new(),
            output_dir: String::new(),
            db: String::new(),
            run_id: String::new(),
            scans: 0,
            linger_s: 1.0,
            input_timeout_s: 45.0,
        }
    }
}

impl NodeParams for InspectorParams {
    const NODE: &'static str = NODE;
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "reference", description: "the part's CAD mesh (.stl, .ply, .obj) every scan is inspected against (required)", unit: "path", range: Range::Any },
            ParamSpec { name: "reference_scale", description: "metres per unit of the reference file (0.001 for millimetres); 0 = detected from its size, with a warning", unit: "m", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "tolerance_mm", description: "global tolerance ±MM (simple decision rule) when `spec` is empty", unit: "mm", range: Range::Num(1e-6, 1000.0) },
            ParamSpec { name: "spec", description: "tolerance spec YAML (units, bands, regions, critical coverage, decision rule; docs/inspect.md); empty = ±tolerance_mm everywhere", unit: "path", range: Range::Any },
            ParamSpec { name: "pose_guess", description: "where the reference's origin sits in the points' frame, \"x,y,z,yaw,pitch,roll\" (metres, degrees; linematch inspect --pose-guess); empty = a global search", unit: "-", range: Range::Any },
            ParamSpec { name: "max_edge_factor", description: "meshing of the cloud before inspection: longest triangle edge as a multiple of the pixel footprint z/f (as mesh_publisher's)", unit: "1", range: Range::Num(1.0, 100.0) },
            ParamSpec { name: "rig_file", description: "rig calibration YAML; empty = from the camera_info topics and /tf_static", unit: "path", range: Range::Any },
            ParamSpec { name: "output_dir", description: "folder for the per-part reports <output_dir>/<scan_id>/ (inspection.json, deviation.ply, report.md, report.html, deviation_map.png, histogram.svg; never overwritten); empty = publish only", unit: "path", range: Range::Any },
            ParamSpec { name: "db", description: "results database each verdict is recorded in: a SQLite file or postgres://user:pass@host:port/db; empty = <output_dir>/results.sqlite when output_dir is set; none = no database. A failure is logged and shown on /diagnostics; the node keeps running", unit: "-", range: Range::Any },
            ParamSpec { name: "run_id", description: "production run / batch recorded with each part (linematch spc --run)", unit: "-", range: Range::Any },
            ParamSpec { name: "scans", description: "verdicts to publish before exiting, 0 = run until stopped", unit: "1", range: Range::Num(0.0, 1e9) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last verdict so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "input_timeout_s", description: "after line_matcher announces a scan's end (scan_ends), wait at most this for the scan's points (refinement and meshing included: longer than mesh_publisher's own input_timeout_s, 30 s); then the part gets an UNCERTAIN verdict, not inspected, so every scan gets a verdict", unit: "s", range: Range::Num(0.1, 3600.0) },
        ];
        S
    }
}

/// One verdict given.
#[derive(Clone, Debug, Serialize)]
pub struct VerdictReport {
    pub scan_id: String,
    pub decision: Decision,
    pub reason: String,
    pub defects: usize,
    /// Where the report went.
    pub output_dir: Option<PathBuf>,
    /// Alignment, deviations and verdict, seconds.
    pub seconds: f64,
}

/// The inspector's logic.
pub struct Inspector {
    pub params: InspectorParams,
    reference: Reference,
    spec: Spec,
    options: InspectOptions,
    pub rig: RigSource,
    /// START stamp → scan id.
    scans: BTreeMap<i64, String>,
    pub drops: Drops,
    pub reports: Vec<VerdictReport>,
    /// The results database, opened at the first part (again after a failure).
    db: Option<results::Store>,
    /// Parts not recorded, and the last cause.
    pub db_failures: u64,
    pub db_last_error: Option<String>,
    /// When to give up waiting for the points of the scans whose end
    /// `line_matcher` announced (their end event kept, for the verdict's header).
    deadlines: InputDeadlines<ScanEvent>,
}

fn decision_code(d: Decision) -> u8 {
    match d {
        Decision::Pass => InspectionVerdict::PASS,
        Decision::Fail => InspectionVerdict::FAIL,
        Decision::Uncertain => InspectionVerdict::UNCERTAIN,
    }
}

fn metric(name: &str, value: f64, unit: &str) -> Metric {
    Metric {
        name: name.into(),
        value,
        unit: unit.into(),
    }
}

impl Inspector {
    /// Loads the reference and the spec: a missing, unreadable or wrong-unit
    /// reference and a broken spec are errors naming the cause.
    pub fn new(params: InspectorParams) -> Result<Inspector, NodeError> {
        if params.reference.is_empty() {
            return Err(NodeError::param(
                "reference",
                "required: the part's CAD mesh (.stl, .ply, .obj) to inspect against",
            ));
        }
        let scale = (params.reference_scale > 0.0).then_some(params.reference_scale);
        let reference = Reference::load(Path::new(&params.reference), scale)
            .map_err(|e| NodeError::param("reference", e.to_string()))?;
        if let Some(w) = reference.warning() {
            eprintln!("[{NODE}] warning: {w}");
        }
        let spec = if params.spec.is_empty() {
            Spec::symmetric(params.tolerance_mm)
        } else {
            Spec::load(Path::new(&params.spec))
        }
        .map_err(|e| NodeError::param("spec", e.to_string()))?;
        let guess = if params.pose_guess.is_empty() {
            None
        } else {
            let pose = Pose::parse(&params.pose_guess).ok_or_else(|| {
                NodeError::param(
                    "pose_guess",
                    format!(
                        "expected 6 numbers x,y,z,yaw,pitch,roll, got `{}`",
                        params.pose_guess
                    ),
                )
            })?;
            Some(pose.rig_from_object().inverse())
        };
        Ok(Inspector {
            rig: RigSource::new(&params.rig_file)?,
            options: InspectOptions {
                reference_from_scan_guess: guess,
                ..InspectOptions::default()
            },
            params,
            reference,
            spec,
            scans: BTreeMap::new(),
            drops: Drops::default(),
            reports: Vec::new(),
            db: None,
            db_failures: 0,
            db_last_error: None,
            deadlines: InputDeadlines::default(),
        })
    }

    pub fn scans_done(&self) -> u32 {
        self.reports.len() as u32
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

    /// `line_matcher`'s end of a scan (`scan_ends`), heard at `now`: unless the
    /// scan was inspected already, it gets an UNCERTAIN verdict
    /// `input_timeout_s` later if its points have not come by then.
    pub fn on_scan_end(&mut self, ev: &ScanEvent, now: Instant) {
        let key = stamp_key(&ev.header.stamp);
        if self
            .deadlines
            .arm(key, ev.clone(), now, self.params.input_timeout_s)
            && !self.scans.contains_key(&key)
        {
            // Its START was lost: the points still find the scan's id.
            bounded_insert(&mut self.scans, key, ev.scan_id.clone(), 16);
        }
    }

    /// UNCERTAIN verdicts on the scans whose points did not come within
    /// `input_timeout_s` of `line_matcher`'s end; they count toward `scans`.
    pub fn tick(&mut self, now: Instant) -> Vec<Out> {
        let mut out = Vec::new();
        for (key, end) in self.deadlines.due(now) {
            let id = self
                .scans
                .remove(&key)
                .unwrap_or_else(|| end.scan_id.clone());
            out.extend(self.uncertain(
                end.header,
                id,
                format!(
                    "not inspected: no points came within {} s of line_matcher's end (input_timeout_s)",
                    self.params.input_timeout_s
                ),
            ));
        }
        out
    }

    /// START names the scan whose points come under its stamp; an ABORT of a
    /// pending scan (line_matcher ended it below its coverage) gets an
    /// UNCERTAIN verdict: the part was not measured.
    pub fn on_scan_event(&mut self, ev: ScanEvent) -> Vec<Out> {
        let key = stamp_key(&ev.header.stamp);
        match ev.event {
            ScanEvent::START => {
                bounded_insert(&mut self.scans, key, ev.scan_id, 16);
                Vec::new()
            }
            ScanEvent::ABORT => match self.scans.remove(&key) {
                Some(id) => {
                    self.deadlines.done(key);
                    self.uncertain(
                        ev.header,
                        id,
                        format!(
                            "not inspected: the scan was aborted upstream ({})",
                            ev.message
                        ),
                    )
                }
                None => Vec::new(),
            },
            _ => Vec::new(),
        }
    }

    /// The verdict on a scan that could not be inspected.
    fn uncertain(&mut self, header: Header, scan_id: String, reason: String) -> Vec<Out> {
        eprintln!("[{NODE}] scan {scan_id}: UNCERTAIN: {reason}");
        let rec = results::PartRecord::not_inspected(
            &scan_id,
            &self.params.run_id,
            chrono::Utc::now(),
            &self.params.reference,
            &reason,
        );
        self.store(&rec);
        self.reports.push(VerdictReport {
            scan_id: scan_id.clone(),
            decision: Decision::Uncertain,
            reason: reason.clone(),
            defects: 0,
            output_dir: None,
            seconds: 0.0,
        });
        vec![Out::new(
            topics::VERDICT,
            Msg::Verdict(InspectionVerdict {
                header,
                scan_id,
                pass: false,
                verdict: InspectionVerdict::UNCERTAIN,
                summary: reason,
                ..InspectionVerdict::default()
            }),
        )]
    }

    /// A scan's points: mesh, inspect, publish the verdict and the deviation
    /// cloud, write the report.
    pub fn on_points(&mut self, msg: &PointCloud2) -> Vec<Out> {
        let key = stamp_key(&msg.header.stamp);
        self.deadlines.done(key);
        let header = msg.header.clone();
        let scan_id = match self.scans.remove(&key) {
            Some(id) => id,
            None => {
                self.drops.drop(
                    NODE,
                    "unknown scan id",
                    format!("points stamped {key} ns match no START event; inspected under `unknown_{key}`"),
                );
                format!("unknown_{key}")
            }
        };
        let (cloud, _) = match point_cloud_from_msg(msg) {
            Ok(c) => c,
            Err(e) => {
                return self.uncertain(
                    header,
                    scan_id,
                    format!("not inspected: malformed points: {e}"),
                )
            }
        };
        // The scanner's per-point σ (the cloud's `uncertainty` field, m), in the
        // order of the mesh's vertices: the finite points, row by row.
        let sigma_m = match uncertainty_from_msg(msg) {
            Ok(s) => s,
            Err(e) => {
                return self.uncertain(
                    header,
                    scan_id,
                    format!("not inspected: malformed uncertainty field: {e}"),
                )
            }
        };
        self.options.vertex_sigma_mm = sigma_m.map(|s| {
            vertex_values(&cloud, &s)
                .into_iter()
                .map(|u| f64::from(u) * 1e3)
                .collect()
        });
        let focal_px = match self.rig.rig() {
            Ok(rig) => rig.left.fx_px,
            Err(why) => {
                return self.uncertain(header, scan_id, format!("not inspected: no rig ({why})"))
            }
        };
        let mesh = grid_mesh(
            &cloud,
            focal_px,
            &MeshParams {
                max_edge_factor: self.params.max_edge_factor,
            },
        );
        let started = std::time::Instant::now();
        let (r, per_point) =
            match inspect::inspect(&mesh, &self.reference, &self.spec, &self.options) {
                Ok(x) => x,
                Err(e) => return self.uncertain(header, scan_id, format!("not inspected: {e}")),
            };
        let seconds = started.elapsed().as_secs_f64();
        let output_dir = if self.params.output_dir.is_empty() {
            None
        } else {
            let dir = free_dir(&Path::new(&self.params.output_dir).join(&scan_id), NODE);
            match write_report(
                &dir,
                &r,
                &mesh,
                &per_point,
                &self.reference.mesh,
                &scan_id,
                &self.params.reference,
            ) {
                Ok(d) => Some(d),
                Err(e) => {
                    // The verdict still goes out; the failure is said once.
                    eprintln!("[{NODE}] scan {scan_id}: warning: the report was not written: {e}");
                    None
                }
            }
        };
        self.record(&r, &scan_id, output_dir.as_deref());
        eprintln!(
            "[{NODE}] scan {scan_id}: {}: {} (alignment rms {:.4} mm, overlap {:.1} %, {} defect(s), {:.2} s){}",
            r.verdict,
            r.reason,
            r.alignment.rms_mm,
            100.0 * r.alignment.overlap,
            r.defects.len(),
            seconds,
            output_dir
                .as_ref()
                .map(|d| format!("; report {}", d.join("report.html").display()))
                .unwrap_or_default()
        );
        // Deviation colours on the organised grid (vertex k = the k-th finite pixel).
        let half = self.spec.band.half_width_mm();
        let mut colours = RgbImage::new(cloud.width as u32, cloud.height as u32);
        let mut k = 0usize;
        for (i, p) in cloud.points_m.iter().enumerate() {
            let finite = p.iter().all(|c| c.is_finite());
            let c = if finite {
                let d = per_point.deviation_mm.get(k).copied().unwrap_or(f64::NAN);
                k += 1;
                inspect::output::deviation_colour(d, half)
            } else {
                [128, 128, 128]
            };
            let (x, y) = ((i % cloud.width) as u32, (i / cloud.width) as u32);
            colours.put_pixel(x, y, image::Rgb(c));
        }
        let mut outs = vec![Out::new(
            topics::VERDICT,
            Msg::Verdict(verdict_msg(
                header.clone(),
                &scan_id,
                &r,
                output_dir.as_deref(),
            )),
        )];
        match point_cloud_to_msg(&cloud, Some(&colours), header) {
            Ok(dev) => outs.push(Out::new(topics::DEVIATION, Msg::Cloud(dev))),
            Err(e) => self.drops.drop(NODE, "deviation cloud", e),
        }
        self.reports.push(VerdictReport {
            scan_id,
            decision: r.verdict,
            reason: r.reason.clone(),
            defects: r.defects.len(),
            output_dir,
            seconds,
        });
        outs
    }
}

impl Inspector {
    /// The database location of the params: `None` for `none`, or no
    /// `db` and no `output_dir`.
    pub fn db_location(&self) -> Option<String> {
        match self.params.db.as_str() {
            "none" => None,
            "" if self.params.output_dir.is_empty() => None,
            "" => Some(
                Path::new(&self.params.output_dir)
                    .join("results.sqlite")
                    .display()
                    .to_string(),
            ),
            db => Some(db.to_string()),
        }
    }

    /// Records an inspected part; a failure is logged and kept for
    /// /diagnostics, and the node goes on.
    fn record(&mut self, r: &inspect::Inspection, scan_id: &str, dir: Option<&Path>) {
        let rec = results::PartRecord::from_inspection(
            r,
            scan_id,
            &self.params.run_id,
            chrono::Utc::now(),
            "",
            &self.params.reference,
            dir,
        );
        self.store(&rec);
    }

    fn store(&mut self, rec: &results::PartRecord) {
        let Some(loc) = self.db_location() else {
            return;
        };
        if self.params.db.is_empty() && self.db.is_none() {
            // The default database sits in output_dir, which the first report
            // creates; a part not inspected may come before any report.
            if let Err(e) = std::fs::create_dir_all(&self.params.output_dir) {
                eprintln!("[{NODE}] warning: creating {}: {e}", self.params.output_dir);
            }
        }
        let res = match self.db.as_mut() {
            Some(s) => s.insert(rec),
            None => results::Store::open(&loc).and_then(|mut s| {
                let id = s.insert(rec)?;
                self.db = Some(s);
                Ok(id)
            }),
        };
        if let Err(e) = res {
            // Reopen at the next part: the server may be back, the lock gone.
            self.db = None;
            self.db_failures += 1;
            let text = format!("scan {} not recorded: {e}", rec.scan_id);
            eprintln!("[{NODE}] error: results database: {text}");
            self.db_last_error = Some(text);
        }
    }
}

fn write_report(
    dir: &Path,
    r: &inspect::inspection::Inspection,
    mesh: &scan::scene::Mesh,
    per_point: &inspect::inspection::PointResults,
    reference_mesh: &scan::scene::Mesh,
    scan_id: &str,
    reference: &str,
) -> Result<PathBuf, String> {
    let out = AtomicDir::new(dir, false).map_err(|e| e.to_string())?;
    inspect::output::write_outputs(
        out.path(),
        r,
        mesh,
        per_point,
        reference_mesh,
        scan_id,
        reference,
    )
    .map_err(|e| e.to_string())?;
    out.commit().map_err(|e| e.to_string())
}

/// Per spec hole: `hole.NAME.present` (1 or 0), `hole.NAME.diameter` and
/// `hole.NAME.position` (mm), where measured (as the results database's features).
fn hole_metrics(r: &inspect::inspection::Inspection) -> Vec<Metric> {
    let mut out = Vec::new();
    for h in &r.features {
        let m = &h.measured;
        if let Some(p) = m.present {
            out.push(metric(
                &format!("hole.{}.present", h.name),
                f64::from(u8::from(p)),
                "1",
            ));
        }
        if let Some(d) = m.diameter_mm {
            out.push(metric(&format!("hole.{}.diameter", h.name), d, "mm"));
        }
        if let Some(p) = m.position_mm {
            out.push(metric(&format!("hole.{}.position", h.name), p, "mm"));
        }
    }
    out
}

/// Per RPS datum (the spec's `alignment.datums`): `datum.NAME.fixed_dof` and
/// `datum.NAME.rms` (mm), as `inspection.json`'s `alignment.datums`.
fn datum_metrics(r: &inspect::inspection::Inspection) -> Vec<Metric> {
    r.alignment
        .datums
        .iter()
        .flat_map(|d| {
            [
                metric(
                    &format!("datum.{}.fixed_dof", d.name),
                    d.fixed_dof as f64,
                    "1",
                ),
                metric(&format!("datum.{}.rms", d.name), d.rms_mm, "mm"),
            ]
        })
        .collect()
}

/// The verdict message of an inspection.
pub fn verdict_msg(
    header: Header,
    scan_id: &str,
    r: &inspect::inspection::Inspection,
    report_dir: Option<&Path>,
) -> InspectionVerdict {
    let d = &r.deviation;
    InspectionVerdict {
        header,
        scan_id: scan_id.to_string(),
        pass: r.verdict == Decision::Pass,
        verdict: decision_code(r.verdict),
        summary: r.reason.clone(),
        metrics: vec![
            metric("alignment_rms", r.alignment.rms_mm, "mm"),
            metric("overlap", r.alignment.overlap, "1"),
            metric("deviation_mean", d.mean_mm, "mm"),
            metric("deviation_min", d.min_mm, "mm"),
            metric("deviation_max", d.max_mm, "mm"),
            metric("deviation_p95_abs", d.p95_abs_mm, "mm"),
            metric("in_tolerance_share", d.in_tolerance_share, "1"),
            metric("coverage", r.coverage.reference_share, "1"),
            metric("defects", r.defects.len() as f64, "1"),
        ]
        .into_iter()
        .chain(hole_metrics(r))
        .chain(datum_metrics(r))
        .collect(),
        defect_centres: r
            .defects
            .iter()
            .map(|x| Point {
                x: x.centre_reference_m[0],
                y: x.centre_reference_m[1],
                z: x.centre_reference_m[2],
            })
            .collect(),
        defect_peaks_mm: r.defects.iter().map(|x| x.peak_mm).collect(),
        defect_areas_mm2: r.defects.iter().map(|x| x.area_mm2).collect(),
        reference_from_scan: inspect::align::matrix_rows(&r.alignment.reference_from_scan)
            .iter()
            .flatten()
            .copied()
            .collect(),
        report_path: report_dir
            .map(|p| p.display().to_string())
            .unwrap_or_default(),
    }
}

impl Inspector {
    /// Routes messages as a subscriber to camera_info, /tf_static,
    /// scan_events, scan_ends and points would get them (in-process hand-off in
    /// `scanner_container`), arriving at `now`; returns what the inspector
    /// published.
    pub fn feed(&mut self, outs: &[Out], now: Instant) -> Vec<Out> {
        let mut produced = Vec::new();
        for o in outs {
            match (o.topic, &o.msg) {
                (topics::LEFT_INFO, Msg::CameraInfo(ci)) => self.on_camera_info(0, ci.clone()),
                (topics::RIGHT_INFO, Msg::CameraInfo(ci)) => self.on_camera_info(1, ci.clone()),
                (topics::PROJECTOR_INFO, Msg::CameraInfo(ci)) => self.on_camera_info(2, ci.clone()),
                (topics::TF_STATIC, Msg::Tf(tf)) => self.on_tf(tf.clone()),
                (topics::SCAN_EVENTS, Msg::ScanEvent(ev)) => {
                    produced.extend(self.on_scan_event(ev.clone()))
                }
                (topics::SCAN_ENDS, Msg::ScanEvent(ev)) => self.on_scan_end(ev, now),
                (topics::POINTS, Msg::Cloud(pc)) => produced.extend(self.on_points(pc)),
                _ => {}
            }
        }
        produced
    }
}

impl Inspector {
    /// The `/diagnostics` status: verdicts given by decision, the last one.
    pub fn status(&self, name: &str) -> msgs::diagnostic_msgs::DiagnosticStatus {
        use msgs::diagnostic_msgs::KeyValue;
        let count = |d: Decision| self.reports.iter().filter(|r| r.decision == d).count();
        let mut values = vec![
            KeyValue::new("verdicts", self.reports.len().to_string()),
            KeyValue::new("pass", count(Decision::Pass).to_string()),
            KeyValue::new("fail", count(Decision::Fail).to_string()),
            KeyValue::new("uncertain", count(Decision::Uncertain).to_string()),
            KeyValue::new("reference", self.params.reference.clone()),
        ];
        if let Some(loc) = self.db_location() {
            values.push(KeyValue::new(
                "db",
                results::store::Location::parse(&loc)
                    .map(|l| l.display())
                    .unwrap_or(loc),
            ));
            values.push(KeyValue::new("db_failures", self.db_failures.to_string()));
        }
        if let Some(last) = self.reports.last() {
            values.push(KeyValue::new(
                "last",
                format!("{}: {}: {}", last.scan_id, last.decision, last.reason),
            ));
        }
        let mut st = self.drops.status(name, values);
        if let Some(e) = &self.db_last_error {
            st.level = msgs::diagnostic_msgs::DiagnosticStatus::ERROR;
            st.message = format!(
                "results database: {} part(s) not recorded; last: {e}",
                self.db_failures
            );
        }
        st
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    #[test]
    fn the_verdict_message_carries_each_holes_figures_as_metrics() {
        let plate = inspect::synthetic::plate_with_hole(0.06, 0.04, 0.005, 0.01, 128);
        let reference = inspect::reference::Reference::from_mesh(plate.clone()).unwrap();
        let spec = inspect::spec::Spec::parse(
            "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nholes:\n  - {name: bore, centre: [30, 20, 5], \
             diameter: 10, diameter_tolerance: {minus: 1.5, plus: 1.5}, position_tolerance: 1.5}\n",
        )
        .unwrap();
        let scan =
            inspect::synthetic::ortho_scan(&plate, nalgebra::Vector3::new(0.3, 0.4, -1.0), 2e-4);
        let opt = inspect::InspectOptions {
            reference_from_scan_guess: Some(nalgebra::Isometry3::identity()),
            ..Default::default()
        };
        let (r, _) = inspect::inspect(&scan, &reference, &spec, &opt).unwrap();
        let v = verdict_msg(Header::default(), "scan_0000", &r, None);
        let get = |n: &str| {
            v.metrics
                .iter()
                .find(|m| m.name == n)
                .map(|m| (m.value, m.unit.clone()))
        };
        assert_eq!(get("hole.bore.present"), Some((1.0, "1".to_string())));
        let (d, unit) = get("hole.bore.diameter").unwrap();
        assert_eq!(unit, "mm");
        assert_eq!(d, r.features[0].measured.diameter_mm.unwrap());
        assert!(get("hole.bore.position").is_some());
    }

    #[test]
    fn the_verdict_message_carries_each_datums_fit_as_metrics() {
        let reference = inspect::reference::Reference::from_mesh(
            inspect::synthetic::stepped_block(0.06, 0.04, 0.03, 0.015),
        )
        .unwrap();
        // The datums of inspect/tests/datums.rs: the lower top, a side, the end.
        let spec = inspect::spec::Spec::parse(
            "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nregions:\n\
             \x20 - {name: A, box: {min: [31, 1, 14.5], max: [59, 39, 15.5]}}\n\
             \x20 - {name: B, box: {min: [1, -0.5, 1], max: [59, 0.5, 14]}}\n\
             \x20 - {name: C, box: {min: [-0.5, 1, 1], max: [0.5, 39, 28]}}\n\
             alignment: {datums: [A, B, C]}\n",
        )
        .unwrap();
        let scan = inspect::synthetic::ortho_scan(
            &inspect::synthetic::stepped_block(0.06, 0.04, 0.03, 0.015),
            nalgebra::Vector3::new(0.3, 0.4, -1.0),
            5e-4,
        );
        let (r, _) = inspect::inspect(
            &scan,
            &reference,
            &spec,
            &inspect::InspectOptions::default(),
        )
        .unwrap();
        let v = verdict_msg(Header::default(), "scan_0000", &r, None);
        let get = |n: &str| v.metrics.iter().find(|m| m.name == n).map(|m| m.value);
        assert_eq!(
            [
                get("datum.A.fixed_dof"),
                get("datum.B.fixed_dof"),
                get("datum.C.fixed_dof")
            ],
            [Some(3.0), Some(2.0), Some(1.0)]
        );
        assert_eq!(get("datum.A.rms"), Some(r.alignment.datums[0].rms_mm));
    }
}
