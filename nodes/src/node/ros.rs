//! A running node on ros2-client ([`RosNode`]): the DDS context on
//! `ROS_DOMAIN_ID`, its parameter services and clock, publishers for [`Out`]
//! messages, `/diagnostics`, the `~/capture` and `~/scan` servers, and
//! SIGINT/SIGTERM. Command lines are [`super::node_args`]; the plumbing under
//! every runtime module (names, QoS, typed topics) is [`super::dds`].

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus};
use msgs::RosMessage;
use ros2_client::{
    Context, ContextOptions, Name, Node, NodeName, NodeOptions, Publisher, Subscription,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

use super::clock::{ClockReader, NodeClock};
use super::dds::{
    create_topic, domain_id, err, qos_for, resolve, rmem_max, scan_action_topic_qos,
    service_mapping, service_qos, shutdown_flag, socket_buffer_warning, topic_name, EXIT_ACK_WAIT,
};
use super::diagnostics::Diagnostics;
use super::node_args::{use_sim_time_of, NodeArgs};
use super::param_services::{ParamServices, ParamTable, SharedTable};
use super::params::NodeParams;
use super::{topics, Msg, NodeError, Out};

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

impl RosNode {
    /// Creates the context (on `ROS_DOMAIN_ID`), the node with its parameters
    /// declared, and starts its spinner (parameter services, graph events).
    pub fn new<P: NodeParams>(args: &NodeArgs, p: &P) -> Result<RosNode, NodeError> {
        let shutdown = shutdown_flag()?;
        let domain = domain_id()?;
        let context = Context::with_options(
            ContextOptions::new()
                .domain_id(domain)
                .endpoint_user_data(super::dds::endpoint_user_data()),
        )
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
        self.wait_acknowledged_until(Instant::now() + max_wait, max_wait)
    }

    /// As [`RosNode::wait_acknowledged`], up to the instant `end` (one deadline
    /// shared by the nodes of a container); `max_wait` is what the warnings name.
    pub fn wait_acknowledged_until(&self, end: Instant, max_wait: Duration) -> Vec<String> {
        let mut late = Vec::new();
        for (topic, p) in &self.pubs {
            let left = end.saturating_duration_since(Instant::now());
            let acked = p.wait_for_acknowledgments(left);
            if !matches!(acked, Ok(true)) {
                let name = self.resolve(topic);
                eprintln!(
                    "[{}] warning: {name}: not acknowledged by every subscriber within {:.0} s of exiting ({acked:?}); a reader that has not got it never will",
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

/// The server of `~/capture`.
pub type CaptureServer =
    ros2_client::Server<msgs::std_srvs::TriggerRequest, msgs::std_srvs::TriggerResponse>;
