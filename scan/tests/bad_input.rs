#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Bad input gets a clear error naming the file and field, never a panic.

use std::path::Path;

use scan::rig::{parse_rig, rig_to_yaml, Rig};
use scan::scene::load_mesh;

fn default_yaml() -> String {
    rig_to_yaml(&Rig::table1())
}

fn err_of(yaml: &str) -> String {
    let e = parse_rig(yaml, Path::new("bad-rig.yaml")).unwrap_err();
    assert!(e.is_bad_input());
    e.to_string()
}

/// Replaces the n-th occurrence (0-based) of `from` after the line containing `anchor`.
fn edit_after(yaml: &str, anchor: &str, from: &str, to: &str) -> String {
    let start = yaml.find(anchor).unwrap();
    let off = yaml[start..].find(from).unwrap() + start;
    format!("{}{}{}", &yaml[..off], to, &yaml[off + from.len()..])
}

#[test]
fn missing_field_is_named() {
    let y = default_yaml().replacen("  image_height: 1048\n", "", 1);
    let e = err_of(&y);
    assert!(
        e.contains("bad-rig.yaml") && e.contains("image_height"),
        "{e}"
    );
}

#[test]
fn non_positive_focal_length_is_named() {
    let y = edit_after(&default_yaml(), "left:", "- 2203.8567493112946", "- -5.0");
    let e = err_of(&y);
    assert!(
        e.contains("left.camera_matrix.data[0]") && e.contains("positive"),
        "{e}"
    );
}

#[test]
fn non_orthonormal_rotation_is_named() {
    let yaml = default_yaml();
    let y = edit_after(&yaml, "right:", "  rig_from_camera:\n    rotation:\n      rows: 3\n      cols: 3\n      data:\n      - ", "  rig_from_camera:\n    rotation:\n      rows: 3\n      cols: 3\n      data:\n      - 1.5 #");
    let e = err_of(&y);
    assert!(
        e.contains("right.rig_from_camera.rotation") && e.contains("not a rotation"),
        "{e}"
    );
}

#[test]
fn image_size_that_disagrees_with_k_is_named() {
    let y = edit_after(
        &default_yaml(),
        "left:",
        "image_width: 1328",
        "image_width: 400",
    );
    let e = err_of(&y);
    assert!(
        e.contains("left.camera_matrix") && e.contains("disagrees with K"),
        "{e}"
    );
}

#[test]
fn broken_yaml_is_a_parse_error_naming_the_file() {
    let e = err_of("optics: [unclosed\n");
    assert!(
        e.contains("bad-rig.yaml") && e.contains("cannot parse"),
        "{e}"
    );
}

#[test]
fn nan_in_rig_is_refused() {
    let y = edit_after(&default_yaml(), "projector:", "- 1600.0", "- .nan");
    let e = err_of(&y);
    assert!(e.contains("projector.camera_matrix.data[0]"), "{e}");
}

#[test]
fn bad_meshes_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.obj");
    let e = load_mesh(&missing, 1.0).unwrap_err().to_string();
    assert!(e.contains("missing.obj"), "{e}");

    let garbage = dir.path().join("garbage.ply");
    std::fs::write(&garbage, b"this is not a ply file").unwrap();
    let e = load_mesh(&garbage, 1.0).unwrap_err().to_string();
    assert!(e.contains("garbage.ply") && e.contains("bad mesh"), "{e}");

    let empty = dir.path().join("empty.obj");
    std::fs::write(&empty, b"# nothing here\n").unwrap();
    let e = load_mesh(&empty, 1.0).unwrap_err().to_string();
    assert!(e.contains("empty.obj") && e.contains("no triangles"), "{e}");

    let bad_index = dir.path().join("bad_index.ply");
    std::fs::write(&bad_index, b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9\n").unwrap();
    let e = load_mesh(&bad_index, 1.0).unwrap_err().to_string();
    assert!(
        e.contains("bad_index.ply") && e.contains("indexes a vertex"),
        "{e}"
    );

    let stl = dir.path().join("truncated.stl");
    std::fs::write(&stl, [0u8; 90]).unwrap();
    let e = load_mesh(&stl, 1.0).unwrap_err().to_string();
    assert!(e.contains("truncated.stl"), "{e}");

    let unknown = dir.path().join("mesh.xyz");
    std::fs::write(&unknown, b"1 2 3").unwrap();
    let e = load_mesh(&unknown, 1.0).unwrap_err().to_string();
    assert!(e.contains("unknown mesh format"), "{e}");
}

#[test]
fn bad_simulator_parameters_are_named() {
    let p = scan::sim::SimParams {
        supersample: 9,
        ..Default::default()
    };
    let e = p.validate().unwrap_err().to_string();
    assert!(e.contains("supersample"), "{e}");
    let p = scan::sim::SimParams {
        projector_blur_proj_px: f64::NAN,
        ..Default::default()
    };
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .contains("projector_blur_proj_px"));
}

#[test]
fn regression_rig_with_unequal_left_right_image_sizes_is_refused() {
    // Frame buffers are sized from one camera: unequal sizes used to panic in `sim --frames`.
    let yaml = default_yaml();
    let y = edit_after(&yaml, "right:", "image_width: 1328", "image_width: 1320");
    let e = err_of(&y);
    assert!(
        e.contains("right.image_width") && e.contains("1320x1048"),
        "{e}"
    );
}

#[test]
fn missing_rig_file_is_bad_input_naming_it() {
    let e = scan::rig::load_rig(Path::new("/nonexistent/rig.yaml")).unwrap_err();
    assert!(e.is_bad_input());
    assert!(e.to_string().contains("/nonexistent/rig.yaml"), "{e}");
}
