//! `bag_player` node: publishes an MCAP bag's messages with their recorded timing
//! (see `linematch_nodes::node::bag_player`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::bag_player::{Player, PlayerParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::raw::{publisher_raw, publisher_raw_acked, qos_from_desc};
use linematch_nodes::node::ros::{exit_code, parse_args, RosNode};
use linematch_nodes::node::{topics, NodeError};
use msgs::builtin_interfaces::Time;
use msgs::diagnostic_msgs::KeyValue;
use msgs::rosgraph_msgs::Clock;

/// `/clock` at `clock_hz` (when on): the publisher and when it is next due.
struct ClockOut {
    publisher: ros2_client::Publisher<Clock>,
    period: Duration,
    next: Instant,
}

impl ClockOut {
    fn send(&self, ns: u64, name: &str) {
        let clock = Time::from_nanos(i64::try_from(ns).unwrap_or(i64::MAX));
        if let Err(e) = self.publisher.publish(Clock { clock }) {
            eprintln!("[{name}] warning: /clock: {e:?}");
        }
    }

    /// Publishes the time when the period has come round.
    fn tick(&mut self, ns: u64, name: &str) {
        let now = Instant::now();
        if now >= self.next {
            self.send(ns, name);
            self.next += self.period;
            if self.next < now {
                self.next = now + self.period;
            }
        }
    }
}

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
    // As `ros2 bag play --clock HZ --clock-topics-all` (rclcpp::ClockQoS).
    let mut clock = if p.clock_hz > 0.0 {
        Some(ClockOut {
            publisher: ros.publisher::<Clock>(topics::CLOCK)?,
            period: Duration::from_secs_f64(1.0 / p.clock_hz),
            next: Instant::now(),
        })
    } else {
        None
    };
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
        if let Some(c) = &mut clock {
            c.tick(player.clock_ns(0.0), &name);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Before the first message /clock holds the bag's start (rosbag2's paused clock).
    ros.pause_serving(p.start_delay_s, || {
        if let Some(c) = &mut clock {
            c.tick(player.clock_ns(0.0), &name);
        }
    });
    let t0 = Instant::now();
    let mut published = 0u64;
    while !ros.stopping() && !player.finished() {
        let now = t0.elapsed().as_secs_f64();
        let r = player.next_stamped(now).map(|(t, log_ns, data)| {
            // The bag's time immediately before each message (--clock-topics-all).
            if let Some(c) = &clock {
                c.send(log_ns, &name);
            }
            (t, pubs[t].publish_raw(data))
        });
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
        if let Some(c) = &mut clock {
            c.tick(player.clock_ns(t0.elapsed().as_secs_f64()), &name);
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
    // The clock stays at the bag's end while the player lingers.
    let end = player.clock_ns(t0.elapsed().as_secs_f64());
    ros.linger_serving(p.linger_s, || {
        if let Some(c) = &mut clock {
            c.tick(end, &name);
        }
    });
    Ok(())
}

fn main() -> ExitCode {
    exit_code(run(), PlayerParams::NODE)
}
