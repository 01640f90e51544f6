//! Small conversions from message data to what rerun logs.

use crate::rr;

/// `[u8; 3]` per valid point of a cloud, grey without colours.
pub(crate) fn colour_at(colours: Option<&image::RgbImage>, i: usize) -> [u8; 3] {
    colours
        .and_then(|c| c.as_raw().get(3 * i..3 * i + 3))
        .map_or([200, 200, 200], |p| [p[0], p[1], p[2]])
}

pub(crate) fn f32_bytes(values: impl Iterator<Item = f32>) -> Vec<u8> {
    values.flat_map(f32::to_le_bytes).collect()
}

/// A rig pose (the device's pose in the rig frame) as a rerun transform.
pub(crate) fn transform_of(iso: &nalgebra::Isometry3<f64>) -> rr::Transform3D {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion().coords;
    rr::Transform3D::from_translation([t.x as f32, t.y as f32, t.z as f32]).with_quaternion(
        rr::Quaternion::from_xyzw([q.x as f32, q.y as f32, q.z as f32, q.w as f32]),
    )
}

/// Area-weighted vertex normals (zero for vertices of no triangle).
pub(crate) fn vertex_normals(v: &[[f32; 3]], tris: &[[u32; 3]]) -> Vec<[f32; 3]> {
    let mut n = vec![[0.0f32; 3]; v.len()];
    let sub = |a: [f32; 3], b: [f32; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    for t in tris {
        let [Some(a), Some(b), Some(c)] = t.map(|i| v.get(i as usize).copied()) else {
            continue;
        };
        let (e1, e2) = (sub(b, a), sub(c, a));
        let f = [
            e1[1] * e2[2] - e1[2] * e2[1],
            e1[2] * e2[0] - e1[0] * e2[2],
            e1[0] * e2[1] - e1[1] * e2[0],
        ];
        for i in t {
            if let Some(x) = n.get_mut(*i as usize) {
                for k in 0..3 {
                    x[k] += f[k];
                }
            }
        }
    }
    for x in &mut n {
        let l = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
        if l > 0.0 {
            *x = [x[0] / l, x[1] / l, x[2] / l];
        }
    }
    n
}
