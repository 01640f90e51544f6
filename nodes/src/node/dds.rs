//! The DDS plumbing every runtime module shares, and nothing above it: topic
//! names and QoS, topics whose endpoints announce their type hash, the services'
//! request mapping and QoS, `ROS_DOMAIN_ID`, the kernel's socket limits, taking
//! samples, the shutdown flag and the exit code. It imports no other runtime
//! module, so [`super::ros`], [`super::raw`] and [`super::param_services`] can
//! all stand on it without importing each other in a circle.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use msgs::RosMessage;
use ros2_client::qos::{Durability, History, WhenFull};
use ros2_client::{Name, Node, QosProfile, Subscription};
use serde::de::DeserializeOwned;

use super::NodeError;

/// A runtime error from a ros2-client or RustDDS call, with what was attempted.
pub(super) fn err(what: &str, e: impl std::fmt::Debug) -> NodeError {
    NodeError::other(what, format!("{e:?}"))
}

/// A ros2-client QoS profile from a rosbag2 description (unknown and system-default
/// kinds become reliable / volatile / keep last; depth at least 1).
pub fn qos_from_desc(d: &bag::QosDesc) -> QosProfile {
    let mut q = QosProfile::publisher_default();
    q = match d.reliability {
        bag::qos::Reliability::BestEffort => q.reliability_best_effort(),
        _ => q.reliability_reliable(WhenFull::Wait(Duration::from_millis(500))),
    };
    q = q.durability(match d.durability {
        bag::qos::Durability::TransientLocal => Durability::TransientLocal,
        _ => Durability::Volatile,
    });
    q.history(match d.history {
        bag::qos::History::KeepAll => History::KeepAll,
        _ => History::KeepLast {
            depth: d.depth.max(1) as usize,
        },
    })
}

/// The QoS of each topic (see docs/nodes.md for the reasons; the table is
/// [`super::qos::qos_desc_for`], which the bags' `offered_qos_profiles` use too).
pub fn qos_for(topic: &str) -> QosProfile {
    qos_from_desc(&super::qos::qos_desc_for(topic))
}

/// The longest a process waits, before it exits, for its reliable samples to be
/// acknowledged by every matched subscription: one deadline for all its writers
/// (RustDDS repairs a large sample's lost fragments only while its writer lives).
///
/// It equals `bag_recorder`'s default `product_wait_s` (30 s), the longest the
/// suite's own reader waits for a scan's products: a writer that gave up sooner
/// left an outside recorder without them. At the patched repair's 3.2 MB/s per
/// reader (patches/rustdds/PATCH.md) the 22 MB cloud and the 27 MB marker of a
/// full-size scan take about 15 s when they arrive only through repair; 10 s
/// lost them in 3 of 6 runs (docs/nodes.md, "An outside reader of the
/// container"). The wait ends early once everything is acknowledged, so it
/// costs only where a reader is slow, or was killed and is still matched until
/// its lease runs out.
pub const EXIT_ACK_WAIT: Duration = Duration::from_secs(30);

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

/// The USER_DATA with which ROS 2 Jazzy's RMWs advertise an endpoint's type in
/// DDS discovery: `typehash=RIHS01_<64 hex>;`, no terminating NUL (rmw_dds_common's
/// `encode_type_hash_for_user_data_qos`, which rmw_cyclonedds_cpp and
/// rmw_fastrtps_cpp put in every DataWriter's and DataReader's USER_DATA QoS).
pub fn type_hash_user_data(hash: &msgs::TypeHash) -> Vec<u8> {
    format!("typehash={hash};").into_bytes()
}

/// The DDS type name of a definition, as ros2-client and the rmw layers spell it:
/// `std_srvs::srv::dds_::Trigger_Request_`.
pub fn dds_type_name(d: &msgs::MessageDefinition) -> String {
    format!("{}::{}::dds_::{}_", d.package, d.interface, d.name)
}

/// [`type_hash_user_data`] of every type the suite puts on the wire, keyed by
/// [`dds_type_name`], for ros2-client's `ContextOptions::endpoint_user_data`
/// (patches/ros2-client): the endpoints ros2-client makes itself then carry it
/// too, as Jazzy's RMWs do. Those are the request and reply topics of the
/// services (each endpoint the hash of its own `_Request` or `_Response`
/// message, as rmw_cyclonedds_cpp's `rmw_init_cs` and rmw_fastrtps_cpp's
/// `rmw_create_service` put them), and the `~/scan` action's: its goal, result
/// and cancel services (`Scan_SendGoal_Request` …, `action_msgs/srv/CancelGoal_*`)
/// and its feedback and status topics (`Scan_FeedbackMessage`,
/// `action_msgs/msg/GoalStatusArray`), the six parameter services
/// (`rcl_interfaces/srv/*_Request`, `_Response`), `/parameter_events`
/// (`rcl_interfaces/msg/ParameterEvent`) and `/rosout` (`rcl_interfaces/msg/Log`).
pub fn endpoint_user_data() -> HashMap<String, Vec<u8>> {
    let mut defs = msgs::all_definitions();
    defs.extend(msgs::action_msgs::definitions());
    defs.extend(msgs::rcl_interfaces::definitions());
    defs.into_iter()
        .filter_map(|d| {
            // Every definition of the crate has a description (msgs' tests);
            // one that had none would only go without its hash.
            let hash = msgs::type_hash::type_hash(d).ok()?;
            Some((dds_type_name(d), type_hash_user_data(&hash)))
        })
        .collect()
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
            &super::qos_for(crate::node::topics::SCAN_EVENTS),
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

    /// The endpoints ros2-client makes itself, for a service (`std_srvs/Trigger`)
    /// and the `~/scan` action, carry the type hash of their own message in their
    /// discovery data, as Jazzy's RMWs give them: a service's request endpoints
    /// the `_Request`'s, its reply endpoints the `_Response`'s; the action's
    /// three services likewise, its feedback and status topics their messages'.
    /// A second RustDDS participant discovers them over the wire. Fails without
    /// the ros2-client patch's `ContextOptions::endpoint_user_data` (no USER_DATA
    /// on those endpoints).
    #[test]
    #[allow(clippy::unwrap_used)]
    fn services_and_the_actions_endpoints_carry_their_messages_type_hashes() {
        use msgs::{RosAction, RosService};
        use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};
        use std::collections::BTreeMap;
        use std::time::{Duration, Instant};

        let domain = (212 + (std::process::id() + 9) % 18) as u16;
        let table = super::endpoint_user_data();
        let context = Context::with_options(
            ContextOptions::new()
                .domain_id(domain)
                .endpoint_user_data(table.clone()),
        )
        .unwrap();
        let mut node = context
            .new_node(
                NodeName::new("/test", "service_hashes").unwrap(),
                NodeOptions::new(),
            )
            .unwrap();
        let base = format!("hashes_{}", std::process::id());
        let qos = super::service_qos();
        let _server = node
            .create_server::<msgs::std_srvs::TriggerRequest, msgs::std_srvs::TriggerResponse>(
                super::service_mapping(),
                &Name::new("/test", &format!("{base}_capture")).unwrap(),
                &msgs::std_srvs::Trigger::service_type_name(),
                qos.clone(),
                qos,
            )
            .unwrap();
        let (feedback, status) = super::scan_action_topic_qos();
        let _action = node
            .create_action_server::<msgs::linematch_msgs::ScanGoal, msgs::linematch_msgs::ScanResult, msgs::linematch_msgs::ScanFeedback>(
                super::service_mapping(),
                &Name::new("/test", &format!("{base}_scan")).unwrap(),
                &msgs::linematch_msgs::Scan::action_type_name(),
                ros2_client::action::ActionServerQosPolicies {
                    goal_service: super::service_qos(),
                    result_service: super::service_qos(),
                    cancel_service: super::service_qos(),
                    feedback_publisher: feedback,
                    status_publisher: status,
                },
            )
            .unwrap();

        // What the endpoints should carry, by DDS type name: each message's
        // hash from msgs (checked against rosidl's in msgs' tests).
        let hash_of = |d: &msgs::MessageDefinition| {
            super::type_hash_user_data(&msgs::type_hash::type_hash(d).unwrap())
        };
        let parts = &msgs::action_msgs::SCAN_PARTS;
        let mut want: BTreeMap<String, Vec<u8>> = [
            <msgs::std_srvs::TriggerRequest as msgs::RosMessage>::DEFINITION,
            <msgs::std_srvs::TriggerResponse as msgs::RosMessage>::DEFINITION,
            &parts.send_goal_request,
            &parts.send_goal_response,
            &parts.get_result_request,
            &parts.get_result_response,
            &parts.feedback_message,
            &msgs::action_msgs::CANCEL_GOAL_REQUEST,
            &msgs::action_msgs::CANCEL_GOAL_RESPONSE,
            &msgs::action_msgs::GOAL_STATUS_ARRAY,
        ]
        .into_iter()
        .map(|d| (super::dds_type_name(d), hash_of(d)))
        .collect();
        assert_eq!(
            table.get("std_srvs::srv::dds_::Trigger_Request_"),
            want.get("std_srvs::srv::dds_::Trigger_Request_")
        );

        let observer = ros2_client::dds::rustdds::DomainParticipant::new(domain).unwrap();
        // (type name, is a writer) → USER_DATA, of every endpoint of the test's names.
        let mut seen: BTreeMap<(String, bool), Vec<u8>> = BTreeMap::new();
        let end = Instant::now() + Duration::from_secs(30);
        while seen.len() < want.len() && Instant::now() < end {
            for w in observer.discovered_writers() {
                let t = &w.publication_topic_data;
                if t.topic_name.contains(&base) {
                    seen.insert((t.type_name.clone(), true), w.user_data.clone());
                }
            }
            for r in observer.discovered_readers() {
                let t = &r.subscription_topic_data;
                if t.topic_name().contains(&base) {
                    seen.insert((t.type_name().clone(), false), r.user_data.clone());
                }
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        // The server reads requests and writes replies; the action server also
        // writes feedback and status (no readers of its own for those).
        for ((type_name, _writer), user_data) in &seen {
            let w = want.get(type_name).unwrap_or_else(|| {
                panic!("an endpoint of type {type_name}, which the test did not expect")
            });
            assert_eq!(
                String::from_utf8_lossy(user_data),
                String::from_utf8_lossy(w),
                "USER_DATA of the endpoint of {type_name}"
            );
        }
        let kinds: Vec<(String, bool)> = seen.keys().cloned().collect();
        let request = |t: &str| (t.to_string(), false);
        let reply = |t: &str| (t.to_string(), true);
        for k in [
            request("std_srvs::srv::dds_::Trigger_Request_"),
            reply("std_srvs::srv::dds_::Trigger_Response_"),
            request("linematch_msgs::action::dds_::Scan_SendGoal_Request_"),
            reply("linematch_msgs::action::dds_::Scan_SendGoal_Response_"),
            request("linematch_msgs::action::dds_::Scan_GetResult_Request_"),
            reply("linematch_msgs::action::dds_::Scan_GetResult_Response_"),
            request("action_msgs::srv::dds_::CancelGoal_Request_"),
            reply("action_msgs::srv::dds_::CancelGoal_Response_"),
            reply("linematch_msgs::action::dds_::Scan_FeedbackMessage_"),
            reply("action_msgs::msg::dds_::GoalStatusArray_"),
        ] {
            assert!(
                kinds.contains(&k),
                "no endpoint {k:?} discovered in 30 s: {kinds:?}"
            );
            want.remove(&k.0);
        }
        assert!(want.is_empty(), "{want:?}");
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
