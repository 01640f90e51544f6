//! Kill and restart: each processing node, killed with SIGKILL during a scan and
//! started again, takes up the next scan (camera_info and /tf_static are
//! transient local, so the new process gets the rig; the scan it missed is lost,
//! nothing else). The capture runs 3 scans of a small simulated object; the node
//! under test is killed during scan 0 and restarted; scan 2 must come out of
//! mesh_publisher with its metrics. A killed capture restarted for one scan gives
//! a complete scan_0000 through the same, still running, nodes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use linematch_nodes::node::dds::EXIT_ACK_WAIT;

fn bin(n: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(n)
}

/// Starts a node whose stderr goes to `logs/NAME.log` (appended: a restarted
/// node's log follows the killed one's), shown when the test fails.
fn start(n: &str, dom: &str, args: &[String], logs: &Path) -> Child {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(logs.join(format!("{n}.log")))
        .unwrap();
    Command::new(bin(n))
        .args(args)
        .env("ROS_DOMAIN_ID", dom)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap()
}

/// Every node's log, for a failure message.
fn logs_of(logs: &Path) -> String {
    let mut out = String::new();
    for n in [
        "stereo_capture",
        "line_matcher",
        "gan_refiner",
        "mesh_publisher",
    ] {
        let text = std::fs::read_to_string(logs.join(format!("{n}.log"))).unwrap_or_default();
        out.push_str(&format!("--- {n} ---\n{text}\n"));
    }
    out
}

fn stop(mut c: Child) {
    unsafe {
        libc::kill(c.id() as i32, libc::SIGTERM);
    }
    let t0 = Instant::now();
    while c.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(5) {
            let _ = c.kill();
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let _ = c.wait();
}

fn run(victim: &str, dom: &str) {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let samples = tmp.path().join("samples");
    let logs = tmp.path().to_path_buf();
    let p = |s: String| ["-p".to_string(), s];
    let args = |n: &str| -> Vec<String> {
        match n {
            "line_matcher" => vec![],
            "gan_refiner" => vec![],
            "mesh_publisher" => p(format!("output_dir:={}", out.display())).to_vec(),
            _ => unreachable!(),
        }
    };
    let mut nodes: Vec<(String, Child)> = ["line_matcher", "gan_refiner", "mesh_publisher"]
        .iter()
        .map(|n| (n.to_string(), start(n, dom, &args(n), &logs)))
        .collect();
    // 3 scans of 60 pairs at 40 Hz: 1.5 s each; a 1 s pause between them comes from
    // waiting for the two scan_events subscribers (matcher and mesh publisher).
    let mut cap_args: Vec<String> = Vec::new();
    for s in [
        "scale:=0.2",
        "line_positions:=60",
        "rate_hz:=40",
        "scans:=3",
        "wait_for_subscribers:=2",
        "start_delay_s:=1.0",
        "linger_s:=2.0",
    ] {
        cap_args.extend(p(s.to_string()));
    }
    cap_args.extend(p(format!("output_dir:={}", samples.display())));
    let mut cap = start("stereo_capture", dom, &cap_args, &logs);
    // Kill the victim once scan 0 runs (its ground truth folder appears at START).
    let t0 = Instant::now();
    while !samples.join("scan_0000").is_dir() {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "scan 0 never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));
    let expect = if victim == "stereo_capture" {
        // The capture itself: a new one (1 scan) goes on after the ids in its
        // output folder (scan_0000 is there), so its scan is scan_0001 and
        // nothing is overwritten; the matcher ends the killed scan_0000 when the
        // new START comes (or after its idle timeout).
        cap.kill().unwrap();
        cap.wait().unwrap();
        std::thread::sleep(Duration::from_millis(300));
        let mut again = cap_args.clone();
        again.extend(p("scans:=1".to_string()));
        cap = start("stereo_capture", dom, &again, &logs);
        "scan_0001"
    } else {
        let i = nodes.iter().position(|n| n.0 == victim).unwrap();
        nodes[i].1.kill().unwrap(); // SIGKILL
        nodes[i].1.wait().unwrap();
        std::thread::sleep(Duration::from_millis(300));
        nodes[i].1 = start(victim, dom, &args(victim), &logs);
        "scan_0002"
    };
    let status = cap.wait().unwrap();
    assert!(status.success(), "{}", logs_of(&logs));
    let metrics = out.join(expect).join("metrics.json");
    let t0 = Instant::now();
    while !metrics.is_file() && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(50));
    }
    for (_, c) in nodes {
        stop(c);
    }
    assert!(
        metrics.is_file(),
        "{victim} restarted: {expect} produced no metrics\n{}",
        logs_of(&logs)
    );
    let m: serde_json::Value = serde_json::from_slice(&std::fs::read(&metrics).unwrap()).unwrap();
    let epe = m
        .pointer("/evaluation/epe/mean_px")
        .and_then(serde_json::Value::as_f64)
        .unwrap();
    // Stated tolerance: the pass-through (no model) paper matcher on a small
    // simulated gnome lands at 0.02-0.07 px (README); 0.2 px would mean a broken scan.
    assert!(epe < 0.2, "{victim} restarted: EPE of scan 2 {epe} px");
    eprintln!("{victim} killed in scan 0 and restarted: {expect} EPE {epe:.4} px");
}

#[test]
fn a_killed_and_restarted_line_matcher_takes_up_the_next_scan() {
    run("line_matcher", &(40 + std::process::id() % 20).to_string());
}

#[test]
fn a_killed_and_restarted_gan_refiner_takes_up_the_next_scan() {
    run("gan_refiner", &(60 + std::process::id() % 20).to_string());
}

#[test]
fn a_killed_and_restarted_mesh_publisher_takes_up_the_next_scan() {
    run(
        "mesh_publisher",
        &(80 + std::process::id() % 20).to_string(),
    );
}

#[test]
fn a_killed_and_restarted_capture_scans_again_through_the_running_nodes() {
    run(
        "stereo_capture",
        &(100 + std::process::id() % 20).to_string(),
    );
}

/// A capture killed mid-scan (SIGKILL: no COMPLETE, no ABORT) never leaves the
/// matcher waiting: with `scans: 1` it ends the scan `idle_timeout_s` after the
/// last pair and exits 0. The bounds are the issue's: the scan ends (the
/// matcher's "ended: idle timeout" report) within idle_timeout_s + 1 s of the
/// kill (the kill comes after the last pair, so this is a loose bound on the node;
/// no speed is asserted). The exit may then take up to `EXIT_ACK_WAIT` more: the
/// killed capture's reader of `scan_ends` stays matched until its lease runs out,
/// and the matcher's last samples wait that long for its acknowledgement (it
/// warns naming the topic). Regression: with that reader the old test's exit
/// bound of idle_timeout_s + 1 s failed although the scan had ended in time.
#[test]
fn a_capture_killed_mid_scan_ends_the_matchers_scan_within_idle_timeout() {
    let dom = (120 + std::process::id() % 20).to_string();
    let tmp = tempfile::tempdir().unwrap();
    let logs = tmp.path().to_path_buf();
    let idle_s = 2.0;
    let p = |s: &str| ["-p".to_string(), s.to_string()];
    let m_args: Vec<String> = [
        p("scans:=1"),
        p(&format!("idle_timeout_s:={idle_s}")),
        p("linger_s:=0"),
    ]
    .concat();
    let mut matcher = start("line_matcher", &dom, &m_args, &logs);
    let cap_args: Vec<String> = [
        p("scale:=0.2"),
        p("line_positions:=400"),
        p("rate_hz:=40"),
        p("scans:=1"),
        p("wait_for_subscribers:=1"),
        p("start_delay_s:=0.5"),
    ]
    .concat();
    let mut cap = start("stereo_capture", &dom, &cap_args, &logs);
    // Kill it once frames flow (the matcher logs nothing before a scan's end, so
    // wait a fixed 4 s: start-up, discovery, the 0.5 s delay, then frames; the
    // 400-pair sweep at 40 Hz lasts 10 s).
    std::thread::sleep(Duration::from_secs(4));
    assert!(
        cap.try_wait().unwrap().is_none(),
        "capture ended early\n{}",
        logs_of(&logs)
    );
    cap.kill().unwrap();
    cap.wait().unwrap();
    let killed = Instant::now();
    let matcher_log = logs.join("line_matcher.log");
    let ended = |deadline: Duration| loop {
        let text = std::fs::read_to_string(&matcher_log).unwrap_or_default();
        if text.contains("ended: idle timeout") {
            break Some(killed.elapsed());
        }
        if killed.elapsed() > deadline {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let scan_end = ended(Duration::from_secs_f64(idle_s + 1.0));
    // The exit: the scan's end, the bounded acknowledgement wait, linger 0, and
    // 2 s for the process to wind down.
    let exit_bound = Duration::from_secs_f64(idle_s + 1.0 + 2.0) + EXIT_ACK_WAIT;
    let status = loop {
        if let Some(s) = matcher.try_wait().unwrap() {
            break Some(s);
        }
        if killed.elapsed() > exit_bound {
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let waited = killed.elapsed().as_secs_f64();
    if status.is_none() {
        stop(matcher);
    }
    let log = logs_of(&logs);
    let Some(scan_end) = scan_end else {
        panic!(
            "line_matcher did not end the scan within {:.1} s of the capture's kill\n{log}",
            idle_s + 1.0
        )
    };
    let status = status.unwrap_or_else(|| {
        panic!("line_matcher still running {waited:.1} s after the capture was killed\n{log}")
    });
    assert!(status.success(), "{log}");
    eprintln!(
        "line_matcher ended the killed capture's scan {:.2} s after the kill and exited after {waited:.2} s",
        scan_end.as_secs_f64()
    );
}
