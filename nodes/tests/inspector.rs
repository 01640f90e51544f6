#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The inspector's step function fed by the other nodes' steps (no DDS), as
//! `scanner_container` feeds it: stereo_capture simulates the stepped block of
//! `nodes/tests/inspect_cli.rs` (60 × 40 × 30 mm, step at 15 mm, an STL in
//! millimetres) at scale 0.25, nominal or with a 0.5 mm deep, 10 mm radius dent;
//! line_matcher (spacetime) → gan_refiner (no model: the rough flow passes) →
//! mesh_publisher → inspector.
//!
//! Tolerance ±0.198 mm and the defect position bound (3.8 mm: three pixels of
//! 1.27 mm at 0.7 m at this scale) are those of `inspect_cli.rs`, derived there
//! from the measured noise of a calibration scan (±6 σ_f of its filtered
//! deviations) and the rig's pixel footprint; this is the same scan (same
//! renderer, matcher, pose and seed) reaching the inspector through the nodes.

use std::path::Path;

use inspect::synthetic::{box_mesh, stepped_block};
use linematch_nodes::node::chain::Chain;
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::inspector::{Inspector, InspectorParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::{InspectionVerdict, ScanEvent};
use nalgebra::Point3;
use scan::io::{write_mesh, MeshFormat};
use scan::scene::Mesh;

const POSE: &str = "0,0,0.7,25,150,0";
const DENT: &str = "dent:centre_mm=15,20,30,radius_mm=10,depth_mm=0.5";
const DENT_CENTRE_M: [f64; 3] = [0.015, 0.020, 0.030];
const TOLERANCE_MM: f64 = 0.198;
const POSITION_BOUND_M: f64 = 0.0038;

fn t(ns: i64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + ns)
}

fn write_mm(path: &Path, m: &Mesh) {
    let mm = Mesh {
        vertices_m: m
            .vertices_m
            .iter()
            .map(|p| Point3::from(p.coords * 1e3))
            .collect(),
        ..m.clone()
    };
    write_mesh(path, &mm, MeshFormat::Stl).unwrap();
}

fn inspector(reference: &Path, out: &Path) -> Inspector {
    let mut i = Inspector::new(InspectorParams {
        reference: reference.display().to_string(),
        reference_scale: 0.001,
        tolerance_mm: TOLERANCE_MM,
        output_dir: out.display().to_string(),
        ..InspectorParams::default()
    })
    .unwrap();
    i.drops.quiet = true;
    i
}

/// One simulated scan of `cad` (with `defect`) through the nodes' steps into
/// `insp`; returns everything published (the inspector's output included).
fn scan_through_nodes(cad: &Path, defect: &str, dir: &Path, insp: &mut Inspector) -> Vec<Out> {
    let mut cap = Capture::new(CaptureParams {
        scale: 0.25,
        mesh: cad.display().to_string(),
        mesh_scale: 0.001,
        defect: defect.into(),
        pose: POSE.into(),
        seed: 1,
        output_dir: dir.join("samples").display().to_string(),
        ..CaptureParams::default()
    })
    .unwrap();
    let mut matcher = LineMatcher::new(MatcherParams {
        method: "spacetime".into(),
        ..MatcherParams::default()
    })
    .unwrap();
    matcher.drops.quiet = true;
    let mut chain = Chain::new(
        matcher,
        GanRefiner::new(RefinerParams::default()).unwrap(),
        MeshPublisher::new(MeshParamsNode::default()).unwrap(),
    );
    let mut all = Vec::new();
    let mut feed = |outs: Vec<Out>, all: &mut Vec<Out>| {
        let mut produced = insp.feed(&outs, std::time::Instant::now());
        let chained = chain.feed(outs.clone(), std::time::Instant::now());
        produced.extend(insp.feed(&chained, std::time::Instant::now()));
        produced.extend(chained);
        all.extend(outs);
        all.extend(produced);
    };
    feed(cap.static_messages(t(0)), &mut all);
    feed(cap.start_scan(t(1_000)).unwrap(), &mut all);
    let mut k = 0i64;
    while cap.scanning() {
        feed(cap.step(t(1_000_000 + k * 8_333_333)).unwrap(), &mut all);
        k += 1;
    }
    all
}

fn verdicts(outs: &[Out]) -> Vec<InspectionVerdict> {
    outs.iter()
        .filter_map(|o| match (o.topic, &o.msg) {
            (topics::VERDICT, Msg::Verdict(v)) => Some(v.clone()),
            _ => None,
        })
        .collect()
}

#[test]
fn a_dented_part_fails_at_the_dent_and_the_nominal_part_passes() {
    let dir = tempfile::tempdir().unwrap();
    let cad = dir.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));

    // Nominal.
    let mut insp = inspector(&cad, &dir.path().join("inspection"));
    let outs = scan_through_nodes(&cad, "", &dir.path().join("nominal"), &mut insp);
    let v = verdicts(&outs);
    assert_eq!(v.len(), 1, "one verdict per scan");
    let nominal = &v[0];
    assert_eq!(
        nominal.verdict,
        InspectionVerdict::PASS,
        "{}",
        nominal.summary
    );
    assert!(nominal.pass);
    assert!(nominal.defect_centres.is_empty());
    assert_eq!(nominal.reference_from_scan.len(), 16);
    let points = outs
        .iter()
        .find_map(|o| match (o.topic, &o.msg) {
            (topics::POINTS, Msg::Cloud(c)) => Some(c.clone()),
            _ => None,
        })
        .unwrap();
    // The verdict and the deviation cloud carry the scan's START stamp, as its points do.
    assert_eq!(nominal.header.stamp, points.header.stamp);
    let dev = outs
        .iter()
        .find_map(|o| match (o.topic, &o.msg) {
            (topics::DEVIATION, Msg::Cloud(c)) => Some(c.clone()),
            _ => None,
        })
        .unwrap();
    assert_eq!((dev.width, dev.height), (points.width, points.height));
    let report = Path::new(&nominal.report_path);
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("inspection.json")).unwrap()).unwrap();
    assert_eq!(json["verdict"], "pass");

    // Dented: FAIL, with a defect at the dent.
    let outs = scan_through_nodes(&cad, DENT, &dir.path().join("dented"), &mut insp);
    let v = verdicts(&outs);
    assert_eq!(v.len(), 1);
    let dented = &v[0];
    assert_eq!(
        dented.verdict,
        InspectionVerdict::FAIL,
        "{}",
        dented.summary
    );
    assert!(!dented.pass);
    assert_eq!(dented.defect_centres.len(), dented.defect_peaks_mm.len());
    let near: Vec<(f64, f64)> = dented
        .defect_centres
        .iter()
        .zip(&dented.defect_peaks_mm)
        .map(|(c, &peak)| {
            let d = ((c.x - DENT_CENTRE_M[0]).powi(2)
                + (c.y - DENT_CENTRE_M[1]).powi(2)
                + (c.z - DENT_CENTRE_M[2]).powi(2))
            .sqrt();
            (d, peak)
        })
        .filter(|(d, _)| *d < POSITION_BOUND_M)
        .collect();
    assert_eq!(near.len(), 1, "defects: {:?}", dented.defect_centres);
    assert!(
        near[0].1 < -TOLERANCE_MM,
        "a dent: its peak is below the band: {near:?}"
    );
    // Two reports, never one over the other.
    assert_ne!(dented.report_path, nominal.report_path);
    assert_eq!(insp.scans_done(), 2);
    for f in ["report.html", "deviation_map.png", "histogram.svg"] {
        assert!(Path::new(&dented.report_path).join(f).is_file(), "{f}");
    }
    // Both parts are in the default database, <output_dir>/results.sqlite,
    // with their verdicts and the dent's defect row.
    assert_eq!(insp.db_failures, 0, "{:?}", insp.db_last_error);
    let db = rusqlite::Connection::open(dir.path().join("inspection/results.sqlite")).unwrap();
    let rows: Vec<(String, String, String)> = db
        .prepare("SELECT scan_id, verdict, report_dir FROM parts ORDER BY id")
        .unwrap()
        .query_map([], |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert_eq!((rows[0].1.as_str(), rows[1].1.as_str()), ("pass", "fail"));
    assert_eq!(rows[1].2, dented.report_path);
    let defects: i64 = db
        .query_row("SELECT COUNT(*) FROM defects d JOIN parts p ON p.id = d.part_id WHERE p.verdict = 'fail'", [], |r| r.get(0))
        .unwrap();
    assert_eq!(defects as usize, dented.defect_centres.len());

    // The nominal scan's points against another part (the block without its
    // step): never a pass.
    let mut other = inspector(
        &{
            let p = dir.path().join("box.stl");
            write_mm(&p, &box_mesh([0.06, 0.04, 0.03]));
            p
        },
        &dir.path().join("other"),
    );
    let replay: Vec<Out> = scan_through_nodes(&cad, "", &dir.path().join("again"), &mut insp)
        .into_iter()
        .filter(|o| o.topic != topics::VERDICT && o.topic != topics::DEVIATION)
        .collect();
    let v = verdicts(&other.feed(&replay, std::time::Instant::now()));
    assert_eq!(v.len(), 1);
    assert_ne!(v[0].verdict, InspectionVerdict::PASS, "{}", v[0].summary);
}

#[test]
fn an_aborted_scan_gets_an_uncertain_verdict_saying_so() {
    let dir = tempfile::tempdir().unwrap();
    let cad = dir.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    let mut insp = inspector(&cad, &dir.path().join("inspection"));
    let start = ScanEvent {
        header: msgs::std_msgs::Header {
            stamp: t(5),
            frame_id: String::new(),
        },
        scan_id: "scan_0007".into(),
        event: ScanEvent::START,
        ..ScanEvent::default()
    };
    assert!(insp.on_scan_event(start.clone()).is_empty());
    // An ABORT of another scan says nothing of this one.
    let mut other = start.clone();
    other.header.stamp = t(6);
    other.event = ScanEvent::ABORT;
    assert!(insp.on_scan_event(other).is_empty());
    let abort = ScanEvent {
        event: ScanEvent::ABORT,
        message: "coverage 12 % below min_coverage 50 %".into(),
        ..start
    };
    let v = verdicts(&insp.on_scan_event(abort));
    assert_eq!(v.len(), 1);
    assert_eq!(v[0].verdict, InspectionVerdict::UNCERTAIN);
    assert!(!v[0].pass);
    assert_eq!(v[0].scan_id, "scan_0007");
    assert!(
        v[0].summary.contains("aborted") && v[0].summary.contains("coverage 12 %"),
        "{}",
        v[0].summary
    );
    assert_eq!(insp.scans_done(), 1);
    // Recorded as an uncertain part with the reason, and no features.
    let db = rusqlite::Connection::open(dir.path().join("inspection/results.sqlite")).unwrap();
    let (id, verdict, reason): (String, String, String) = db
        .query_row("SELECT scan_id, verdict, reason FROM parts", [], |r| {
            Ok((r.get(0)?, r.get(1)?, r.get(2)?))
        })
        .unwrap();
    assert_eq!((id.as_str(), verdict.as_str()), ("scan_0007", "uncertain"));
    assert_eq!(reason, v[0].summary);
    let features: i64 = db
        .query_row("SELECT COUNT(*) FROM features", [], |r| r.get(0))
        .unwrap();
    assert_eq!(features, 0);
}

/// Regression (the inspector's share of a lost product): a scan whose points
/// never came left the inspector without a verdict, waiting. Now the part gets
/// UNCERTAIN `input_timeout_s` after `line_matcher`'s end (not before), once,
/// under the scan's id and stamp, and it counts toward `scans`.
#[test]
fn a_scan_whose_points_never_come_gets_an_uncertain_verdict_after_input_timeout_s() {
    let dir = tempfile::tempdir().unwrap();
    let cad = dir.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    let mut insp = inspector(&cad, &dir.path().join("inspection"));
    let timeout_s = insp.params.input_timeout_s;
    let end = ScanEvent {
        header: msgs::std_msgs::Header {
            stamp: t(9),
            frame_id: String::new(),
        },
        scan_id: "scan_0009".into(),
        event: ScanEvent::COMPLETE,
        ..ScanEvent::default()
    };
    let mut start = end.clone();
    start.event = ScanEvent::START;
    assert!(insp.on_scan_event(start).is_empty());
    let t0 = std::time::Instant::now();
    insp.on_scan_end(&end, t0);
    let before = t0 + std::time::Duration::from_secs_f64(timeout_s - 0.001);
    assert!(insp.tick(before).is_empty());
    assert_eq!(insp.scans_done(), 0);
    let after = t0 + std::time::Duration::from_secs_f64(timeout_s);
    let v = verdicts(&insp.tick(after));
    assert_eq!(v.len(), 1);
    assert_eq!(v[0].verdict, InspectionVerdict::UNCERTAIN);
    assert_eq!(v[0].scan_id, "scan_0009");
    assert_eq!(v[0].header.stamp, t(9));
    assert!(v[0].summary.contains("no points came"), "{}", v[0].summary);
    assert_eq!(insp.scans_done(), 1);
    assert!(insp
        .tick(after + std::time::Duration::from_secs(100))
        .is_empty());
}

#[test]
fn a_missing_reference_or_a_broken_spec_is_an_error_naming_it() {
    let dir = tempfile::tempdir().unwrap();
    let e = Inspector::new(InspectorParams::default())
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("reference"), "{e}");
    let missing = dir.path().join("nothing.stl");
    let e = Inspector::new(InspectorParams {
        reference: missing.display().to_string(),
        ..InspectorParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("nothing.stl"), "{e}");
    let cad = dir.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    let spec = dir.path().join("spec.yaml");
    std::fs::write(&spec, "units: mm\ntolerance: [oops\n").unwrap();
    let e = Inspector::new(InspectorParams {
        reference: cad.display().to_string(),
        reference_scale: 0.001,
        spec: spec.display().to_string(),
        ..InspectorParams::default()
    })
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("spec.yaml"), "{e}");
}

#[test]
fn an_unreachable_database_is_reported_on_diagnostics_and_the_node_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let cad = dir.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    // A port nothing listens on: bound, then released.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut insp = Inspector::new(InspectorParams {
        reference: cad.display().to_string(),
        reference_scale: 0.001,
        tolerance_mm: TOLERANCE_MM,
        output_dir: dir.path().join("inspection").display().to_string(),
        db: format!("postgres://qc:secret@127.0.0.1:{port}/qc?connect_timeout=5"),
        ..InspectorParams::default()
    })
    .unwrap();
    insp.drops.quiet = true;
    let outs = scan_through_nodes(&cad, "", &dir.path().join("nominal"), &mut insp);
    // The verdict and the report are out all the same.
    let v = verdicts(&outs);
    assert_eq!(v.len(), 1);
    assert_eq!(v[0].verdict, InspectionVerdict::PASS, "{}", v[0].summary);
    assert!(Path::new(&v[0].report_path).join("report.html").is_file());
    assert_eq!(insp.db_failures, 1);
    let st = insp.status("inspector");
    assert_eq!(st.level, msgs::diagnostic_msgs::DiagnosticStatus::ERROR);
    assert!(
        st.message.contains("1 part(s) not recorded"),
        "{}",
        st.message
    );
    assert!(st.message.contains("connecting"), "{}", st.message);
    assert!(!st.message.contains("secret"), "{}", st.message);
    // No SQLite file appeared instead.
    assert!(!dir.path().join("inspection/results.sqlite").exists());
}
