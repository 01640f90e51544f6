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
//! autostarted node through its lifecycle services ([`autostart`]). An
//! autostarted `scanner_container` entry is driven node by node: each node it
//! hosts managed (`autostart_targets`).

mod added_nodes;
pub mod autostart;
mod command;
mod file;

pub use added_nodes::{record_node, rerun_node};
use command::node_params;
pub use command::command_for;

pub use file::{read, Entry, LaunchError, LaunchFile, NodeEntry, ParamEntry, Remap};

use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::process::{Child, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// The lifecycle nodes an autostarted entry `n` puts up, by name and fully
/// qualified name: the node itself, or each managed node a `scanner_container`
/// hosts (the inspector when its `inspect` is set; its in-process recorder is
/// not a lifecycle node).
fn autostart_targets(
    f: &LaunchFile,
    base: &Path,
    overrides: &[String],
    n: &NodeEntry,
) -> Vec<(String, String)> {
    let name = n.display_name();
    let ns = n.namespace.as_deref();
    if n.exec != "scanner_container" {
        return vec![(name.clone(), autostart::fully_qualified(ns, &name))];
    }
    let inspect = node_params::<crate::node::container::ContainerParams>(
        f,
        base,
        overrides,
        "scanner_container",
    )
    .is_some_and(|p| p.inspect);
    crate::node::container::HOSTED
        .iter()
        .filter(|h| **h != "bag_recorder" && (**h != "inspector" || inspect))
        .map(|h| (format!("{name}/{h}"), autostart::fully_qualified(ns, h)))
        .collect()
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
                        let secs = options
                            .autostart_timeout_s
                            .unwrap_or(autostart::DEFAULT_TIMEOUT_S);
                        for (node, fq) in autostart_targets(&f, &base, overrides, &e.node) {
                            autostarts.push((
                                node,
                                autostart::spawn(
                                    fq,
                                    &options.env,
                                    Duration::from_secs_f64(secs.max(0.0)),
                                    Arc::clone(&autostart_stop),
                                ),
                            ));
                        }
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
