#![allow(clippy::unwrap_used, clippy::expect_used)]
use scan::io::FlowImage;
use scan::matching::{MatchParams, Matcher, Method};
use scan::rig::Rig;
use scan::scene::{BuiltinObject, Pattern, Scene, Tracer};
use scan::sim::{Scan, Side, SimParams};
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s: f64 = args.get(1).map(|a| a.parse().unwrap()).unwrap_or(0.5);
    let obj = args.get(2).map(|a| a.as_str()).unwrap_or("gnome");
    let pat = args.get(3).and_then(|a| Pattern::from_name(a));
    let noise = args.get(4).map(|a| a != "nonoise").unwrap_or(true);
    let rig = Rig::table1().scaled(s);
    let mut scene = Scene::builtin(BuiltinObject::from_name(obj).unwrap(), 1);
    if let Some(p) = pat {
        scene.material = scan::scene::Material::matte(p, 1);
    }
    let env = |k: &str, d: f64| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let params = SimParams {
        noise,
        stripe_width_proj_px: env("STRIPE", 1.0),
        projector_blur_proj_px: env("PBLUR", 0.6),
        ..SimParams::default()
    };
    let scan = Scan::render(&rig, &scene, &params).unwrap();
    let gt = FlowImage {
        width: scan.ground_truth.width,
        height: scan.ground_truth.height,
        data: scan.ground_truth.flow_px.clone(),
    };
    let tracer = Tracer::new(&scan.mesh_left).unwrap();
    for m in Method::ALL {
        let t = Instant::now();
        let mut matcher =
            Matcher::new(m, &rig, scan.num_frames(), &MatchParams::default()).unwrap();
        for k in 0..scan.num_frames() {
            let l = scan.frame(Side::Left, k);
            let r = scan.frame(Side::Right, k);
            matcher.push(l.as_raw(), r.as_raw()).unwrap();
        }
        let res = matcher.finish().unwrap();
        let el = t.elapsed();
        let e = scan::metrics::epe(&res.flow, &gt).unwrap();
        let cloud = scan::recon::triangulate_flow(&rig, &res.flow, None).unwrap();
        let (sd, _) = scan::metrics::surface_distance(&cloud.points_m, &tracer);
        println!("{:9} EPE mean {:.4} med {:.4} p95 {:.4} cov {:.3} | SD mean {:.4} rms {:.4} p95 {:.4} mm  ({:?})", m.name(), e.mean_px, e.median_px, e.p95_px, e.coverage, sd.mean_mm, sd.rms_mm, sd.p95_mm, el);
    }
    let gcloud = scan::recon::triangulate_flow(&rig, &gt, None).unwrap();
    let (sd, _) = scan::metrics::surface_distance(&gcloud.points_m, &tracer);
    println!("GT SD mean {:.6} mm", sd.mean_mm);
}
