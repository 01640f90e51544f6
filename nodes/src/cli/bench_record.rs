//! `linematch bench record`: how many full-size mono8 stereo frames per second the
//! bag writer sustains (CDR encoding of each Image, as the recorder does, plus the
//! MCAP writing with each compression), beside the raw sequential write speed of
//! the same disk in the same run. Every measurement ends with fsync, so the page
//! cache does not flatter either side; the raw speed is measured before and after
//! the bags because a shared disk varies.

use std::io::Write;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use msgs::builtin_interfaces::Time;
use msgs::sensor_msgs::Image;
use msgs::std_msgs::Header;
use msgs::RosMessage;
use scan::rig::Rig;
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, Side, SimParams};

#[derive(Args, Debug)]
pub struct BenchRecordArgs {
    /// Folder on the disk to measure (files are removed afterwards).
    #[arg(long, default_value = "out/bench")]
    pub dir: PathBuf,
    /// Seconds per measurement.
    #[arg(long, default_value_t = 4.0)]
    pub seconds: f64,
    /// Distinct simulated frame pairs to cycle through (rendered once, full size).
    #[arg(long, default_value_t = 24)]
    pub frames: u32,
    /// Target: stereo frame pairs per second.
    #[arg(long, default_value_t = 120.0)]
    pub target_fps: f64,
}

fn fsync(f: &std::fs::File) -> anyhow::Result<()> {
    f.sync_all().context("fsync")
}

pub fn run(a: BenchRecordArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.dir).with_context(|| format!("creating {}", a.dir.display()))?;
    eprintln!("rendering {} full-size frame pairs of the gnome…", a.frames);
    let rig = Rig::table1();
    let scene = Scene::builtin(BuiltinObject::Gnome, 1);
    let scan = Scan::render(
        &rig,
        &scene,
        &SimParams {
            line_positions: a.frames,
            ..SimParams::default()
        },
    )?;
    let (w, h) = (scan.cameras[0].width as u32, scan.cameras[0].height as u32);
    let mut scratch = [scan.scratch(Side::Left), scan.scratch(Side::Right)];
    let mut pairs = Vec::new();
    for k in 0..scan.num_frames() {
        let mut out = [vec![0u8; (w * h) as usize], vec![0u8; (w * h) as usize]];
        scan.frame_pair(k, &mut scratch, &mut out);
        pairs.push(out);
    }
    let frame_bytes = (w * h) as f64;
    println!("recording benchmark: {w}x{h} mono8 stereo frames ({:.2} MB each), {} distinct pairs cycled, {:.1} s per measurement, disk of {}", frame_bytes / 1e6, pairs.len(), a.seconds, a.dir.display());

    // The disk's raw sequential write speed: frame-sized writes, then fsync;
    // measured before and after the bags (a shared disk varies), the mean used.
    let raw_write = |buf: &[u8]| -> anyhow::Result<f64> {
        let raw_path = a.dir.join("raw.bin");
        let mut f = std::fs::File::create(&raw_path)?;
        let t0 = Instant::now();
        let mut written = 0u64;
        while t0.elapsed().as_secs_f64() < a.seconds {
            f.write_all(buf)?;
            written += buf.len() as u64;
        }
        fsync(&f)?;
        let s = t0.elapsed().as_secs_f64();
        drop(f);
        std::fs::remove_file(&raw_path)?;
        Ok(written as f64 / s / frame_bytes)
    };
    let raw_before = raw_write(&pairs[0][0])?;
    println!(
        "  {:<6} {:>12} {:>12} {:>10} {:>14} {:>12}",
        "codec", "pairs/s", "frames/s", "MB/s in", "file MB/s", "vs raw disk"
    );
    for codec in ["none", "lz4", "zstd"] {
        let path = a.dir.join(format!("bench-{codec}.mcap"));
        let _ = std::fs::remove_file(&path);
        let opts = bag::WriteOptions {
            compression: codec.parse()?,
            ..bag::WriteOptions::default()
        };
        let mut wtr = bag::BagWriter::create(&path, opts)?;
        let q = bag::QosDesc::reliable(64);
        let tl = wtr.add_topic("/scanner/left/image_raw", Image::TYPE_NAME, &q)?;
        let tr = wtr.add_topic("/scanner/right/image_raw", Image::TYPE_NAME, &q)?;
        let t0 = Instant::now();
        let mut n = 0u64;
        while t0.elapsed().as_secs_f64() < a.seconds {
            let p = &pairs[n as usize % pairs.len()];
            let stamp = Time {
                sec: (n / 120) as i32,
                nanosec: ((n % 120) * 8_333_333) as u32,
            };
            for (side, topic, frame) in [("left", tl, &p[0]), ("right", tr, &p[1])] {
                let img = Image {
                    header: Header::new(stamp, side),
                    height: h,
                    width: w,
                    encoding: "mono8".into(),
                    is_bigendian: 0,
                    step: w,
                    data: frame.clone(),
                };
                let cdr = msgs::to_cdr_payload(&img)?;
                let t = n * 8_333_333;
                wtr.write(topic, t, t, &cdr)?;
            }
            n += 1;
        }
        wtr.finish()?;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)?;
        fsync(&file)?;
        let s = t0.elapsed().as_secs_f64();
        let size = file.metadata()?.len() as f64;
        drop(file);
        std::fs::remove_file(&path)?;
        let pps = n as f64 / s;
        println!(
            "  {codec:<6} {pps:12.1} {:12.1} {:10.1} {:14.1} {:11.2}x   {}",
            pps * 2.0,
            pps * 2.0 * frame_bytes / 1e6,
            size / s / 1e6,
            pps * 2.0 / raw_before,
            if pps >= a.target_fps {
                format!("meets {} pairs/s", a.target_fps)
            } else {
                format!("below {} pairs/s", a.target_fps)
            }
        );
    }
    let raw_after = raw_write(&pairs[0][0])?;
    for (when, fps) in [("before", raw_before), ("after", raw_after)] {
        println!("  raw sequential write ({when}): {:8.1} MB/s = {fps:7.1} frames/s = {:6.1} stereo pairs/s", fps * frame_bytes / 1e6, fps / 2.0);
    }
    println!("(one writer thread; 'vs raw disk' = frames/s recorded over the raw disk's frames/s before; the recorder node adds DDS on top: docs/bags.md)");
    Ok(())
}
