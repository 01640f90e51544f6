#![allow(clippy::unwrap_used, clippy::expect_used)]
//! Conversions between messages and core types: round trips, and every
//! validation failure as an error naming its field.

use image::{GrayImage, Luma, Rgb, RgbImage};
use msgs::builtin_interfaces::Time;
use msgs::convert::*;
use msgs::geometry_msgs::Quaternion;
use msgs::sensor_msgs::{CameraInfo, Image, PointCloud2, PointField};
use msgs::std_msgs::{ColorRGBA, Header};
use msgs::visualization_msgs::Marker;
use msgs::{from_cdr_payload, to_cdr_payload, ConvertError};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use scan::io::FlowImage;
use scan::recon::PointCloud;
use scan::rig::Rig;
use scan::scene::Mesh as CoreMesh;

fn header() -> Header {
    Header::new(Time::new(12, 34), "scanner_left_optical")
}

fn field_of(e: ConvertError) -> String {
    e.field().to_string()
}

fn gray() -> GrayImage {
    GrayImage::from_fn(5, 3, |x, y| Luma([(x * 40 + y * 7) as u8]))
}

fn rgb() -> RgbImage {
    RgbImage::from_fn(4, 3, |x, y| {
        Rgb([(x * 50) as u8, (y * 80) as u8, (x + y) as u8])
    })
}

#[test]
fn mono8_round_trip() {
    let img = gray();
    let msg = gray_to_image(img.clone(), header());
    assert_eq!((msg.width, msg.height, msg.step), (5, 3, 5));
    assert_eq!(msg.encoding, "mono8");
    assert_eq!(msg.is_bigendian, 0);
    assert_eq!(msg.header, header());
    assert_eq!(image_to_gray(&msg).unwrap(), img);
    // Through the wire as well.
    let back: Image = from_cdr_payload(&to_cdr_payload(&msg).unwrap()).unwrap();
    assert_eq!(image_to_gray(&back).unwrap(), img);
}

#[test]
fn mono8_with_row_padding_and_8uc1() {
    let mut msg = gray_to_image(gray(), header());
    let mut padded = Vec::new();
    for row in msg.data.chunks(5) {
        padded.extend_from_slice(row);
        padded.extend_from_slice(&[0xEE; 3]);
    }
    msg.data = padded;
    msg.step = 8;
    msg.encoding = "8UC1".into();
    assert_eq!(image_to_gray(&msg).unwrap(), gray());
}

#[test]
fn mono8_validation() {
    let good = gray_to_image(gray(), header());
    let bad = |f: &dyn Fn(&mut Image)| {
        let mut m = good.clone();
        f(&mut m);
        image_to_gray(&m).unwrap_err()
    };
    let e = bad(&|m| m.encoding = "rgb8".into());
    assert_eq!(e.field(), "encoding");
    assert!(e.to_string().contains("sensor_msgs/msg/Image"), "{e}");
    assert!(e.to_string().contains("`rgb8`"), "{e}");
    assert_eq!(field_of(bad(&|m| m.width = 0)), "width");
    assert_eq!(field_of(bad(&|m| m.height = 0)), "height");
    assert_eq!(field_of(bad(&|m| m.step = 4)), "step");
    assert_eq!(field_of(bad(&|m| m.is_bigendian = 2)), "is_bigendian");
    let e = bad(&|m| {
        m.data.pop();
    });
    assert_eq!(e.field(), "data");
    assert!(
        e.to_string()
            .contains("length 14 but step × height = 5 × 3 = 15"),
        "{e}"
    );
    // Height disagreeing with the data is the same error.
    assert_eq!(field_of(bad(&|m| m.height = 4)), "data");
    assert_eq!(field_of(bad(&|m| m.step = 6)), "data");
}

#[test]
fn rgb8_round_trip_and_bgr8() {
    let img = rgb();
    let msg = rgb_to_image(img.clone(), header());
    assert_eq!((msg.width, msg.height, msg.step), (4, 3, 12));
    assert_eq!(msg.encoding, "rgb8");
    assert_eq!(&msg.data[..3], &img.get_pixel(0, 0).0);
    assert_eq!(image_to_rgb(&msg).unwrap(), img);

    let mut bgr = msg.clone();
    bgr.encoding = "bgr8".into();
    for px in bgr.data.chunks_exact_mut(3) {
        px.swap(0, 2);
    }
    assert_eq!(image_to_rgb(&bgr).unwrap(), img);

    let mut wrong = msg.clone();
    wrong.encoding = "mono8".into();
    assert_eq!(field_of(image_to_rgb(&wrong).unwrap_err()), "encoding");
    let mut short = msg.clone();
    short.step = 11;
    assert_eq!(field_of(image_to_rgb(&short).unwrap_err()), "step");
    // A mono8 message is not a texture, and an rgb8 one is not a frame.
    assert!(image_to_gray(&msg).is_err());
    assert!(image_to_rgb(&gray_to_image(gray(), header())).is_err());
}

fn flow() -> FlowImage {
    let mut f = FlowImage::new_invalid(4, 3);
    for y in 0..3 {
        for x in 0..4 {
            if (x + y) % 3 != 0 {
                f.data[y * 4 + x] = [x as f32 * 0.25 - 100.0, y as f32 * -0.125];
            }
        }
    }
    f
}

fn same_flow(a: &FlowImage, b: &FlowImage) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.data.len() == b.data.len()
        && a.data
            .iter()
            .zip(&b.data)
            .all(|(p, q)| p[0].to_bits() == q[0].to_bits() && p[1].to_bits() == q[1].to_bits())
}

#[test]
fn flow_round_trip_keeps_nan() {
    let f = flow();
    let msg = flow_to_image(&f, header()).unwrap();
    assert_eq!(msg.encoding, "32FC2");
    assert_eq!((msg.width, msg.height, msg.step), (4, 3, 32));
    assert_eq!(msg.is_bigendian, 0);
    assert_eq!(msg.data.len(), 4 * 3 * 8);
    // Pixel (1, 0): u = -99.75, v = -0.0 as little-endian float32 pairs.
    assert_eq!(&msg.data[8..12], &(-99.75f32).to_le_bytes());
    assert_eq!(&msg.data[12..16], &(-0.0f32).to_le_bytes());
    assert!(f32::from_le_bytes([msg.data[0], msg.data[1], msg.data[2], msg.data[3]]).is_nan());
    let back = image_to_flow(&msg).unwrap();
    assert!(same_flow(&back, &f));
    let wire: Image = from_cdr_payload(&to_cdr_payload(&msg).unwrap()).unwrap();
    assert!(same_flow(&image_to_flow(&wire).unwrap(), &f));
}

#[test]
fn flow_big_endian_and_validation() {
    let f = flow();
    let mut be = flow_to_image(&f, header()).unwrap();
    be.is_bigendian = 1;
    for c in be.data.chunks_exact_mut(4) {
        c.reverse();
    }
    assert!(same_flow(&image_to_flow(&be).unwrap(), &f));

    let mut inf = flow_to_image(&f, header()).unwrap();
    inf.data[8 * 5..8 * 5 + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let e = image_to_flow(&inf).unwrap_err();
    assert_eq!(e.field(), "data[pixel (1, 1)]");
    let mut enc = flow_to_image(&f, header()).unwrap();
    enc.encoding = "32FC1".into();
    assert_eq!(field_of(image_to_flow(&enc).unwrap_err()), "encoding");
    let mut len = flow_to_image(&f, header()).unwrap();
    len.data.truncate(20);
    assert_eq!(field_of(image_to_flow(&len).unwrap_err()), "data");

    let mut broken = flow();
    broken.data.pop();
    let e = flow_to_image(&broken, header()).unwrap_err();
    assert_eq!(e.field(), "data");
    assert!(e.to_string().starts_with("scan::io::FlowImage"), "{e}");
    assert_eq!(
        field_of(flow_to_image(&FlowImage::new_invalid(0, 3), header()).unwrap_err()),
        "width"
    );
}

fn cloud() -> PointCloud {
    let (w, h) = (4, 3);
    let points_m = (0..w * h)
        .map(|i| {
            if i % 5 == 2 {
                [f32::NAN; 3]
            } else {
                [
                    i as f32 * 0.01 - 0.02,
                    i as f32 * -0.003,
                    0.7 + i as f32 * 1e-4,
                ]
            }
        })
        .collect();
    PointCloud {
        width: w,
        height: h,
        points_m,
    }
}

fn same_points(a: &PointCloud, b: &PointCloud) -> bool {
    a.width == b.width
        && a.height == b.height
        && a.points_m.len() == b.points_m.len()
        && a.points_m
            .iter()
            .zip(&b.points_m)
            .all(|(p, q)| (0..3).all(|k| p[k].to_bits() == q[k].to_bits()))
}

#[test]
fn organised_cloud_round_trip() {
    let c = cloud();
    let colours = rgb();
    let msg = point_cloud_to_msg(&c, Some(&colours), header()).unwrap();
    assert_eq!((msg.width, msg.height), (4, 3));
    assert_eq!(msg.point_step, 16);
    assert_eq!(msg.row_step, 64);
    assert!(!msg.is_dense);
    assert!(!msg.is_bigendian);
    assert_eq!(msg.data.len(), 16 * 12);
    let names: Vec<(&str, u32, u8, u32)> = msg
        .fields
        .iter()
        .map(|f| (f.name.as_str(), f.offset, f.datatype, f.count))
        .collect();
    assert_eq!(
        names,
        [
            ("x", 0, 7, 1),
            ("y", 4, 7, 1),
            ("z", 8, 7, 1),
            ("rgb", 12, 7, 1)
        ]
    );
    // Point (1, 0): rgb of texture pixel (1, 0) = (50, 0, 1), packed 0x00_32_00_01.
    assert_eq!(&msg.data[16 + 12..16 + 16], &[0x01, 0x00, 0x32, 0x00]);
    let (back, back_colours) = point_cloud_from_msg(&msg).unwrap();
    assert!(same_points(&back, &c));
    assert_eq!(back_colours.unwrap(), colours);

    let wire: PointCloud2 = from_cdr_payload(&to_cdr_payload(&msg).unwrap()).unwrap();
    assert!(same_points(&point_cloud_from_msg(&wire).unwrap().0, &c));

    let plain = point_cloud_to_msg(&c, None, header()).unwrap();
    let (_, white) = point_cloud_from_msg(&plain).unwrap();
    assert!(white.unwrap().pixels().all(|p| p.0 == [255, 255, 255]));
}

#[test]
fn foreign_cloud_layouts_are_read() {
    // Big endian, fields out of order, padding inside points and at row ends,
    // rgba as UINT32, a partly NaN point.
    let pts = [[1.0f32, 2.0, 3.0], [4.0, f32::NAN, 6.0]];
    let mut data = Vec::new();
    for p in pts {
        let mut point = vec![0u8; 32];
        point[0..4].copy_from_slice(&p[2].to_be_bytes());
        point[8..12].copy_from_slice(&p[0].to_be_bytes());
        point[16..20].copy_from_slice(&p[1].to_be_bytes());
        point[24..28].copy_from_slice(&0xFF10_2030u32.to_be_bytes());
        data.extend(point);
    }
    data.extend([0u8; 8]);
    let msg = PointCloud2 {
        header: header(),
        height: 1,
        width: 2,
        fields: vec![
            PointField::new("z", 0, PointField::FLOAT32, 1),
            PointField::new("x", 8, PointField::FLOAT32, 1),
            PointField::new("y", 16, PointField::FLOAT32, 1),
            PointField::new("rgba", 24, PointField::UINT32, 1),
        ],
        is_bigendian: true,
        point_step: 32,
        row_step: 72,
        data,
        is_dense: false,
    };
    let (c, colours) = point_cloud_from_msg(&msg).unwrap();
    assert_eq!(c.points_m[0], [1.0, 2.0, 3.0]);
    assert!(c.points_m[1].iter().all(|v| v.is_nan()));
    assert_eq!(colours.unwrap().get_pixel(1, 0).0, [0x10, 0x20, 0x30]);
}

#[test]
fn cloud_validation() {
    let good = point_cloud_to_msg(&cloud(), None, header()).unwrap();
    let bad = |f: &dyn Fn(&mut PointCloud2)| {
        let mut m = good.clone();
        f(&mut m);
        point_cloud_from_msg(&m).unwrap_err()
    };
    assert_eq!(field_of(bad(&|m| m.width = 0)), "width");
    assert_eq!(field_of(bad(&|m| m.height = 0)), "height");
    let e = bad(&|m| {
        m.fields.remove(2);
    });
    assert_eq!(e.field(), "fields");
    assert!(e.to_string().contains("no field `z`"), "{e}");
    assert_eq!(
        field_of(bad(&|m| m.fields[2].datatype = PointField::FLOAT64)),
        "fields[2].datatype"
    );
    assert_eq!(field_of(bad(&|m| m.fields[0].count = 2)), "fields[0].count");
    assert_eq!(
        field_of(bad(&|m| m.fields[1].offset = 14)),
        "fields[1].offset"
    );
    assert_eq!(field_of(bad(&|m| m.row_step = 60)), "row_step");
    assert_eq!(field_of(bad(&|m| m.row_step = 68)), "data");
    assert_eq!(
        field_of(bad(&|m| {
            m.data.pop();
        })),
        "data"
    );
    let e =
        bad(&|m| m.data[16 * 5 + 8..16 * 5 + 12].copy_from_slice(&f32::NEG_INFINITY.to_le_bytes()));
    assert_eq!(e.field(), "data[point (1, 1)].z");

    let mut c = cloud();
    c.points_m.pop();
    assert_eq!(
        field_of(point_cloud_to_msg(&c, None, header()).unwrap_err()),
        "points_m"
    );
    let small = RgbImage::new(2, 2);
    assert_eq!(
        field_of(point_cloud_to_msg(&cloud(), Some(&small), header()).unwrap_err()),
        "colours"
    );
}

fn core_mesh() -> CoreMesh {
    CoreMesh {
        vertices_m: vec![
            Point3::new(0.0, 0.0, 0.7),
            Point3::new(0.01, 0.0, 0.7),
            Point3::new(0.0, 0.01, 0.71),
            Point3::new(0.01, 0.01, 0.705),
        ],
        triangles: vec![[0, 2, 1], [1, 2, 3]],
        uvs: None,
    }
}

#[test]
fn mesh_round_trip_and_marker() {
    let m = core_mesh();
    let msg = mesh_to_msg(&m);
    assert_eq!(msg.triangles[1].vertex_indices, [1, 2, 3]);
    assert_eq!(msg.vertices[3].z, 0.705);
    assert_eq!(mesh_from_msg(&msg).unwrap(), m);
    let wire = from_cdr_payload(&to_cdr_payload(&msg).unwrap()).unwrap();
    assert_eq!(mesh_from_msg(&wire).unwrap(), m);
    assert_eq!(
        mesh_from_msg(&Default::default()).unwrap(),
        CoreMesh::default()
    );

    let marker = mesh_to_marker(&m, header(), "scan", 3, ColorRGBA::new(0.8, 0.8, 0.8, 1.0));
    assert_eq!(marker.type_, Marker::TRIANGLE_LIST);
    assert_eq!(marker.action, Marker::ADD);
    assert_eq!(marker.points.len(), 6);
    assert_eq!(marker.points[1], msg.vertices[2]);
    assert_eq!(marker.pose.orientation.w, 1.0);
    assert_eq!(
        (marker.scale.x, marker.scale.y, marker.scale.z),
        (1.0, 1.0, 1.0)
    );
}

#[test]
fn mesh_validation() {
    let mut msg = mesh_to_msg(&core_mesh());
    msg.triangles[1].vertex_indices[2] = 4;
    let e = mesh_from_msg(&msg).unwrap_err();
    assert_eq!(e.field(), "triangles[1].vertex_indices[2]");
    assert!(e.to_string().contains("there are 4 vertices"), "{e}");
    let mut msg = mesh_to_msg(&core_mesh());
    msg.vertices[2].y = f64::NAN;
    assert_eq!(field_of(mesh_from_msg(&msg).unwrap_err()), "vertices[2].y");
}

#[test]
fn camera_info_round_trip() {
    let rig = Rig::table1();
    let cam = &rig.left;
    let info = camera_info_from_camera(cam, header());
    assert_eq!(info.distortion_model, "plumb_bob");
    assert_eq!((info.width, info.height), (1328, 1048));
    assert_eq!(info.d, cam.distortion.to_opencv().to_vec());
    assert_eq!(
        info.k,
        [cam.fx_px, 0.0, cam.cx_px, 0.0, cam.fy_px, cam.cy_px, 0.0, 0.0, 1.0]
    );
    assert_eq!(info.r, [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(
        info.p,
        [cam.fx_px, 0.0, cam.cx_px, 0.0, 0.0, cam.fy_px, cam.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0]
    );
    let back = camera_from_camera_info(&info, "left", cam.rig_from_camera).unwrap();
    assert_eq!(&back, cam);
    let wire: CameraInfo = from_cdr_payload(&to_cdr_payload(&info).unwrap()).unwrap();
    assert_eq!(
        &camera_from_camera_info(&wire, "left", cam.rig_from_camera).unwrap(),
        cam
    );
}

#[test]
fn camera_info_validation() {
    let rig = Rig::table1();
    let good = camera_info_from_camera(&rig.right, header());
    let bad = |f: &dyn Fn(&mut CameraInfo)| {
        let mut m = good.clone();
        f(&mut m);
        field_of(camera_from_camera_info(&m, "right", Isometry3::identity()).unwrap_err())
    };
    assert_eq!(
        bad(&|m| m.distortion_model = "equidistant".into()),
        "distortion_model"
    );
    assert_eq!(bad(&|m| m.d.truncate(4)), "d");
    assert_eq!(bad(&|m| m.d[3] = f64::NAN), "d[3]");
    assert_eq!(bad(&|m| m.k[0] = 0.0), "k[0]");
    assert_eq!(bad(&|m| m.k[4] = -1.0), "k[4]");
    assert_eq!(bad(&|m| m.k[1] = 0.5), "k[1]");
    assert_eq!(bad(&|m| m.k[8] = 2.0), "k[8]");
    assert_eq!(bad(&|m| m.p[11] = f64::INFINITY), "p[11]");
    assert_eq!(bad(&|m| m.width = 0), "width");
    assert_eq!(bad(&|m| m.height = 0), "height");
    assert_eq!(bad(&|m| m.binning_y = 2), "binning_y");
    assert_eq!(bad(&|m| m.roi.width = 100), "roi");
    // A ROI covering the whole image is the same as none, binning 1 as 0.
    let mut full = good.clone();
    full.roi.width = full.width;
    full.roi.height = full.height;
    full.binning_x = 1;
    assert!(camera_from_camera_info(&full, "right", Isometry3::identity()).is_ok());
}

#[test]
fn rig_round_trip_through_tf_and_camera_info() {
    let rig = Rig::table1();
    let frames = RigFrames::default();
    let tf = rig_to_tf(&rig, &frames, Time::new(5, 0));
    assert_eq!(tf.transforms.len(), 3);
    for (t, child, cam) in [
        (&tf.transforms[0], &frames.left, &rig.left),
        (&tf.transforms[1], &frames.right, &rig.right),
        (&tf.transforms[2], &frames.projector, &rig.projector),
    ] {
        assert_eq!(t.header.frame_id, frames.rig);
        assert_eq!(t.header.stamp, Time::new(5, 0));
        assert_eq!(&t.child_frame_id, child);
        let v = cam.rig_from_camera.translation.vector;
        assert_eq!(
            (
                t.transform.translation.x,
                t.transform.translation.y,
                t.transform.translation.z
            ),
            (v.x, v.y, v.z)
        );
    }
    // The left camera sits at x = -0.15 m in the rig frame.
    assert_eq!(tf.transforms[0].transform.translation.x, -0.15);

    let info = |c| camera_info_from_camera(c, header());
    let back = rig_from_msgs(
        &info(&rig.left),
        &info(&rig.right),
        &info(&rig.projector),
        &tf,
        &frames,
        rig.optics,
    )
    .unwrap();
    assert_eq!(back, rig);

    let inverse = lookup_transform(&tf, &frames.left, &frames.rig).unwrap();
    let expected = rig.left.rig_from_camera.inverse();
    assert!((inverse.translation.vector - expected.translation.vector).norm() < 1e-15);
    assert!(inverse.rotation.angle_to(&expected.rotation) < 1e-12);

    let e = lookup_transform(&tf, &frames.rig, "nowhere").unwrap_err();
    assert_eq!(e.field(), "transforms");
    let mut skewed = tf.clone();
    skewed.transforms[1].transform.rotation.w = 2.0;
    let e = lookup_transform(&skewed, &frames.rig, &frames.right).unwrap_err();
    assert_eq!(e.field(), "transforms[1].transform.rotation");
    assert!(e.to_string().starts_with("tf2_msgs/msg/TFMessage"), "{e}");
}

#[test]
fn pose_and_transform_round_trip() {
    let iso = Isometry3::from_parts(
        Translation3::new(0.1, -0.2, 0.3),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.4),
    );
    assert_eq!(
        isometry_from_transform(&transform_from_isometry(&iso)).unwrap(),
        iso
    );
    assert_eq!(isometry_from_pose(&pose_from_isometry(&iso)).unwrap(), iso);
    let mut p = pose_from_isometry(&iso);
    p.orientation = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 0.0,
    };
    assert_eq!(field_of(isometry_from_pose(&p).unwrap_err()), "orientation");
    let mut t = transform_from_isometry(&iso);
    t.translation.y = f64::NAN;
    assert_eq!(
        field_of(isometry_from_transform(&t).unwrap_err()),
        "translation.y"
    );
    // Slightly off-unit quaternions (as written with few digits) are normalised.
    let mut q = transform_from_isometry(&iso);
    q.rotation.w *= 1.0 + 1e-6;
    let r = isometry_from_transform(&q).unwrap();
    assert!((r.rotation.into_inner().norm() - 1.0).abs() < 1e-15);
}

#[test]
fn a_cloud_with_uncertainty_carries_it_as_a_fifth_float32_field() {
    let c = cloud();
    let sigma: Vec<f32> = (0..12)
        .map(|i| {
            if i % 5 == 2 {
                f32::NAN
            } else {
                1e-5 * i as f32
            }
        })
        .collect();
    let msg = point_cloud_to_msg_with_uncertainty(&c, None, Some(&sigma), header()).unwrap();
    assert_eq!(msg.point_step, 20);
    assert_eq!(msg.row_step, 80);
    assert_eq!(msg.data.len(), 20 * 12);
    let last = msg.fields.last().unwrap();
    assert_eq!(
        (last.name.as_str(), last.offset, last.datatype, last.count),
        ("uncertainty", 16, 7, 1)
    );
    // Point 3's σ is 3e-5 m, little-endian at bytes 16..20 of its 20.
    assert_eq!(&msg.data[3 * 20 + 16..3 * 20 + 20], &3e-5f32.to_le_bytes());
    let wire: PointCloud2 = from_cdr_payload(&to_cdr_payload(&msg).unwrap()).unwrap();
    let (back, _) = point_cloud_from_msg(&wire).unwrap();
    assert!(same_points(&back, &c));
    let back_sigma = uncertainty_from_msg(&wire).unwrap().unwrap();
    assert!(back_sigma
        .iter()
        .zip(&sigma)
        .all(|(a, b)| a.to_bits() == b.to_bits()));
    // A cloud without the field has none; a wrong count is refused.
    assert!(
        uncertainty_from_msg(&point_cloud_to_msg(&c, None, header()).unwrap())
            .unwrap()
            .is_none()
    );
    let e = point_cloud_to_msg_with_uncertainty(&c, None, Some(&sigma[..5]), header()).unwrap_err();
    assert_eq!(field_of(e), "uncertainty");
}
