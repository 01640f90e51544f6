//! Two hosts: the capture in one network namespace, the matcher, refiner and mesh
//! publisher in another, joined by a veth pair (10.77.x.1 ↔ 10.77.x.2, multicast
//! routed over it). Discovery and the frames cross the virtual link (its byte
//! counters show it); the scan completes with no frame lost.
//!
//! Needs root and iproute2 (`ip netns`); where namespaces cannot be made the test
//! says so and passes (a machine without the capability, not a failure of ours).

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};

fn bin(n: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(n)
}

fn ip(args: &[&str]) -> bool {
    Command::new("ip")
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

struct Net {
    a: String,
    b: String,
}

impl Drop for Net {
    fn drop(&mut self) {
        ip(&["netns", "del", &self.a]);
        ip(&["netns", "del", &self.b]);
    }
}

fn make_net(tag: u32) -> Option<Net> {
    let (a, b) = (format!("lm{tag}a"), format!("lm{tag}b"));
    if !ip(&["netns", "add", &a]) {
        return None;
    }
    let net = Net {
        a: a.clone(),
        b: b.clone(),
    };
    let (va, vb) = (format!("v{tag}a"), format!("v{tag}b"));
    let sub = 10 + tag % 200;
    let ok = ip(&["netns", "add", &b])
        && ip(&["link", "add", &va, "type", "veth", "peer", "name", &vb])
        && ip(&["link", "set", &va, "netns", &a])
        && ip(&["link", "set", &vb, "netns", &b])
        && ip(&[
            "-n",
            &a,
            "addr",
            "add",
            &format!("10.77.{sub}.1/24"),
            "dev",
            &va,
        ])
        && ip(&[
            "-n",
            &b,
            "addr",
            "add",
            &format!("10.77.{sub}.2/24"),
            "dev",
            &vb,
        ])
        && ip(&["-n", &a, "link", "set", &va, "up"])
        && ip(&["-n", &b, "link", "set", &vb, "up"])
        && ip(&["-n", &a, "link", "set", "lo", "up"])
        && ip(&["-n", &b, "link", "set", "lo", "up"])
        && ip(&["-n", &a, "route", "add", "224.0.0.0/4", "dev", &va])
        && ip(&["-n", &b, "route", "add", "224.0.0.0/4", "dev", &vb]);
    ok.then_some(net)
}

fn in_ns(ns: &str, node: &str, args: &[String]) -> Child {
    Command::new("ip")
        .args(["netns", "exec", ns])
        .arg(bin(node))
        .args(args)
        .env("ROS_DOMAIN_ID", "7")
        .stderr(Stdio::piped())
        .stdout(Stdio::null())
        .spawn()
        .unwrap()
}

fn tx_bytes(ns: &str, dev: &str) -> u64 {
    let o = Command::new("ip")
        .args(["-n", ns, "-s", "-j", "link", "show", dev])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    v[0]["stats64"]["tx"]["bytes"].as_u64().unwrap_or(0)
}

#[test]
fn the_suite_runs_across_two_network_namespaces() {
    let tag = std::process::id() % 1000;
    let Some(net) = make_net(tag) else {
        // CI runs as root with iproute2 (.ci/run installs it): there a skip would
        // hide a failure, so it is one.
        assert!(
            std::env::var_os("CI").is_none(),
            "cannot create network namespaces under CI (needs root and iproute2)"
        );
        eprintln!("SKIPPED: cannot create network namespaces here (needs root and iproute2)");
        return;
    };
    let tmp = tempfile::tempdir().unwrap();
    let p = |s: String| vec!["-p".to_string(), s];
    let consumers: Vec<Child> = [
        ("line_matcher", p("scans:=1".into())),
        ("gan_refiner", p("scans:=1".into())),
        (
            "mesh_publisher",
            [
                p("scans:=1".into()),
                p(format!("output_dir:={}", tmp.path().join("out").display())),
            ]
            .concat(),
        ),
    ]
    .into_iter()
    .map(|(n, a)| in_ns(&net.b, n, &a))
    .collect();
    let mut cap_args = Vec::new();
    for s in [
        "scale:=0.25",
        "line_positions:=80",
        "rate_hz:=40",
        "wait_for_subscribers:=2",
        "wait_timeout_s:=30",
    ] {
        cap_args.extend(p(s.into()));
    }
    // No output folder for the capture: the ground truth reaches mesh_publisher in
    // the other namespace only on its topics (issue 19: the folder in
    // ScanEvent.message was a side channel that fails between hosts).
    let cap = in_ns(&net.a, "stereo_capture", &cap_args);
    let out = cap.wait_with_output().unwrap();
    let cap_log = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(
        out.status.success() && cap_log.contains("(2 subscriber(s) of scan_events)"),
        "{cap_log}"
    );
    let mut logs = String::new();
    for c in consumers {
        let o = c.wait_with_output().unwrap();
        logs.push_str(&String::from_utf8_lossy(&o.stderr));
        assert!(o.status.success(), "{logs}");
    }
    assert!(logs.contains("80 frame pairs, 0 lost"), "{logs}");
    // 160 mono8 frames of 332×262 px went over the veth: at least their bytes.
    let sent = tx_bytes(&net.a, &format!("v{tag}a"));
    assert!(
        sent >= 160 * 332 * 262,
        "only {sent} bytes left namespace {}",
        net.a
    );
    // The one scan's folder (its id has the capture's start time: no output_dir there).
    let scans: Vec<_> = std::fs::read_dir(tmp.path().join("out"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("metrics.json").is_file())
        .collect();
    assert_eq!(scans.len(), 1, "{scans:?}");
    let m: serde_json::Value =
        serde_json::from_slice(&std::fs::read(scans[0].join("metrics.json")).unwrap()).unwrap();
    assert!(m["points"].as_u64().unwrap() > 1000);
    // Metrics against the ground truth that came over the veth on its topics. Stated
    // tolerance, as in cli.rs: a sub-pixel flow is better than a tenth of a pixel.
    let epe = m["evaluation"]["epe"]["mean_px"].as_f64();
    assert!(
        epe.is_some_and(|e| e > 0.0 && e < 0.1),
        "no metrics from the ground-truth topics: {m}\n{logs}"
    );
    eprintln!(
        "two namespaces: {sent} bytes over the veth, {} points",
        m["points"]
    );
}
