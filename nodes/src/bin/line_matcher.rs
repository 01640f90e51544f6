//! `line_matcher` node: frame pairs to rough flow (see
//! `linematch_nodes::node::line_matcher`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and subscribes
//! (the rig comes in on the latched camera_info and `/tf_static`, taken while
//! inactive too), activate starts matching, deactivate stops it (frames and
//! scan events that arrive meanwhile are dropped), cleanup drops the matcher,
//! shutdown exits.

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::lifecycle::{Callback, CallbackReturn, State};
use linematch_nodes::node::lifecycle_services::{idle_status, LifecycleServices, STATE_KEY};
use linematch_nodes::node::line_matcher::{LineMatcher, MatcherParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{
    exit_code, parse_managed_args, take_all, take_all_stamped, RosNode,
};
use linematch_nodes::node::{topics, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;
use msgs::linematch_msgs::{FrameInfo, ScanEvent};
use msgs::sensor_msgs::{CameraInfo, Image};
use msgs::tf2_msgs::TFMessage;
use ros2_client::Subscription;

/// A frame-topic or scan-event sample of one loop round.
enum Input {
    Image(usize, Image),
    Info(FrameInfo),
    Event(ScanEvent),
}

/// What configure makes: the matcher and its subscriptions.
struct Configured {
    m: LineMatcher,
    infos: [Subscription<CameraInfo>; 3],
    tf: Subscription<TFMessage>,
    events: Subscription<ScanEvent>,
    left: Subscription<Image>,
    right: Subscription<Image>,
    frame_info: Subscription<FrameInfo>,
    reported: usize,
}

impl Configured {
    /// The rig: camera_info of the cameras and the projector, `/tf_static`.
    fn take_rig(&mut self, bad: &mut u64) -> bool {
        let mut any = false;
        for (i, s) in self.infos.iter().enumerate() {
            for info in take_all(s, bad) {
                any = true;
                self.m.on_camera_info(i, info);
            }
        }
        for t in take_all(&self.tf, bad) {
            any = true;
            self.m.on_tf(t);
        }
        any
    }

    /// Drops the frames and scan events that came (an inactive node's).
    fn drop_frames(&self, bad: &mut u64) -> bool {
        let mut any = !take_all(&self.left, bad).is_empty();
        any |= !take_all(&self.right, bad).is_empty();
        any |= !take_all(&self.frame_info, bad).is_empty();
        any |= !take_all(&self.events, bad).is_empty();
        any
    }
}

fn configure(ros: &mut RosNode, p: MatcherParams) -> Result<Configured, NodeError> {
    let m = LineMatcher::new(p)?;
    let c = Configured {
        m,
        infos: [
            ros.subscribe(topics::LEFT_INFO)?,
            ros.subscribe(topics::RIGHT_INFO)?,
            ros.subscribe(topics::PROJECTOR_INFO)?,
        ],
        tf: ros.subscribe(topics::TF_STATIC)?,
        events: ros.subscribe(topics::SCAN_EVENTS)?,
        left: ros.subscribe(topics::LEFT_IMAGE)?,
        right: ros.subscribe(topics::RIGHT_IMAGE)?,
        frame_info: ros.subscribe(topics::FRAME_INFO)?,
        reported: 0,
    };
    ros.advertise(
        topics::FLOW_ROUGH,
        &linematch_nodes::node::Msg::Image(Default::default()),
    )?;
    // A scan the matcher ends without the capture's COMPLETE is announced here.
    ros.advertise(
        topics::SCAN_EVENTS,
        &linematch_nodes::node::Msg::ScanEvent(Default::default()),
    )?;
    Ok(c)
}

/// The node's lifecycle callbacks: configure (re)reads the parameters, with the
/// changes set meanwhile; a failing configure is an error (rclcpp: an
/// exception), so on_error drops what was made and the node is unconfigured.
fn on_transition(ros: &mut RosNode, conf: &mut Option<Configured>, cb: Callback) -> CallbackReturn {
    match cb {
        Callback::Configure => match ros
            .current_params::<MatcherParams>()
            .and_then(|p| configure(ros, p))
        {
            Ok(c) => {
                *conf = Some(c);
                CallbackReturn::Success
            }
            Err(e) => {
                eprintln!("[{}] error: configure: {e}", ros.name());
                CallbackReturn::Error
            }
        },
        Callback::Cleanup | Callback::Shutdown(_) | Callback::Error(_) => {
            *conf = None;
            CallbackReturn::Success
        }
        Callback::Activate | Callback::Deactivate => CallbackReturn::Success,
    }
}

fn run() -> Result<(), NodeError> {
    let Some((args, p, managed)) = parse_managed_args::<MatcherParams>(
        "Line matcher: assembles scans from frame pairs and publishes the rough flow",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let mut lifecycle = if managed {
        Some(LifecycleServices::start(&mut ros)?)
    } else {
        None
    };
    let mut conf = if managed {
        None
    } else {
        Some(configure(&mut ros, p.clone())?)
    };
    let mut bad = 0u64;
    ros.accept_param_updates();
    while !ros.stopping() {
        let mut busy = false;
        if let Some(lc) = lifecycle.as_mut() {
            busy |= lc.serve(|cb| on_transition(&mut ros, &mut conf, cb));
            match lc.state() {
                State::Finalized => break,
                State::Active => {}
                state => {
                    ros.diagnostics(|| idle_status(&name, state));
                    if let Some(c) = conf.as_mut() {
                        busy |= c.take_rig(&mut bad);
                        busy |= c.drop_frames(&mut bad);
                    }
                    if !busy {
                        std::thread::sleep(Duration::from_millis(5));
                    }
                    continue;
                }
            }
        }
        let Some(c) = conf.as_mut() else {
            break;
        };
        if c.m.finished() {
            break;
        }
        if let Some(np) = ros.param_update::<MatcherParams>() {
            if let Err(e) = c.m.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        c.take_rig(&mut bad);
        // Frames and events of this round in the order the capture wrote them (its
        // source timestamps): a COMPLETE finds its scan's last frames in, and the
        // next scan's first frames come after its START (continuous scanning).
        let mut round: Vec<(i64, Input)> = Vec::new();
        round.extend(
            take_all_stamped(&c.left, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(0, m))),
        );
        round.extend(
            take_all_stamped(&c.right, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Image(1, m))),
        );
        round.extend(
            take_all_stamped(&c.frame_info, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Info(m))),
        );
        round.extend(
            take_all_stamped(&c.events, &mut bad)
                .into_iter()
                .map(|(m, t)| (t, Input::Event(m))),
        );
        round.sort_by_key(|(t, _)| *t);
        busy |= !round.is_empty();
        let mut outs = Vec::new();
        for (_, input) in round {
            outs.extend(match input {
                Input::Image(side, img) => c.m.on_image(side, img),
                Input::Info(fi) => c.m.on_frame_info(fi),
                Input::Event(ev) => c.m.on_scan_event(ev),
            });
        }
        outs.extend(c.m.tick(Time::now()));
        for r in &c.m.reports[c.reported..] {
            eprintln!("[{name}] {r}");
        }
        c.reported = c.m.reports.len();
        ros.publish(outs)?;
        let m = &c.m;
        let managed_kv = lifecycle
            .as_ref()
            .map(|l| KeyValue::new(STATE_KEY, l.state().label()));
        ros.diagnostics(|| {
            let mut values = vec![KeyValue::new("undecodable samples", bad.to_string())];
            values.extend(managed_kv);
            m.status(&name, values)
        });
        if !busy {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    let linger = conf.as_ref().map_or(p.linger_s, |c| c.m.params.linger_s);
    match lifecycle.as_mut() {
        // A managed node answers `~/get_state` (finalized, after a shutdown)
        // while it lingers; no transition is available any more.
        Some(lc) => ros.linger_serving(linger, || {
            lc.serve(|_| CallbackReturn::Failure);
        }),
        None => ros.linger(linger),
    }
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), MatcherParams::NODE)
}
