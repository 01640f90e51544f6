//! `bag_player` node: publishes an MCAP bag's messages with their recorded timing
//! (see `linematch_nodes::node::bag_player`). With `--managed` a lifecycle node
//! (docs/nodes.md, "Lifecycle"): configure loads the parameters, opens the bag
//! and advertises its topics (and `/clock`), activate plays (the first time
//! after waiting for subscribers and `start_delay_s`), deactivate pauses the
//! replay where it is (as `ros2 bag play`'s pause; `/clock` stays at the
//! paused time), a later activate resumes it, cleanup closes the bag, shutdown
//! exits.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::bag_player::{Player, PlayerParams};
use linematch_nodes::node::dds::exit_code;
use linematch_nodes::node::dds::qos_from_desc;
use linematch_nodes::node::lifecycle_services::LifecycleServices;
use linematch_nodes::node::managed::{self, state_kv, ManagedNode, Round};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::raw::{publisher_raw, publisher_raw_acked, RawPublisher};
use linematch_nodes::node::ros::RosNode;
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

/// Where the replay is: waiting for subscribers (since), in the start delay
/// (until), or playing.
#[derive(Clone, Copy, Debug)]
enum Phase {
    Waiting(Instant),
    Delay(Instant),
    Playing,
}

/// What configure makes: the bag, its publishers, and the replay's position.
struct Configured {
    player: Player,
    pubs: Vec<Box<dyn RawPublisher>>,
    clock: Option<ClockOut>,
    /// The scan_events topic, whose subscribers are waited for.
    events: Option<usize>,
    phase: Option<Phase>,
    /// Play time before the last activation, and when that began.
    played_s: f64,
    resumed: Option<Instant>,
    published: u64,
}

impl Configured {
    /// Seconds of replay so far (frozen while inactive).
    fn play_s(&self) -> f64 {
        self.played_s + self.resumed.map_or(0.0, |t| t.elapsed().as_secs_f64())
    }

    fn tick_clock(&mut self, name: &str) {
        let ns = match self.phase {
            Some(Phase::Playing) => self.player.clock_ns(self.play_s()),
            // Before the first message /clock holds the bag's start (rosbag2's paused clock).
            _ => self.player.clock_ns(0.0),
        };
        if let Some(c) = &mut self.clock {
            c.tick(ns, name);
        }
    }
}

impl ManagedNode for Configured {
    type Params = PlayerParams;
    const ABOUT: &'static str = "Bag player: publishes an MCAP bag's messages with their recorded timing, a rate factor or as fast as possible";

    fn configure(ros: &mut RosNode, p: PlayerParams) -> Result<Configured, NodeError> {
        let player = Player::new(p.clone())?;
        let mut pubs = Vec::new();
        for t in player.topics() {
            // rate 0: as fast as the subscribers keep up (each message acknowledged
            // by every matched reader before the next).
            let qos = qos_from_desc(&t.qos);
            pubs.push(if p.rate == 0.0 {
                publisher_raw_acked(ros, &t.name, &t.type_name, &qos)?
            } else {
                publisher_raw(ros, &t.name, &t.type_name, &qos)?
            });
        }
        // As `ros2 bag play --clock HZ --clock-topics-all` (rclcpp::ClockQoS).
        let clock = if p.clock_hz > 0.0 {
            Some(ClockOut {
                publisher: ros.publisher::<Clock>(topics::CLOCK)?,
                period: Duration::from_secs_f64(1.0 / p.clock_hz),
                next: Instant::now(),
            })
        } else {
            None
        };
        eprintln!(
            "[{}] playing {} messages on {} topics from {}",
            ros.name(),
            player.len(),
            pubs.len(),
            p.bag
        );
        // Like stereo_capture: wait on the subscribers of scan_events (every node of
        // the suite subscribes to it), or, for a bag without it, on every topic in all.
        let events = player
            .topics()
            .iter()
            .position(|t| t.name.ends_with("/scan_events"));
        Ok(Configured {
            player,
            pubs,
            clock,
            events,
            phase: None,
            played_s: 0.0,
            resumed: None,
            published: 0,
        })
    }

    fn activate(&mut self, _ros: &mut RosNode) -> Result<(), NodeError> {
        match self.phase {
            None => self.phase = Some(Phase::Waiting(Instant::now())),
            Some(Phase::Playing) => self.resumed = Some(Instant::now()),
            Some(_) => {}
        }
        Ok(())
    }

    /// Pauses the replay where it is.
    fn deactivate(&mut self, _ros: &mut RosNode) -> Result<(), NodeError> {
        self.played_s = self.play_s();
        self.resumed = None;
        Ok(())
    }

    /// Paused: `/clock` stays where the replay is.
    fn idle(&mut self, ros: &mut RosNode) -> bool {
        let name = ros.name().to_string();
        self.tick_clock(&name);
        false
    }

    fn step(
        &mut self,
        ros: &mut RosNode,
        lifecycle: Option<&mut LifecycleServices>,
    ) -> Result<Round, NodeError> {
        let name = ros.name().to_string();
        let p = &self.player.params;
        match self.phase {
            Some(Phase::Waiting(since)) => {
                let n: usize = match self.events {
                    Some(i) => self.pubs[i].subscriptions(&ros.node),
                    None => self.pubs.iter().map(|x| x.subscriptions(&ros.node)).sum(),
                };
                let timed_out = since.elapsed().as_secs_f64() > p.wait_timeout_s;
                if timed_out {
                    eprintln!(
                        "[{name}] warning: {n} of {} subscriptions after {} s; playing anyway",
                        p.wait_for_subscribers, p.wait_timeout_s
                    );
                }
                if p.wait_for_subscribers == 0 || n >= p.wait_for_subscribers as usize || timed_out
                {
                    let delay = Duration::from_secs_f64(p.start_delay_s.max(0.0));
                    self.phase = Some(Phase::Delay(Instant::now() + delay));
                }
                self.tick_clock(&name);
                std::thread::sleep(Duration::from_millis(10));
                return Ok(Round::Idle);
            }
            Some(Phase::Delay(until)) => {
                let now = Instant::now();
                if now >= until {
                    self.phase = Some(Phase::Playing);
                    self.resumed = Some(now);
                } else {
                    // The player paces itself (no wake sources): until the
                    // delay ends, at most 10 ms (its /clock ticks meanwhile).
                    std::thread::sleep((until - now).min(Duration::from_millis(10)));
                }
                self.tick_clock(&name);
                return Ok(Round::Idle);
            }
            Some(Phase::Playing) | None => {}
        }
        if self.player.finished() {
            let secs = self.play_s();
            eprintln!(
                "[{name}] published {} messages in {secs:.2} s",
                self.published
            );
            // The clock stays at the bag's end while the player lingers.
            let end = self.player.clock_ns(secs);
            let clock = &mut self.clock;
            ros.linger_serving(self.player.params.linger_s, || {
                if let Some(c) = clock.as_mut() {
                    c.tick(end, &name);
                }
            });
            return Ok(Round::DoneLingered);
        }
        let now = self.play_s();
        let clock = &self.clock;
        let pubs = &self.pubs;
        let r = self.player.next_stamped(now).map(|(t, log_ns, data)| {
            // The bag's time immediately before each message (--clock-topics-all).
            if let Some(c) = clock {
                c.send(log_ns, &name);
            }
            (t, pubs[t].publish_raw(data))
        });
        let busy = match r {
            Some((_, Ok(()))) => {
                self.published += 1;
                true
            }
            Some((t, Err(e))) => {
                let topic = self.player.topics()[t].name.clone();
                self.player
                    .drops
                    .drop(&name, "not published", format!("{topic}: {e}"));
                true
            }
            None => {
                std::thread::sleep(Duration::from_secs_f64(
                    self.player.wait_s(now).clamp(0.0, 0.005),
                ));
                false
            }
        };
        self.tick_clock(&name);
        let (published, bag) = (self.published, self.player.params.bag.clone());
        let player = &self.player;
        let managed_kv = state_kv(&lifecycle);
        ros.diagnostics(|| {
            let mut values = vec![
                KeyValue::new("published", published.to_string()),
                KeyValue::new("bag", bag),
            ];
            values.extend(managed_kv);
            player.drops.status(&name, values)
        });
        Ok(Round::busy(busy))
    }

    fn linger_s(&self) -> f64 {
        self.player.params.linger_s
    }

    fn linger_of(p: &PlayerParams) -> f64 {
        p.linger_s
    }
}

fn main() -> ExitCode {
    exit_code(managed::run::<Configured>(), PlayerParams::NODE)
}
