//! Board poses in the rig's working volume, drawn from a seeded counter-based
//! generator (the same seed gives the same poses on every machine).

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::board::Board;

/// SplitMix64: a counter-based 64-bit mixer.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Uniform in `[lo, hi)` from stream `(seed, view, k)`.
fn uniform(seed: u64, view: u64, k: u64, lo: f64, hi: f64) -> f64 {
    let u = (mix64(seed ^ mix64((view << 8) ^ k)) >> 11) as f64 / (1u64 << 53) as f64;
    lo + (hi - lo) * u
}

/// Ranges the poses are drawn from (rig frame: x along the baseline, y down, z
/// towards the object).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseRanges {
    /// Distance of the board centre along the rig's z axis, metres.
    pub distance_m: (f64, f64),
    /// Largest offset of the board centre across x and y, metres.
    pub lateral_m: (f64, f64),
    /// Largest tilt about the board's x and y axes, degrees.
    pub tilt_deg: f64,
    /// Largest roll about the board normal, degrees.
    pub roll_deg: f64,
}

impl Default for PoseRanges {
    /// The paper rig's working volume (~300 mm deep around 700 mm): 0.6–0.8 m,
    /// ±40 mm across, ±30 mm up and down, tilts up to 35° (the plane orientations
    /// Zhang's method needs to separate focal length from distance), roll ±15°.
    fn default() -> Self {
        PoseRanges {
            distance_m: (0.6, 0.8),
            lateral_m: (0.04, 0.03),
            tilt_deg: 35.0,
            roll_deg: 15.0,
        }
    }
}

/// `n` board poses (`rig_from_board`), the printed face towards the rig.
pub fn working_volume_poses(
    board: &Board,
    n: usize,
    seed: u64,
    ranges: &PoseRanges,
) -> Vec<Isometry3<f64>> {
    let c = board.centre_board_m().coords;
    (0..n as u64)
        .map(|v| {
            let z = uniform(seed, v, 0, ranges.distance_m.0, ranges.distance_m.1);
            let x = uniform(seed, v, 1, -ranges.lateral_m.0, ranges.lateral_m.0);
            let y = uniform(seed, v, 2, -ranges.lateral_m.1, ranges.lateral_m.1);
            let t = ranges.tilt_deg.to_radians();
            let ax = uniform(seed, v, 3, -t, t);
            let ay = uniform(seed, v, 4, -t, t);
            let r = ranges.roll_deg.to_radians();
            let az = uniform(seed, v, 5, -r, r);
            // Board z (into the board) points away from the rig, like the cameras' z.
            let rot = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), ax)
                * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), ay)
                * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), az);
            let centre = Vector3::new(x, y, z);
            Isometry3::from_parts(Translation3::from(centre - rot * c), rot)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poses_are_in_the_volume_and_reproducible() {
        let b = Board::standard();
        let r = PoseRanges::default();
        let p = working_volume_poses(&b, 50, 7, &r);
        assert_eq!(p, working_volume_poses(&b, 50, 7, &r));
        assert_ne!(p, working_volume_poses(&b, 50, 8, &r));
        for pose in &p {
            let c = pose.transform_point(&b.centre_board_m());
            assert!((0.6..0.8).contains(&c.z), "{c}");
            assert!(c.x.abs() <= 0.04 && c.y.abs() <= 0.03, "{c}");
            // The printed face (−z of the board) looks back at the rig.
            let n = pose.rotation * Vector3::new(0.0, 0.0, -1.0);
            assert!(n.z < -(35f64.to_radians().cos().powi(2)) + 1e-9, "{n}");
        }
    }
}
