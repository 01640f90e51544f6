//! Issue 16: the ROS 2 command line. launch_ros and every ROS 2 tool start a node
//! with `--ros-args -r __ns:=… -r __node:=… -r from:=to -p name:=value
//! --params-file F`; our executables took only `--namespace/--name/--remap`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn bin(n: &str) -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_linematch")).with_file_name(n)
}

#[test]
fn a_node_started_with_ros_args_takes_its_name_namespace_and_parameters() {
    // -p inside --ros-args reaches the parameters: a bad value is refused by name.
    let o = Command::new(bin("line_matcher"))
        .args(["--ros-args", "-r", "__ns:=/cell", "-p", "method:=nonsense"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("method") && err.contains("nonsense"), "{err}");
    // An unsupported ROS argument is an error naming it, not silently ignored.
    let o = Command::new(bin("line_matcher"))
        .args(["--ros-args", "--enclave", "/e"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("--enclave"), "{err}");
    // __ns and __node: the node comes up as /cell/m2 (its first log line says so).
    let mut child = Command::new(bin("line_matcher"))
        .args([
            "--ros-args",
            "-r",
            "__ns:=/cell",
            "-r",
            "__node:=m2",
            "-p",
            "scans:=0",
            "--",
        ])
        .env("ROS_DOMAIN_ID", (150 + std::process::id() % 20).to_string())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    let t0 = Instant::now();
    let mut up = None;
    while t0.elapsed() < Duration::from_secs(20) {
        if let Ok(l) = rx.recv_timeout(Duration::from_millis(200)) {
            if l.contains("up: node") {
                up = Some(l);
                break;
            }
        }
    }
    let _ = child.kill();
    let _ = child.wait();
    let up = up.expect("no `up: node` line within 20 s");
    assert!(up.contains("up: node /cell/m2"), "{up}");
}
