//! `linematch bench products`: delivery of large scan products (a full-size
//! `flow/rough` is 1328×1048×8 B = 11.1 MB) between two DDS participants while a
//! third streams full-size frame pairs to the second, as in the suite during
//! back-to-back scans: products sent and received, their delivery time (receive
//! − header stamp), beside the same products with no frames streaming (same run).
//! Three participants in one process; the suite's QoS for every topic.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::anyhow;
use clap::Args;
use msgs::builtin_interfaces::Time;
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::RosMessage;
use ros2_client::{Context, ContextOptions, Node, NodeName, NodeOptions, Publisher, Subscription};

use linematch_nodes::node::dds::{qos_for, topic_name};
use linematch_nodes::node::topics;
use linematch_nodes::node::wake::{Wake, IDLE_WAIT};

#[derive(Args, Debug)]
pub struct BenchProductsArgs {
    /// Frame pairs per second streamed beside the products (0 = none).
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Products to send per run.
    #[arg(long, default_value_t = 4)]
    pub products: u32,
    /// Seconds between products.
    #[arg(long, default_value_t = 2.0)]
    pub period_s: f64,
    /// Product width × height (32FC2: 8 bytes per pixel); default the full-size flow.
    #[arg(long, default_value_t = 1328)]
    pub width: u32,
    #[arg(long, default_value_t = 1048)]
    pub height: u32,
    /// Longest wait for a product after the last was sent, s.
    #[arg(long, default_value_t = 30.0)]
    pub wait_s: f64,
    /// Stream the frames into the products' receiver instead of their sender,
    /// as they reach a reader outside `scanner_container` that records or
    /// shows both (frames from the capture's participant, products from
    /// another).
    #[arg(long)]
    pub frames_into_receiver: bool,
    /// ROS domain of the benchmark.
    #[arg(long, default_value_t = 45)]
    pub domain: u16,
}

fn node(ctx: &Context, name: &str) -> anyhow::Result<Node> {
    ctx.new_node(
        NodeName::new("/bench", name).map_err(|e| anyhow!("{e:?}"))?,
        NodeOptions::new(),
    )
    .map_err(|e| anyhow!("{e:?}"))
}

fn image_topic(n: &mut Node, t: &str) -> anyhow::Result<ros2_client::dds::rustdds::Topic> {
    let name = topic_name(&format!("/bench/{t}"))?;
    n.create_topic(&name, Image::message_type_name(), &qos_for(t))
        .map_err(|e| anyhow!("{e:?}"))
}

fn image_pub(n: &mut Node, t: &str) -> anyhow::Result<Publisher<Image>> {
    let topic = image_topic(n, t)?;
    n.create_publisher::<Image>(&topic, None)
        .map_err(|e| anyhow!("{e:?}"))
}

fn image_sub(n: &mut Node, t: &str) -> anyhow::Result<Subscription<Image>> {
    let topic = image_topic(n, t)?;
    n.create_subscription::<Image>(&topic, None)
        .map_err(|e| anyhow!("{e:?}"))
}

/// One run: products delivered (delivery seconds each, `None` = never), frames
/// the middle participant took.
fn run_once(a: &BenchProductsArgs, fps: f64) -> anyhow::Result<(Vec<Option<f64>>, u64)> {
    let cam_ctx = Context::with_options(ContextOptions::new().domain_id(a.domain))
        .map_err(|e| anyhow!("{e:?}"))?;
    let mid_ctx = Context::with_options(ContextOptions::new().domain_id(a.domain))
        .map_err(|e| anyhow!("{e:?}"))?;
    let end_ctx = Context::with_options(ContextOptions::new().domain_id(a.domain))
        .map_err(|e| anyhow!("{e:?}"))?;
    let mut cam = node(&cam_ctx, "camera")?;
    let mut mid = node(&mid_ctx, "matcher")?;
    let mut end = node(&end_ctx, "refiner")?;
    let frame_pubs = [
        image_pub(&mut cam, topics::LEFT_IMAGE)?,
        image_pub(&mut cam, topics::RIGHT_IMAGE)?,
    ];
    // Taken on the middle's thread either way; only the participant differs.
    let frames_into = if a.frames_into_receiver {
        &mut end
    } else {
        &mut mid
    };
    let frame_subs = [
        image_sub(frames_into, topics::LEFT_IMAGE)?,
        image_sub(frames_into, topics::RIGHT_IMAGE)?,
    ];
    let product_pub = image_pub(&mut mid, topics::FLOW_ROUGH)?;
    let mut product_sub = image_sub(&mut end, topics::FLOW_ROUGH)?;
    let t0 = Instant::now();
    while (frame_pubs
        .iter()
        .any(|p| p.get_subscription_count(&cam) == 0)
        || product_pub.get_subscription_count(&mid) == 0)
        && t0.elapsed() < Duration::from_secs(10)
    {
        std::thread::sleep(Duration::from_millis(20));
    }
    let (w, h) = (a.width, a.height);
    let stop = Arc::new(AtomicBool::new(false));
    // The camera: frame pairs at `fps` until stopped.
    let s = stop.clone();
    let camera = std::thread::spawn(move || {
        let frame = (1328 * 1048) as usize;
        let period = Duration::from_secs_f64(1.0 / fps.max(1e-9));
        let mut next = Instant::now();
        while fps > 0.0 && !s.load(Ordering::SeqCst) {
            let now = Instant::now();
            if now < next {
                std::thread::sleep(next - now);
            }
            next += period;
            for p in &frame_pubs {
                let img = Image {
                    header: Header::new(Time::now(), "bench"),
                    height: 1048,
                    width: 1328,
                    encoding: "mono8".into(),
                    is_bigendian: 0,
                    step: 1328,
                    data: vec![0u8; frame],
                };
                let _ = p.publish(img);
            }
        }
    });
    // The middle: takes frames, publishes products.
    let s = stop.clone();
    let (products, period) = (a.products, Duration::from_secs_f64(a.period_s));
    let middle = std::thread::spawn(move || {
        let mut frames = 0u64;
        let mut sent = 0;
        let mut next = Instant::now() + Duration::from_millis(500);
        while !s.load(Ordering::SeqCst) {
            for sub in &frame_subs {
                while let Ok(Some(_)) = sub.take() {
                    frames += 1;
                }
            }
            if sent < products && Instant::now() >= next {
                let data = vec![0u8; (w * h * 8) as usize];
                let img = Image {
                    header: Header::new(Time::now(), "bench"),
                    height: h,
                    width: w,
                    encoding: "32FC2".into(),
                    is_bigendian: 0,
                    step: w * 8,
                    data,
                };
                if let Err(e) = product_pub.publish(img) {
                    eprintln!("product publish: {e:?}");
                }
                sent += 1;
                next += period;
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        frames
    });
    // The end: receives products.
    let mut delivered: Vec<Option<f64>> = vec![None; a.products as usize];
    let mut got = 0;
    let deadline = Instant::now()
        + Duration::from_secs_f64(0.5 + a.period_s * f64::from(a.products) + a.wait_s);
    // Woken by each product as it arrives (its latency is taken then).
    let mut wake = Wake::new("bench", vec![&mut product_sub]);
    while got < a.products && Instant::now() < deadline {
        while let Ok(Some((img, _))) = product_sub.take() {
            let secs = (Time::now().to_nanos() - img.header.stamp.to_nanos()) as f64 / 1e9;
            if let Some(slot) = delivered.get_mut(got as usize) {
                *slot = Some(secs);
            }
            got += 1;
        }
        wake.wait(IDLE_WAIT.min(deadline.saturating_duration_since(Instant::now())));
    }
    stop.store(true, Ordering::SeqCst);
    let _ = camera.join();
    let frames = middle
        .join()
        .map_err(|_| anyhow!("middle thread panicked"))?;
    Ok((delivered, frames))
}

pub fn run(a: BenchProductsArgs) -> anyhow::Result<()> {
    let mb = f64::from(a.width * a.height * 8) / 1e6;
    println!(
        "products benchmark: {} products of {mb:.1} MB ({}x{} 32FC2, QoS of flow/rough) every {} s between two participants; beside them full-size frame pairs at {} pairs/s into the {} participant (QoS of image_raw)",
        a.products,
        a.width,
        a.height,
        a.period_s,
        a.fps,
        if a.frames_into_receiver {
            "receiving"
        } else {
            "sending"
        }
    );
    println!("  {}", linematch_nodes::node::dds::socket_limit_line());
    for (label, fps) in [("no frames", 0.0), ("with frames", a.fps)] {
        let (d, frames) = run_once(&a, fps)?;
        let got: Vec<f64> = d.iter().flatten().copied().collect();
        let each: Vec<String> = d
            .iter()
            .map(|v| v.map_or("never".to_string(), |s| format!("{s:.2} s")))
            .collect();
        println!(
            "  {label:>12}: {} of {} delivered; delivery time each: {}; frames taken: {frames}",
            got.len(),
            d.len(),
            each.join(", ")
        );
    }
    Ok(())
}
