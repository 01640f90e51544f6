//! `bag_recorder` node: records the suite's topics (or chosen ones) into an MCAP
//! bag (see `linematch_nodes::node::bag_recorder`).

use std::process::ExitCode;
use std::time::{Duration, Instant};

use linematch_nodes::node::bag_recorder::{recorded_topics, Recorder, RecorderParams};
use linematch_nodes::node::params::NodeParams;
use linematch_nodes::node::raw::{qos_from_desc, subscribe_raw};
use linematch_nodes::node::ros::{exit_code, parse_args, RosNode};
use linematch_nodes::node::NodeError;
use msgs::diagnostic_msgs::{DiagnosticStatus, KeyValue};

fn now_ns() -> u64 {
    u64::try_from(msgs::builtin_interfaces::Time::now().to_nanos()).unwrap_or(0)
}

fn run() -> Result<(), NodeError> {
    let Some((args, p)) = parse_args::<RecorderParams>(
        "Bag recorder: the suite's topics (or chosen ones) into an MCAP bag in the rosbag2 profile",
    )?
    else {
        return Ok(());
    };
    let mut ros = RosNode::new(&args, &p)?;
    let name = ros.name().to_string();
    let topics = recorded_topics(&p, |t| ros.resolve(t))?;
    let mut subs = Vec::new();
    for t in &topics {
        subs.push(subscribe_raw(
            &mut ros,
            &t.name,
            &t.type_name,
            &qos_from_desc(&t.qos),
        )?);
    }
    let mut rec = Recorder::new(p.clone(), topics)?;
    eprintln!(
        "[{name}] recording {} topics to {}",
        rec.topics().len(),
        p.output
    );
    let mut bad = 0u64;
    let mut done_at: Option<Instant> = None;
    let mut error = None;
    let mut stopping_since: Option<Instant> = None;
    'outer: loop {
        if ros.stopping() {
            // Asked to stop: the products of ended scans still on the way are
            // waited for (at most product_wait_s after the scan ended).
            let since = *stopping_since.get_or_insert_with(Instant::now);
            if rec.products_settled(now_ns()) || since.elapsed().as_secs_f64() >= p.product_wait_s {
                break;
            }
        }
        let mut busy = false;
        for (i, s) in subs.iter().enumerate() {
            for (cdr, source_ns) in s.take_raw(&mut bad) {
                busy = true;
                let now = now_ns();
                let publish = source_ns.and_then(|t| u64::try_from(t).ok()).unwrap_or(now);
                if let Err(e) = rec.on_message(i, &cdr, now, publish) {
                    error = Some(e);
                    break 'outer;
                }
            }
        }
        if rec.done(now_ns()) && done_at.is_none() {
            done_at = Some(Instant::now());
        }
        if done_at.is_some_and(|t| t.elapsed().as_secs_f64() >= p.linger_s) {
            break;
        }
        let (n, scans, short) = (
            rec.messages(),
            rec.scans_complete(),
            if rec.products_settled(now_ns()) {
                rec.missing().len()
            } else {
                0
            },
        );
        ros.diagnostics(|| DiagnosticStatus {
            level: if bad == 0 && short == 0 {
                DiagnosticStatus::OK
            } else {
                DiagnosticStatus::WARN
            },
            name: name.clone(),
            message: if short > 0 {
                format!("{short} scan(s) recorded without all their products")
            } else if bad == 0 {
                "recording".into()
            } else {
                format!("{bad} samples could not be taken")
            },
            hardware_id: "linematch".into(),
            values: vec![
                KeyValue::new("messages", n.to_string()),
                KeyValue::new("scans complete", scans.to_string()),
                KeyValue::new("scans missing products", short.to_string()),
                KeyValue::new("output", p.output.clone()),
            ],
        });
        if !busy {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    rec.close(&name)?;
    match error {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

fn main() -> ExitCode {
    exit_code(run(), RecorderParams::NODE)
}
