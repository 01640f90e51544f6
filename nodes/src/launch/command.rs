//! The command line of a launch entry's node, and the launcher's own reading of
//! the same entry's parameters: both from one reading of its `param` list
//! ([`param_sources`]) and of the command line's `NODE.NAME:=VALUE` overrides.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::file::scalar;
use super::{LaunchError, LaunchFile, NodeEntry};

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
    let (files, values) = param_sources(n, base)?;
    for f in files {
        c.arg("--params-file").arg(f);
    }
    for v in values {
        c.arg("-p").arg(v);
    }
    for r in &n.remap {
        c.arg("--remap").arg(format!("{}:={}", r.from, r.to));
    }
    for v in overrides_for(overrides, &name) {
        c.arg("-p").arg(v);
    }
    if n.exec == "scanner_container" {
        // A container takes its hosted nodes' overrides as they are.
        for o in overrides {
            if o.split_once('.').is_some_and(|(node, _)| {
                node != name && crate::node::container::HOSTED.contains(&node)
            }) {
                c.arg("-p").arg(o);
            }
        }
    }
    Ok(c)
}

/// What a launch entry's `param` list gives its node, read once for its command
/// line ([`command_for`]) and for the launcher's own look at its parameters
/// ([`node_params`]): the parameter files (as given where they exist, else
/// relative to the launch file's folder `base`) and the inline `NAME:=VALUE`
/// values. Nodes load every file before the values, so their order between the
/// two kinds does not matter.
fn param_sources(n: &NodeEntry, base: &Path) -> Result<(Vec<PathBuf>, Vec<String>), LaunchError> {
    let mut files = Vec::new();
    let mut values = Vec::new();
    for p in &n.param {
        match (&p.from, &p.name, &p.value) {
            (Some(f), None, None) => files.push(if Path::new(f).exists() {
                PathBuf::from(f)
            } else {
                base.join(f)
            }),
            (None, Some(k), Some(v)) => values.push(format!("{k}:={}", scalar(v))),
            _ => {
                return Err(LaunchError::Node {
                    node: n.display_name(),
                    reason: "each `param` entry needs either `from` or `name` and `value`".into(),
                })
            }
        }
    }
    Ok((files, values))
}

/// The `NAME:=VALUE` parts of the command line's `NODE.NAME:=VALUE` overrides
/// that name node `name`.
fn overrides_for<'a>(overrides: &'a [String], name: &'a str) -> impl Iterator<Item = &'a str> {
    overrides.iter().filter_map(move |o| {
        o.split_once('.')
            .and_then(|(node, rest)| (node == name).then_some(rest))
    })
}

/// The parameters node `exec` of the launch file would load (its parameter files,
/// inline values, then the `NODE.NAME:=VALUE` overrides); `None` if it is absent
/// or its parameters do not load (the node itself will say why).
pub(super) fn node_params<P: crate::node::params::NodeParams>(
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
    let (files, inline) = param_sources(n, base).ok()?;
    let hosted_value = |v: &str| {
        let key = v.split_once(":=").map_or(v, |(k, _)| k);
        key.split_once('.')
            .is_some_and(|(node, _)| crate::node::container::HOSTED.contains(&node))
    };
    let inline = inline.iter().filter_map(|v| match &prefix {
        // The container's own values, not its hosted nodes'.
        None if n.exec == "scanner_container" && hosted_value(v) => None,
        None => Some(v.as_str()),
        Some(pre) => v.strip_prefix(pre.as_str()),
    });
    let values = inline
        .chain(overrides_for(overrides, &name))
        .map(parse_override)
        .collect::<Result<Vec<_>, _>>()
        .ok()?;
    load_skipping(
        &name,
        &files,
        &values,
        &[crate::node::node_args::MANAGED_PARAM],
    )
    .ok()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::launch::{file, LaunchFile};
    use std::process::Command;

    fn args_of(c: &Command) -> Vec<String> {
        c.get_args()
            .map(|a| a.to_string_lossy().into_owned())
            .collect()
    }

    /// Issue 19 ("the launcher repeats its parameter parsing"): the parameters a
    /// node is started with and those the launcher reads for it come from one
    /// reading of the entry, so they cannot disagree: the file, then the inline
    /// value over it, then the command line's override over both; for a node
    /// hosted by a container, the container's `NODE.NAME` values.
    #[test]
    fn a_nodes_command_line_and_the_launchers_view_of_its_parameters_agree() {
        use crate::node::mesh_publisher::MeshParamsNode;
        let dir = tempfile::tempdir().unwrap();
        let bin = dir.path().join("bin");
        std::fs::create_dir(&bin).unwrap();
        for exe in ["mesh_publisher", "scanner_container"] {
            std::fs::write(bin.join(exe), "").unwrap();
        }
        std::fs::write(
            dir.path().join("mesh.yaml"),
            "mesh_publisher:\n  ros__parameters:\n    output_dir: from_file\n",
        )
        .unwrap();
        let launch = |text: &str| {
            let path = dir.path().join("launch.yaml");
            std::fs::write(&path, text).unwrap();
            file::read(&path).unwrap()
        };
        let separate = launch(
            "launch:\n  - node:\n      pkg: linematch\n      exec: mesh_publisher\n      param:\n        - from: mesh.yaml\n",
        );
        let out_dir = |f: &LaunchFile, o: &[String]| {
            node_params::<MeshParamsNode>(f, dir.path(), o, "mesh_publisher").map(|p| p.output_dir)
        };
        assert_eq!(out_dir(&separate, &[]).as_deref(), Some("from_file"));
        let cmd = command_for(&separate.launch[0].node, &bin, dir.path(), &[]).unwrap();
        let file_arg = dir.path().join("mesh.yaml").display().to_string();
        assert_eq!(
            args_of(&cmd),
            [
                "--name",
                "mesh_publisher",
                "--params-file",
                file_arg.as_str()
            ]
        );

        let inline = launch(
            "launch:\n  - node:\n      pkg: linematch\n      exec: mesh_publisher\n      param:\n        - from: mesh.yaml\n        - { name: output_dir, value: inline }\n",
        );
        assert_eq!(out_dir(&inline, &[]).as_deref(), Some("inline"));
        let cli = [
            "mesh_publisher.output_dir:=cli".to_string(),
            "other.x:=1".into(),
        ];
        assert_eq!(out_dir(&inline, &cli).as_deref(), Some("cli"));
        let cmd = command_for(&inline.launch[0].node, &bin, dir.path(), &cli).unwrap();
        assert_eq!(
            args_of(&cmd)[4..],
            ["-p", "output_dir:=inline", "-p", "output_dir:=cli"]
        );

        let hosted = launch(
            "launch:\n  - node:\n      pkg: linematch\n      exec: scanner_container\n      name: scanner\n      param:\n        - { name: mesh_publisher.output_dir, value: in_container }\n",
        );
        assert_eq!(out_dir(&hosted, &[]).as_deref(), Some("in_container"));
        assert_eq!(out_dir(&hosted, &cli).as_deref(), Some("cli"));
        let cmd = command_for(&hosted.launch[0].node, &bin, dir.path(), &cli).unwrap();
        assert_eq!(
            args_of(&cmd)[2..],
            [
                "-p",
                "mesh_publisher.output_dir:=in_container",
                "-p",
                "mesh_publisher.output_dir:=cli"
            ]
        );

        let bad = launch(
            "launch:\n  - node:\n      pkg: linematch\n      exec: mesh_publisher\n      param:\n        - { name: output_dir }\n",
        );
        assert_eq!(out_dir(&bad, &[]), None);
        let e = command_for(&bad.launch[0].node, &bin, dir.path(), &[]).unwrap_err();
        assert!(
            e.to_string()
                .contains("either `from` or `name` and `value`"),
            "{e}"
        );
    }

    /// A container entry's own parameters (its `inspect`, which tells the
    /// launcher's autostart whether the inspector is hosted) are read past the
    /// values of its hosted nodes, which are not its own parameters.
    #[test]
    fn a_containers_own_parameters_are_read_past_its_hosted_nodes_values() {
        use crate::node::container::ContainerParams;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("launch.yaml");
        let inspect = |entry_values: &str, o: &[String]| {
            std::fs::write(
                &path,
                format!("launch:\n  - node:\n      pkg: linematch\n      exec: scanner_container\n      name: scanner\n      param:\n        - {{ name: mesh_publisher.output_dir, value: x }}\n{entry_values}"),
            )
            .unwrap();
            let f = file::read(&path).unwrap();
            node_params::<ContainerParams>(&f, dir.path(), o, "scanner_container")
                .map(|p| p.inspect)
        };
        assert_eq!(inspect("", &[]), Some(false));
        assert_eq!(
            inspect("        - { name: inspect, value: true }\n", &[]),
            Some(true)
        );
        assert_eq!(inspect("", &["scanner.inspect:=true".into()]), Some(true));
    }
}
