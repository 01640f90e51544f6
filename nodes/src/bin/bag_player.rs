//! `bag_player` node: publishes an MCAP bag's messages with their recorded timing
//! (see `linematch_nodes::node::bag_player`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::bag_player::{Player, PlayerParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::raw::{publisher_raw, publisher_raw_acked, qos_from_desc};
use linematch_nodes::node::ros::{exit_code, parse_args, RosNode};
use linematch_nodes::node::NodeError;
use msgs::diagnostic_msgs::KeyValue;

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<PlayerParams>("Bag player: publishes an MCAP bag's messages with their recorded timing, a rate factor or as fast as possible")? else {
        return Ok(());
    };
    let mut player = Player::new(p.clone())?;
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let mut pubs = Vec::new();
    for t in player.topics() {
        // rate 0: as fast as the subscribers keep up (each message acknowledged
        // by every matched reader before the next).
        let qos = qos_from_desc(&t.qos);
        pubs.push(if p.rate == 0.0 {
            publisher_raw_acked(&mut ros, &t.name, &t.type_name, &qos)?
        } else {
            publisher_raw(&mut ros, &t.name, &t.type_name, &qos)?
        });
    }
    eprintln!(
        "[{name}] playing {} messages on {} topics from {}",
        player.len(),
        pubs.len(),
        p.bag
    );
    let wait_start = Instant::now();
    // Like stereo_capture: wait on the subscribers of scan_events (every node of the
    // suite subscribes to it), or, for a bag without it, on every topic in all.
    let events = player
        .topics()
        .iter()
        .position(|t| t.name.ends_with("/scan_events"));
    while p.wait_for_subscribers > 0 && !ros.stopping() {
        let n: usize = match events {
            Some(i) => pubs[i].subscriptions(&ros.node),
            None => pubs.iter().map(|x| x.subscriptions(&ros.node)).sum(),
        };
        if n >= p.wait_for_subscribers as usize {
            break;
        }
        if wait_start.elapsed().as_secs_f64() > p.wait_timeout_s {
            eprintln!(
                "[{name}] warning: {n} of {} subscriptions after {} s; playing anyway",
                p.wait_for_subscribers, p.wait_timeout_s
            );
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    ros.pause_serving(p.start_delay_s, || {});
    let t0 = Instant::now();
    let mut published = 0u64;
    while !ros.stopping() && !player.finished() {
        let now = t0.elapsed().as_secs_f64();
        let r = player
            .next(now)
            .map(|(t, data)| (t, pubs[t].publish_raw(data)));
        match r {
            Some((_, Ok(()))) => published += 1,
            Some((t, Err(e))) => {
                let topic = player.topics()[t].name.clone();
                player
                    .drops
                    .drop(&name, "not published", format!("{topic}: {e}"));
            }
            None => std::thread::sleep(Duration::from_secs_f64(
                player.wait_s(now).clamp(0.0, 0.005),
            )),
        }
        ros.diagnostics(|| {
            player.drops.status(
                &name,
                vec![
                    KeyValue::new("published", published.to_string()),
                    KeyValue::new("bag", p.bag.clone()),
                ],
            )
        });
    }
    eprintln!(
        "[{name}] published {published} messages in {:.2} s",
        t0.elapsed().as_secs_f64()
    );
    ros.linger(p.linger_s);
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), PlayerParams::NODE)
}
