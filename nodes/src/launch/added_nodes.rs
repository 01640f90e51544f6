//! The nodes `linematch launch` adds to a file's: `rerun_bridge` for
//! `--rerun[=SINK]` and `bag_recorder` for `--record[=FILE]`, writing beside the
//! scans' products and counted by a `stereo_capture` that waits for its
//! subscribers.

use std::path::Path;

use super::command::node_params;
use super::{LaunchFile, NodeEntry, ParamEntry};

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

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::launch::file::{self, scalar};

    fn param(node: &NodeEntry, name: &str) -> Option<String> {
        node.param
            .iter()
            .find(|p| p.name.as_deref() == Some(name))
            .and_then(|p| p.value.as_ref())
            .map(scalar)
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
