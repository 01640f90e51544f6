//! Procedural training shapes (`scan::scene::procedural`): determinism, bounds,
//! validity, winding, and that holes and steps are really there.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::HashMap;
use std::sync::OnceLock;
use std::time::Instant;

use nalgebra::{Point3, Unit, Vector3};
use scan::scene::procedural::{ProceduralShape, BOUND_RADIUS_M, MAX_TRIANGLES};
use scan::scene::{procedural_default_pose, procedural_mesh, BuiltinObject, Mesh, Tracer};

/// Seeds the shared checks run over.
const SEEDS: [u64; 8] = [0, 1, 2, 3, 4, 5, 6, 7];

/// Working volume (`shared/DESIGN.md`, rig table): ~300×300×300 mm around the
/// convergence point 700 mm in front of the rig, i.e. ±150 mm about the object
/// origin at the default pose.
const WORKING_HALF_M: f64 = 0.150;

fn meshes() -> &'static [(u64, Mesh)] {
    static M: OnceLock<Vec<(u64, Mesh)>> = OnceLock::new();
    M.get_or_init(|| SEEDS.iter().map(|&s| (s, procedural_mesh(s))).collect())
}

fn signed_volume_m3(m: &Mesh) -> f64 {
    m.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| m.vertices_m[i as usize].coords);
            a.dot(&b.cross(&c)) / 6.0
        })
        .sum()
}

#[test]
fn deterministic_for_a_seed() {
    for &(seed, ref m) in &meshes()[..2] {
        assert_eq!(*m, procedural_mesh(seed), "seed {seed}");
    }
}

#[test]
fn seeds_give_different_shapes() {
    let ms = meshes();
    for i in 0..ms.len() {
        for j in i + 1..ms.len() {
            assert_ne!(ms[i].1, ms[j].1, "seeds {} and {}", ms[i].0, ms[j].0);
            let (vi, vj) = (signed_volume_m3(&ms[i].1), signed_volume_m3(&ms[j].1));
            assert!(
                (vi - vj).abs() > 1e-9,
                "seeds {} {}: same volume",
                ms[i].0,
                ms[j].0
            );
        }
    }
}

#[test]
fn valid_bounded_and_within_triangle_budget() {
    let pose = procedural_default_pose();
    assert_eq!(pose, BuiltinObject::Blob.default_pose());
    let iso = pose.rig_from_object();
    for (seed, m) in meshes() {
        m.validate("procedural").unwrap();
        assert!(m.uvs.is_none());
        let n = m.triangles.len();
        assert!(
            (20_000..=MAX_TRIANGLES).contains(&n),
            "seed {seed}: {n} triangles"
        );
        // No degenerate triangles.
        assert_eq!(
            m.clone().without_degenerate().triangles.len(),
            n,
            "seed {seed}"
        );
        for t in &m.triangles {
            assert!(
                t[0] != t[1] && t[1] != t[2] && t[0] != t[2],
                "seed {seed}: {t:?}"
            );
        }
        // Object frame: within the bounding sphere (plus one cell) ...
        let r_max = m
            .vertices_m
            .iter()
            .map(|v| v.coords.norm())
            .fold(0.0, f64::max);
        assert!(
            r_max <= BOUND_RADIUS_M + 0.002,
            "seed {seed}: radius {r_max}"
        );
        // ... so inside the working volume at the default pose (and any rotation).
        for v in &m.vertices_m {
            let p = iso.transform_point(v);
            assert!(
                p.x.abs() <= WORKING_HALF_M && p.y.abs() <= WORKING_HALF_M,
                "{seed}: {p}"
            );
            assert!((p.z - 0.7).abs() <= WORKING_HALF_M, "seed {seed}: {p}");
        }
        // Same size class as the built-in blob: spans 100–250 mm.
        let (lo, hi) = m.bounds().unwrap();
        let ext = hi - lo;
        assert!(
            ext.max() > 0.10 && ext.max() <= 0.25,
            "seed {seed}: extent {ext}"
        );
    }
}

#[test]
fn closed_and_wound_outwards() {
    for (seed, m) in meshes() {
        // Counter-clockwise seen from outside: positive enclosed volume, close to
        // the volume of the implicit solid (estimated by sampling it).
        let vol = signed_volume_m3(m);
        let shape = ProceduralShape::from_seed(*seed);
        let (lo, hi) = m.bounds().unwrap();
        let n = 40;
        let step = (hi - lo) / n as f64;
        let inside = (0..n * n * n)
            .filter(|k| {
                let (i, j, l) = (k % n, (k / n) % n, k / (n * n));
                let p = lo
                    + step.component_mul(&Vector3::new(
                        i as f64 + 0.5,
                        j as f64 + 0.5,
                        l as f64 + 0.5,
                    ));
                shape.sdf(&p) < 0.0
            })
            .count();
        let vol_sdf = inside as f64 * step.x * step.y * step.z;
        assert!(vol > 0.0, "seed {seed}: signed volume {vol}");
        assert!(
            (vol / vol_sdf - 1.0).abs() < 0.05,
            "seed {seed}: {vol} vs {vol_sdf} m³"
        );
        // Watertight enough: nearly every directed edge has its reverse.
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &m.triangles {
            for k in 0..3 {
                *edges.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let unmatched = edges
            .iter()
            .filter(|(&(a, b), &c)| edges.get(&(b, a)).copied().unwrap_or(0) != c)
            .count();
        let frac = unmatched as f64 / edges.len() as f64;
        assert!(
            frac < 1e-4,
            "seed {seed}: {unmatched} of {} edges unmatched",
            edges.len()
        );
        // Normals face away from the inside: just outside each sampled triangle's
        // centroid along its normal the solid's distance is positive.
        let h = 0.0015;
        let stride = (m.triangles.len() / 2000).max(1);
        let (mut good, mut total) = (0, 0);
        for t in m.triangles.iter().step_by(stride) {
            let [a, b, c] = t.map(|i| m.vertices_m[i as usize]);
            let nrm = (b - a).cross(&(c - a)).normalize();
            let g = Point3::from((a.coords + b.coords + c.coords) / 3.0);
            total += 1;
            if shape.sdf(&(g + nrm * h)) > shape.sdf(&(g - nrm * h)) {
                good += 1;
            }
        }
        assert!(
            good as f64 > 0.97 * total as f64,
            "seed {seed}: {good}/{total} outward"
        );
    }
}

/// Silhouette and depth seen along the object z axis (the viewing direction at
/// the default pose) on a 1 mm grid.
struct DepthView {
    n: usize,
    depth: Vec<Option<(f64, f64)>>, // (depth m, normal z)
}

fn view(m: &Mesh) -> DepthView {
    let tracer = Tracer::new(m).unwrap();
    let n = 260;
    let dir = Unit::new_normalize(Vector3::z());
    let depth = (0..n * n)
        .map(|k| {
            let (i, j) = (k % n, k / n);
            let o = Point3::new(
                (i as f64 - n as f64 / 2.0) * 0.001,
                (j as f64 - n as f64 / 2.0) * 0.001,
                -0.5,
            );
            tracer.cast(&o, &dir, 1.0).map(|h| (h.t_m, h.normal.z))
        })
        .collect();
    DepthView { n, depth }
}

impl DepthView {
    /// Area (mm²) of missed pixels not connected to the border: holes through
    /// the silhouette.
    fn enclosed_miss_mm2(&self) -> usize {
        let n = self.n;
        let mut outside = vec![false; n * n];
        let mut stack: Vec<usize> = (0..n * n)
            .filter(|&k| {
                let (i, j) = (k % n, k / n);
                (i == 0 || j == 0 || i == n - 1 || j == n - 1) && self.depth[k].is_none()
            })
            .collect();
        for &k in &stack {
            outside[k] = true;
        }
        while let Some(k) = stack.pop() {
            let (i, j) = (k % n, k / n);
            let nbs = [
                (i.wrapping_sub(1), j),
                (i + 1, j),
                (i, j.wrapping_sub(1)),
                (i, j + 1),
            ];
            for (a, b) in nbs {
                if a < n && b < n {
                    let q = b * n + a;
                    if !outside[q] && self.depth[q].is_none() {
                        outside[q] = true;
                        stack.push(q);
                    }
                }
            }
        }
        (0..n * n)
            .filter(|&k| self.depth[k].is_none() && !outside[k])
            .count()
    }

    /// Neighbouring pixels (1 mm apart) whose depths differ by more than 4 mm
    /// while both surfaces face the viewer within 60°: steps, pocket walls and
    /// occluding edges.
    fn depth_steps(&self) -> usize {
        let n = self.n;
        let mut count = 0;
        for j in 0..n {
            for i in 0..n {
                let Some((d0, n0)) = self.depth[j * n + i] else {
                    continue;
                };
                for q in [
                    (i + 1 < n).then(|| j * n + i + 1),
                    (j + 1 < n).then(|| (j + 1) * n + i),
                ]
                .into_iter()
                .flatten()
                {
                    if let Some((d1, n1)) = self.depth[q] {
                        if (d1 - d0).abs() > 0.004 && n0 < -0.5 && n1 < -0.5 {
                            count += 1;
                        }
                    }
                }
            }
        }
        count
    }
}

#[test]
fn some_shapes_have_through_holes_and_steps() {
    let (mut with_hole, mut with_step) = (0, 0);
    for (seed, m) in meshes() {
        let v = view(m);
        let (hole, steps) = (v.enclosed_miss_mm2(), v.depth_steps());
        let f = ProceduralShape::from_seed(*seed).features();
        println!("seed {seed}: see-through {hole} mm², {steps} depth steps; {f:?}");
        with_hole += usize::from(hole >= 20);
        with_step += usize::from(steps >= 30);
    }
    assert!(with_hole >= 1, "no seed has a hole through its silhouette");
    assert!(with_step >= 2, "only {with_step} seeds have depth steps");
}

#[test]
fn every_shape_has_a_discontinuity_feature() {
    for seed in 0..200 {
        let f = ProceduralShape::from_seed(seed).features();
        assert!(f.parts >= 3 && f.bumps >= 1, "seed {seed}: {f:?}");
        assert!(
            f.through_holes + f.pockets + f.terrace_steps + f.step_blocks > 0,
            "seed {seed}: {f:?}"
        );
    }
}

/// Prints generation time and size per shape (`cargo test --release --test
/// procedural -- --nocapture timing`); asserts nothing about speed.
#[test]
fn timing() {
    for seed in 100..106 {
        let t = Instant::now();
        let m = procedural_mesh(seed);
        let s = t.elapsed().as_secs_f64();
        let cell = ProceduralShape::from_seed(seed).cell_m();
        println!(
            "seed {seed}: {:.3} s, cell {:.2} mm, {} triangles, {} vertices, area {:.0} cm²",
            s,
            cell * 1e3,
            m.triangles.len(),
            m.vertices_m.len(),
            m.area_m2() * 1e4
        );
    }
}
