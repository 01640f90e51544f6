use scan::rig::Rig;
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, SimParams, Side};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s: f64 = args.get(1).map(|a| a.parse().unwrap()).unwrap_or(0.25);
    let obj = args.get(2).map(|a| a.as_str()).unwrap_or("gnome");
    let rig = Rig::table1().scaled(s);
    let scene = Scene::builtin(BuiltinObject::from_name(obj).unwrap(), 1);
    let t = Instant::now();
    let scan = Scan::render(&rig, &scene, &SimParams::default()).unwrap();
    println!("render {:?} samples {} {}", t.elapsed(), scan.cameras[0].samples.len(), scan.cameras[1].samples.len());
    let t = Instant::now();
    let n = scan.num_frames();
    let mut scratch = [scan.scratch(Side::Left), scan.scratch(Side::Right)];
    let (w, h) = (rig.left.width_px as usize, rig.left.height_px as usize);
    let mut out = [vec![0u8; w * h], vec![0u8; w * h]];
    let mut sum = 0u64;
    for k in 0..n {
        scan.frame_pair(k, &mut scratch, &mut out);
        sum += out[0][w * h / 2] as u64;
    }
    println!("{} frames {:?} ({})", n, t.elapsed(), sum);
    std::fs::create_dir_all("/tmp/q").unwrap();
    scan.frame(Side::Left, n / 2).save("/tmp/q/l.png").unwrap();
    scan.frame(Side::Right, n / 2).save("/tmp/q/r.png").unwrap();
    scan.texture(Side::Left).save("/tmp/q/tl.png").unwrap();
    scan.texture(Side::Right).save("/tmp/q/tr.png").unwrap();
    println!("gt valid {}", scan.ground_truth.valid_count());
}
