//! The launch file: its shape (ROS 2's YAML launch frontend: `node` and
//! `lifecycle_node` entries) and reading it.

use std::path::{Path, PathBuf};

use serde::Deserialize;

/// A launch file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchFile {
    pub launch: Vec<Entry>,
}

/// One entry: a `node`, or a `lifecycle_node` (a managed node, with
/// `autostart`), as launch_ros's YAML frontend spells them.
#[derive(Debug, Deserialize)]
#[serde(try_from = "RawEntry")]
pub struct Entry {
    pub node: NodeEntry,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEntry {
    #[serde(default)]
    node: Option<NodeEntry>,
    #[serde(default)]
    lifecycle_node: Option<NodeEntry>,
}

impl TryFrom<RawEntry> for Entry {
    type Error = String;

    fn try_from(r: RawEntry) -> Result<Entry, String> {
        match (r.node, r.lifecycle_node) {
            (Some(n), None) if n.autostart.is_some() => Err(format!(
                "node `{}`: `autostart` belongs to a `lifecycle_node` entry (as in launch_ros), not to `node`",
                n.display_name()
            )),
            (Some(node), None) => Ok(Entry { node }),
            (None, Some(mut node)) => {
                node.lifecycle = true;
                Ok(Entry { node })
            }
            (None, None) => Err("an entry needs `node` or `lifecycle_node`".into()),
            (Some(_), Some(_)) => {
                Err("an entry is either a `node` or a `lifecycle_node`, not both".into())
            }
        }
    }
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
    /// launch_ros's `autostart` (a `lifecycle_node`'s only): once the node is
    /// up, configure it, then activate it.
    #[serde(default)]
    pub autostart: Option<bool>,
    /// A `lifecycle_node` entry: the node is started managed (`--managed`).
    #[serde(skip)]
    pub lifecycle: bool,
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

pub(super) fn scalar(v: &serde_yaml_ng::Value) -> String {
    match v {
        serde_yaml_ng::Value::String(s) => s.clone(),
        other => serde_yaml_ng::to_string(other)
            .unwrap_or_default()
            .trim()
            .to_string(),
    }
}

/// Reads a launch file.
pub fn read(path: &Path) -> Result<LaunchFile, LaunchError> {
    let text = std::fs::read_to_string(path).map_err(|e| LaunchError::File {
        path: path.into(),
        reason: e.to_string(),
    })?;
    let f: LaunchFile = serde_yaml_ng::from_str(&text).map_err(|e| LaunchError::File {
        path: path.into(),
        reason: e.to_string(),
    })?;
    if f.launch.is_empty() {
        return Err(LaunchError::File {
            path: path.into(),
            reason: "`launch` lists no node".into(),
        });
    }
    Ok(f)
}
