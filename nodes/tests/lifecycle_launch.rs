//! launch_ros's `autostart` in `linematch launch` (issue 16): a `lifecycle_node`
//! entry starts the node managed; with `autostart: true` the launcher
//! configures it, then activates it, once its lifecycle services answer (as
//! Jazzy's LifecycleNode), and it does its job; without, it stays
//! unconfigured (design.ros2.org, "Managed nodes": a managed node starts
//! unconfigured). An autostart that cannot be done stops the launch, saying
//! what it gave up on. Also: `managed: true` in a `--params-file`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

#[path = "common/lifecycle_client.rs"]
mod lifecycle_client;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use lifecycle_client::{exit_within, start, wait_for, KillOnDrop, LcClient};
use msgs::sensor_msgs::Image;

fn domain(offset: u32) -> u16 {
    (20 + (std::process::id() * 7 + offset) % 90) as u16
}

/// `linematch launch FILE ARGS` on `dom` with `text` as FILE.
fn launch(dir: &tempfile::TempDir, text: &str, args: &[&str], dom: u16, piped: bool) -> KillOnDrop {
    let file = dir.path().join("launch.yaml");
    std::fs::write(&file, text).unwrap();
    KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_linematch"))
            .arg("launch")
            .arg(&file)
            .args(args)
            .env("ROS_DOMAIN_ID", dom.to_string())
            .stderr(if piped {
                Stdio::piped()
            } else {
                Stdio::inherit()
            })
            .spawn()
            .unwrap(),
    )
}

/// A launch that fails: its exit status is 1 and its log names `what`.
fn fails_saying(mut l: KillOnDrop, what: &str) {
    let st = exit_within(&mut l.0, 90).expect("the launch ends");
    let mut log = String::new();
    std::io::Read::read_to_string(&mut l.0.stderr.take().unwrap(), &mut log).unwrap();
    assert_eq!(st.code(), Some(1), "{log}");
    assert!(log.contains(what), "the log does not say `{what}`:\n{log}");
}

/// A valid rough flow (one finite pixel) stamped `sec`.
fn flow(sec: i32) -> Image {
    let mut f = scan::io::FlowImage::new_invalid(8, 4);
    f.data[0] = [1.0, 0.0];
    let header = msgs::std_msgs::Header {
        stamp: msgs::builtin_interfaces::Time { sec, nanosec: 0 },
        frame_id: "left_camera".into(),
    };
    msgs::convert::flow_to_image(&f, header).unwrap()
}

#[test]
fn an_autostarted_lifecycle_node_becomes_active_and_refines() {
    use linematch_nodes::node::dds::{qos_for, topic_name};
    use linematch_nodes::node::topics;
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(1);
    let mut l = launch(
        &dir,
        "launch:\n  - lifecycle_node: {pkg: linematch, exec: gan_refiner, name: gan_refiner, namespace: /scanner, autostart: true, param: [{name: linger_s, value: 0.5}]}\n",
        &[],
        dom,
        false,
    );
    let mut lc = LcClient::new(dom, "/scanner/gan_refiner");
    // Nobody but the launcher configures and activates it.
    assert!(
        wait_for(90, || lc.state() == "active"),
        "the autostarted node did not become active"
    );
    let rough_topic = lc
        .node
        .create_topic(
            &topic_name("/scanner/flow/rough").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::FLOW_ROUGH),
        )
        .unwrap();
    let refined_topic = lc
        .node
        .create_topic(
            &topic_name("/scanner/flow/refined").unwrap(),
            <Image as msgs::RosMessage>::message_type_name(),
            &qos_for(topics::FLOW_REFINED),
        )
        .unwrap();
    let rough = lc
        .node
        .create_publisher::<Image>(&rough_topic, None)
        .unwrap();
    let refined = lc
        .node
        .create_subscription::<Image>(&refined_topic, None)
        .unwrap();
    let mut got = Vec::new();
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end && got.is_empty() {
        rough.publish(flow(7)).unwrap();
        std::thread::sleep(Duration::from_millis(100));
        while let Ok(Some((img, _))) = refined.take() {
            got.push(img.header.stamp.sec);
        }
    }
    assert!(
        got.contains(&7),
        "no refined flow from the autostarted node: {got:?}"
    );
    assert!(lc.set("shutdown"));
    let st = exit_within(&mut l.0, 30).expect("the launch ends after the node's shutdown");
    assert!(st.success(), "launch exited with {st:?}");
}

#[test]
fn a_lifecycle_node_without_autostart_stays_unconfigured() {
    let dir = tempfile::tempdir().unwrap();
    let dom = domain(2);
    let mut l = launch(
        &dir,
        "launch:\n  - lifecycle_node: {pkg: linematch, exec: gan_refiner, name: gan_refiner, namespace: /scanner, param: [{name: linger_s, value: 0.5}]}\n",
        &[],
        dom,
        false,
    );
    let lc = LcClient::new(dom, "/scanner/gan_refiner");
    assert_eq!(lc.state(), "unconfigured");
    std::thread::sleep(Duration::from_secs(3));
    assert_eq!(lc.state(), "unconfigured");
    assert!(lc.set("shutdown"));
    let st = exit_within(&mut l.0, 30).expect("the launch ends after the node's shutdown");
    assert!(st.success(), "launch exited with {st:?}");
}

/// A configure that fails (no such model) is not retried: the launch stops
/// every node and exits 1, naming the transition and the node.
#[test]
fn an_autostart_whose_configure_fails_stops_the_launch() {
    let dir = tempfile::tempdir().unwrap();
    let l = launch(
        &dir,
        "launch:\n  - lifecycle_node: {pkg: linematch, exec: gan_refiner, name: gan_refiner, namespace: /scanner, autostart: true, param: [{name: model, value: /nonexistent/m.onnx}]}\n",
        &[],
        domain(3),
        true,
    );
    fails_saying(l, "configure of /scanner/gan_refiner was not successful");
}

/// With no time to wait the launcher gives up at once, saying on what.
#[test]
fn an_autostart_that_times_out_says_what_it_gave_up_on() {
    let dir = tempfile::tempdir().unwrap();
    let l = launch(
        &dir,
        "launch:\n  - lifecycle_node: {pkg: linematch, exec: gan_refiner, name: gan_refiner, namespace: /cell, autostart: true}\n",
        &["--autostart-timeout", "0"],
        domain(4),
        true,
    );
    fails_saying(
        l,
        "gave up waiting for /cell/gan_refiner's lifecycle services",
    );
}

/// `autostart` is a `lifecycle_node`'s (launch_ros); on a `node` it is refused.
#[test]
fn autostart_on_a_plain_node_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let l = launch(
        &dir,
        "launch:\n  - node: {pkg: linematch, exec: gan_refiner, autostart: true}\n",
        &[],
        domain(5),
        true,
    );
    let mut c = l;
    let st = exit_within(&mut c.0, 30).expect("the launch ends");
    let mut log = String::new();
    std::io::Read::read_to_string(&mut c.0.stderr.take().unwrap(), &mut log).unwrap();
    assert!(!st.success());
    assert!(log.contains("belongs to a `lifecycle_node`"), "{log}");
}

/// `managed: true` in a parameter file (the ROS 2 YAML form) makes the node
/// managed, as `--managed` does; the command line wins over the file.
#[test]
fn managed_can_come_from_a_params_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("p.yaml");
    std::fs::write(
        &file,
        "gan_refiner:\n  ros__parameters:\n    managed: true\n    linger_s: 0.5\n",
    )
    .unwrap();
    let f = file.to_str().unwrap();
    let dom = domain(6);
    let mut n = start("gan_refiner", &["--params-file", f], dom);
    let lc = LcClient::new(dom, "/scanner/gan_refiner");
    assert_eq!(lc.state(), "unconfigured");
    lc.bring_up();
    lc.bring_down(&mut n.0);

    // `-p managed:=false` on the command line wins: the node processes at once
    // and serves no lifecycle; it is stopped with SIGTERM.
    let mut un = start(
        "gan_refiner",
        &["--params-file", f, "-p", "managed:=false"],
        domain(7),
    );
    std::thread::sleep(Duration::from_secs(2));
    assert!(
        un.0.try_wait().unwrap().is_none(),
        "the unmanaged node runs"
    );

    // A value that is not a boolean is refused at start, naming it.
    std::fs::write(&file, "/**:\n  ros__parameters:\n    managed: sometimes\n").unwrap();
    let o = Command::new(lifecycle_client::bin("gan_refiner"))
        .args(["--params-file", f])
        .env("ROS_DOMAIN_ID", domain(8).to_string())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("managed"), "{err}");
}
