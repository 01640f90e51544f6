//! The nodes' step functions without DDS: capture → matcher → refiner
//! (pass-through) → mesh publisher against the library pipeline on the same scene,
//! malformed messages, and the parameter files.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use linematch_nodes::node::chain::Chain;
use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::mesh_publisher::{MeshParamsNode, MeshPublisher};
use linematch_nodes::node::params::{self, NodeParams};
use linematch_nodes::node::stereo_capture::{Capture, CaptureParams};
use linematch_nodes::node::{topics, Msg, Out};
use msgs::builtin_interfaces::Time;
use msgs::linematch_msgs::ScanEvent;
use scan::matching::{MatchParams, Method};
use scan::metrics::epe;

fn small_capture(out: &str) -> Capture {
    Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 80,
        output_dir: out.to_string(),
        ..CaptureParams::default()
    })
    .unwrap()
}

/// The other three nodes, routed as DDS would.
fn new_chain(out_dir: &str) -> Chain {
    chain_with_mesh(MeshParamsNode {
        output_dir: out_dir.to_string(),
        ..MeshParamsNode::default()
    })
}

/// [`new_chain`] with the mesh publisher's parameters given.
fn chain_with_mesh(mesh: MeshParamsNode) -> Chain {
    // Messages arrive here in the order they were made, so a COMPLETE with
    // pairs missing means they were lost: end at once (the wait for late
    // pairs is tested in `a_complete_before_the_last_pairs_waits_for_them`).
    let mut matcher = LineMatcher::new(MatcherParams {
        complete_wait_s: 0.0,
        ..MatcherParams::default()
    })
    .unwrap();
    matcher.drops.quiet = true;
    Chain::new(
        matcher,
        GanRefiner::new(RefinerParams::default()).unwrap(),
        MeshPublisher::new(mesh).unwrap(),
    )
}

fn t(ns: i64) -> Time {
    Time::from_nanos(1_700_000_000_000_000_000 + ns)
}

/// Runs one scan through the chain; `mangle` may alter or drop frame messages.
/// Returns what the chain's nodes published.
fn run_scan(
    cap: &mut Capture,
    chain: &mut Chain,
    mut mangle: impl FnMut(usize, Out) -> Option<Out>,
) -> Vec<Out> {
    let mut published = chain.feed_and_flush(cap.static_messages(t(0)), std::time::Instant::now());
    published
        .extend(chain.feed_and_flush(cap.start_scan(t(1_000)).unwrap(), std::time::Instant::now()));
    let mut k = 0;
    while cap.scanning() {
        let outs = cap.step(t(1_000_000 + k as i64 * 8_333_333)).unwrap();
        let outs = outs
            .into_iter()
            .filter_map(|o| {
                if o.topic == topics::SCAN_EVENTS {
                    Some(o)
                } else {
                    mangle(k, o)
                }
            })
            .collect();
        published.extend(chain.feed_and_flush(outs, std::time::Instant::now()));
        k += 1;
    }
    published
}

#[test]
fn step_pipeline_matches_the_library_pipeline() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let mut cap = small_capture(dir.path().join("samples").to_str().unwrap());
    let mut chain = new_chain(out.to_str().unwrap());
    let published = run_scan(&mut cap, &mut chain, |_, o| Some(o));

    // The library on the same rendered scene.
    let scan = cap.sim_scan().unwrap();
    let lib = scan::pipeline::match_scan(
        scan,
        Method::Paper,
        &MatchParams::default(),
        false,
        &mut || {},
    )
    .unwrap();
    let rough = LineMatcher::flow_of(&published).expect("flow/rough published");
    assert_eq!(rough.width, lib.flow.width);
    // Same frames, same matcher: the flow is identical bit for bit (NaN where NaN).
    let same = rough.data.iter().zip(&lib.flow.data).all(|(a, b)| {
        (a[0].to_bits() == b[0].to_bits() || (a[0].is_nan() && b[0].is_nan()))
            && (a[1].to_bits() == b[1].to_bits() || (a[1].is_nan() && b[1].is_nan()))
    });
    assert!(same, "node flow differs from scan::pipeline's");
    assert_eq!(chain.matcher.reports[0].frames_lost, 0);

    // Pass-through: refined = rough.
    let refined = published
        .iter()
        .find(|o| o.topic == topics::FLOW_REFINED)
        .unwrap();
    let rough_img = published
        .iter()
        .find(|o| o.topic == topics::FLOW_ROUGH)
        .unwrap();
    match (&refined.msg, &rough_img.msg) {
        (Msg::Image(a), Msg::Image(b)) => assert_eq!(a, b),
        _ => panic!("not images"),
    }

    // Mesh publisher: cloud, mesh, marker, files and EPE equal to the library's.
    let topics_out: Vec<_> = published.iter().map(|o| o.topic).collect();
    for tp in [topics::POINTS, topics::MESH, topics::MESH_MARKER] {
        assert!(topics_out.contains(&tp), "{tp} not published");
    }
    let rep = &chain.mesh.reports[0];
    assert!(rep.triangles > 1000, "{} triangles", rep.triangles);
    let e = rep.evaluation.as_ref().expect("metrics with ground truth");
    let truth = scan::io::FlowImage {
        width: scan.ground_truth.width,
        height: scan.ground_truth.height,
        data: scan.ground_truth.flow_px.clone(),
    };
    let lib_epe = epe(&lib.flow, &truth).unwrap();
    // Tolerance 1e-9 px: the ground truth round-trips through B.exr (float32, exact).
    assert!(
        (e.epe.mean_px - lib_epe.mean_px).abs() < 1e-9,
        "node {} vs library {}",
        e.epe.mean_px,
        lib_epe.mean_px
    );
    assert!(e.epe.mean_px < 0.2, "EPE {}", e.epe.mean_px);
    let sdir = out.join("scan_0000");
    for f in ["mesh.ply", "mesh.stl", "metrics.json", "report.md"] {
        assert!(sdir.join(f).is_file(), "{f} missing");
    }
    eprintln!(
        "nodes EPE {:.4} px, library {:.4} px, {} triangles",
        e.epe.mean_px, lib_epe.mean_px, rep.triangles
    );
}

#[test]
fn lost_frames_are_tolerated_and_reported() {
    let mut cap = small_capture("");
    let mut chain = new_chain("");
    let mut held = Vec::new();
    run_scan(&mut cap, &mut chain, |k, o| {
        // Frame 10 lost entirely; frame 20 held back and never delivered.
        if k == 10 {
            return None;
        }
        if k == 20 {
            held.push(o);
            return None;
        }
        Some(o)
    });
    // (The delayed pair is never delivered here: counted as lost too.)
    let r = &chain.matcher.reports[0];
    assert_eq!(r.frames_lost, 2);
    assert_eq!(r.frames_received, 78);
    assert!(r.valid_pixels > 1000);
    // Its left and right images, their camera_info and the frame_info.
    assert_eq!(held.len(), 5);
}

#[test]
fn malformed_messages_are_dropped_and_counted() {
    let mut cap = small_capture("");
    let mut chain = new_chain("");
    run_scan(&mut cap, &mut chain, |k, o| {
        match (k, o.topic, o.msg.clone()) {
            // Wrong encoding on one frame, short data on another, an unknown scan id on a third.
            (5, topics::LEFT_IMAGE, Msg::Image(mut i)) => {
                i.encoding = "rgb8".into();
                Some(Out::new(o.topic, Msg::Image(i)))
            }
            (6, topics::RIGHT_IMAGE, Msg::Image(mut i)) => {
                i.data.truncate(i.data.len() - 7);
                Some(Out::new(o.topic, Msg::Image(i)))
            }
            (7, topics::FRAME_INFO, Msg::FrameInfo(mut f)) => {
                f.scan_id = "nonexistent".into();
                Some(Out::new(o.topic, Msg::FrameInfo(f)))
            }
            _ => Some(o),
        }
    });
    let d = &chain.matcher.drops;
    assert_eq!(d.count("malformed image"), 2);
    // The pair of the unknown scan is held for a scan that may yet start...
    assert_eq!(d.count("unknown scan id"), 0);
    // The scan still completes, those three frames lost.
    assert_eq!(chain.matcher.reports[0].frames_lost, 3);
    assert_eq!(chain.mesh.reports.len(), 1);
    // ...and dropped as unknown when another scan starts instead.
    let start = ScanEvent {
        scan_id: "next".into(),
        event: ScanEvent::START,
        line_positions: 80,
        ..ScanEvent::default()
    };
    chain.matcher.on_scan_event(start);
    assert_eq!(chain.matcher.drops.count("unknown scan id"), 1);

    // COMPLETE for a scan never started, a flow that is all NaN, a flow with a
    // wrong step: dropped, no panic.
    let ev = ScanEvent {
        scan_id: "ghost".into(),
        event: ScanEvent::COMPLETE,
        ..ScanEvent::default()
    };
    assert!(chain.matcher.on_scan_event(ev).is_empty());
    let nan = scan::io::FlowImage::new_invalid(8, 4);
    let img = msgs::convert::flow_to_image(&nan, Default::default()).unwrap();
    // An empty flow is passed on unrefined (so the scan ends downstream too).
    let passed = chain.refiner.on_rough(img.clone());
    assert!(matches!(&passed[..], [o] if o.topic == topics::FLOW_REFINED));
    assert!(chain.mesh.on_flow(img.clone()).is_empty());
    let mut bad = img;
    bad.step += 1;
    assert!(chain.mesh.on_flow(bad.clone()).is_empty());
    assert!(chain.refiner.on_rough(bad).is_empty());
    assert_eq!(chain.refiner.drops.count("empty flow"), 1);
    assert_eq!(chain.refiner.drops.count("malformed flow"), 1);
    assert_eq!(chain.mesh.drops.count("empty flow"), 1);
    assert_eq!(chain.mesh.drops.count("malformed flow"), 1);
    // A flow whose stamp matches no scan.
    let mut one = scan::io::FlowImage::new_invalid(8, 4);
    one.data[0] = [1.0, 0.0];
    let img = msgs::convert::flow_to_image(&one, Default::default()).unwrap();
    assert!(chain.mesh.on_flow(img).is_empty());
    assert_eq!(chain.mesh.drops.count("unknown scan id"), 1);
}

/// Regression (the 400-scan `bench suite` run): with back-to-back scans the
/// matcher took the next scan's first frames before that scan's START (frames and
/// events are separate topics) and dropped them as of an unknown scan, so every
/// few scans lost its first frames. They are now held until their START.
#[test]
fn frames_of_the_next_scan_before_its_start_are_kept_for_it() {
    let mut cap = Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 12,
        scans: 2,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut chain = new_chain("");
    chain.feed_and_flush(cap.static_messages(t(0)), std::time::Instant::now());
    // First scan: everything but its COMPLETE, which is held back.
    chain.feed_and_flush(cap.start_scan(t(1_000)).unwrap(), std::time::Instant::now());
    let mut complete = Vec::new();
    let mut k = 0;
    while cap.scanning() {
        let out = cap.step(t(1_000_000 + k * 8_333_333)).unwrap();
        let (ev, frames): (Vec<Out>, Vec<Out>) = out
            .into_iter()
            .partition(|o| o.topic == topics::SCAN_EVENTS);
        complete.extend(ev);
        chain.feed_and_flush(frames, std::time::Instant::now());
        k += 1;
    }
    assert_eq!(complete.len(), 1);
    // Second scan: its first three frame pairs arrive while the first scan is still
    // open (its COMPLETE and this START not yet taken).
    let start = cap.start_scan(t(2_000_000_000)).unwrap();
    let (events, textures): (Vec<Out>, Vec<Out>) = start
        .into_iter()
        .partition(|o| o.topic == topics::SCAN_EVENTS);
    chain.feed_and_flush(textures, std::time::Instant::now());
    let mut held = Some([complete, events].concat());
    let mut k = 0;
    let mut fifth = Vec::new();
    while cap.scanning() {
        let out = cap.step(t(2_001_000_000 + k * 8_333_333)).unwrap();
        if k == 5 {
            fifth = out.clone();
        }
        chain.feed_and_flush(out, std::time::Instant::now());
        k += 1;
        if k == 3 {
            chain.feed_and_flush(held.take().unwrap(), std::time::Instant::now());
        }
    }
    assert_eq!(chain.matcher.reports.len(), 2);
    for r in &chain.matcher.reports {
        assert_eq!((r.frames_received, r.frames_lost), (12, 0), "{r:?}");
    }
    assert_eq!(chain.matcher.drops.total(), 0);

    // A frame pair of a scan that has ended is late: dropped, not held.
    chain.feed_and_flush(fifth, std::time::Instant::now());
    assert_eq!(chain.matcher.drops.count("late frame"), 1);
}

/// Regression (bench suite at 120 Hz from a full-size bag): the last pairs of a
/// scan arrived after its COMPLETE (separate topics) and were dropped as late;
/// the matcher now waits `complete_wait_s` for them.
#[test]
fn a_complete_before_the_last_pairs_waits_for_them() {
    let mut cap = Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 10,
        scans: 2,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut m = LineMatcher::new(MatcherParams::default()).unwrap();
    assert_eq!(m.params.complete_wait_s, 0.5);
    let feed = |m: &mut LineMatcher, outs: Vec<Out>| -> Vec<Out> {
        let mut r = Vec::new();
        for o in outs {
            r.extend(match o.msg {
                Msg::CameraInfo(ci) => {
                    let w = [
                        topics::LEFT_INFO,
                        topics::RIGHT_INFO,
                        topics::PROJECTOR_INFO,
                    ]
                    .iter()
                    .position(|t| *t == o.topic)
                    .unwrap();
                    m.on_camera_info(w, ci);
                    Vec::new()
                }
                Msg::Tf(tf) => {
                    m.on_tf(tf);
                    Vec::new()
                }
                Msg::ScanEvent(ev) => m.on_scan_event(ev),
                Msg::FrameInfo(fi) => m.on_frame_info(fi),
                Msg::Image(i) if o.topic == topics::LEFT_IMAGE => m.on_image(0, i),
                Msg::Image(i) if o.topic == topics::RIGHT_IMAGE => m.on_image(1, i),
                _ => Vec::new(),
            });
        }
        r
    };
    let sec = |s: f64| Time::from_nanos(1_700_000_000_000_000_000 + (s * 1e9) as i64);
    feed(&mut m, cap.static_messages(sec(0.0)));
    // Scan 1: the last two pairs come after COMPLETE.
    for scan in 0..2 {
        feed(&mut m, cap.start_scan(sec(1.0 + scan as f64)).unwrap());
        let mut late = Vec::new();
        let mut k = 0;
        let mut flow = Vec::new();
        while cap.scanning() {
            let out = cap.step(sec(1.1 + scan as f64 + k as f64 * 0.01)).unwrap();
            if out.iter().any(|o| o.topic == topics::SCAN_EVENTS) {
                flow.extend(feed(&mut m, out));
            } else if k >= 8 {
                late.extend(out);
            } else {
                flow.extend(feed(&mut m, out));
            }
            k += 1;
        }
        assert!(
            flow.is_empty(),
            "COMPLETE with two pairs missing publishes nothing yet"
        );
        assert!(
            m.tick(sec(5.0 + 10.0 * scan as f64)).is_empty(),
            "the first tick starts the wait"
        );
        if scan == 0 {
            // The late pairs arrive within the wait: the scan ends with none lost.
            let out = feed(&mut m, late);
            assert!(LineMatcher::flow_of(&out).is_some());
            assert_eq!(m.reports[0].frames_lost, 0);
        } else {
            // They never come: after complete_wait_s the scan ends with them lost.
            assert!(m.tick(sec(15.4)).is_empty(), "0.4 s < 0.5 s");
            let out = m.tick(sec(15.5));
            assert!(LineMatcher::flow_of(&out).is_some());
            assert_eq!(
                (m.reports[1].frames_received, m.reports[1].frames_lost),
                (8, 2)
            );
        }
    }
}

#[test]
fn a_kernel_receive_limit_below_the_dds_request_is_warned_about() {
    use linematch_nodes::node::dds::{socket_buffer_warning, DDS_RECEIVE_BUFFER_BYTES};
    // The threshold is what RustDDS asks for (8 MiB); Linux grants at most rmem_max.
    let w = socket_buffer_warning(Some(4_194_304)).unwrap();
    assert!(
        w.contains("4194304") && w.contains("sysctl -w net.core.rmem_max=8388608"),
        "{w}"
    );
    assert!(socket_buffer_warning(Some(DDS_RECEIVE_BUFFER_BYTES)).is_none());
    assert!(
        socket_buffer_warning(None).is_none(),
        "no /proc: nothing to say"
    );
}

fn check_params_file<P: NodeParams>() {
    let path = format!(
        "{}/../config/params/{}.yaml",
        env!("CARGO_MANIFEST_DIR"),
        P::NODE
    );
    let file = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        file,
        params::defaults_yaml::<P>().unwrap(),
        "{path} is stale: regenerate with `{} --print-params`",
        P::NODE
    );
    // The file loads to the defaults.
    let loaded: P = params::load(P::NODE, &[&path], &[]).unwrap();
    assert_eq!(
        serde_json::to_value(loaded).unwrap(),
        serde_json::to_value(P::default()).unwrap()
    );
    assert_eq!(
        P::specs().len(),
        serde_json::to_value(P::default())
            .unwrap()
            .as_object()
            .unwrap()
            .len()
    );
}

#[test]
fn parameter_files_are_the_defaults() {
    check_params_file::<CaptureParams>();
    check_params_file::<MatcherParams>();
    check_params_file::<RefinerParams>();
    check_params_file::<MeshParamsNode>();
    check_params_file::<linematch_nodes::node::bag_recorder::RecorderParams>();
    check_params_file::<linematch_nodes::node::bag_player::PlayerParams>();
    check_params_file::<linematch_nodes::node::container::ContainerParams>();
}

#[test]
fn parameters_merge_and_are_checked() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("p.yaml");
    std::fs::write(&f, "/**:\n  ros__parameters:\n    scans: 3\nstereo_capture:\n  ros__parameters:\n    scale: 0.5\nother_node:\n  ros__parameters:\n    bogus: 1\n").unwrap();
    let o = vec![params::parse_override("rate_hz:=30").unwrap()];
    let p: CaptureParams = params::load("stereo_capture", &[&f], &o).unwrap();
    assert_eq!((p.scans, p.scale, p.rate_hz), (3, 0.5, 30.0));
    let bad = vec![params::parse_override("scale:=7").unwrap()];
    let e = params::load::<CaptureParams>("stereo_capture", &[&f], &bad).unwrap_err();
    assert!(e.to_string().contains("scale"), "{e}");
    let unknown = vec![params::parse_override("nope:=1").unwrap()];
    assert!(params::load::<CaptureParams>("stereo_capture", &[&f], &unknown).is_err());
    let choice = vec![params::parse_override("method:=magic").unwrap()];
    assert!(params::load::<MatcherParams>("line_matcher", &[&f], &choice).is_err());
}

/// Issue 16: `use_sim_time` was an unknown parameter. Every node takes it from
/// `-p`, a file's `/**` or node entry (in load order), and its own struct
/// neither needs nor rejects it; a value that is not a boolean is an error.
#[test]
fn use_sim_time_is_every_nodes_parameter_from_files_and_overrides() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("p.yaml");
    std::fs::write(&f, "/**:\n  ros__parameters:\n    use_sim_time: true\nline_matcher:\n  ros__parameters:\n    use_sim_time: false\n").unwrap();
    let none: Vec<(String, serde_json::Value)> = vec![];
    assert!(!params::use_sim_time("stereo_capture", &[] as &[&std::path::Path], &none).unwrap());
    assert!(params::use_sim_time("stereo_capture", &[&f], &none).unwrap());
    // The node's own entry comes after `/**`.
    assert!(!params::use_sim_time("line_matcher", &[&f], &none).unwrap());
    let on = vec![params::parse_override("use_sim_time:=true").unwrap()];
    assert!(params::use_sim_time("line_matcher", &[&f], &on).unwrap());
    let p: CaptureParams = params::load("stereo_capture", &[&f], &on).unwrap();
    assert_eq!(p.scans, CaptureParams::default().scans);
    let bad = vec![params::parse_override("use_sim_time:=sometimes").unwrap()];
    let e = params::use_sim_time("stereo_capture", &[&f], &bad).unwrap_err();
    assert!(
        e.to_string().contains("use_sim_time") && e.to_string().contains("sometimes"),
        "{e}"
    );
}

#[test]
fn refiner_publishes_refined_flow_only_where_the_rough_flow_is_valid_unless_completing() {
    // The fixture model of scan/tests (a tiny seeded LineMatchGAN, 64×48 px).
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scan/tests/fixtures/refine/tiny.onnx");
    let (w, h) = (64usize, 48usize);
    let rough = scan::io::FlowImage {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|k| {
                let (x, y) = (k % w, k / w);
                // A hole of 10×8 px in a smooth flow.
                if (20..30).contains(&x) && (20..28).contains(&y) {
                    [f32::NAN; 2]
                } else {
                    [-120.0 + 0.1 * x as f32, 0.3 + 0.01 * y as f32]
                }
            })
            .collect(),
    };
    let tex = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 5) as u8, 90])
    });
    let header = msgs::std_msgs::Header {
        stamp: t(5),
        frame_id: "scanner_left_optical".into(),
    };
    let valid_counts = |complete_holes: bool| {
        let params = RefinerParams {
            model: model.display().to_string(),
            threads: 1,
            complete_holes,
            ..RefinerParams::default()
        };
        let mut r = GanRefiner::new(params).unwrap();
        assert!(r
            .on_texture(0, msgs::convert::rgb_to_image(tex.clone(), header.clone()))
            .is_empty());
        assert!(r
            .on_texture(1, msgs::convert::rgb_to_image(tex.clone(), header.clone()))
            .is_empty());
        let out = r.on_rough(msgs::convert::flow_to_image(&rough, header.clone()).unwrap());
        assert_eq!(out.len(), 1);
        let Msg::Image(img) = &out[0].msg else {
            panic!("not an image")
        };
        let refined = msgs::convert::image_to_flow(img).unwrap();
        let in_hole = (0..w * h)
            .filter(|&k| !rough.data[k][0].is_finite() && refined.data[k][0].is_finite())
            .count();
        let total = refined.data.iter().filter(|f| f[0].is_finite()).count();
        (in_hole, total)
    };
    let (in_hole, total) = valid_counts(false);
    assert_eq!(
        in_hole, 0,
        "refined flow published inside the rough flow's hole"
    );
    assert!(total > 0);
    // With completion on, the fixture model fills (part of) the hole: the same
    // refiner, so the difference above is the parameter's doing.
    let (in_hole_completing, _) = valid_counts(true);
    assert!(
        in_hole_completing > 0,
        "the fixture model completes nothing: the test would not see the parameter"
    );
}

#[test]
fn refiner_bounds_each_rough_pixel_to_max_correction_px() {
    // The tiny fixture model moves the smooth rough flow by some amount; with the
    // bound every published pixel is within it of its rough value, and a pixel moved
    // farther carries the rough value exactly.
    let model = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scan/tests/fixtures/refine/tiny.onnx");
    let (w, h) = (64usize, 48usize);
    let rough = scan::io::FlowImage {
        width: w,
        height: h,
        data: (0..w * h)
            .map(|k| [-120.0 + 0.1 * (k % w) as f32, 0.3 + 0.01 * (k / w) as f32])
            .collect(),
    };
    let tex = image::RgbImage::from_fn(w as u32, h as u32, |x, y| {
        image::Rgb([(x * 4) as u8, (y * 5) as u8, 90])
    });
    let header = msgs::std_msgs::Header {
        stamp: t(5),
        frame_id: "scanner_left_optical".into(),
    };
    let refine = |bound: f64| {
        let mut r = GanRefiner::new(RefinerParams {
            model: model.display().to_string(),
            threads: 1,
            max_correction_px: bound,
            ..RefinerParams::default()
        })
        .unwrap();
        for side in 0..2 {
            assert!(r
                .on_texture(
                    side,
                    msgs::convert::rgb_to_image(tex.clone(), header.clone())
                )
                .is_empty());
        }
        let out = r.on_rough(msgs::convert::flow_to_image(&rough, header.clone()).unwrap());
        let Msg::Image(img) = &out[0].msg else {
            panic!("not an image")
        };
        msgs::convert::image_to_flow(img).unwrap()
    };
    let dist = |a: [f32; 2], b: [f32; 2]| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
    let free = refine(0.0);
    let moves: Vec<f32> = free
        .data
        .iter()
        .zip(&rough.data)
        .filter(|(f, _)| f[0].is_finite())
        .map(|(f, r)| dist(*f, *r))
        .collect();
    let mut sorted = moves.clone();
    sorted.sort_by(f32::total_cmp);
    // The median correction as the bound: about half the pixels move farther.
    let bound = sorted[sorted.len() / 2];
    assert!(
        bound > 0.0,
        "the fixture model moves nothing: the test would not see the bound"
    );
    let bounded = refine(bound as f64);
    let (mut kept, mut reverted) = (0, 0);
    for k in 0..w * h {
        let (b, f, r) = (bounded.data[k], free.data[k], rough.data[k]);
        if !f[0].is_finite() {
            continue;
        }
        if dist(f, r) <= bound {
            assert_eq!(b, f, "pixel {k}: a correction within the bound is kept");
            kept += 1;
        } else {
            assert_eq!(b, r, "pixel {k}: beyond the bound the rough value");
            reverted += 1;
        }
    }
    assert!(kept > 0 && reverted > 0, "{kept} kept, {reverted} reverted");
}

/// Issue: camera_info was published once, latched, so image_transport's
/// CameraSubscriber (an exact-time pairing of each image with the camera_info
/// of the same stamp), image_proc and RViz's Camera display paired no frame.
/// Paired here as CameraSubscriber does: by topic pair and exact stamp.
#[test]
fn regression_every_frame_has_a_camera_info_of_its_stamp() {
    let mut cap = small_capture("");
    cap.start_scan(t(1_000)).unwrap();
    let mut frames = 0;
    let mut k = 0;
    while cap.scanning() {
        let out = cap.step(t(1_000_000 + k * 8_333_333)).unwrap();
        k += 1;
        for (img_topic, info_topic) in [
            (topics::LEFT_IMAGE, topics::LEFT_INFO),
            (topics::RIGHT_IMAGE, topics::RIGHT_INFO),
        ] {
            let Some(Msg::Image(img)) = out.iter().find(|o| o.topic == img_topic).map(|o| &o.msg)
            else {
                continue;
            };
            let infos: Vec<_> = out
                .iter()
                .filter_map(|o| match &o.msg {
                    Msg::CameraInfo(ci) if o.topic == info_topic => Some(ci),
                    _ => None,
                })
                .collect();
            assert_eq!(infos.len(), 1, "frame {k}: {info_topic}");
            assert_eq!(
                infos[0].header, img.header,
                "frame {k}: stamp or frame_id differ"
            );
            assert_eq!((infos[0].width, infos[0].height), (img.width, img.height));
            frames += 1;
        }
    }
    assert_eq!(frames, 2 * 80);
}

/// Issue 16: a writable parameter set at run time takes effect at the next
/// scan: the matcher keeps the scan under way on its method and timeouts, and
/// the next START takes the new ones; between scans a set applies at once.
#[test]
fn a_parameter_set_during_a_scan_takes_effect_at_the_next_scan() {
    let mut cap = Capture::new(CaptureParams {
        scale: 0.25,
        line_positions: 10,
        scans: 2,
        ..CaptureParams::default()
    })
    .unwrap();
    let mut m = LineMatcher::new(MatcherParams::default()).unwrap();
    m.drops.quiet = true;
    assert_eq!(m.params.method, "paper");
    let feed = |m: &mut LineMatcher, outs: Vec<Out>| {
        for o in outs {
            match o.msg {
                Msg::CameraInfo(ci) => {
                    let w = [
                        topics::LEFT_INFO,
                        topics::RIGHT_INFO,
                        topics::PROJECTOR_INFO,
                    ]
                    .iter()
                    .position(|t| *t == o.topic)
                    .unwrap();
                    m.on_camera_info(w, ci);
                }
                Msg::Tf(tf) => m.on_tf(tf),
                Msg::ScanEvent(ev) => drop(m.on_scan_event(ev)),
                Msg::FrameInfo(fi) => drop(m.on_frame_info(fi)),
                Msg::Image(i) if o.topic == topics::LEFT_IMAGE => drop(m.on_image(0, i)),
                Msg::Image(i) if o.topic == topics::RIGHT_IMAGE => drop(m.on_image(1, i)),
                _ => {}
            }
        }
    };
    let sec = |s: f64| Time::from_nanos(1_700_000_000_000_000_000 + (s * 1e9) as i64);
    feed(&mut m, cap.static_messages(sec(0.0)));
    feed(&mut m, cap.start_scan(sec(1.0)).unwrap());
    let changed = MatcherParams {
        method: "spacetime".into(),
        complete_wait_s: 2.0,
        max_pending: 3, // read only: not taken
        ..MatcherParams::default()
    };
    let mut k = 0;
    while cap.scanning() {
        if k == 3 {
            m.set_params(changed.clone()).unwrap();
        }
        if k > 3 && cap.scanning() {
            assert_eq!(
                m.params.method, "paper",
                "the scan under way keeps its method"
            );
            assert_eq!(m.params.complete_wait_s, 0.5);
        }
        feed(&mut m, cap.step(sec(1.1 + k as f64 * 0.01)).unwrap());
        k += 1;
    }
    assert_eq!(m.reports.len(), 1, "scan 1 matched");
    feed(&mut m, cap.start_scan(sec(2.0)).unwrap());
    assert_eq!(
        m.params.method, "spacetime",
        "the next START takes the new method"
    );
    assert_eq!(m.params.complete_wait_s, 2.0);
    assert_eq!(m.params.max_pending, MatcherParams::default().max_pending);
    // An unknown method is refused and changes nothing.
    let bad = MatcherParams {
        method: "magic".into(),
        ..MatcherParams::default()
    };
    assert!(m.set_params(bad).is_err());
}

#[test]
fn mesh_publisher_publishes_only_the_points_within_max_uncertainty_mm() {
    let bound_mm = 0.05;
    let out = tempfile::tempdir().unwrap();
    let mut cap = small_capture("");
    let mut chain = chain_with_mesh(MeshParamsNode {
        max_uncertainty_mm: bound_mm,
        output_dir: out.path().display().to_string(),
        ..MeshParamsNode::default()
    });
    let published = run_scan(&mut cap, &mut chain, |_, o| Some(o));
    let rough = LineMatcher::flow_of(&published).expect("flow/rough published");
    let cloud = published
        .iter()
        .find_map(|o| match (&o.msg, o.topic) {
            (Msg::Cloud(c), topics::POINTS) => Some(c.clone()),
            _ => None,
        })
        .expect("points published");
    let (points, _) = msgs::convert::point_cloud_from_msg(&cloud).unwrap();
    let sigma = msgs::convert::uncertainty_from_msg(&cloud)
        .unwrap()
        .expect("the cloud carries the uncertainty field");
    // Every published point has a known σ within the bound; pixels without a point have none.
    let mut kept = 0;
    for (p, s) in points.points_m.iter().zip(&sigma) {
        if p[0].is_finite() {
            assert!(*s <= (bound_mm * 1e-3) as f32, "σ {s} m above the bound");
            kept += 1;
        } else {
            assert!(s.is_nan());
        }
    }
    // The same bound through the library on the same flow keeps the same points
    // (the refiner passes the rough flow through; the mesh publisher's input is
    // refined, its σ from the rough flow's scatter).
    let rig = cap.sim_scan().unwrap().rig.clone();
    let lib = scan::uncertainty::bound_flow(
        &rig,
        &rough,
        &rough,
        &scan::uncertainty::UncertaintyModel::SHIPPED_REFINED,
        (bound_mm * 1e-3) as f32,
        None,
    )
    .unwrap();
    let lib_kept = lib.flow.data.iter().filter(|f| f[0].is_finite()).count();
    assert_eq!(kept, lib_kept);
    // Silhouette pixels have fewer than 12 of 25 neighbours with flow, so no σ:
    // any bound removes them.
    assert!(lib.removed > 0, "a bound of {bound_mm} mm removed nothing");
    assert_eq!(chain.mesh.reports[0].points, kept);
    // mesh.ply carries the same σ per vertex (the cloud's finite points, row by
    // row), as the vertex property `uncertainty` that `linematch inspect` reads.
    let dir = chain.mesh.reports[0]
        .output_dir
        .clone()
        .expect("files written");
    let ply = dir.join("mesh.ply");
    let (in_mesh, in_file) =
        scan::scene::load_mesh_with_vertex_scalar(&ply, 1.0, scan::io::PLY_UNCERTAINTY).unwrap();
    let in_file = in_file.expect("mesh.ply has the uncertainty property");
    let published: Vec<f64> = points
        .points_m
        .iter()
        .zip(&sigma)
        .filter(|(p, _)| p[0].is_finite())
        .map(|(_, s)| f64::from(*s))
        .collect();
    assert_eq!(in_file, published);
    assert_eq!(in_mesh.vertices_m.len(), kept);
}

#[test]
fn refiner_without_a_model_runs_the_quadric_fit_on_request_at_once_and_on_the_rough_pixels() {
    // `classical: quadric`: the rough flow alone is enough (no texture comes), the
    // output keeps the rough flow's pixels exactly, and noise on a plane of flow is
    // pooled (the quadric's centre value keeps 0.23 of the noise RMS under its
    // default window, σ = 2 px at the rig's full width, scan::refine::quadric; < 1/2
    // leaves room for the border).
    let (w, h) = (1328usize, 40usize);
    let clean = |k: usize| -100.0 + 0.05 * (k % w) as f32 + 0.02 * (k / w) as f32;
    let noise = |k: usize| if (k * 7919) % 13 < 6 { 0.03 } else { -0.03 };
    let mut rough = scan::io::FlowImage {
        width: w,
        height: h,
        data: (0..w * h).map(|k| [clean(k) + noise(k), 0.0]).collect(),
    };
    for k in 0..w * h {
        if (k % w) < 4 {
            rough.data[k] = [f32::NAN; 2];
        }
    }
    let header = msgs::std_msgs::Header {
        stamp: t(5),
        frame_id: "scanner_left_optical".into(),
    };
    let mut r = GanRefiner::new(RefinerParams {
        classical: "quadric".into(),
        ..RefinerParams::default()
    })
    .unwrap();
    assert_eq!(r.mode(), "quadfit");
    let out = r.on_rough(msgs::convert::flow_to_image(&rough, header.clone()).unwrap());
    assert_eq!(out.len(), 1, "published without waiting for textures");
    let Msg::Image(img) = &out[0].msg else {
        panic!("not an image")
    };
    let fitted = msgs::convert::image_to_flow(img).unwrap();
    let (mut e_in, mut e_out, mut n) = (0.0f64, 0.0f64, 0);
    for k in 0..w * h {
        assert_eq!(
            fitted.data[k][0].is_finite(),
            rough.data[k][0].is_finite(),
            "pixel {k}: the fit changed which pixels have flow"
        );
        let (x, y) = (k % w, k / w);
        if (12..w - 8).contains(&x) && (8..h - 8).contains(&y) {
            e_in += f64::from(rough.data[k][0] - clean(k)).powi(2);
            e_out += f64::from(fitted.data[k][0] - clean(k)).powi(2);
            n += 1;
        }
    }
    let (e_in, e_out) = ((e_in / n as f64).sqrt(), (e_out / n as f64).sqrt());
    assert!(e_out < 0.5 * e_in, "noise RMS in {e_in}, out {e_out}");
    // The default is still the pass-through, and a wrong name is a clear error.
    let pass = GanRefiner::new(RefinerParams::default()).unwrap();
    assert_eq!(pass.mode(), "pass-through");
    let Err(e) = GanRefiner::new(RefinerParams {
        classical: "cubic".into(),
        ..RefinerParams::default()
    }) else {
        panic!("`cubic` accepted")
    };
    assert!(e.to_string().contains("classical"), "{e}");
}

/// `physics` and `effects` reach the simulator the capture renders with; a bad
/// name is an error that names the parameter and the name.
#[test]
fn the_capture_s_physics_and_effects_reach_the_simulator() {
    use linematch_nodes::node::stereo_capture::sim_params;
    use scan::sim::SimParams;
    let field = sim_params(&CaptureParams {
        physics: "field".into(),
        rate_hz: 60.0,
        ..CaptureParams::default()
    })
    .unwrap();
    assert_eq!(
        field,
        SimParams {
            seed: 1,
            frame_rate_hz: 60.0,
            ..SimParams::field()
        }
    );
    let some = sim_params(&CaptureParams {
        effects: "speckle=0.2, black-level".into(),
        ..CaptureParams::default()
    })
    .unwrap();
    assert_eq!((some.speckle_contrast, some.black_level_dn), (0.2, 4.0));
    assert_eq!(some.subsurface_mm, 0.0, "the default preset has no subsurface scattering");
    for (params, names) in [
        (
            CaptureParams {
                effects: "speckle,glare".into(),
                ..CaptureParams::default()
            },
            ["effects", "glare"],
        ),
        (
            CaptureParams {
                physics: "lab".into(),
                ..CaptureParams::default()
            },
            ["physics", "lab"],
        ),
        (
            CaptureParams {
                effects: "speckle=3".into(),
                ..CaptureParams::default()
            },
            ["effects", "speckle_contrast"],
        ),
    ] {
        let e = sim_params(&params).unwrap_err().to_string();
        assert!(names.iter().all(|n| e.contains(n)), "{names:?}: {e}");
        assert!(Capture::new(params).is_err());
    }
}
