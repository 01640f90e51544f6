//! launch_ros's `autostart` of a `lifecycle_node` entry: once the node is up,
//! the launcher configures it, then activates it, through the node's lifecycle
//! services (`~/get_state`, `~/change_state`), as launch_ros's LifecycleNode
//! (Jazzy) emits a LifecycleTransition of configure and activate after it starts
//! the process.
//!
//! The launcher's client is a DDS participant of its own, on the nodes'
//! `ROS_DOMAIN_ID` and in the request/reply mapping of their
//! `RMW_IMPLEMENTATION`. It goes by the state `~/get_state` answers (a request
//! may be lost while discovery is under way, and a node busy configuring
//! answers nothing until it is done): unconfigured → `configure`, inactive →
//! `activate`, active → done. A transition the node answers `success: false`
//! to while its state has not moved on is a failure (its configure failed;
//! the node's log says why); any other state (finalized, errorprocessing …),
//! or no answer within the timeout (for the services and both transitions in
//! all), is a failure naming what was waited for.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use msgs::lifecycle_msgs::{
    ChangeState, ChangeStateRequest, ChangeStateResponse, GetState, GetStateRequest,
    GetStateResponse, Transition,
};
use msgs::RosService;
use ros2_client::{Client, Context, ContextOptions, Message, Name, NodeName, NodeOptions};

use crate::node::dds::{service_mapping_for, service_qos};

/// The default of `linematch launch --autostart-timeout`: how long the launcher
/// waits for a node's lifecycle services and for each transition.
pub const DEFAULT_TIMEOUT_S: f64 = 120.0;

/// The fully qualified name of a node started `--namespace NS --name NAME`
/// (the node's own rule: no namespace is `/scanner`, a relative one gets `/`).
///
/// ```
/// use linematch_nodes::launch::autostart::fully_qualified;
/// assert_eq!(fully_qualified(None, "gan_refiner"), "/scanner/gan_refiner");
/// assert_eq!(fully_qualified(Some("/cell/"), "m"), "/cell/m");
/// assert_eq!(fully_qualified(Some("cell"), "m"), "/cell/m");
/// assert_eq!(fully_qualified(Some("/"), "m"), "/m");
/// ```
pub fn fully_qualified(namespace: Option<&str>, name: &str) -> String {
    let ns = namespace.unwrap_or("/scanner").trim_end_matches('/');
    match ns {
        "" => format!("/{name}"),
        ns if ns.starts_with('/') => format!("{ns}/{name}"),
        ns => format!("/{ns}/{name}"),
    }
}

/// Where the nodes' DDS is: domain and RMW, from the environment the launcher
/// gives its nodes (`env`, e.g. `ROS_DOMAIN_ID`), else its own.
fn env_of(env: &[(String, String)], key: &str) -> Option<String> {
    env.iter()
        .rev()
        .find(|(k, _)| k == key)
        .map(|(_, v)| v.clone())
        .or_else(|| std::env::var(key).ok())
}

/// Starts driving node `fq` (fully qualified) to active in a thread; its result
/// is `Err` with what it gave up on.
pub fn spawn(
    fq: String,
    env: &[(String, String)],
    timeout: Duration,
    stop: Arc<AtomicBool>,
) -> JoinHandle<Result<(), String>> {
    let domain = env_of(env, "ROS_DOMAIN_ID");
    let rmw = env_of(env, "RMW_IMPLEMENTATION");
    std::thread::spawn(move || drive(&fq, domain.as_deref(), rmw.as_deref(), timeout, &stop))
}

/// The lifecycle clients of one node.
struct Lc {
    change: Client<ChangeStateRequest, ChangeStateResponse>,
    get: Client<GetStateRequest, GetStateResponse>,
    _node: ros2_client::Node,
    _ctx: Context,
}

/// Sends `req` (again every second, while `resend`) until a response to one of
/// the requests comes, the deadline passes or `stop` is set.
fn call<Q: Message + Clone + 'static, P: Message + 'static>(
    c: &Client<Q, P>,
    req: &Q,
    resend: bool,
    deadline: Instant,
    stop: &AtomicBool,
) -> Result<Option<P>, String> {
    let mut ids = Vec::new();
    let mut sent = None::<Instant>;
    while Instant::now() < deadline && !stop.load(Ordering::SeqCst) {
        if sent.is_none_or(|t| resend && t.elapsed() >= Duration::from_secs(1)) {
            ids.push(
                c.send_request(req.clone())
                    .map_err(|e| format!("request not sent: {e:?}"))?,
            );
            sent = Some(Instant::now());
        }
        if let Ok(Some((id, r))) = c.receive_response() {
            if ids.contains(&id) {
                return Ok(Some(r));
            }
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(None)
}

fn drive(
    fq: &str,
    domain: Option<&str>,
    rmw: Option<&str>,
    timeout: Duration,
    stop: &AtomicBool,
) -> Result<(), String> {
    let domain: u16 = match domain.map(str::trim) {
        None | Some("") => 0,
        Some(d) => d
            .parse()
            .map_err(|_| format!("ROS_DOMAIN_ID `{d}` is not a domain id"))?,
    };
    let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
        .map_err(|e| format!("DDS context: {e:?}"))?;
    let mut node = ctx
        .new_node(
            NodeName::new("/", &format!("launch_autostart_{}", std::process::id()))
                .map_err(|e| format!("{e:?}"))?,
            NodeOptions::new(),
        )
        .map_err(|e| format!("DDS node: {e:?}"))?;
    let name = |s: &str| Name::new(fq, s).map_err(|e| format!("{fq}/{s}: {e:?}"));
    let mapping = service_mapping_for(rmw);
    let qos = service_qos();
    let change = node
        .create_client(
            mapping,
            &name("change_state")?,
            &ChangeState::service_type_name(),
            qos.clone(),
            qos.clone(),
        )
        .map_err(|e| format!("client ~/change_state: {e:?}"))?;
    let get = node
        .create_client(
            mapping,
            &name("get_state")?,
            &GetState::service_type_name(),
            qos.clone(),
            qos,
        )
        .map_err(|e| format!("client ~/get_state: {e:?}"))?;
    let lc = Lc {
        change,
        get,
        _node: node,
        _ctx: ctx,
    };
    let secs = timeout.as_secs_f64();
    let deadline = Instant::now() + timeout;
    let mut last: Option<(String, &str)> = None;
    loop {
        let Some(st) = call(&lc.get, &GetStateRequest::default(), true, deadline, stop)? else {
            if stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            return Err(match last {
                None => format!(
                    "gave up waiting for {fq}'s lifecycle services after {secs} s ({fq}/get_state did not answer)"
                ),
                Some((state, label)) => format!(
                    "gave up after {secs} s: {fq} was {state}, {label} sent, and {fq}/get_state did not answer again"
                ),
            });
        };
        let state = st.current_state.label;
        let (id, label) = match state.as_str() {
            "active" => return Ok(()),
            "unconfigured" => (Transition::TRANSITION_CONFIGURE, "configure"),
            "inactive" => (Transition::TRANSITION_ACTIVATE, "activate"),
            other => {
                return Err(format!(
                    "{fq} is {other}: it cannot be configured and activated"
                ))
            }
        };
        if Instant::now() >= deadline {
            return Err(format!(
                "gave up after {secs} s: {fq} is still {state} ({label} not done)"
            ));
        }
        eprintln!("[launch] autostart: {label} {fq} (it is {state})");
        let req = ChangeStateRequest {
            transition: Transition {
                id,
                label: label.into(),
            },
        };
        // Sent once: the state (asked again above) tells whether it got there.
        // A node whose callback takes long answers late: 2 s, then the state.
        let wait = (Instant::now() + Duration::from_secs(2)).min(deadline);
        if let Some(r) = call(&lc.change, &req, false, wait, stop)? {
            if !r.success {
                let now = call(&lc.get, &GetStateRequest::default(), true, deadline, stop)?
                    .map(|s| s.current_state.label);
                if now.as_deref() == Some(state.as_str()) {
                    return Err(format!(
                        "{label} of {fq} was not successful (it is {state} again; its log says why)"
                    ));
                }
            }
        }
        if stop.load(Ordering::SeqCst) {
            return Ok(());
        }
        last = Some((state, label));
    }
}

/// The autostarts that have finished, taken out of `running` (each said on
/// stderr); the first failure, naming its node, if any.
pub fn poll(running: &mut Vec<(String, JoinHandle<Result<(), String>>)>) -> Option<String> {
    let mut failure = None;
    let mut i = 0;
    while i < running.len() {
        if !running[i].1.is_finished() {
            i += 1;
            continue;
        }
        let (name, h) = running.swap_remove(i);
        match h.join() {
            Ok(Ok(())) => eprintln!("[launch] autostart: {name} is active"),
            Ok(Err(e)) => {
                failure.get_or_insert(format!("{name}: {e}"));
            }
            Err(_) => {
                failure.get_or_insert(format!("{name}: the autostart thread panicked"));
            }
        }
    }
    failure
}
