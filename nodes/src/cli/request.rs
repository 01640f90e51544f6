//! `linematch request`: start a scan on a running `stereo_capture` (set `start:
//! trigger`) through its `~/scan` action (goal, feedback, result) or its
//! `~/capture` std_srvs/Trigger service, as any ROS 2 client would.

use std::time::{Duration, Instant};

use anyhow::bail;
use clap::{Args, Subcommand};
use msgs::linematch_msgs::{Scan, ScanFeedback, ScanGoal, ScanResult};
use msgs::std_srvs::{Trigger, TriggerRequest, TriggerResponse};
use msgs::{RosAction, RosService};
use ros2_client::action::{ActionClientQosPolicies, GoalStatusEnum};
use ros2_client::{Context, ContextOptions, Name, NodeName, NodeOptions};

use linematch_nodes::node::dds::{scan_action_topic_qos, service_mapping, service_qos};

#[derive(Subcommand, Debug)]
pub enum RequestCommand {
    /// Send a `~/scan` goal: prints feedback while the scan runs and the result;
    /// exit status 0 when the goal succeeded, 1 when rejected, canceled, aborted
    /// or not answered.
    Scan(ScanRequestArgs),
    /// Call `~/capture` (std_srvs/Trigger): prints the response; exit status 0
    /// when it was accepted, 1 when refused or not answered.
    Capture(TargetArgs),
}

#[derive(Args, Debug)]
pub struct TargetArgs {
    /// The capture node's full name (namespace and node name).
    #[arg(long, default_value = "/scanner/stereo_capture")]
    pub node: String,
    /// Longest wait for the node to be discovered and to answer, s.
    #[arg(long, default_value_t = 30.0)]
    pub timeout_s: f64,
    /// DDS domain (default: $ROS_DOMAIN_ID, else 0).
    #[arg(long)]
    pub domain_id: Option<u16>,
}

#[derive(Args, Debug)]
pub struct ScanRequestArgs {
    #[command(flatten)]
    pub target: TargetArgs,
    /// Object to scan (source sim: a built-in object); empty = the configured one.
    #[arg(long, default_value = "")]
    pub object: String,
    /// Longest time for the scan itself after its goal was accepted, s.
    #[arg(long, default_value_t = 600.0)]
    pub scan_timeout_s: f64,
}

struct Caller {
    _ctx: Context,
    node: ros2_client::Node,
    deadline: Instant,
}

impl Caller {
    fn new(t: &TargetArgs) -> anyhow::Result<Caller> {
        let domain = match t.domain_id {
            Some(d) => d,
            None => linematch_nodes::node::dds::domain_id()?,
        };
        let ctx = Context::with_options(ContextOptions::new().domain_id(domain))
            .map_err(|e| anyhow::anyhow!("DDS context: {e:?}"))?;
        let name = format!("linematch_request_{}", std::process::id());
        let mut node = ctx
            .new_node(
                NodeName::new("/", &name).map_err(|e| anyhow::anyhow!("node name: {e:?}"))?,
                NodeOptions::new(),
            )
            .map_err(|e| anyhow::anyhow!("node: {e:?}"))?;
        // The spinner delivers the match events `wait_for_service` waits on.
        let spinner = node
            .spinner()
            .map_err(|e| anyhow::anyhow!("spinner: {e:?}"))?;
        std::thread::spawn(move || futures::executor::block_on(spinner.spin()));
        Ok(Caller {
            _ctx: ctx,
            node,
            deadline: Instant::now() + Duration::from_secs_f64(t.timeout_s.max(0.0)),
        })
    }

    fn late(&self) -> bool {
        Instant::now() > self.deadline
    }

    /// Waits until the service has a server matched (request reader and response
    /// writer), at most until the deadline; whether it has.
    fn wait_for<Q: ros2_client::Message + 'static, P: ros2_client::Message + 'static>(
        &self,
        client: &ros2_client::Client<Q, P>,
    ) -> bool {
        let (tx, rx) = futures::channel::oneshot::channel::<()>();
        let left = self.deadline.saturating_duration_since(Instant::now());
        std::thread::spawn(move || {
            std::thread::sleep(left);
            let _ = tx.send(());
        });
        let wait = Box::pin(client.wait_for_service(&self.node));
        matches!(
            futures::executor::block_on(futures::future::select(wait, rx)),
            futures::future::Either::Left(_)
        )
    }
}

/// `/ns/node` + `base` → the ros2-client name `/ns/node/base`.
fn private_name(node: &str, base: &str) -> anyhow::Result<Name> {
    let node = node.trim_end_matches('/');
    if !node.starts_with('/') {
        bail!("--node `{node}`: give the full name, e.g. /scanner/stereo_capture");
    }
    Name::new(node, base).map_err(|e| anyhow::anyhow!("--node `{node}`: {e:?}"))
}

const POLL: Duration = Duration::from_millis(10);

pub fn run(cmd: RequestCommand) -> anyhow::Result<()> {
    match cmd {
        RequestCommand::Capture(t) => capture(&t),
        RequestCommand::Scan(a) => scan(&a),
    }
}

fn capture(t: &TargetArgs) -> anyhow::Result<()> {
    let mut c = Caller::new(t)?;
    let name = private_name(&t.node, "capture")?;
    let client = c
        .node
        .create_client::<TriggerRequest, TriggerResponse>(
            service_mapping(),
            &name,
            &Trigger::service_type_name(),
            service_qos(),
            service_qos(),
        )
        .map_err(|e| anyhow::anyhow!("client {}/capture: {e:?}", t.node))?;
    if !c.wait_for(&client) {
        bail!("no {}/capture service found in {} s (is stereo_capture running on this ROS_DOMAIN_ID?)", t.node, t.timeout_s);
    }
    let id = client
        .send_request(TriggerRequest::default())
        .map_err(|e| anyhow::anyhow!("request not sent: {e:?}"))?;
    loop {
        if let Some((rid, r)) = client
            .receive_response()
            .map_err(|e| anyhow::anyhow!("response unreadable: {e:?}"))?
        {
            if rid == id {
                if r.success {
                    println!("accepted: {}", r.message);
                    return Ok(());
                }
                bail!("refused: {}", r.message);
            }
        }
        if c.late() {
            bail!("{}/capture did not answer in {} s", t.node, t.timeout_s);
        }
        std::thread::sleep(POLL);
    }
}

fn scan(a: &ScanRequestArgs) -> anyhow::Result<()> {
    let t = &a.target;
    let mut c = Caller::new(t)?;
    let name = private_name(&t.node, "scan")?;
    let (feedback, status) = scan_action_topic_qos();
    let qos = ActionClientQosPolicies {
        goal_service: service_qos(),
        result_service: service_qos(),
        cancel_service: service_qos(),
        feedback_subscription: feedback,
        status_subscription: status,
    };
    let client = c
        .node
        .create_action_client::<ScanGoal, ScanResult, ScanFeedback>(
            service_mapping(),
            &name,
            &Scan::action_type_name(),
            qos,
        )
        .map_err(|e| anyhow::anyhow!("action client {}/scan: {e:?}", t.node))?;
    // The goal and result services must be matched before the goal goes out.
    if !(c.wait_for(client.goal_client()) && c.wait_for(client.result_client())) {
        bail!(
            "no {}/scan action found in {} s (is stereo_capture running on this ROS_DOMAIN_ID?)",
            t.node,
            t.timeout_s
        );
    }
    // ros2-client offers no wait for the feedback topic's match; discovery of the
    // feedback writer comes with the same participant's other endpoints, so a short
    // pause suffices in practice (feedback is informative; the result is not lost).
    std::thread::sleep(Duration::from_millis(300));
    let (rid, goal_id) = client
        .send_goal(ScanGoal {
            object: a.object.clone(),
        })
        .map_err(|e| anyhow::anyhow!("goal not sent: {e:?}"))?;
    let accepted = loop {
        if let Some(r) = client
            .receive_goal_response(rid)
            .map_err(|e| anyhow::anyhow!("goal response unreadable: {e:?}"))?
        {
            break r.accepted;
        }
        if c.late() {
            bail!(
                "{}/scan did not answer the goal in {} s",
                t.node,
                t.timeout_s
            );
        }
        std::thread::sleep(POLL);
    };
    if !accepted {
        bail!("rejected: the capture refused the goal (its log says why: start must be `trigger`, no scan running or pending, scans left, a known object)");
    }
    println!("accepted: goal {goal_id:?}");
    let rr = client
        .request_result(goal_id)
        .map_err(|e| anyhow::anyhow!("result request not sent: {e:?}"))?;
    c.deadline = Instant::now() + Duration::from_secs_f64(a.scan_timeout_s.max(0.0));
    // Feedback printed at most twice a second, and the last one.
    let mut last_print: Option<(Instant, u32)> = None;
    let (status, result) = loop {
        while let Some(fb) = client
            .receive_feedback(goal_id)
            .map_err(|e| anyhow::anyhow!("feedback unreadable: {e:?}"))?
        {
            let due = match last_print {
                None => true,
                Some((t, n)) => {
                    n != fb.frames_captured
                        && (t.elapsed() >= Duration::from_millis(500)
                            || fb.frames_captured == fb.frames_expected)
                }
            };
            if due {
                println!(
                    "feedback: {} of {} frame pairs",
                    fb.frames_captured, fb.frames_expected
                );
                last_print = Some((Instant::now(), fb.frames_captured));
            }
        }
        if let Some(r) = client
            .receive_result(rr)
            .map_err(|e| anyhow::anyhow!("result unreadable: {e:?}"))?
        {
            break r;
        }
        if c.late() {
            bail!("no result from {}/scan in {} s", t.node, a.scan_timeout_s);
        }
        std::thread::sleep(POLL);
    };
    let word = match status {
        GoalStatusEnum::Succeeded => "succeeded",
        GoalStatusEnum::Canceled => "canceled",
        GoalStatusEnum::Aborted => "aborted",
        _ => "unknown",
    };
    let line = format!(
        "scan_id {} frame_count {} dropped_frames {}: {}",
        result.scan_id, result.frame_count, result.dropped_frames, result.message
    );
    if status != GoalStatusEnum::Succeeded {
        bail!("goal {word}: {line}");
    }
    println!("{word}: {line}");
    Ok(())
}
