//! `linematch bench transport`: full-size mono8 stereo frames over DDS (RustDDS
//! through ros2-client, the suite's QoS for `left/image_raw` and
//! `right/image_raw`) from a publisher to a subscriber in two DDS participants on
//! loopback, paced at each given rate: pairs delivered, drops, latency (receive
//! time − header stamp) and throughput, beside memcpy of the same frames in the
//! same run (the ceiling for anything that touches every frame once), and beside
//! the in-process hand-off of `scanner_container` (frames moved through its
//! bounded channel to another thread) at the same rates.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use clap::Args;
use msgs::builtin_interfaces::Time;
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::RosMessage;
use ros2_client::{Context, ContextOptions, NodeName, NodeOptions};

use linematch_nodes::node::dds::{qos_for, topic_name};
use linematch_nodes::node::topics;

#[derive(Args, Debug)]
pub struct BenchTransportArgs {
    /// Pair rates to measure (frame pairs per second, i.e. per camera).
    #[arg(long, value_delimiter = ',', default_value = "30,60,120")]
    pub fps: Vec<f64>,
    /// Seconds of frames per rate.
    #[arg(long, default_value_t = 3.0)]
    pub seconds: f64,
    /// Frame size (default: the rig's 1328×1048).
    #[arg(long, default_value_t = 1328)]
    pub width: u32,
    #[arg(long, default_value_t = 1048)]
    pub height: u32,
    /// ROS domain of the benchmark (its own, so a running suite is not disturbed).
    #[arg(long, default_value_t = 42)]
    pub domain: u16,
}

fn now_ns() -> i64 {
    Time::now().to_nanos()
}

fn percentile(v: &mut [f64], p: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * p).round() as usize]
}

pub fn run(a: BenchTransportArgs) -> anyhow::Result<()> {
    let (w, h) = (a.width, a.height);
    let frame = (w * h) as usize;
    // memcpy ceiling of the same frames, same run.
    let src = vec![7u8; frame];
    let mut dst = vec![0u8; frame];
    let t0 = Instant::now();
    let mut copies = 0u64;
    while t0.elapsed().as_secs_f64() < 1.0 {
        dst.copy_from_slice(&src);
        std::hint::black_box(&mut dst);
        copies += 1;
    }
    let memcpy_fps = copies as f64 / t0.elapsed().as_secs_f64();
    println!("transport benchmark: {w}x{h} mono8 ({:.2} MB) stereo frames, RustDDS on loopback, QoS of left/right image_raw (reliable, keep last 64), {:.1} s per rate", frame as f64 / 1e6, a.seconds);
    println!(
        "  memcpy of a frame, one core: {memcpy_fps:.0} frames/s ({:.1} GB/s)",
        memcpy_fps * frame as f64 / 1e9
    );
    println!("  {}", linematch_nodes::node::dds::socket_limit_line());
    println!(
        "  {:>8} {:>8} {:>10} {:>8} {:>10} {:>10} {:>10} {:>10} {:>11}",
        "pairs/s",
        "sent",
        "received",
        "dropped",
        "got fps",
        "lat p50",
        "lat p95",
        "lat max",
        "vs memcpy"
    );
    for fps in &a.fps {
        let ctx_pub = Context::with_options(ContextOptions::new().domain_id(a.domain))
            .map_err(|e| anyhow!("{e:?}"))?;
        let ctx_sub = Context::with_options(ContextOptions::new().domain_id(a.domain))
            .map_err(|e| anyhow!("{e:?}"))?;
        let mut np = ctx_pub
            .new_node(
                NodeName::new("/bench", "pub").map_err(|e| anyhow!("{e:?}"))?,
                NodeOptions::new(),
            )
            .map_err(|e| anyhow!("{e:?}"))?;
        let mut ns = ctx_sub
            .new_node(
                NodeName::new("/bench", "sub").map_err(|e| anyhow!("{e:?}"))?,
                NodeOptions::new(),
            )
            .map_err(|e| anyhow!("{e:?}"))?;
        let mut pubs = Vec::new();
        let mut subs = Vec::new();
        for t in [topics::LEFT_IMAGE, topics::RIGHT_IMAGE] {
            let name = topic_name(&format!("/bench/{t}"))?;
            let tp = np
                .create_topic(&name, Image::message_type_name(), &qos_for(t))
                .map_err(|e| anyhow!("{e:?}"))?;
            let ts = ns
                .create_topic(&name, Image::message_type_name(), &qos_for(t))
                .map_err(|e| anyhow!("{e:?}"))?;
            pubs.push(
                np.create_publisher::<Image>(&tp, None)
                    .map_err(|e| anyhow!("{e:?}"))?,
            );
            subs.push(
                ns.create_subscription::<Image>(&ts, None)
                    .map_err(|e| anyhow!("{e:?}"))?,
            );
        }
        // Discovery.
        let t0 = Instant::now();
        while pubs.iter().any(|p| p.get_subscription_count(&np) == 0)
            && t0.elapsed() < Duration::from_secs(10)
        {
            std::thread::sleep(Duration::from_millis(20));
        }
        let done = Arc::new(AtomicBool::new(false));
        let d2 = done.clone();
        let reader = std::thread::spawn(move || {
            let mut lat_ms = Vec::new();
            let mut got = [0u64; 2];
            let mut idle_since: Option<Instant> = None;
            loop {
                let mut any = false;
                for (i, s) in subs.iter().enumerate() {
                    while let Ok(Some((img, _))) = s.take() {
                        lat_ms.push((now_ns() - img.header.stamp.to_nanos()) as f64 / 1e6);
                        got[i] += 1;
                        any = true;
                    }
                }
                if any {
                    idle_since = None;
                } else if d2.load(Ordering::SeqCst) {
                    let t = *idle_since.get_or_insert_with(Instant::now);
                    if t.elapsed() > Duration::from_millis(1500) {
                        break;
                    }
                }
                if !any {
                    std::thread::sleep(Duration::from_micros(200));
                }
            }
            (got, lat_ms)
        });
        let n = (fps * a.seconds).round() as u64;
        let period = Duration::from_secs_f64(1.0 / fps);
        let mut next = Instant::now();
        let started = Instant::now();
        for k in 0..n {
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            let stamp = Time::now();
            for (i, p) in pubs.iter().enumerate() {
                if let Err(e) = p.publish(test_frame(k, i, w, h, stamp)) {
                    eprintln!("publish: {e:?}");
                }
            }
        }
        let pub_s = started.elapsed().as_secs_f64();
        done.store(true, Ordering::SeqCst);
        let (got, mut lat) = reader
            .join()
            .map_err(|_| anyhow!("reader thread panicked"))?;
        let sent = 2 * n;
        let received = got[0] + got[1];
        let got_fps = received as f64 / 2.0 / pub_s;
        println!(
            "  {fps:8.1} {sent:8} {received:10} {:8} {got_fps:10.1} {:9.1}ms {:9.1}ms {:9.1}ms {:10.3}x{}",
            sent.saturating_sub(received),
            percentile(&mut lat, 0.5),
            percentile(&mut lat, 0.95),
            percentile(&mut lat, 1.0),
            2.0 * got_fps / memcpy_fps,
            if pub_s > a.seconds * 1.1 { format!("   (publishing took {pub_s:.1} s: the writer blocked)") } else { String::new() }
        );
        drop(np);
        drop(ns);
    }
    println!("('vs memcpy' = frames/s delivered over frames/s memcpy copies; latency = receive time − header stamp, same clock)");
    println!("  in-process hand-off (scanner_container: frames moved through a bounded channel to another thread, no serialisation, no copy):");
    for fps in &a.fps {
        let (sent, received, mut lat) = in_process(*fps, a.seconds, w, h);
        println!(
            "  {fps:8.1} {sent:8} {received:10} {:8} {:>10} {:9.3}ms {:9.3}ms {:9.3}ms",
            sent.saturating_sub(received),
            "",
            percentile(&mut lat, 0.5),
            percentile(&mut lat, 0.95),
            percentile(&mut lat, 1.0),
        );
    }
    Ok(())
}

/// The same paced stereo frames through `scanner_container`'s channel
/// (`std::sync::mpsc::sync_channel`, its default depth) to a reader thread:
/// (sent, received, latencies in ms).
fn in_process(fps: f64, seconds: f64, w: u32, h: u32) -> (u64, u64, Vec<f64>) {
    let depth = linematch_nodes::node::container::ContainerParams::default().channel_depth;
    let (tx, rx) = std::sync::mpsc::sync_channel::<Vec<Image>>(depth as usize);
    let reader = std::thread::spawn(move || {
        let mut lat_ms = Vec::new();
        let mut got = 0u64;
        for pair in rx {
            for img in pair {
                lat_ms.push((now_ns() - img.header.stamp.to_nanos()) as f64 / 1e6);
                std::hint::black_box(&img.data);
                got += 1;
            }
        }
        (got, lat_ms)
    });
    let n = (fps * seconds).round() as u64;
    let period = Duration::from_secs_f64(1.0 / fps);
    let mut next = Instant::now();
    for k in 0..n {
        let now = Instant::now();
        if now < next {
            std::thread::sleep(next - now);
        }
        next += period;
        let stamp = Time::now();
        let pair: Vec<Image> = (0..2).map(|i| test_frame(k, i, w, h, stamp)).collect();
        if tx.send(pair).is_err() {
            break;
        }
    }
    drop(tx);
    let (got, lat) = reader.join().unwrap_or_default();
    (2 * n, got, lat)
}

/// Frame `k` of camera `i`: black with one bright pixel (so no two are equal).
fn test_frame(k: u64, i: usize, w: u32, h: u32, stamp: Time) -> Image {
    let frame = (w * h) as usize;
    let mut data = vec![0u8; frame];
    data[(k as usize * 13 + i) % frame] = 255;
    Image {
        header: Header::new(stamp, "bench"),
        height: h,
        width: w,
        encoding: "mono8".into(),
        is_bigendian: 0,
        step: w,
        data,
    }
}
