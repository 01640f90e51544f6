//! `gan_refiner` node: rough flow plus textures to refined flow (see
//! `linematch_nodes::node::gan_refiner`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters and the model
//! and subscribes, activate starts refining, deactivate stops it (samples that
//! arrive meanwhile are dropped), cleanup unloads the model, shutdown exits.

use std::process::ExitCode;
use std::time::Duration;

use linematch_nodes::node::gan_refiner::{GanRefiner, RefinerParams};
use linematch_nodes::node::lifecycle::{Callback, CallbackReturn, State};
use linematch_nodes::node::lifecycle_services::{idle_status, LifecycleServices, STATE_KEY};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::ros::{exit_code, parse_managed_args, take_all, RosNode};
use linematch_nodes::node::{topics, Msg, NodeError};
use msgs::diagnostic_msgs::KeyValue;
use msgs::sensor_msgs::Image;
use ros2_client::Subscription;

/// What configure makes: the refiner (model loaded) and its subscriptions.
struct Configured {
    r: GanRefiner,
    tl: Subscription<Image>,
    tr: Subscription<Image>,
    rough: Subscription<Image>,
}

fn configure(ros: &mut RosNode, p: RefinerParams) -> Result<Configured, NodeError> {
    let r = GanRefiner::new(p)?;
    eprintln!("[{}] mode: {}", ros.name(), r.mode());
    let c = Configured {
        r,
        tl: ros.subscribe(topics::LEFT_TEXTURE)?,
        tr: ros.subscribe(topics::RIGHT_TEXTURE)?,
        rough: ros.subscribe(topics::FLOW_ROUGH)?,
    };
    ros.advertise(topics::FLOW_REFINED, &Msg::Image(Default::default()))?;
    Ok(c)
}

/// The node's lifecycle callbacks: configure (re)reads the parameters, with the
/// changes set meanwhile, and loads the model; a failing configure is an error
/// (rclcpp: an exception), so on_error drops what was made and the node is
/// unconfigured again.
fn on_transition(ros: &mut RosNode, conf: &mut Option<Configured>, cb: Callback) -> CallbackReturn {
    let name = ros.name().to_string();
    match cb {
        Callback::Configure => {
            match ros
                .current_params::<RefinerParams>()
                .and_then(|p| configure(ros, p))
            {
                Ok(c) => {
                    *conf = Some(c);
                    CallbackReturn::Success
                }
                Err(e) => {
                    eprintln!("[{name}] error: configure: {e}");
                    CallbackReturn::Error
                }
            }
        }
        Callback::Cleanup | Callback::Shutdown(_) | Callback::Error(_) => {
            *conf = None;
            CallbackReturn::Success
        }
        Callback::Activate | Callback::Deactivate => CallbackReturn::Success,
    }
}

fn run() -> Result<(), NodeError> {
    let Some((args, p, managed)) = parse_managed_args::<RefinerParams>(
        "GAN refiner: LineMatchGAN refinement of the rough flow (or a flagged pass-through)",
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
                    // Inactive: configured but not processing; what arrives is dropped.
                    if let Some(c) = conf.as_ref() {
                        for s in [&c.tl, &c.tr, &c.rough] {
                            busy |= !take_all(s, &mut bad).is_empty();
                        }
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
        if c.r.finished() {
            break;
        }
        if let Some(np) = ros.param_update::<RefinerParams>() {
            if let Err(e) = c.r.set_params(np) {
                eprintln!("[{name}] warning: parameter change not applied: {e}");
            }
        }
        for img in take_all(&c.tl, &mut bad) {
            busy = true;
            ros.publish(c.r.on_texture(0, img))?;
        }
        for img in take_all(&c.tr, &mut bad) {
            busy = true;
            ros.publish(c.r.on_texture(1, img))?;
        }
        for img in take_all(&c.rough, &mut bad) {
            busy = true;
            ros.publish(c.r.on_rough(img))?;
        }
        let (mode, done) = (c.r.mode(), c.r.scans_done());
        let r = &c.r;
        let managed_kv = lifecycle
            .as_ref()
            .map(|l| KeyValue::new(STATE_KEY, l.state().label()));
        ros.diagnostics(|| {
            let mut values = vec![
                KeyValue::new("mode", mode),
                KeyValue::new("flows published", done.to_string()),
            ];
            values.extend(managed_kv);
            r.drops.status(&name, values)
        });
        if !busy {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    let linger = conf.as_ref().map_or(p.linger_s, |c| c.r.params.linger_s);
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
    exit_code(run(), RefinerParams::NODE)
}
