//! Every node executable's command line: `--name/--namespace/--remap`,
//! parameter files and `-p NAME:=VALUE` overrides, the ROS 2 form
//! (`--ros-args -r __ns:=… -p …`) translated to ours, `--managed`, and
//! `--help` with the parameter table. Pure: no DDS.

use std::path::PathBuf;

use clap::{CommandFactory, FromArgMatches, Parser};

use super::params::{self, NodeParams};
use super::NodeError;

/// Command line of every node executable.
#[derive(Parser, Debug, Clone)]
pub struct NodeArgs {
    /// ROS 2 parameter file (`node_name: ros__parameters: {...}`; `/**` applies to
    /// every node); repeatable, later files win.
    #[arg(long = "params-file", value_name = "FILE")]
    pub params_file: Vec<PathBuf>,
    /// Parameter override NAME:=VALUE (after the files); repeatable.
    #[arg(short = 'p', long = "param", value_name = "NAME:=VALUE")]
    pub param: Vec<String>,
    /// Namespace of the node and its relative topics.
    #[arg(long, default_value = "/scanner", value_name = "NS")]
    pub namespace: String,
    /// Node name (default: the executable's).
    #[arg(long, value_name = "NAME")]
    pub name: Option<String>,
    /// Topic remapping FROM:=TO (FROM as the node names it, e.g. `left/image_raw`;
    /// TO relative to the namespace or absolute); repeatable.
    #[arg(long = "remap", short = 'r', value_name = "FROM:=TO")]
    pub remap: Vec<String>,
    /// Print the default parameter file (the config/params/<node>.yaml form) and exit.
    #[arg(long)]
    pub print_params: bool,
}

/// The ROS 2 command line (`--ros-args … [--]`, as launch_ros and every ROS 2 tool
/// pass it) in our terms: `-r __ns:=NS` → `--namespace NS`, `-r __node:=NAME`
/// (or `__name`) → `--name NAME`, `-r FROM:=TO` / `--remap` → `--remap FROM:=TO`,
/// `-p NAME:=VALUE` / `--param` and `--params-file FILE` as they are;
/// `--log-level`, `--enable-rosout-logs`, `--disable-stdout-logs` and the like are
/// accepted and ignored (said on stderr); anything else inside `--ros-args` is an
/// error naming it. Arguments outside `--ros-args` pass unchanged.
///
/// ```
/// use linematch_nodes::node::node_args::ros_args_to_ours;
/// let a = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
/// let out = ros_args_to_ours(a(&["n", "--ros-args", "-r", "__ns:=/cell", "-r", "__node:=m2",
///     "-r", "flow/rough:=/x", "-p", "scans:=1", "--params-file", "p.yaml", "--"])).unwrap();
/// assert_eq!(out, a(&["n", "--namespace", "/cell", "--name", "m2", "--remap", "flow/rough:=/x",
///     "-p", "scans:=1", "--params-file", "p.yaml"]));
/// assert!(ros_args_to_ours(a(&["n", "--ros-args", "--enclave", "/e"])).is_err());
/// ```
pub fn ros_args_to_ours(args: Vec<String>) -> Result<Vec<String>, NodeError> {
    let mut out = Vec::new();
    let mut it = args.into_iter();
    let mut inside = false;
    let bad = |what: &str| NodeError::param("--ros-args", what.to_string());
    while let Some(a) = it.next() {
        if !inside {
            if a == "--ros-args" {
                inside = true;
            } else {
                out.push(a);
            }
            continue;
        }
        match a.as_str() {
            "--" => inside = false,
            "--ros-args" => {}
            "-r" | "--remap" => {
                let v = it.next().ok_or_else(|| bad("-r needs FROM:=TO"))?;
                match v.split_once(":=") {
                    Some(("__ns", ns)) => out.extend(["--namespace".into(), ns.to_string()]),
                    Some(("__node" | "__name", n)) => out.extend(["--name".into(), n.to_string()]),
                    Some(_) => out.extend(["--remap".into(), v]),
                    None => return Err(bad(&format!("-r {v}: expected FROM:=TO"))),
                }
            }
            "-p" | "--param" | "--params-file" => {
                let v = it
                    .next()
                    .ok_or_else(|| bad(&format!("{a} needs a value")))?;
                out.extend([a, v]);
            }
            "--log-level" | "--log-config-file" | "--log-file-name" => {
                let v = it.next().unwrap_or_default();
                eprintln!("note: {a} {v} is accepted and ignored (logs go to stderr)");
            }
            "--enable-rosout-logs" | "--disable-rosout-logs" | "--enable-stdout-logs"
            | "--disable-stdout-logs" | "--enable-external-lib-logs"
            | "--disable-external-lib-logs" => {
                eprintln!("note: {a} is accepted and ignored (logs go to stderr)");
            }
            other => {
                return Err(bad(&format!(
                    "`{other}` is not supported here (supported: -r __ns:=, -r __node:=, -r FROM:=TO, -p NAME:=VALUE, --params-file FILE, --log-level)"
                )))
            }
        }
    }
    Ok(out)
}

/// `argv` (ours, after [`ros_args_to_ours`]) as the command line of executable
/// `name`, whose `--help` shows `about` and then `help`; `--help` and `--version`
/// print and exit, as clap does.
pub fn node_args_from(
    name: &'static str,
    about: &'static str,
    help: String,
    argv: Vec<String>,
) -> Result<NodeArgs, NodeError> {
    let cmd = NodeArgs::command().name(name).about(about).after_help(help);
    NodeArgs::from_arg_matches(&cmd.get_matches_from(argv))
        .map_err(|e| NodeError::param("arguments", e.to_string()))
}

/// Parses the command line of node `P::NODE`, prints `--print-params`, loads the
/// parameters. `Ok(None)` when the program should exit 0 (printing done).
pub fn parse_args<P: NodeParams>(about: &'static str) -> Result<Option<(NodeArgs, P)>, NodeError> {
    let help = format!(
        "Parameters (set in a --params-file or with -p NAME:=VALUE):\n\n{}",
        params::help_table::<P>()
    );
    let args = node_args_from(
        P::NODE,
        about,
        help,
        ros_args_to_ours(std::env::args().collect())?,
    )?;
    if args.print_params {
        print!("{}", params::defaults_yaml::<P>()?);
        return Ok(None);
    }
    let p = load_params::<P>(&args)?;
    Ok(Some((args, p)))
}

/// The flag of a managed (lifecycle) node on the command line.
pub const MANAGED_FLAG: &str = "--managed";

/// `args` without [`MANAGED_FLAG`] and without a `-p managed:=true|false` (or
/// `--param`) override, and whether the node is managed: the flag (outside a
/// `--ros-args` section), or the override's value (as a launch file's `param`
/// entry or `ros2 run … --ros-args -p managed:=true` gives it; the last one
/// wins). Apply it after [`ros_args_to_ours`]. A value other than true / false is
/// an error naming it.
///
/// ```
/// use linematch_nodes::node::node_args::take_managed_flag;
/// let a = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
/// assert_eq!(take_managed_flag(a(&["n", "--managed", "-p", "scans:=1"])).unwrap(), (a(&["n", "-p", "scans:=1"]), true));
/// assert_eq!(take_managed_flag(a(&["n", "-p", "scans:=1"])).unwrap(), (a(&["n", "-p", "scans:=1"]), false));
/// assert_eq!(take_managed_flag(a(&["n", "-p", "managed:=true"])).unwrap(), (a(&["n"]), true));
/// assert_eq!(take_managed_flag(a(&["n", "--managed", "--param", "managed:=false"])).unwrap().1, false);
/// assert!(take_managed_flag(a(&["n", "-p", "managed:=yes please"])).is_err());
/// // Inside --ros-args the flag is not ours (and ros_args_to_ours refuses it).
/// let inside = a(&["n", "--ros-args", "--managed"]);
/// assert_eq!(take_managed_flag(inside.clone()).unwrap(), (inside, false));
/// assert!(take_managed_flag(a(&["n", "--ros-args", "--", "--managed"])).unwrap().1);
/// ```
pub fn take_managed_flag(args: Vec<String>) -> Result<(Vec<String>, bool), NodeError> {
    take_managed_arg(args).map(|(a, m)| (a, m.unwrap_or(false)))
}

/// As [`take_managed_flag`], with `None` when the command line does not say
/// (then a parameter file may: [`parse_managed_args`]).
///
/// ```
/// use linematch_nodes::node::node_args::take_managed_arg;
/// let a = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
/// assert_eq!(take_managed_arg(a(&["n", "-p", "scans:=1"])).unwrap().1, None);
/// assert_eq!(take_managed_arg(a(&["n", "-p", "managed:=false"])).unwrap().1, Some(false));
/// assert_eq!(take_managed_arg(a(&["n", "--managed"])).unwrap().1, Some(true));
/// ```
pub fn take_managed_arg(args: Vec<String>) -> Result<(Vec<String>, Option<bool>), NodeError> {
    let mut inside = false;
    let mut managed = None;
    let mut out = Vec::with_capacity(args.len());
    let mut it = args.into_iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--ros-args" => inside = true,
            "--" if inside => inside = false,
            MANAGED_FLAG if !inside => {
                managed = Some(true);
                continue;
            }
            "-p" | "--param" => {
                let Some(v) = it.next() else {
                    out.push(a);
                    continue;
                };
                match v.split_once(":=") {
                    Some((k, val)) if k.trim() == MANAGED_PARAM => {
                        managed = match val.trim().to_ascii_lowercase().as_str() {
                            "true" => Some(true),
                            "false" => Some(false),
                            _ => {
                                return Err(NodeError::param(
                                    MANAGED_PARAM,
                                    format!("`{val}` is not a bool (true or false)"),
                                ))
                            }
                        };
                    }
                    _ => out.extend([a, v]),
                }
                continue;
            }
            _ => {}
        }
        out.push(a);
    }
    Ok((out, managed))
}

/// The command-line parameter that makes a node managed (`-p managed:=true`).
pub const MANAGED_PARAM: &str = "managed";

/// As [`parse_args`], for a node that can also run managed: with `--managed`,
/// `-p managed:=true` or `managed: true` in a `--params-file` (the command line
/// wins over the files, a later file over an earlier one) it starts
/// `unconfigured` and serves the lifecycle services
/// ([`super::lifecycle_services`]); the flag is `true` then.
pub fn parse_managed_args<P: NodeParams>(
    about: &'static str,
) -> Result<Option<(NodeArgs, P, bool)>, NodeError> {
    let (argv, managed) = take_managed_arg(ros_args_to_ours(std::env::args().collect())?)?;
    let help = format!(
        "{MANAGED_FLAG} (or -p {MANAGED_PARAM}:=true): start as a managed (lifecycle) node: unconfigured until `ros2 lifecycle set NODE configure`, processing only once `activate`d (docs/nodes.md, \"Lifecycle\").\n\nParameters (set in a --params-file or with -p NAME:=VALUE):\n\n{}",
        params::help_table::<P>()
    );
    let args = node_args_from(P::NODE, about, help, argv)?;
    if args.print_params {
        print!("{}", params::defaults_yaml::<P>()?);
        return Ok(None);
    }
    let name = args.name.clone().unwrap_or_else(|| P::NODE.to_string());
    let managed = match managed {
        Some(m) => m,
        None => params::bool_param(&name, &args.params_file, MANAGED_PARAM)?.unwrap_or(false),
    };
    let p = load_params_skipping::<P>(&args, &[MANAGED_PARAM])?;
    Ok(Some((args, p, managed)))
}

/// Node `P`'s parameters from a command line: its parameter files, then its
/// `-p NAME:=VALUE` overrides, under its `--name` (default `P::NODE`).
pub fn load_params<P: NodeParams>(args: &NodeArgs) -> Result<P, NodeError> {
    load_params_skipping::<P>(args, &[])
}

/// As [`load_params`], leaving out the parameters named in `skip`.
pub fn load_params_skipping<P: NodeParams>(args: &NodeArgs, skip: &[&str]) -> Result<P, NodeError> {
    let overrides = args
        .param
        .iter()
        .map(|s| params::parse_override(s))
        .collect::<Result<Vec<_>, _>>()?;
    let name = args.name.clone().unwrap_or_else(|| P::NODE.to_string());
    // Checked here too, so that a bad value fails at start like any parameter.
    params::use_sim_time(&name, &args.params_file, &overrides)?;
    params::load_skipping::<P>(&name, &args.params_file, &overrides, skip)
}

/// `use_sim_time` of a command line (`-p use_sim_time:=true`, or a parameter
/// file's `/**` or node entry); false unless set.
pub fn use_sim_time_of(args: &NodeArgs, default_name: &str) -> Result<bool, NodeError> {
    let overrides = args
        .param
        .iter()
        .map(|s| params::parse_override(s))
        .collect::<Result<Vec<_>, _>>()?;
    let name = args
        .name
        .clone()
        .unwrap_or_else(|| default_name.to_string());
    params::use_sim_time(&name, &args.params_file, &overrides)
}
