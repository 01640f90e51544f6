//! `linematch launch FILE`: starts the nodes of a launch file in the shape of a
//! ROS 2 YAML launch file as separate processes, prefixes and forwards their
//! logs, and stops them all on Ctrl-C / SIGTERM or when one exits with an error
//! (naming it). Ends with 0 when every node has exited 0.
//!
//! ```yaml
//! launch:
//!   - node:
//!       pkg: linematch
//!       exec: stereo_capture          # an executable beside `linematch`
//!       name: stereo_capture          # optional
//!       namespace: /scanner           # optional
//!       param:
//!         - from: config/params/stereo_capture.yaml
//!         - { name: scale, value: 0.25 }
//!       remap:
//!         - { from: left/image_raw, to: /cam/left }
//!   - lifecycle_node:                 # a managed node (started with --managed)
//!       pkg: linematch
//!       exec: gan_refiner
//!       name: gan_refiner
//!       namespace: /scanner
//!       autostart: true               # configure, then activate, once it is up
//! ```
//!
//! `lifecycle_node` and its `autostart` are launch_ros's spelling (its
//! LifecycleNode action in the YAML frontend, Jazzy); the launcher drives an
//! autostarted node through its lifecycle services ([`autostart`]).

pub mod autostart;
mod file;

use file::scalar;
pub use file::{read, Entry, LaunchError, LaunchFile, NodeEntry, ParamEntry, Remap};

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// The command line of one node. `overrides` are `NODE.NAME:=VALUE` strings; those
/// naming this node are appended as `-p NAME:=VALUE`.
pub fn command_for(
    n: &NodeEntry,
    bin_dir: &Path,
    base: &Path,
    overrides: &[String],
) -> Result<Command, LaunchError> {
    let name = n.display_name();
    let exe = bin_dir.join(&n.exec);
    if !exe.is_file() {
        return Err(LaunchError::Node {
            node: name,
            reason: format!("executable {} not found (pkg {})", exe.display(), n.pkg),
        });
    }
    let mut c = Command::new(exe);
    if n.lifecycle {
        c.arg(crate::node::node_args::MANAGED_FLAG);
    }
    c.arg("--name").arg(&name);
    if let Some(ns) = &n.namespace {
        c.arg("--namespace").arg(ns);
    }
    for p in &n.param {
        match (&p.from, &p.name, &p.value) {
            (Some(f), None, None) => {
                let path = if Path::new(f).exists() {
                    PathBuf::from(f)
                } else {
                    base.join(f)
                };
                c.arg("--params-file").arg(path);
            }
            (None, Some(k), Some(v)) => {
                c.arg("-p").arg(format!("{k}:={}", scalar(v)));
            }
            _ => {
                return Err(LaunchError::Node {
                    node: name,
                    reason: "each `param` entry needs either `from` or `name` and `value`".into(),
                })
            }
        }
    }
    for r in &n.remap {
        c.arg("--remap").arg(format!("{}:={}", r.from, r.to));
    }
    for o in overrides {
        if let Some((node, rest)) = o.split_once('.') {
            if node == name {
                c.arg("-p").arg(rest);
            } else if n.exec == "scanner_container"
                && crate::node::container::HOSTED.contains(&node)
            {
                // A container takes its hosted nodes' overrides as they are.
                c.arg("-p").arg(o);
            }
        }
    }
    Ok(c)
}

fn forward(
    name: String,
    stream: impl Read + Send + 'static,
    quiet: bool,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines() {
            match line {
                Ok(l) if !quiet || l.contains("warning") || l.contains("error") => {
                    eprintln!("[{name}] {l}")
                }
                Ok(_) => {}
                Err(_) => break,
            }
        }
    })
}

fn terminate(children: &mut [(String, Child, Option<i32>)]) {
    terminate_within(children, Duration::from_secs(5));
}

/// SIGTERM to every running child, then SIGKILL to those still running after `grace`.
fn terminate_within(children: &mut [(String, Child, Option<i32>)], grace: Duration) {
    for (_, c, status) in children.iter_mut() {
        if status.is_none() {
            if let Ok(pid) = i32::try_from(c.id()) {
                // SIGTERM so the node shuts down cleanly.
                // SAFETY: kill(2) with a pid of a child we spawned; no memory is touched.
                unsafe {
                    libc::kill(pid, libc::SIGTERM);
                }
            }
        }
    }
    let deadline = Instant::now() + grace;
    for (name, c, status) in children.iter_mut() {
        if status.is_some() {
            continue;
        }
        loop {
            match c.try_wait() {
                Ok(Some(s)) => {
                    *status = Some(s.code().unwrap_or(-1));
                    break;
                }
                Ok(None) if Instant::now() < deadline => {
                    std::thread::sleep(Duration::from_millis(20))
                }
                _ => {
                    eprintln!(
                        "[launch] {name} did not stop within {} s: killing it",
                        grace.as_secs_f64()
                    );
                    let _ = c.kill();
                    let _ = c.wait();
                    *status = Some(-9);
                    break;
                }
            }
        }
    }
}

/// What `linematch launch` adds to a launch file's nodes.
#[derive(Clone, Debug, Default)]
pub struct LaunchOptions {
    /// `--rerun[=SINK]`: also start `rerun_bridge` with this sink (see [`rerun_node`]).
    pub rerun: Option<String>,
    /// `--record[=FILE]`: also start `bag_recorder` writing FILE (see [`record_node`]).
    pub record: Option<String>,
    /// Environment set for every node (e.g. `ROS_DOMAIN_ID`).
    pub env: Vec<(String, String)>,
    /// Forward only the nodes' lines that contain `warning` or `error`.
    pub quiet: bool,
    /// Filled with each node's name and process id as it starts (benchmarks read
    /// the nodes' memory from /proc).
    pub pids: Option<NodePids>,
    /// Longest wait for an autostarted `lifecycle_node` to reach active
    /// (default [`autostart::DEFAULT_TIMEOUT_S`]).
    pub autostart_timeout_s: Option<f64>,
}

/// Node names and process ids, shared with whoever watches the nodes.
pub type NodePids = Arc<std::sync::Mutex<Vec<(String, u32)>>>;

/// The parameters node `exec` of the launch file would load (its parameter files,
/// inline values, then the `NODE.NAME:=VALUE` overrides); `None` if it is absent
/// or its parameters do not load (the node itself will say why).
fn node_params<P: crate::node::params::NodeParams>(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    exec: &str,
) -> Option<P> {
    use crate::node::params::{load_skipping, parse_override};
    // A node hosted by a `scanner_container` entry: its section of the
    // container's files, the container's `exec.NAME` values and the overrides.
    let (n, name, prefix) = match f.launch.iter().find(|e| e.node.exec == exec) {
        Some(e) => (&e.node, e.node.display_name(), None),
        None if crate::node::container::HOSTED.contains(&exec) => {
            let e = f
                .launch
                .iter()
                .find(|e| e.node.exec == "scanner_container")?;
            (&e.node, exec.to_string(), Some(format!("{exec}.")))
        }
        None => return None,
    };
    let mut files = Vec::new();
    let mut values = Vec::new();
    for p in &n.param {
        match (&p.from, &p.name, &p.value) {
            (Some(f), None, None) => files.push(if Path::new(f).exists() {
                PathBuf::from(f)
            } else {
                base.join(f)
            }),
            (None, Some(k), Some(v)) => match &prefix {
                None => values.push(parse_override(&format!("{k}:={}", scalar(v))).ok()?),
                Some(pre) => {
                    if let Some(k) = k.strip_prefix(pre.as_str()) {
                        values.push(parse_override(&format!("{k}:={}", scalar(v))).ok()?)
                    }
                }
            },
            _ => return None,
        }
    }
    for o in overrides {
        if let Some((node, rest)) = o.split_once('.') {
            if node == name {
                values.push(parse_override(rest).ok()?);
            }
        }
    }
    load_skipping(&name, &files, &values, &[crate::node::node_args::MANAGED_PARAM]).ok()
}

/// The `rerun_bridge` entry of `--rerun[=SINK]`: in the namespace of the file's
/// first node; with sink `rrd` it records to `<mesh_publisher's output_dir, else
/// out>/scan.rrd`; it exits after as many scans as `stereo_capture` captures (0 =
/// until stopped). Also returns the overrides it needs: a `stereo_capture` that
/// waits for N > 0 subscribers of `scan_events` waits for N + 1 (the bridge), so
/// the bridge sees the scan from its START. `-p rerun_bridge.NAME:=VALUE` still
/// overrides every parameter.
pub fn rerun_node(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    sink: &str,
) -> (NodeEntry, Vec<String>) {
    use crate::node::stereo_capture::CaptureParams;
    let capture = node_params::<CaptureParams>(f, base, overrides, "stereo_capture");
    let mut param = vec![value("sink", sink.into())];
    if sink == "rrd" {
        param.push(value(
            "rrd_path",
            products_file(f, base, overrides, "scan.rrd"),
        ));
    }
    if let Some(c) = &capture {
        param.push(value(
            "scans",
            serde_yaml_ng::Value::Number(u64::from(c.scans).into()),
        ));
    }
    added_node(f, base, overrides, "rerun_bridge", param)
}

/// An inline parameter of a node the launcher adds.
fn value(name: &str, v: serde_yaml_ng::Value) -> ParamEntry {
    ParamEntry {
        from: None,
        name: Some(name.into()),
        value: Some(v),
    }
}

/// `<mesh_publisher's output_dir, else out>/FILE`: where the files of the nodes
/// that `--rerun` / `--record` add go, beside the scans' products.
fn products_file(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    file: &str,
) -> serde_yaml_ng::Value {
    use crate::node::mesh_publisher::MeshParamsNode;
    let out_dir = node_params::<MeshParamsNode>(f, base, overrides, "mesh_publisher")
        .map(|p| p.output_dir)
        .filter(|d| !d.is_empty())
        .unwrap_or_else(|| "out".into());
    Path::new(&out_dir).join(file).display().to_string().into()
}

/// A node that `--rerun` / `--record` add: named after its executable, in the
/// namespace of the file's first node; with the override that makes a
/// `stereo_capture` waiting for N > 0 subscribers of `scan_events` wait for one
/// more (the overrides so far already hold the other added nodes' increments).
fn added_node(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    exec: &str,
    param: Vec<ParamEntry>,
) -> (NodeEntry, Vec<String>) {
    use crate::node::stereo_capture::CaptureParams;
    let mut extra = Vec::new();
    if let Some(c) = node_params::<CaptureParams>(f, base, overrides, "stereo_capture") {
        if c.wait_for_subscribers > 0 {
            let name = f
                .launch
                .iter()
                .find(|e| e.node.exec == "stereo_capture")
                .map_or_else(|| "stereo_capture".to_string(), |e| e.node.display_name());
            extra.push(format!(
                "{name}.wait_for_subscribers:={}",
                c.wait_for_subscribers + 1
            ));
        }
    }
    let node = NodeEntry {
        pkg: "linematch".into(),
        exec: exec.into(),
        name: Some(exec.into()),
        namespace: f.launch.first().and_then(|e| e.node.namespace.clone()),
        param,
        remap: Vec::new(),
        autostart: None,
        lifecycle: false,
    };
    (node, extra)
}

/// The `bag_recorder` entry of `--record[=FILE]`: in the namespace of the file's
/// first node, recording everything the suite publishes to FILE (empty: `<mesh_publisher's
/// output_dir, else out>/scan.mcap`, replaced if it exists). It runs until every
/// other node has finished (then the launcher stops it with SIGTERM, which closes
/// the bag). Like [`rerun_node`] it returns the override that makes a waiting
/// `stereo_capture` wait for it too. `-p bag_recorder.NAME:=VALUE`
/// overrides every parameter.
pub fn record_node(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    file: &str,
) -> (NodeEntry, Vec<String>) {
    let mut param = Vec::new();
    if file.is_empty() {
        param.push(value(
            "output",
            products_file(f, base, overrides, "scan.mcap"),
        ));
        param.push(value("overwrite", true.into()));
    } else {
        param.push(value("output", file.into()));
    }
    added_node(f, base, overrides, "bag_recorder", param)
}

/// Every `NODE.NAME:=VALUE` override must name a node of the file (or one its
/// `scanner_container` hosts): one that names none was silently ignored.
fn check_overrides(f: &LaunchFile, path: &Path, overrides: &[String]) -> Result<(), LaunchError> {
    let has_container = f.launch.iter().any(|e| e.node.exec == "scanner_container");
    for o in overrides {
        let node = o.split_once('.').map(|(n, _)| n);
        let known = node.is_some_and(|n| {
            f.launch.iter().any(|e| e.node.display_name() == n)
                || (has_container && crate::node::container::HOSTED.contains(&n))
        });
        if !known {
            let names: Vec<String> = f.launch.iter().map(|e| e.node.display_name()).collect();
            return Err(LaunchError::File {
                path: path.into(),
                reason: format!(
                    "-p {o}: names no node of the file (NODE.NAME:=VALUE; its nodes: {})",
                    names.join(", ")
                ),
            });
        }
    }
    Ok(())
}

/// Runs a launch file; returns the exit code (0 all nodes exited 0, 1 a node
/// failed, 130 interrupted).
pub fn run(path: &Path, overrides: &[String], stop: Arc<AtomicBool>) -> Result<i32, LaunchError> {
    run_with(path, overrides, &LaunchOptions::default(), stop)
}

/// [`run`] with the nodes [`LaunchOptions`] add.
pub fn run_with(
    path: &Path,
    overrides: &[String],
    options: &LaunchOptions,
    stop: Arc<AtomicBool>,
) -> Result<i32, LaunchError> {
    let mut f = read(path)?;
    let bin_dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .ok_or_else(|| LaunchError::File {
            path: path.into(),
            reason: "cannot locate the executables".into(),
        })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut overrides = overrides.to_vec();
    if let Some(sink) = &options.rerun {
        if !bin_dir.join("rerun_bridge").is_file() {
            return Err(LaunchError::Node {
                node: "rerun_bridge".into(),
                reason: format!("--rerun: {} not found; build it with `cargo build --release -p linematch-rerun`", bin_dir.join("rerun_bridge").display()),
            });
        }
        let (node, extra) = rerun_node(&f, &base, &overrides, sink);
        overrides.extend(extra);
        f.launch.push(Entry { node });
    }
    if let Some(file) = &options.record {
        let (node, extra) = record_node(&f, &base, &overrides, file);
        overrides.extend(extra);
        f.launch.push(Entry { node });
    }
    // The recorder runs until the nodes it records have finished (then SIGTERM
    // closes its bag); see the loop below.
    let recorder = options.record.as_ref().map(|_| "bag_recorder".to_string());
    let recorder_wait_s = node_params::<crate::node::bag_recorder::RecorderParams>(
        &f,
        &base,
        &overrides,
        "bag_recorder",
    )
    .map_or(
        crate::node::bag_recorder::RecorderParams::default().product_wait_s,
        |p| p.product_wait_s,
    );
    let overrides = overrides.as_slice();
    check_overrides(&f, path, overrides)?;
    let mut cmds = Vec::new();
    for e in &f.launch {
        cmds.push((
            e.node.display_name(),
            command_for(&e.node, &bin_dir, &base, overrides)?,
        ));
    }
    let mut children: Vec<(String, Child, Option<i32>)> = Vec::new();
    let mut threads = Vec::new();
    // The autostarted lifecycle nodes being driven to active.
    let mut autostarts = Vec::new();
    let autostart_stop = Arc::new(AtomicBool::new(false));
    for (name, mut cmd) in cmds {
        cmd.stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .stdin(Stdio::null());
        cmd.envs(options.env.iter().map(|(k, v)| (k.as_str(), v.as_str())));
        // A launcher killed (even with SIGKILL) takes its nodes with it: each child
        // gets SIGTERM when the launcher dies (Linux parent-death signal).
        // SAFETY: prctl(2) between fork and exec touches no memory of the parent.
        unsafe {
            use std::os::unix::process::CommandExt;
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                Ok(())
            });
        }
        match cmd.spawn() {
            Ok(mut child) => {
                if !options.quiet {
                    eprintln!("[launch] started {name} (pid {})", child.id());
                }
                if let Some(p) = &options.pids {
                    if let Ok(mut v) = p.lock() {
                        v.push((name.clone(), child.id()));
                    }
                }
                if let Some(o) = child.stdout.take() {
                    threads.push(forward(name.clone(), o, options.quiet));
                }
                if let Some(e) = child.stderr.take() {
                    threads.push(forward(name.clone(), e, options.quiet));
                }
                if let Some(e) = f.launch.iter().find(|e| e.node.display_name() == name) {
                    if e.node.lifecycle && e.node.autostart == Some(true) {
                        let fq = autostart::fully_qualified(e.node.namespace.as_deref(), &name);
                        let secs = options
                            .autostart_timeout_s
                            .unwrap_or(autostart::DEFAULT_TIMEOUT_S);
                        autostarts.push((
                            name.clone(),
                            autostart::spawn(
                                fq,
                                &options.env,
                                Duration::from_secs_f64(secs.max(0.0)),
                                Arc::clone(&autostart_stop),
                            ),
                        ));
                    }
                }
                children.push((name, child, None));
            }
            Err(e) => {
                terminate(&mut children);
                return Err(LaunchError::Node {
                    node: name,
                    reason: format!("cannot start: {e}"),
                });
            }
        }
    }
    let code = loop {
        if stop.load(Ordering::SeqCst) {
            eprintln!("[launch] interrupted: stopping every node");
            terminate(&mut children);
            break 130;
        }
        let mut failed = None;
        for (name, c, status) in children.iter_mut() {
            if status.is_some() {
                continue;
            }
            if let Ok(Some(s)) = c.try_wait() {
                let code = s.code().unwrap_or(-1);
                *status = Some(code);
                if code == 0 {
                    eprintln!("[launch] {name} finished");
                } else {
                    failed = Some((name.clone(), code));
                }
            }
        }
        if let Some((name, code)) = failed {
            eprintln!("[launch] {name} exited with status {code}: stopping the others");
            terminate(&mut children);
            break 1;
        }
        if let Some(why) = autostart::poll(&mut autostarts) {
            eprintln!("[launch] autostart: {why}: stopping every node");
            terminate(&mut children);
            break 1;
        }
        if children.iter().all(|c| c.2.is_some()) {
            break 0;
        }
        if let Some(r) = &recorder {
            let others_done = children
                .iter()
                .filter(|c| &c.0 != r)
                .all(|c| c.2 == Some(0));
            if others_done {
                // Late messages (the mesh after COMPLETE) have been published by now;
                // give them a moment on the wire, then close the bag.
                std::thread::sleep(Duration::from_millis(500));
                eprintln!("[launch] every recorded node finished: stopping {r}");
                let i = children.iter().position(|c| &c.0 == r).unwrap_or(0);
                // The recorder waits up to its product_wait_s for products of
                // ended scans still on the wire, then closes the bag.
                terminate_within(
                    &mut children[i..=i],
                    Duration::from_secs_f64(recorder_wait_s + 5.0),
                );
                let code = children[i].2.unwrap_or(-1);
                if code != 0 && children.iter().all(|c| c.2.is_some()) {
                    eprintln!("[launch] {r} exited with status {code}");
                    break 1;
                }
            }
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    autostart_stop.store(true, Ordering::SeqCst);
    for (_, t) in autostarts {
        let _ = t.join();
    }
    for t in threads {
        let _ = t.join();
    }
    Ok(code)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn param(node: &NodeEntry, name: &str) -> Option<String> {
        node.param
            .iter()
            .find(|p| p.name.as_deref() == Some(name))
            .and_then(|p| p.value.as_ref())
            .map(|v| scalar(v))
    }

    /// `--record` and `--rerun=rrd` write beside the products: mesh_publisher's
    /// output_dir as the demo launch gives it, or as an override moves it, else
    /// `out`; `stereo_capture` waiting for 2 subscribers waits for one more.
    #[test]
    fn the_added_nodes_write_into_mesh_publishers_output_dir() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let path = root.join("config/launch/demo.yaml");
        let f = file::read(&path).unwrap();
        let base = root.as_path();
        let (rec, extra) = record_node(&f, base, &[], "");
        assert_eq!(param(&rec, "output").as_deref(), Some("out/demo/scan.mcap"));
        assert_eq!(param(&rec, "overwrite").as_deref(), Some("true"));
        assert_eq!(
            extra,
            vec!["stereo_capture.wait_for_subscribers:=3".to_string()]
        );
        let moved = ["mesh_publisher.output_dir:=elsewhere".to_string()];
        let (rr, _) = rerun_node(&f, base, &moved, "rrd");
        assert_eq!(
            param(&rr, "rrd_path").as_deref(),
            Some("elsewhere/scan.rrd")
        );
        let (named, _) = record_node(&f, base, &[], "my.mcap");
        assert_eq!(param(&named, "output").as_deref(), Some("my.mcap"));
        assert_eq!(param(&named, "overwrite"), None);
    }
}
