#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Regression test for the simulator's effects (subsurface scattering, speckle,
//! fixed pattern, motion, interreflection): with every effect off, the simulator
//! still renders, byte for byte, the frames `stereo_capture` recorded into
//! bags/gnome on 2026-12-15, before the effects existed. So the default physics,
//! and every figure measured with it, are unchanged by them.

use std::path::{Path, PathBuf};

use msgs::sensor_msgs::Image;
use scan::rig::Rig;
use scan::scene::{BuiltinObject, Scene};
use scan::sim::{Scan, Side, SimParams};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

#[test]
fn default_physics_renders_the_frames_recorded_in_bags_gnome() {
    let b = bag::Bag::open(&root().join("bags/gnome/scan.mcap")).unwrap();
    // The capture parameters of bags/gnome/expected.json's command.
    let rig = Rig::table1().scaled(0.25);
    let params = SimParams {
        line_positions: 160,
        seed: 1,
        ..SimParams::default()
    };
    let scan = Scan::render(&rig, &Scene::builtin(BuiltinObject::Gnome, 1), &params).unwrap();
    for (topic, side) in [
        ("/scanner/left/image_raw", Side::Left),
        ("/scanner/right/image_raw", Side::Right),
    ] {
        let frames: Vec<Image> = b
            .messages
            .iter()
            .filter(|m| b.topic_of(m).name == topic)
            .map(|m| b.decode::<Image>(m).unwrap())
            .collect();
        assert_eq!(frames.len(), 160, "{topic}: frames in the bag");
        for k in [0, 57, 80, 159] {
            let rendered = scan.frame(side, k);
            assert_eq!(
                (frames[k].width, frames[k].height),
                rendered.dimensions(),
                "{topic} frame {k}: size"
            );
            let differing = frames[k]
                .data
                .iter()
                .zip(rendered.as_raw())
                .filter(|(a, b)| a != b)
                .count();
            assert_eq!(
                differing, 0,
                "{topic} frame {k}: pixels that differ from the bag"
            );
        }
    }
}
