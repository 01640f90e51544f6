//! Managed (lifecycle) nodes over DDS (issue 16), as `ros2 lifecycle get / list /
//! set` would drive them:
//!
//! - on rmw_cyclonedds_cpp: the Cyclone DDS client `tests/interop/rmw_cyclonedds_client.py`
//!   (`lifecycle` mode: rmw_cyclonedds's request/reply mapping, an independent
//!   DDS implementation) walks `gan_refiner --managed` and `line_matcher
//!   --managed` through every transition, is refused the ones the state does
//!   not have, and reads each change on `~/transition_event`; a configure that
//!   fails (a model that does not exist) goes through errorprocessing back to
//!   unconfigured;
//! - on rmw_fastrtps_cpp's mapping (ServiceMapping::Enhanced, ros2-client as
//!   the client): `gan_refiner --managed` refines nothing while unconfigured or
//!   inactive and passes flows on once active.
//!
//! The Cyclone part needs `LINEMATCH_INTEROP_PYTHON` (scripts/test.sh sets it);
//! without it that part says SKIPPED and passes, except under CI.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/lifecycle_client.rs"]
mod lifecycle_client;

use lifecycle_client::{bin, call, exit_within, root, KillOnDrop, LcClient};

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use msgs::lifecycle_msgs::{
    ChangeState, ChangeStateRequest, ChangeStateResponse, GetState, GetStateRequest,
    GetStateResponse, Transition,
};
use msgs::sensor_msgs::Image;
use msgs::RosService;
use ros2_client::{
    Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile, ServiceMapping,
};
use serde_json::{json, Value};

/// Runs `node --managed ARGS` on rmw_cyclonedds_cpp and the Cyclone client's
/// `lifecycle` mode with `steps`; the client's JSON and the node.
fn drive_from_cyclone(
    python: &Path,
    node: &str,
    args: &[&str],
    steps: &str,
    domain: u32,
) -> (Value, KillOnDrop) {
    let child = Command::new(bin(node))
        .arg("--managed")
        .args(args)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp")
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let node_guard = KillOnDrop(child);
    let o = Command::new(python)
        .arg(root().join("tests/interop/rmw_cyclonedds_client.py"))
        .args(["--timeout", "60", "lifecycle", "--node"])
        .arg(format!("/scanner/{node}"))
        .args(["--steps", steps])
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "rmw_cyclonedds_client lifecycle: {stdout} {}",
        String::from_utf8_lossy(&o.stderr)
    );
    (serde_json::from_str(stdout.trim()).unwrap(), node_guard)
}

/// The `[id, label, start id, goal id]` of the events (timestamps checked apart).
fn events(r: &Value) -> Vec<Value> {
    let ev = r["events"].as_array().unwrap();
    let stamps: Vec<u64> = ev.iter().map(|e| e[4].as_u64().unwrap()).collect();
    assert!(
        stamps.windows(2).all(|w| w[0] <= w[1])
            && stamps.iter().all(|&t| t > 1_600_000_000_000_000_000),
        "timestamps are system-clock nanoseconds, in order: {stamps:?}"
    );
    ev.iter().map(|e| json!([e[0], e[1], e[2], e[3]])).collect()
}

/// `ros2 lifecycle get / list / set` on rmw_cyclonedds_cpp, for one node: every
/// transition of the cycle, two refused ones, the events, and the exit.
fn full_cycle_from_cyclone(node: &str, domain: u32) {
    let Some(python) = testenv::peer_python(
        testenv::INTEROP,
        "the lifecycle is not driven from Cyclone DDS",
    ) else {
        return;
    };
    let steps = "activate,configure,configure,activate,deactivate,cleanup,shutdown";
    let (r, mut n) = drive_from_cyclone(&python, node, &[], steps, domain);
    assert_eq!(r["initial"], json!([1, "unconfigured"]), "{r}");
    let states: Vec<u64> = r["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s[0].as_u64().unwrap())
        .collect();
    assert_eq!(states, [0, 1, 2, 3, 4, 10, 11, 12, 13, 14, 15]);
    assert_eq!(
        r["transitions"],
        json!([[1, "configure", 1, 10], [5, "shutdown", 1, 12]])
    );
    let s = r["steps"].as_array().unwrap();
    let got: Vec<(bool, Value)> = s
        .iter()
        .map(|x| (x["success"].as_bool().unwrap(), x["state"].clone()))
        .collect();
    let want = vec![
        // activate while unconfigured: refused, nothing changes.
        (false, json!([1, "unconfigured"])),
        (true, json!([2, "inactive"])),
        // configure while inactive: refused.
        (false, json!([2, "inactive"])),
        (true, json!([3, "active"])),
        (true, json!([2, "inactive"])),
        (true, json!([1, "unconfigured"])),
        (true, json!([4, "finalized"])),
    ];
    // After the shutdown the node answers only while it lingers (1 s): the
    // client may find it gone (state null); the events below say finalized.
    assert_eq!(got.len(), want.len(), "{r}");
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        if i == want.len() - 1 && g.1.is_null() {
            assert!(g.0, "shutdown succeeded: {r}");
            continue;
        }
        assert_eq!(g, w, "step {i} ({}): {r}", s[i]["label"]);
    }
    assert_eq!(
        s[1]["transitions"],
        json!([
            [2, "cleanup", 2, 11],
            [3, "activate", 2, 13],
            [6, "shutdown", 2, 12]
        ])
    );
    assert_eq!(
        s[3]["transitions"],
        json!([[4, "deactivate", 3, 14], [7, "shutdown", 3, 12]])
    );
    assert_eq!(
        events(&r),
        vec![
            json!([1, "configure", 1, 10]),
            json!([10, "transition_success", 10, 2]),
            json!([3, "activate", 2, 13]),
            json!([30, "transition_success", 13, 3]),
            json!([4, "deactivate", 3, 14]),
            json!([40, "transition_success", 14, 2]),
            json!([2, "cleanup", 2, 11]),
            json!([20, "transition_success", 11, 1]),
            json!([5, "shutdown", 1, 12]),
            json!([50, "transition_success", 12, 4]),
        ],
        "{r}"
    );
    let st = exit_within(&mut n.0, 15).expect("the node exits after its shutdown");
    assert!(st.success(), "{node} exited with {st:?}");
}

#[test]
fn gan_refiner_goes_through_its_lifecycle_from_cyclone() {
    full_cycle_from_cyclone("gan_refiner", 160 + std::process::id() % 10);
}

#[test]
fn line_matcher_goes_through_its_lifecycle_from_cyclone() {
    full_cycle_from_cyclone("line_matcher", 170 + std::process::id() % 10);
}

/// A configure whose callback fails (the model file does not exist) is an error:
/// errorprocessing, then on_error's success, back to unconfigured; change_state
/// says it did not succeed, and a configure after that is available again.
#[test]
fn a_failing_configure_goes_through_errorprocessing_to_unconfigured() {
    let Some(python) = testenv::peer_python(
        testenv::INTEROP,
        "the lifecycle is not driven from Cyclone DDS",
    ) else {
        return;
    };
    let domain = 180 + std::process::id() % 10;
    let (r, _n) = drive_from_cyclone(
        &python,
        "gan_refiner",
        &["-p", "model:=/nonexistent/linematchgan.onnx"],
        "configure",
        domain,
    );
    let s = &r["steps"][0];
    assert_eq!(s["success"], false, "{r}");
    assert_eq!(s["state"], json!([1, "unconfigured"]), "{r}");
    assert_eq!(
        s["transitions"],
        json!([[1, "configure", 1, 10], [5, "shutdown", 1, 12]])
    );
    assert_eq!(
        events(&r),
        vec![
            json!([1, "configure", 1, 10]),
            json!([12, "transition_error", 10, 15]),
            json!([60, "transition_success", 15, 1]),
        ],
        "{r}"
    );
}

/// On rmw_fastrtps's mapping: `gan_refiner --managed` (pass-through) passes on no
/// rough flow while unconfigured or inactive, every one once active, none again
/// once deactivated.
#[test]
fn gan_refiner_processes_only_while_active() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;

    let dom = (190 + std::process::id() % 10) as u16;
    let _node = KillOnDrop(
        // As `ros2 run` / launch_ros pass a parameter (the other tests use --managed).
        Command::new(bin("gan_refiner"))
            .args(["--ros-args", "-p", "managed:=true"])
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
    let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "lifecycle_client").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let qos = QosProfile::publisher_default();
    let name = |s: &str| Name::new("/scanner/gan_refiner", s).unwrap();
    let change = node
        .create_client::<ChangeStateRequest, ChangeStateResponse>(
            ServiceMapping::Enhanced,
            &name("change_state"),
            &ChangeState::service_type_name(),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let get = node
        .create_client::<GetStateRequest, GetStateResponse>(
            ServiceMapping::Enhanced,
            &name("get_state"),
            &GetState::service_type_name(),
            qos.clone(),
            qos,
        )
        .unwrap();
    let rough_topic = node
        .create_topic(
            &topic_name("/scanner/flow/rough").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::FLOW_ROUGH),
        )
        .unwrap();
    let refined_topic = node
        .create_topic(
            &topic_name("/scanner/flow/refined").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::FLOW_REFINED),
        )
        .unwrap();
    let diag_topic = node
        .create_topic(
            &topic_name("/diagnostics").unwrap(),
            <msgs::diagnostic_msgs::DiagnosticArray as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::DIAGNOSTICS),
        )
        .unwrap();
    let diagnostics = node
        .create_subscription::<msgs::diagnostic_msgs::DiagnosticArray>(&diag_topic, None)
        .unwrap();
    // Whether /diagnostics says gan_refiner is in `state` within 5 s (1 Hz).
    let diagnosed = |state: &str| {
        let end = Instant::now() + Duration::from_secs(5);
        while Instant::now() < end {
            while let Ok(Some((a, _))) = diagnostics.take() {
                if a.status.iter().any(|s| {
                    s.name.contains("gan_refiner")
                        && s.values
                            .iter()
                            .any(|kv| kv.key == "lifecycle state" && kv.value == state)
                }) {
                    return true;
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        false
    };
    let rough = node.create_publisher::<Image>(&rough_topic, None).unwrap();
    let refined = node
        .create_subscription::<Image>(&refined_topic, None)
        .unwrap();

    let state = || call(&get, GetStateRequest::default()).current_state;
    let set = |label: &str| {
        call(
            &change,
            ChangeStateRequest {
                transition: Transition {
                    id: 0,
                    label: label.into(),
                },
            },
        )
        .success
    };
    // A valid flow (one finite pixel) stamped `sec`.
    let flow = |sec: i32| {
        let mut f = scan::io::FlowImage::new_invalid(8, 4);
        f.data[0] = [1.0, 0.0];
        let header = msgs::std_msgs::Header {
            stamp: msgs::builtin_interfaces::Time { sec, nanosec: 0 },
            frame_id: "left_camera".into(),
        };
        msgs::convert::flow_to_image(&f, header).unwrap()
    };
    // Publishes flows stamped `sec` for `secs` (discovery may still match), and
    // gives the stamps of the refined flows that came meanwhile.
    let feed = |sec: i32, secs: u64, stop_at_first: bool| {
        let mut got = Vec::new();
        let end = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < end {
            rough.publish(flow(sec)).unwrap();
            std::thread::sleep(Duration::from_millis(100));
            while let Ok(Some((img, _))) = refined.take() {
                got.push(img.header.stamp.sec);
            }
            if stop_at_first && !got.is_empty() {
                break;
            }
        }
        got
    };

    assert_eq!(state().label, "unconfigured");
    assert!(feed(1, 2, false).is_empty(), "refined while unconfigured");
    assert!(set("configure"));
    assert_eq!(state().label, "inactive");
    assert!(feed(2, 2, false).is_empty(), "refined while inactive");
    assert!(diagnosed("inactive"), "/diagnostics does not say inactive");
    assert!(!set("configure"), "configure is refused while inactive");
    assert!(set("activate"));
    assert_eq!(state().label, "active");
    let got = feed(3, 20, true);
    assert!(got.contains(&3), "no refined flow while active: {got:?}");
    assert!(diagnosed("active"), "/diagnostics does not say active");
    assert!(set("deactivate"));
    assert_eq!(state().label, "inactive");
    // What was on the way before the deactivate may still come; then nothing.
    std::thread::sleep(Duration::from_millis(500));
    while let Ok(Some(_)) = refined.take() {}
    let after = feed(4, 2, false);
    assert!(
        !after.contains(&4),
        "refined while inactive again: {after:?}"
    );
}

/// On rmw_fastrtps's mapping: `stereo_capture --managed` starts no scan while
/// unconfigured or inactive, scans once active, and a deactivate in the middle
/// of a scan aborts it, saying why; no scan starts while it is inactive again,
/// and it exits after its shutdown.
#[test]
fn stereo_capture_scans_only_while_active_and_a_deactivate_aborts_the_scan() {
    use linematch_nodes::node::capture_loop::DEACTIVATED;
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    use msgs::linematch_msgs::ScanEvent;

    let dom = (200 + std::process::id() % 10) as u16;
    let mut capture = KillOnDrop(
        Command::new(bin("stereo_capture"))
            .arg("--managed")
            // 200 pairs at 20 Hz: a 10 s scan, deactivated in its first second.
            .args([
                "-p",
                "scale:=0.1",
                "-p",
                "supersample:=1",
                "-p",
                "line_positions:=200",
            ])
            .args([
                "-p",
                "rate_hz:=20.0",
                "-p",
                "scans:=0",
                "-p",
                "start_delay_s:=0.0",
            ])
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
    let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
    let mut node = ctx
        .new_node(
            NodeName::new("/test", "capture_lifecycle_client").unwrap(),
            NodeOptions::new(),
        )
        .unwrap();
    let qos = QosProfile::publisher_default();
    let name = |s: &str| Name::new("/scanner/stereo_capture", s).unwrap();
    let change = node
        .create_client::<ChangeStateRequest, ChangeStateResponse>(
            ServiceMapping::Enhanced,
            &name("change_state"),
            &ChangeState::service_type_name(),
            qos.clone(),
            qos.clone(),
        )
        .unwrap();
    let get = node
        .create_client::<GetStateRequest, GetStateResponse>(
            ServiceMapping::Enhanced,
            &name("get_state"),
            &GetState::service_type_name(),
            qos.clone(),
            qos,
        )
        .unwrap();
    let events_topic = node
        .create_topic(
            &topic_name("/scanner/scan_events").unwrap(),
            <ScanEvent as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::SCAN_EVENTS),
        )
        .unwrap();
    let events = node
        .create_subscription::<ScanEvent>(&events_topic, None)
        .unwrap();
    let state = || call(&get, GetStateRequest::default()).current_state.label;
    let set = |label: &str| {
        call(
            &change,
            ChangeStateRequest {
                transition: Transition {
                    id: 0,
                    label: label.into(),
                },
            },
        )
        .success
    };
    // The scan events that come within `secs` (until one of kind `until`).
    let watch = |secs: u64, until: Option<u8>| {
        let mut got = Vec::new();
        let end = Instant::now() + Duration::from_secs(secs);
        while Instant::now() < end {
            while let Ok(Some((e, _))) = events.take() {
                got.push(e);
            }
            if until.is_some_and(|k| got.iter().any(|e| e.event == k)) {
                break;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        got
    };

    assert_eq!(state(), "unconfigured");
    assert!(watch(2, None).is_empty(), "a scan while unconfigured");
    assert!(set("configure"));
    assert_eq!(state(), "inactive");
    assert!(watch(2, None).is_empty(), "a scan while inactive");
    assert!(set("activate"));
    let got = watch(30, Some(ScanEvent::START));
    assert!(
        got.iter().any(|e| e.event == ScanEvent::START),
        "no scan started once active: {got:?}"
    );
    assert!(set("deactivate"));
    assert_eq!(state(), "inactive");
    let got = watch(10, Some(ScanEvent::ABORT));
    let abort = got
        .iter()
        .find(|e| e.event == ScanEvent::ABORT)
        .unwrap_or_else(|| panic!("the scan was not aborted: {got:?}"));
    assert!(abort.message.contains(DEACTIVATED), "{}", abort.message);
    let again = watch(2, None);
    assert!(
        !again.iter().any(|e| e.event == ScanEvent::START),
        "a scan while inactive again: {again:?}"
    );
    assert!(set("shutdown"));
    let st = exit_within(&mut capture.0, 15).expect("the capture exits after its shutdown");
    assert!(st.success(), "stereo_capture exited with {st:?}");
}

/// A launch file's `param: [{name: managed, value: true}]` starts the node
/// managed and leaves it unconfigured; a client configures and activates it,
/// its shutdown ends the node with 0 and so the launch.
#[test]
fn a_launch_file_starts_a_managed_node_unconfigured() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("managed.yaml");
    std::fs::write(
        &file,
        "launch:\n  - node: {pkg: linematch, exec: gan_refiner, name: gan_refiner, param: [{name: managed, value: true}, {name: linger_s, value: 0.5}]}\n",
    )
    .unwrap();
    let dom = (210 + std::process::id() % 10) as u16;
    let mut launcher = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .args(["launch", file.to_str().unwrap()])
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap(),
    );
    let lc = LcClient::new(dom, "/scanner/gan_refiner");
    assert_eq!(lc.state(), "unconfigured");
    assert!(lc.set("configure"));
    assert!(lc.set("activate"));
    assert_eq!(lc.state(), "active");
    assert!(lc.set("shutdown"));
    let st = exit_within(&mut launcher.0, 20).expect("the launch ends after the node's shutdown");
    assert!(st.success(), "launch exited with {st:?}");
}
