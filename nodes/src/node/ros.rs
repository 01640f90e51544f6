//! The ros2-client runtime the node executables share: command line (namespace,
//! remapping, parameter files, `--help` with the parameter table), the DDS
//! context on `ROS_DOMAIN_ID`, QoS per topic, publishers for [`Out`] messages,
//! `/diagnostics`, and SIGINT/SIGTERM handling.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clap::{CommandFactory, FromArgMatches, Parser};
use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use msgs::RosMessage;
use ros2_client::{
    Context, ContextOptions, Name, Node, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::clock::{ClockReader, NodeClock};
use super::diagnostics::Diagnostics;
use super::param_services::{ParamServices, ParamTable, SharedTable};
use super::params::{self, NodeParams};
use super::{topics, Msg, NodeError, Out};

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
/// use linematch_nodes::node::ros::ros_args_to_ours;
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

/// Parses the command line of node `P::NODE`, prints `--print-params`, loads the
/// parameters. `Ok(None)` when the program should exit 0 (printing done).
pub fn parse_args<P: NodeParams>(about: &'static str) -> Result<Option<(NodeArgs, P)>, NodeError> {
    let help = format!(
        "Parameters (set in a --params-file or with -p NAME:=VALUE):\n\n{}",
        params::help_table::<P>()
    );
    let cmd = NodeArgs::command()
        .name(P::NODE)
        .about(about)
        .after_help(help);
    let matches = cmd.get_matches_from(ros_args_to_ours(std::env::args().collect())?);
    let args = NodeArgs::from_arg_matches(&matches)
        .map_err(|e| NodeError::param("arguments", e.to_string()))?;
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
/// use linematch_nodes::node::ros::take_managed_flag;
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
/// use linematch_nodes::node::ros::take_managed_arg;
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
    let cmd = NodeArgs::command()
        .name(P::NODE)
        .about(about)
        .after_help(help);
    let matches = cmd.get_matches_from(argv);
    let args = NodeArgs::from_arg_matches(&matches)
        .map_err(|e| NodeError::param("arguments", e.to_string()))?;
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

/// The QoS of each topic (see docs/nodes.md for the reasons; the table is
/// [`super::qos::qos_desc_for`], which the bags' `offered_qos_profiles` use too).
pub fn qos_for(topic: &str) -> QosProfile {
    super::raw::qos_from_desc(&super::qos::qos_desc_for(topic))
}

/// The longest a node waits, before it exits, for its reliable samples to be
/// acknowledged by every matched subscription (RustDDS repairs a large sample's
/// lost fragments only while its writer lives).
pub const EXIT_ACK_WAIT: Duration = Duration::from_secs(10);

/// `ROS_DOMAIN_ID` (0 when unset); a value that is not 0–232 is an error.
pub fn domain_id() -> Result<u16, NodeError> {
    match std::env::var("ROS_DOMAIN_ID") {
        Err(_) => Ok(0),
        Ok(s) if s.trim().is_empty() => Ok(0),
        Ok(s) => s
            .trim()
            .parse::<u16>()
            .ok()
            .filter(|d| *d <= 232)
            .ok_or_else(|| {
                NodeError::param("ROS_DOMAIN_ID", format!("`{s}` is not a domain id 0–232"))
            }),
    }
}

/// Set by SIGINT / SIGTERM; one flag per process (every node of a container
/// shares it: the handler can be installed only once).
pub fn shutdown_flag() -> Result<Arc<AtomicBool>, NodeError> {
    static FLAG: std::sync::OnceLock<Result<Arc<AtomicBool>, String>> = std::sync::OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        ctrlc::set_handler(move || f.store(true, Ordering::SeqCst))
            .map(|()| flag)
            .map_err(|e| e.to_string())
    })
    .clone()
    .map_err(|e| NodeError::other("signal handler", e))
}

/// `AnyPub`, a typed publisher of one of [`Msg`]'s types, from
/// [`suite_messages!`]'s list.
macro_rules! define_any_pub {
    ($($variant:ident($ty:ty),)*) => {
        enum AnyPub {
            $($variant(Publisher<$ty>),)*
        }

        impl AnyPub {
            /// The publisher of `topic` for messages like `sample`.
            fn new(ros: &mut RosNode, topic: &str, sample: &Msg) -> Result<AnyPub, NodeError> {
                Ok(match sample {
                    $(Msg::$variant(_) => AnyPub::$variant(ros.publisher(topic)?),)*
                })
            }

            /// Publishes `msg`; an error names the cause (also a message of
            /// another type than the publisher's).
            fn publish(&self, msg: Msg) -> Result<(), String> {
                match (self, msg) {
                    $((AnyPub::$variant(p), Msg::$variant(m)) => {
                        p.publish(m).map_err(|e| format!("{e:?}"))
                    })*
                    #[allow(unreachable_patterns)]
                    _ => Err("the message's type is not the topic's".into()),
                }
            }

            fn subscription_count(&self, node: &Node) -> usize {
                match self {
                    $(AnyPub::$variant(p) => p.get_subscription_count(node),)*
                }
            }

            fn wait_for_acknowledgments(&self, max_wait: Duration) -> Result<bool, String> {
                match self {
                    $(AnyPub::$variant(p) => {
                        p.wait_for_acknowledgments(max_wait).map_err(|e| format!("{e:?}"))
                    })*
                }
            }
        }
    };
}

suite_messages!(define_any_pub);

/// A running ros2-client node.
pub struct RosNode {
    pub node: Node,
    _context: Context,
    _param_services: ParamServices,
    params: SharedTable,
    params_seen: u64,
    _clock_reader: Option<ClockReader>,
    clock: NodeClock,
    name: String,
    namespace: String,
    remaps: HashMap<String, String>,
    pubs: HashMap<&'static str, AnyPub>,
    diag: Diagnostics,
    pub shutdown: Arc<AtomicBool>,
}

fn err(what: &str, e: impl std::fmt::Debug) -> NodeError {
    NodeError::other(what, format!("{e:?}"))
}

impl RosNode {
    /// Creates the context (on `ROS_DOMAIN_ID`), the node with its parameters
    /// declared, and starts its spinner (parameter services, graph events).
    pub fn new<P: NodeParams>(args: &NodeArgs, p: &P) -> Result<RosNode, NodeError> {
        let shutdown = shutdown_flag()?;
        let domain = domain_id()?;
        let context = Context::with_options(ContextOptions::new().domain_id(domain))
            .map_err(|e| err("DDS context", e))?;
        let name = args.name.clone().unwrap_or_else(|| P::NODE.to_string());
        let ns = args.namespace.trim_end_matches('/');
        let namespace = if ns.is_empty() {
            "/".to_string()
        } else if ns.starts_with('/') {
            ns.to_string()
        } else {
            format!("/{ns}")
        };
        // The parameter services are ours (param_services.rs, from `p`'s specs):
        // ros2-client's describe_parameters has no description, unit or range,
        // so its services and its parameter store are not used.
        let options = NodeOptions::new()
            .enable_rosout(true)
            .start_parameter_services(false);
        let node_name = NodeName::new(&namespace, &name).map_err(|e| err("node name", e))?;
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| err("node", e))?;
        let mut remaps = HashMap::new();
        for r in &args.remap {
            let (from, to) = r
                .split_once(":=")
                .ok_or_else(|| NodeError::param("--remap", format!("`{r}`: expected FROM:=TO")))?;
            remaps.insert(from.trim().to_string(), to.trim().to_string());
        }
        let fully_qualified = format!("{}/{name}", namespace.trim_end_matches('/'));
        let sim_time = use_sim_time_of(args, P::NODE)?;
        let clock = NodeClock::new(sim_time);
        let params = Arc::new(std::sync::Mutex::new(ParamTable::new(p, sim_time)));
        let events = node
            .create_publisher(&context.get_parameter_events_topic(), None)
            .map_err(|e| err("publisher /parameter_events", e))?;
        let param_services = ParamServices::start(
            &mut node,
            &fully_qualified,
            Arc::clone(&params),
            events,
            clock.clone(),
            Arc::clone(&shutdown),
        )?;
        let clock_reader = if sim_time {
            let t = Self::topic_in::<msgs::rosgraph_msgs::Clock>(
                &node,
                &context.domain_participant(),
                &namespace,
                &remaps,
                topics::CLOCK,
            )?;
            let sub = node
                .create_subscription(&t, None)
                .map_err(|e| err("subscription /clock", e))?;
            Some(ClockReader::start(
                sub,
                clock.clone(),
                &name,
                Arc::clone(&shutdown),
            )?)
        } else {
            None
        };
        let diag_topic = Self::topic_in::<DiagnosticArray>(
            &node,
            &context.domain_participant(),
            &namespace,
            &remaps,
            topics::DIAGNOSTICS,
        )?;
        let diag_pub = node
            .create_publisher(&diag_topic, None)
            .map_err(|e| err("publisher /diagnostics", e))?;
        let diag = Diagnostics::start(
            diag_pub,
            &name,
            &fully_qualified,
            clock.clone(),
            Arc::clone(&shutdown),
        )?;
        let spinner = node.spinner().map_err(|e| err("spinner", e))?;
        std::thread::spawn(move || {
            if let Err(e) = futures::executor::block_on(spinner.spin()) {
                eprintln!("spinner stopped: {e:?}");
            }
        });
        eprintln!(
            "[{name}] up: node {namespace}/{name}, ROS_DOMAIN_ID {domain}, clock {}",
            clock.describe()
        );
        if let Some(w) = socket_buffer_warning(rmem_max()) {
            eprintln!("[{name}] warning: {w}");
        }
        Ok(RosNode {
            node,
            _context: context,
            _param_services: param_services,
            params,
            params_seen: 0,
            _clock_reader: clock_reader,
            clock,
            name,
            namespace,
            remaps,
            pubs: HashMap::new(),
            diag,
            shutdown,
        })
    }

    /// The resolved (absolute) name of a topic: remapped, then put in the namespace.
    pub fn resolve(&self, topic: &str) -> String {
        resolve(&self.namespace, &self.remaps, topic)
    }

    fn topic_in<M: RosMessage>(
        node: &Node,
        participant: &ros2_client::dds::rustdds::DomainParticipant,
        namespace: &str,
        remaps: &HashMap<String, String>,
        topic: &str,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        let full = resolve(namespace, remaps, topic);
        let name = topic_name(&full)?;
        create_topic::<M>(node, participant, &name, &qos_for(topic))
    }

    fn topic<M: RosMessage>(
        &mut self,
        topic: &str,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        Self::topic_in::<M>(
            &self.node,
            &self._context.domain_participant(),
            &self.namespace,
            &self.remaps,
            topic,
        )
    }

    /// A typed publisher of `topic` with the topic's QoS (for types [`Msg`] does
    /// not carry, such as the player's `/clock`).
    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        topic: &str,
    ) -> Result<Publisher<M>, NodeError> {
        let t = self.topic::<M>(topic)?;
        self.node
            .create_publisher(&t, None)
            .map_err(|e| err(&format!("publisher {topic}"), e))
    }

    /// A subscription with the topic's QoS.
    pub fn subscribe<M: RosMessage + DeserializeOwned + 'static>(
        &mut self,
        topic: &str,
    ) -> Result<Subscription<M>, NodeError> {
        let t = self.topic::<M>(topic)?;
        self.node
            .create_subscription(&t, None)
            .map_err(|e| err(&format!("subscription {topic}"), e))
    }

    /// Creates the publisher of `topic` for messages like `sample` ahead of use
    /// (so discovery has matched it before the first message).
    pub fn advertise(&mut self, topic: &'static str, sample: &Msg) -> Result<(), NodeError> {
        if self.pubs.contains_key(topic) {
            return Ok(());
        }
        let p = AnyPub::new(self, topic, sample)?;
        self.pubs.insert(topic, p);
        Ok(())
    }

    /// Subscriptions matched by the publisher of `topic` (0 if not advertised).
    pub fn subscription_count(&self, topic: &str) -> usize {
        let Some(p) = self.pubs.get(topic) else {
            return 0;
        };
        let n = &self.node;
        p.subscription_count(n)
    }

    /// Publishes each message on its topic (creating publishers on first use);
    /// returns how many could not be published (each is warned about).
    pub fn publish(&mut self, outs: Vec<Out>) -> Result<usize, NodeError> {
        let mut failed = 0;
        for o in outs {
            self.advertise(o.topic, &o.msg)?;
            let Some(p) = self.pubs.get(o.topic) else {
                continue;
            };
            let r = p.publish(o.msg);
            if let Err(e) = r {
                failed += 1;
                eprintln!(
                    "[{}] warning: publishing on {} failed: {e}",
                    self.name,
                    self.resolve(o.topic)
                );
            }
        }
        Ok(failed)
    }

    /// The node's current `/diagnostics` status (built at most once a second;
    /// a thread publishes the latest at 1 Hz all the while the node runs, see
    /// [`super::diagnostics`]).
    pub fn diagnostics(&mut self, status: impl FnOnce() -> DiagnosticStatus) {
        self.diag.update(status);
    }

    /// From now on the node applies changes of its writable parameters
    /// (`NodeParams::WRITABLE`), taking them with [`RosNode::param_update`];
    /// until then a set of one is refused, saying why.
    pub fn accept_param_updates(&self) {
        super::param_services::lock(&self.params).accept_updates();
    }

    /// The `managed` parameter reads `managed` (a managed node's main sets it
    /// at start; it reads false otherwise).
    pub fn set_started_managed(&self, managed: bool) {
        super::param_services::lock(&self.params).set_started_managed(managed);
    }

    /// The node's parameters with the changes set through `~/set_parameters`,
    /// when there were any since the last call (the node applies them at its
    /// next scan).
    pub fn param_update<P: NodeParams>(&mut self) -> Option<P> {
        let t = super::param_services::lock(&self.params);
        if t.generation() == self.params_seen {
            return None;
        }
        self.params_seen = t.generation();
        match t.params::<P>() {
            Ok(p) => Some(p),
            Err(e) => {
                eprintln!("[{}] warning: parameter change not applied: {e}", self.name);
                None
            }
        }
    }

    /// The node's parameters as they are now, with every change set through
    /// `~/set_parameters` (what a managed node's configure loads).
    pub fn current_params<P: NodeParams>(&mut self) -> Result<P, NodeError> {
        let t = super::param_services::lock(&self.params);
        self.params_seen = t.generation();
        t.params::<P>()
    }

    /// The node's clock: the system clock, or `/clock` with `use_sim_time`.
    pub fn clock(&self) -> &NodeClock {
        &self.clock
    }

    /// The time to stamp what the node originates with ([`NodeClock::now`]).
    pub fn now(&self) -> msgs::builtin_interfaces::Time {
        self.clock.now()
    }

    /// Whether SIGINT / SIGTERM arrived.
    pub fn stopping(&self) -> bool {
        self.shutdown.load(Ordering::SeqCst)
    }

    /// Waits until every matched reliable subscription of every publisher of this
    /// node has acknowledged everything published, at most `max_wait` in all;
    /// returns the topics still unacknowledged (each warned about). A reader that
    /// was killed stays matched until its lease runs out, hence the bound.
    pub fn wait_acknowledged(&self, max_wait: Duration) -> Vec<String> {
        let end = Instant::now() + max_wait;
        let mut late = Vec::new();
        for (topic, p) in &self.pubs {
            let left = end.saturating_duration_since(Instant::now());
            let acked = p.wait_for_acknowledgments(left);
            if !matches!(acked, Ok(true)) {
                let name = self.resolve(topic);
                eprintln!(
                    "[{}] warning: {name}: not acknowledged by every subscriber within {:.0} s of exiting ({acked:?})",
                    self.name,
                    max_wait.as_secs_f64()
                );
                late.push(name);
            }
        }
        late
    }

    /// Before exiting: waits for every publisher's samples to be acknowledged (at
    /// most [`EXIT_ACK_WAIT`]), then sleeps `secs` (for best-effort readers and
    /// late joiners), waking on a signal.
    pub fn linger(&self, secs: f64) {
        self.linger_serving(secs, || {});
    }

    /// As [`RosNode::linger`], calling `serve` every 10 ms meanwhile (a node with
    /// services keeps answering them while it lingers).
    pub fn linger_serving(&self, secs: f64, serve: impl FnMut()) {
        if !self.stopping() {
            self.wait_acknowledged(EXIT_ACK_WAIT);
        }
        self.pause_serving(secs, serve);
    }

    /// Sleeps `secs`, calling `serve` every 10 ms, waking on a signal.
    pub fn pause_serving(&self, secs: f64, mut serve: impl FnMut()) {
        let end = Instant::now() + Duration::from_secs_f64(secs.max(0.0));
        while Instant::now() < end && !self.stopping() {
            serve();
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// The DDS participant under the node (for writers ros2-client does not offer,
    /// such as the player's acknowledgement-paced ones).
    pub fn participant(&self) -> ros2_client::dds::rustdds::DomainParticipant {
        self._context.domain_participant()
    }

    /// The node's private name `~/NAME` (`/namespace/node/NAME`).
    pub fn private_name(&self, base: &str) -> Result<Name, NodeError> {
        let ns = format!("{}/{}", self.namespace.trim_end_matches('/'), self.name);
        Name::new(&ns, base).map_err(|e| err(&format!("name ~/{base}"), e))
    }

    /// The `~/capture` service (std_srvs/Trigger, in the [`service_mapping`] like
    /// the parameter services).
    pub fn capture_service(&mut self) -> Result<CaptureServer, NodeError> {
        use msgs::RosService;
        let name = self.private_name("capture")?;
        let qos = service_qos();
        self.node
            .create_server::<msgs::std_srvs::TriggerRequest, msgs::std_srvs::TriggerResponse>(
                service_mapping(),
                &name,
                &msgs::std_srvs::Trigger::service_type_name(),
                qos.clone(),
                qos,
            )
            .map_err(|e| err("service ~/capture", e))
    }

    /// The `~/scan` action server (linematch_msgs/action/Scan, in the [`service_mapping`]
    /// like `~/capture`): services reliable, status transient local (late clients
    /// see the goals' states), feedback reliable keep last 10.
    pub fn scan_action_server(&mut self) -> Result<super::scan_action::ScanServer, NodeError> {
        use msgs::RosAction;
        let name = self.private_name("scan")?;
        let (feedback, status) = scan_action_topic_qos();
        let qos = ros2_client::action::ActionServerQosPolicies {
            goal_service: service_qos(),
            result_service: service_qos(),
            cancel_service: service_qos(),
            feedback_publisher: feedback,
            status_publisher: status,
        };
        self.node
            .create_action_server(
                service_mapping(),
                &name,
                &msgs::linematch_msgs::Scan::action_type_name(),
                qos,
            )
            .map_err(|e| err("action ~/scan", e))
    }
}

/// The request/reply mapping of our services and clients (parameters,
/// `~/capture`, `~/scan`), chosen as a ROS 2 system chooses its RMW: by
/// `RMW_IMPLEMENTATION`. `rmw_cyclonedds_cpp` puts its own request header in
/// the payload (ServiceMapping::Cyclone); anything else, and unset, gets the
/// mapping of rmw_fastrtps_cpp, ROS 2's default (ServiceMapping::Enhanced).
pub fn service_mapping() -> ros2_client::ServiceMapping {
    service_mapping_for(std::env::var("RMW_IMPLEMENTATION").ok().as_deref())
}

/// [`service_mapping`] for a given `RMW_IMPLEMENTATION` value.
pub fn service_mapping_for(rmw: Option<&str>) -> ros2_client::ServiceMapping {
    match rmw.map(str::trim) {
        Some("rmw_cyclonedds_cpp") => ros2_client::ServiceMapping::Cyclone,
        _ => ros2_client::ServiceMapping::Enhanced,
    }
}

/// QoS of the suite's services and the services of its actions (both ends):
/// reliable, a write waits at most 100 ms for room.
pub fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(ros2_client::qos::WhenFull::Wait(Duration::from_millis(100)))
}

/// QoS of the `~/scan` action's topics (server and client): feedback reliable
/// keep last 10, status reliable, transient local (late clients see the goals'
/// states), keep last 1.
pub fn scan_action_topic_qos() -> (QosProfile, QosProfile) {
    let feedback = service_qos().history(ros2_client::qos::History::KeepLast { depth: 10 });
    let status = service_qos()
        .durability(ros2_client::qos::Durability::TransientLocal)
        .history(ros2_client::qos::History::KeepLast { depth: 1 });
    (feedback, status)
}

/// The socket receive buffer RustDDS asks for (`DomainParticipantBuilder`'s
/// default, 8 MiB); Linux grants at most `net.core.rmem_max`.
pub const DDS_RECEIVE_BUFFER_BYTES: u64 = 8 * 1024 * 1024;

/// The kernel's socket receive limit `net.core.rmem_max`, bytes, if readable.
pub fn rmem_max() -> Option<u64> {
    std::fs::read_to_string("/proc/sys/net/core/rmem_max")
        .ok()?
        .trim()
        .parse()
        .ok()
}

/// The warning for a kernel receive-buffer limit below what DDS asks for: a
/// full-size flow (11 MB) then overflows the socket while frames stream, and
/// RustDDS's fragment repair takes seconds (measured: `linematch bench products`).
pub fn socket_buffer_warning(rmem_max: Option<u64>) -> Option<String> {
    let m = rmem_max?;
    (m < DDS_RECEIVE_BUFFER_BYTES).then(|| {
        format!(
            "net.core.rmem_max is {m} bytes, below the {DDS_RECEIVE_BUFFER_BYTES} DDS asks for: full-size products (flow, cloud, mesh) can stall for seconds while frames stream; \
             raise it with `sudo sysctl -w net.core.rmem_max={DDS_RECEIVE_BUFFER_BYTES} net.core.wmem_max={DDS_RECEIVE_BUFFER_BYTES}` (docs/nodes.md, kernel buffers)"
        )
    })
}

/// `net.core.rmem_max` beside what DDS asks for, for benchmark output.
pub fn socket_limit_line() -> String {
    let rmem = rmem_max();
    format!(
        "kernel socket receive limit net.core.rmem_max: {} (DDS asks for {DDS_RECEIVE_BUFFER_BYTES} bytes)",
        rmem.map_or("unknown".to_string(), |v| format!("{v} bytes"))
    )
}

/// The server of `~/capture`.
pub type CaptureServer =
    ros2_client::Server<msgs::std_srvs::TriggerRequest, msgs::std_srvs::TriggerResponse>;

/// The USER_DATA with which ROS 2 Jazzy's RMWs advertise an endpoint's type in
/// DDS discovery: `typehash=RIHS01_<64 hex>;`, no terminating NUL (rmw_dds_common's
/// `encode_type_hash_for_user_data_qos`, which rmw_cyclonedds_cpp and
/// rmw_fastrtps_cpp put in every DataWriter's and DataReader's USER_DATA QoS).
pub fn type_hash_user_data(hash: &msgs::TypeHash) -> Vec<u8> {
    format!("typehash={hash};").into_bytes()
}

/// ros2-client's `Node::create_topic` for messages `M`, the topic's QoS with `M`'s
/// [`type_hash_user_data`] as its USER_DATA: the writers and readers created on
/// the topic announce it in their discovery (SEDP) data, `PID_USER_DATA`
/// (patches/rustdds), so `ros2 topic info -v` shows their type hash. (The topic is
/// created twice: ros2-client's for its DDS name, then RustDDS's with that name
/// and the QoS ros2-client's `QosProfile` has no room for.)
pub fn create_topic<M: RosMessage>(
    node: &Node,
    participant: &ros2_client::dds::rustdds::DomainParticipant,
    name: &Name,
    qos: &QosProfile,
) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
    use ros2_client::dds::rustdds::{policy, QosPolicies, TopicDescription, TopicKind};
    let plain = node
        .create_topic(name, M::message_type_name(), qos)
        .map_err(|e| err(&format!("topic {name}"), e))?;
    let hash = M::type_hash().map_err(|e| err(&format!("type hash of {}", M::TYPE_NAME), e))?;
    let policies = QosPolicies::from(qos).with_user_data(policy::UserData {
        value: type_hash_user_data(&hash),
    });
    participant
        .create_topic(
            plain.name(),
            plain.get_type().name().to_string(),
            &policies,
            TopicKind::NoKey,
        )
        .map_err(|e| err(&format!("topic {name}"), e))
}

/// The ros2-client name of an absolute topic `/a/b/c` (namespace `/a/b`, base `c`).
pub fn topic_name(full: &str) -> Result<Name, NodeError> {
    let (ns, base) = full.rsplit_once('/').unwrap_or(("", full));
    let ns = if ns.is_empty() { "/" } else { ns };
    Name::new(ns, base).map_err(|e| err(&format!("topic name {full}"), e))
}

/// Remaps `topic` (as the node names it), then resolves it in `namespace`.
pub fn resolve(namespace: &str, remaps: &HashMap<String, String>, topic: &str) -> String {
    let t = remaps.get(topic).map_or(topic, String::as_str);
    if t.starts_with('/') {
        t.to_string()
    } else if namespace == "/" {
        format!("/{t}")
    } else {
        format!("{}/{t}", namespace.trim_end_matches('/'))
    }
}

/// Every message waiting on `sub` (at most 256 per call); undecodable samples are
/// counted in `bad`.
pub fn take_all<M: 'static + DeserializeOwned>(sub: &Subscription<M>, bad: &mut u64) -> Vec<M> {
    take_all_stamped(sub, bad)
        .into_iter()
        .map(|(m, _)| m)
        .collect()
}

/// [`take_all`] with each sample's DDS source timestamp (ns since the epoch; 0
/// when the writer sent none): samples of several topics from one publisher can
/// be put back in the order they were written.
pub fn take_all_stamped<M: 'static + DeserializeOwned>(
    sub: &Subscription<M>,
    bad: &mut u64,
) -> Vec<(M, i64)> {
    let mut out = Vec::new();
    for _ in 0..256 {
        match sub.take() {
            Ok(Some((m, info))) => {
                out.push((m, info.source_timestamp().map_or(0, |t| t.to_nanos())))
            }
            Ok(None) => break,
            Err(_) => *bad += 1,
        }
    }
    out
}

/// Runs a node's main and maps its result to the exit code (2 bad parameters,
/// 1 anything else).
pub fn exit_code(r: Result<(), NodeError>, node: &str) -> std::process::ExitCode {
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("[{node}] error: {e}");
            std::process::ExitCode::from(match e {
                NodeError::Param { .. } | NodeError::Scan(_) => 2,
                _ => 1,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::service_mapping_for;
    use ros2_client::ServiceMapping;

    /// `typehash=RIHS01_<64 lower-case hex>;` and nothing more (no NUL), as
    /// rmw_dds_common's `encode_type_hash_for_user_data_qos` writes it.
    #[test]
    fn type_hash_user_data_is_written_as_jazzys_rmws_write_it() {
        let h = msgs::TypeHash([0xab; 32]);
        assert_eq!(
            super::type_hash_user_data(&h),
            format!("typehash=RIHS01_{};", "ab".repeat(32)).into_bytes()
        );
    }

    /// The writers and readers made on a [`super::create_topic`] topic carry its
    /// type hash in their discovery data (PID_USER_DATA, patches/rustdds): a
    /// second RustDDS participant of the process discovers them over the wire with
    /// it. Fails without the patch (RustDDS 0.15.1 sends no USER_DATA).
    #[test]
    #[allow(clippy::unwrap_used)]
    fn the_sedp_data_of_a_typed_topics_endpoints_carries_the_type_hash() {
        use msgs::linematch_msgs::ScanEvent;
        use msgs::RosMessage;
        use ros2_client::{
            Context, ContextOptions, Name, NodeName, NodeOptions, Publisher, Subscription,
        };
        use std::time::{Duration, Instant};

        // A domain of its own (the integration tests use 10–211, 230–232).
        let domain = (212 + std::process::id() % 18) as u16;
        let context = Context::with_options(ContextOptions::new().domain_id(domain)).unwrap();
        let mut node = context
            .new_node(
                NodeName::new("/test", "user_data").unwrap(),
                NodeOptions::new(),
            )
            .unwrap();
        let base = format!("user_data_{}", std::process::id());
        let topic = super::create_topic::<ScanEvent>(
            &node,
            &context.domain_participant(),
            &Name::new("/test", &base).unwrap(),
            &super::qos_for(super::topics::SCAN_EVENTS),
        )
        .unwrap();
        let _writer: Publisher<ScanEvent> = node.create_publisher(&topic, None).unwrap();
        let _reader: Subscription<ScanEvent> = node.create_subscription(&topic, None).unwrap();

        let observer = ros2_client::dds::rustdds::DomainParticipant::new(domain).unwrap();
        let dds_name = format!("rt/test/{base}");
        let want = super::type_hash_user_data(&ScanEvent::type_hash().unwrap());
        let (mut writer, mut reader) = (None, None);
        let end = Instant::now() + Duration::from_secs(30);
        while (writer.is_none() || reader.is_none()) && Instant::now() < end {
            writer = observer
                .discovered_writers()
                .into_iter()
                .find(|w| w.publication_topic_data.topic_name == dds_name)
                .map(|w| w.user_data);
            reader = observer
                .discovered_readers()
                .into_iter()
                .find(|r| r.subscription_topic_data.topic_name == dds_name)
                .map(|r| r.user_data);
            std::thread::sleep(Duration::from_millis(50));
        }
        let text =
            |u: &Option<Vec<u8>>| u.as_ref().map(|u| String::from_utf8_lossy(u).into_owned());
        let want_text = String::from_utf8(want.clone()).unwrap();
        assert!(want_text.starts_with("typehash=RIHS01_"), "{want_text}");
        assert_eq!(
            text(&writer),
            Some(want_text.clone()),
            "the writer's USER_DATA"
        );
        assert_eq!(text(&reader), Some(want_text), "the reader's USER_DATA");
    }

    #[test]
    fn rmw_implementation_picks_the_service_mapping() {
        assert!(matches!(
            service_mapping_for(None),
            ServiceMapping::Enhanced
        ));
        assert!(matches!(
            service_mapping_for(Some("rmw_fastrtps_cpp")),
            ServiceMapping::Enhanced
        ));
        assert!(matches!(
            service_mapping_for(Some("rmw_cyclonedds_cpp")),
            ServiceMapping::Cyclone
        ));
        assert!(matches!(
            service_mapping_for(Some(" rmw_cyclonedds_cpp\n")),
            ServiceMapping::Cyclone
        ));
    }
}
