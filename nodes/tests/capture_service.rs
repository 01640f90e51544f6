//! `~/capture` (std_srvs/Trigger) over DDS: with `start: trigger` the capture
//! waits for a call before each scan and answers busy during one; with `start:
//! auto` a call is refused with the reason. The caller is a plain ros2-client node.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::log_of;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use msgs::std_srvs::{Trigger, TriggerRequest, TriggerResponse};
use msgs::RosService;
use ros2_client::{
    Context, ContextOptions, Name, NodeName, NodeOptions, QosProfile, ServiceMapping,
};

fn capture(dom: &str, args: &[&str]) -> Child {
    Command::new(Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name("stereo_capture"))
        .args([
            "-p",
            "scale:=0.1",
            "-p",
            "line_positions:=8",
            "-p",
            "supersample:=1",
            "-p",
            "rate_hz:=100",
            "-p",
            "start_delay_s:=0.2",
            "-p",
            "linger_s:=0.2",
        ])
        .args(args)
        .env("ROS_DOMAIN_ID", dom)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

struct Caller {
    _ctx: Context,
    _node: ros2_client::Node,
    client: ros2_client::Client<TriggerRequest, TriggerResponse>,
}

impl Caller {
    fn new(dom: u16) -> Caller {
        let ctx = Context::with_options(ContextOptions::new().domain_id(dom)).unwrap();
        let mut node = ctx
            .new_node(
                NodeName::new("/test", "caller").unwrap(),
                NodeOptions::new(),
            )
            .unwrap();
        let qos = QosProfile::publisher_default()
            .reliability_reliable(ros2_client::qos::WhenFull::Wait(Duration::from_millis(100)));
        let name = Name::new("/scanner/stereo_capture", "capture").unwrap();
        let client = node
            .create_client(
                ServiceMapping::Enhanced,
                &name,
                &Trigger::service_type_name(),
                qos.clone(),
                qos,
            )
            .unwrap();
        Caller {
            _ctx: ctx,
            _node: node,
            client,
        }
    }

    /// One call; the response (discovery must have matched: callers wait first).
    fn call(&self) -> TriggerResponse {
        let id = self.client.send_request(TriggerRequest::default()).unwrap();
        let t0 = Instant::now();
        while t0.elapsed() < Duration::from_secs(20) {
            if let Ok(Some((rid, r))) = self.client.receive_response() {
                if rid == id {
                    return r;
                }
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!("no response to ~/capture in 20 s");
    }
}

#[test]
fn trigger_mode_scans_once_per_call_and_auto_mode_refuses_calls() {
    let dom = (180 + std::process::id() % 50) as u16;
    let mut child = capture(
        &dom.to_string(),
        &["-p", "start:=trigger", "-p", "scans:=2"],
    );
    let caller = Caller::new(dom);
    // Discovery, and time in which an auto capture would have scanned.
    std::thread::sleep(Duration::from_secs(3));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the capture must wait for a call"
    );
    let r = caller.call();
    assert!(r.success && r.message.contains("Z_0000 starts"), "{r:?}");
    // Busy while scanning or about to (8 pairs at 100 Hz: 80 ms) or accepted after.
    let r2 = caller.call();
    assert!(
        r2.success == r2.message.contains("Z_0001 starts"),
        "{r2:?}"
    );
    if !r2.success {
        assert!(r2.message.contains("in progress"), "{r2:?}");
        std::thread::sleep(Duration::from_millis(500));
        let r3 = caller.call();
        assert!(
            r3.success && r3.message.contains("Z_0001 starts"),
            "{r3:?}"
        );
    }
    let (status, log) = log_of(child);
    assert!(status.success(), "{log}");
    assert!(log.contains("scan 2 done"), "{log}");

    // Auto mode: waits for a subscriber that never comes, and refuses calls.
    let dom2 = dom - 100;
    let child = capture(
        &dom2.to_string(),
        &["-p", "wait_for_subscribers:=5", "-p", "wait_timeout_s:=8"],
    );
    let caller = Caller::new(dom2);
    std::thread::sleep(Duration::from_secs(3));
    let r = caller.call();
    assert!(!r.success && r.message.contains("start is `auto`"), "{r:?}");
    let (status, _) = log_of(child);
    assert!(status.success());
}
