#![allow(clippy::unwrap_used, clippy::expect_used)]
//! config/rig.yaml is the built-in Table 1 rig; they must not drift apart.

use std::path::Path;

use scan::rig::{load_rig, parse_rig, rig_to_yaml, Rig};

#[test]
fn shipped_rig_file_equals_table1() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/rig.yaml");
    let rig = load_rig(&path).unwrap();
    let t1 = Rig::table1();
    assert_eq!(rig.left.width_px, 1328);
    assert_eq!(rig.left.height_px, 1048);
    assert_eq!(rig.projector.width_px, 1280);
    for (a, b) in [
        (&rig.left, &t1.left),
        (&rig.right, &t1.right),
        (&rig.projector, &t1.projector),
    ] {
        assert!((a.fx_px - b.fx_px).abs() < 1e-9);
        assert!((a.cx_px - b.cx_px).abs() < 1e-9);
        assert_eq!(a.distortion, b.distortion);
        assert!(
            (a.rig_from_camera.translation.vector - b.rig_from_camera.translation.vector).norm()
                < 1e-12
        );
        assert!(
            a.rig_from_camera
                .rotation
                .angle_to(&b.rig_from_camera.rotation)
                < 1e-9
        );
    }
    assert_eq!(rig.optics, t1.optics);
}

#[test]
fn rig_yaml_round_trips() {
    let rig = Rig::table1().scaled(0.5);
    let back = parse_rig(&rig_to_yaml(&rig), Path::new("mem.yaml")).unwrap();
    assert_eq!(back.left.width_px, 664);
    assert!((back.right.fx_px - rig.right.fx_px).abs() < 1e-9);
}
