//! `bag_player`: publishes a bag's messages with their recorded timing (or a rate
//! factor, or as fast as possible), with a topic filter, remapping and looping. The
//! logic is DDS-free: [`Player::next`] hands out the next due message for a time
//! passed in; the executable (`nodes/src/bin/bag_player.rs`) publishes it.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use super::params::{NodeParams, ParamSpec, Range};
use super::{Drops, NodeError};

/// Parameters of `bag_player`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlayerParams {
    pub bag: String,
    pub rate: f64,
    pub topics: String,
    pub remap: String,
    #[serde(rename = "loop")]
    pub looping: bool,
    pub wait_for_subscribers: u32,
    pub wait_timeout_s: f64,
    pub start_delay_s: f64,
    pub linger_s: f64,
    pub clock_hz: f64,
}

impl Default for PlayerParams {
    fn default() -> Self {
        PlayerParams {
            bag: String::new(),
            rate: 1.0,
            topics: String::new(),
            remap: String::new(),
            looping: false,
            wait_for_subscribers: 0,
            wait_timeout_s: 30.0,
            start_delay_s: 0.5,
            linger_s: 1.0,
            clock_hz: 0.0,
        }
    }
}

impl NodeParams for PlayerParams {
    const NODE: &'static str = "bag_player";
    fn specs() -> &'static [ParamSpec] {
        const S: &[ParamSpec] = &[
            ParamSpec { name: "bag", description: "MCAP bag to play (rosbag2 profile)", unit: "path", range: Range::Any },
            ParamSpec { name: "rate", description: "rate factor on the recorded timing (1 = original, 2 = twice as fast); 0 = as fast as the subscribers keep up (each message waits for every matched reader's acknowledgement)", unit: "1", range: Range::Num(0.0, 1000.0) },
            ParamSpec { name: "topics", description: "comma-separated topics of the bag to play; empty = all", unit: "-", range: Range::Any },
            ParamSpec { name: "remap", description: "comma-separated FROM:=TO renames of the bag's (absolute) topics", unit: "-", range: Range::Any },
            ParamSpec { name: "loop", description: "start over at the end", unit: "bool", range: Range::Any },
            ParamSpec { name: "wait_for_subscribers", description: "before playing, wait until the bag's scan_events topic has this many subscribers (a bag without it: its topics in all)", unit: "1", range: Range::Num(0.0, 1e6) },
            ParamSpec { name: "wait_timeout_s", description: "longest wait for subscribers before playing anyway", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "start_delay_s", description: "pause after creating the publishers (discovery) and before the first message", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "linger_s", description: "time to keep running after the last message so reliable messages are delivered", unit: "s", range: Range::Num(0.0, 3600.0) },
            ParamSpec { name: "clock_hz", description: "publish the bag's time on /clock (rosgraph_msgs/Clock) at this rate and immediately before each message, as `ros2 bag play --clock 40 --clock-topics-all`, for nodes with use_sim_time:=true; 0 = no /clock (rosbag2's default); 40 = `--clock` without a value", unit: "Hz", range: Range::Num(0.0, 10000.0) },
        ];
        S
    }
}

/// A topic the player publishes.
#[derive(Clone, Debug, PartialEq)]
pub struct PlayedTopic {
    /// Name published on (after remapping).
    pub name: String,
    pub type_name: String,
    pub qos: bag::QosDesc,
}

/// The player's logic.
pub struct Player {
    pub params: PlayerParams,
    bag: bag::Bag,
    /// Per bag topic: its index among [`Player::topics`], or `None` when not played.
    map: Vec<Option<usize>>,
    topics: Vec<PlayedTopic>,
    order: Vec<usize>,
    schedule: bag::Schedule,
    /// The playback clock ([`Player::clock_ns`]).
    clock: PlayClock,
    pub drops: Drops,
}

/// Where the replay is in the bag's time: the last message handed out (its log
/// time, when, and the log time of the one after it).
#[derive(Clone, Copy, Debug, Default)]
struct PlayClock {
    last: Option<(u64, f64)>,
    next_ns: Option<u64>,
    /// The first played message's log time, and the latest.
    first_ns: u64,
    end_ns: u64,
}

impl Player {
    /// Opens the bag and plans the replay. A bag that is missing, not MCAP or holds
    /// no readable message is an error; a damaged tail is a warning (what is
    /// readable plays); topics whose messages cannot be decoded are skipped with
    /// the reason.
    pub fn new(params: PlayerParams) -> Result<Player, NodeError> {
        if params.bag.is_empty() {
            return Err(NodeError::param("bag", "no bag file given"));
        }
        let bag = bag::Bag::open_nonempty(std::path::Path::new(&params.bag))
            .map_err(|e| NodeError::param("bag", e.to_string()))?;
        let mut drops = Drops::default();
        if let Some(d) = &bag.damage {
            eprintln!(
                "[bag_player] warning: {}: {d}; playing the {} readable messages",
                params.bag,
                bag.messages.len()
            );
        }
        let filter: Vec<&str> = params
            .topics
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect();
        let mut remap = HashMap::new();
        for r in params
            .remap
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
        {
            let (a, b) = r
                .split_once(":=")
                .ok_or_else(|| NodeError::param("remap", format!("`{r}`: expected FROM:=TO")))?;
            remap.insert(a.trim().to_string(), b.trim().to_string());
        }
        for f in &filter {
            if bag.topic(f).is_none() {
                return Err(NodeError::param(
                    "topics",
                    format!(
                        "the bag has no topic `{f}` (it has: {})",
                        bag.topics
                            .iter()
                            .map(|t| t.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                ));
            }
        }
        let mut topics = Vec::new();
        let mut map = Vec::new();
        for t in &bag.topics {
            let wanted = filter.is_empty() || filter.contains(&t.name.as_str());
            if !wanted {
                map.push(None);
                continue;
            }
            if let Some(u) = &t.unusable {
                eprintln!(
                    "[bag_player] warning: skipping topic {} ({} messages): {u}",
                    t.name, t.count
                );
                map.push(None);
                continue;
            }
            map.push(Some(topics.len()));
            let recorded = t
                .qos
                .first()
                .cloned()
                .unwrap_or_else(|| bag::QosDesc::reliable(64));
            let name = remap
                .get(&t.name)
                .cloned()
                .unwrap_or_else(|| t.name.clone());
            topics.push(PlayedTopic {
                qos: super::qos::played_qos(&name, &recorded),
                name,
                type_name: t.type_name.clone(),
            });
        }
        let mut order = Vec::new();
        for (i, m) in bag.messages.iter().enumerate() {
            match map.get(m.topic).copied().flatten() {
                Some(_) => order.push(i),
                None => {
                    let t = &bag.topics[m.topic];
                    if t.unusable.is_some()
                        && (filter.is_empty() || filter.contains(&t.name.as_str()))
                    {
                        drops.quiet = true;
                        drops.drop("bag_player", "undecodable topic", &t.name);
                        drops.quiet = false;
                    }
                }
            }
        }
        if order.is_empty() {
            return Err(NodeError::param(
                "bag",
                format!(
                    "{}: no message left to play (topics filtered out or not decodable)",
                    params.bag
                ),
            ));
        }
        let times: Vec<u64> = order.iter().map(|&i| bag.messages[i].log_time_ns).collect();
        let pace = if params.rate > 0.0 {
            bag::Pace::Rate(params.rate)
        } else {
            bag::Pace::AsFastAsPossible
        };
        let schedule = bag::Schedule::new(&times, pace, params.looping);
        Ok(Player {
            params,
            bag,
            map,
            topics,
            order,
            schedule,
            clock: PlayClock {
                first_ns: times.first().copied().unwrap_or(0),
                end_ns: times.iter().copied().max().unwrap_or(0),
                ..PlayClock::default()
            },
            drops,
        })
    }

    /// The topics played (index = the first value [`Player::next`] returns).
    pub fn topics(&self) -> &[PlayedTopic] {
        &self.topics
    }

    /// The bag.
    pub fn bag(&self) -> &bag::Bag {
        &self.bag
    }

    /// The next message due at `now_s` (seconds on a monotonic clock): its played
    /// topic's index and its CDR payload.
    pub fn next(&mut self, now_s: f64) -> Option<(usize, &[u8])> {
        self.next_stamped(now_s).map(|(t, _, d)| (t, d))
    }

    /// [`Player::next`] with the message's log time (ns, the bag's time).
    pub fn next_stamped(&mut self, now_s: f64) -> Option<(usize, u64, &[u8])> {
        let k = self.schedule.next_due(now_s)?;
        let log = |i: usize| self.bag.messages[self.order[i]].log_time_ns;
        let this_ns = log(k);
        let after = if k + 1 < self.order.len() {
            Some(log(k + 1))
        } else if self.params.looping {
            Some(log(0))
        } else {
            None
        };
        self.clock.last = Some((this_ns, now_s));
        self.clock.next_ns = after;
        let m = &self.bag.messages[self.order[k]];
        let t = self.map[m.topic]?;
        Some((t, this_ns, &m.data))
    }

    /// The bag's time at `now_s` (ns since the epoch, as the bag recorded it),
    /// what `/clock` carries, as rosbag2's player clock runs: the first
    /// message's time until it is played; then the last played message's time
    /// advanced by the wall time since, times the rate, but never past the next
    /// message's time (the clock does not run ahead of a late message) nor past
    /// the bag's end; with rate 0 (as fast as possible) the last played
    /// message's time. A loop starts the clock over at the bag's start.
    pub fn clock_ns(&self, now_s: f64) -> u64 {
        let Some((last_ns, at_s)) = self.clock.last else {
            return self.clock.first_ns;
        };
        if self.params.rate <= 0.0 {
            return last_ns;
        }
        let end = self.clock.end_ns;
        // The next message comes later in the bag (a looped bag's first does not).
        let cap = self
            .clock
            .next_ns
            .filter(|n| *n >= last_ns)
            .unwrap_or(end)
            .min(end);
        let ahead_ns = ((now_s - at_s).max(0.0) * self.params.rate * 1e9) as u64;
        last_ns.saturating_add(ahead_ns).min(cap.max(last_ns))
    }

    /// Seconds until the next message is due.
    pub fn wait_s(&self, now_s: f64) -> f64 {
        self.schedule.wait_s(now_s)
    }

    /// Whether the replay is over (never when looping).
    pub fn finished(&self) -> bool {
        self.schedule.finished()
    }

    /// Messages in one pass.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }
}
