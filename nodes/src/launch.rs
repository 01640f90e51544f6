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
//! ```

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde::Deserialize;

/// A launch file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    pub launch: Vec<Entry>,
}

/// One entry (only `node` is supported).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub node: NodeEntry,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeEntry {
    pub pkg: String,
    pub exec: String,
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub namespace: Option<String>,
    #[serde(default)]
    pub param: Vec<ParamEntry>,
    #[serde(default)]
    pub remap: Vec<Remap>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamEntry {
    #[serde(default)]
    pub from: Option<String>,
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub value: Option<serde_yaml_ng::Value>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Remap {
    pub from: String,
    pub to: String,
}

/// Errors of the launcher.
#[derive(Debug, thiserror::Error)]
pub enum LaunchError {
    #[error("{path}: {reason}")]
    File { path: PathBuf, reason: String },
    #[error("node `{node}`: {reason}")]
    Node { node: String, reason: String },
}

impl NodeEntry {
    pub fn display_name(&self) -> String {
        self.name.clone().unwrap_or_else(|| self.exec.clone())
    }
}

fn scalar(v: &serde_yaml_ng::Value) -> String {
    match v {
        serde_yaml_ng::Value::String(s) => s.clone(),
        other => serde_yaml_ng::to_string(other).unwrap_or_default().trim().to_string(),
    }
}

/// Reads a launch file.
pub fn read(path: &Path) -> Result<LaunchFile, LaunchError> {
    let text = std::fs::read_to_string(path).map_err(|e| LaunchError::File { path: path.into(), reason: e.to_string() })?;
    let f: LaunchFile = serde_yaml_ng::from_str(&text).map_err(|e| LaunchError::File { path: path.into(), reason: e.to_string() })?;
    if f.launch.is_empty() {
        return Err(LaunchError::File { path: path.into(), reason: "`launch` lists no node".into() });
    }
    Ok(f)
}

/// The command line of one node. `overrides` are `NODE.NAME:=VALUE` strings; those
/// naming this node are appended as `-p NAME:=VALUE`.
pub fn command_for(n: &NodeEntry, bin_dir: &Path, base: &Path, overrides: &[String]) -> Result<Command, LaunchError> {
    let name = n.display_name();
    let exe = bin_dir.join(&n.exec);
    if !exe.is_file() {
        return Err(LaunchError::Node { node: name, reason: format!("executable {} not found (pkg {})", exe.display(), n.pkg) });
    }
    let mut c = Command::new(exe);
    c.arg("--name").arg(&name);
    if let Some(ns) = &n.namespace {
        c.arg("--namespace").arg(ns);
    }
    for p in &n.param {
        match (&p.from, &p.name, &p.value) {
            (Some(f), None, None) => {
                let path = if Path::new(f).exists() { PathBuf::from(f) } else { base.join(f) };
                c.arg("--params-file").arg(path);
            }
            (None, Some(k), Some(v)) => {
                c.arg("-p").arg(format!("{k}:={}", scalar(v)));
            }
            _ => return Err(LaunchError::Node { node: name, reason: "each `param` entry needs either `from` or `name` and `value`".into() }),
        }
    }
    for r in &n.remap {
        c.arg("--remap").arg(format!("{}:={}", r.from, r.to));
    }
    for o in overrides {
        if let Some((node, rest)) = o.split_once('.') {
            if node == name {
                c.arg("-p").arg(rest);
            }
        }
    }
    Ok(c)
}

fn forward(name: String, stream: impl Read + Send + 'static) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        for line in BufReader::new(stream).lines() {
            match line {
                Ok(l) => eprintln!("[{name}] {l}"),
                Err(_) => break,
            }
        }
    })
}

fn terminate(children: &mut [(String, Child, Option<i32>)]) {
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
    let deadline = Instant::now() + Duration::from_secs(5);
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
                Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(20)),
                _ => {
                    eprintln!("[launch] {name} did not stop within 5 s: killing it");
                    let _ = c.kill();
                    let _ = c.wait();
                    *status = Some(-9);
                    break;
                }
            }
        }
    }
}

/// Runs a launch file; returns the exit code (0 all nodes exited 0, 1 a node
/// failed, 130 interrupted).
pub fn run(path: &Path, overrides: &[String], stop: Arc<AtomicBool>) -> Result<i32, LaunchError> {
    let f = read(path)?;
    let bin_dir = std::env::current_exe()
        .ok()
        .and_then(|p| p.parent().map(Path::to_path_buf))
        .ok_or_else(|| LaunchError::File { path: path.into(), reason: "cannot locate the executables".into() })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let mut cmds = Vec::new();
    for e in &f.launch {
        cmds.push((e.node.display_name(), command_for(&e.node, &bin_dir, &base, overrides)?));
    }
    let mut children: Vec<(String, Child, Option<i32>)> = Vec::new();
    let mut threads = Vec::new();
    for (name, mut cmd) in cmds {
        cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).stdin(Stdio::null());
        match cmd.spawn() {
            Ok(mut child) => {
                eprintln!("[launch] started {name} (pid {})", child.id());
                if let Some(o) = child.stdout.take() {
                    threads.push(forward(name.clone(), o));
                }
                if let Some(e) = child.stderr.take() {
                    threads.push(forward(name.clone(), e));
                }
                children.push((name, child, None));
            }
            Err(e) => {
                terminate(&mut children);
                return Err(LaunchError::Node { node: name, reason: format!("cannot start: {e}") });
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
        if children.iter().all(|c| c.2.is_some()) {
            break 0;
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    for t in threads {
        let _ = t.join();
    }
    Ok(code)
}
