//! Seeded procedural shapes for training variety.
//!
//! A shape is an implicit solid — a signed-distance estimate, negative inside — in
//! the object frame of the built-in objects (metres, x right, y down, front facing
//! −z towards the rig, origin at the centre). It is built from
//!
//! - a **body**: a main superquadric (random radii, exponents, orientation) joined
//!   by 2–5 smaller ones, each by a smooth blend or a sharp union (crease);
//! - **displacement**: low-frequency plane waves (smooth, or ridged with sharp
//!   crests) and dome-shaped bumps or dents;
//! - **step blocks**: boxes half sunk into the body (sharp edges, self-occlusion);
//! - **terraces**: a staircase cut into the front, 2–4 flat treads and risers
//!   (depth discontinuities along straight lines);
//! - **holes**: through-holes (round or slots) roughly along the viewing axis and
//!   deep pockets (round or rectangular) from the front;
//!
//! every part drawn at random from the seed; each shape has at least one of the
//! last three kinds. The solid is clipped to a sphere of [`BOUND_RADIUS_M`] around
//! the origin, so it fits the ~300×300×300 mm working volume at any orientation.
//!
//! It is meshed by dual contouring on a cubic grid: cells crossed by the surface are
//! found by following the surface from seed cells, each gets one vertex that
//! minimises the distance to the tangent planes at its edge crossings (which keeps
//! creases sharp), and each crossed grid edge gives a quad. The cell size is picked
//! per shape (0.6–1.5 mm, about 1 mm for a typical shape) so that the mesh has at
//! most [`MAX_TRIANGLES`] triangles. The mesh is closed apart from pinches where the
//! solid is thinner than a cell, wound counter-clockwise seen from outside; pieces
//! that cuts detach from the body are dropped.

use std::f64::consts::PI;
use std::ops::{Add, Div, Mul, Neg, Sub};

use nalgebra::{Matrix3, Point3, Rotation3, Unit, Vector3};

use super::{hash64, Mesh, Pose};

/// Every point of a procedural solid lies within this distance of the object
/// origin (metres); mesh vertices within it plus one grid cell.
pub const BOUND_RADIUS_M: f64 = 0.125;
/// Most triangles a procedural mesh has.
pub const MAX_TRIANGLES: usize = 200_000;
/// Smallest and largest grid cell (metres) of the meshing.
pub const MIN_CELL_M: f64 = 0.0006;
pub const MAX_CELL_M: f64 = 0.0015;
/// Triangle count the cell size is chosen for (headroom below the maximum).
const TARGET_TRIANGLES: f64 = 170_000.0;
/// Cell of the quick pass that estimates the surface area.
const COARSE_CELL_M: f64 = 0.003;

/// The procedural shape of `seed` as a triangle mesh in its object frame
/// (metres, same conventions and size class as [`super::BuiltinObject::Blob`]).
///
/// Deterministic for a seed; about 0.2–0.3 s in release builds on one core,
/// ~170 k triangles.
///
/// ```
/// use scan::scene::{procedural_default_pose, procedural_mesh, procedural::BOUND_RADIUS_M};
///
/// let mesh = procedural_mesh(3);
/// mesh.validate("procedural")?;
/// assert!(mesh.triangles.len() > 10_000);
/// assert!(mesh.vertices_m.iter().all(|v| v.coords.norm() < BOUND_RADIUS_M + 0.003));
/// assert_eq!(mesh, procedural_mesh(3));
/// assert_eq!(procedural_default_pose().z_m, 0.7);
/// # Ok::<(), scan::Error>(())
/// ```
pub fn procedural_mesh(seed: u64) -> Mesh {
    ProceduralShape::from_seed(seed).mesh()
}

/// The default pose of a procedural shape: centred 700 mm in front of the rig,
/// unrotated (the front of the shape faces the rig), like the blob's.
pub fn procedural_default_pose() -> Pose {
    Pose::at_distance(0.7)
}

/// What a procedural shape is made of (counts of each kind of part).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ProceduralFeatures {
    /// Superquadrics in the body (main one included).
    pub parts: usize,
    /// Of those, joined by a sharp union (a crease) rather than a smooth blend.
    pub sharp_unions: usize,
    /// Waves, ridges, bumps and dents displacing the body.
    pub bumps: usize,
    /// Boxes half sunk into the body.
    pub step_blocks: usize,
    /// Treads of the staircase cut into the front (0: none).
    pub terrace_steps: usize,
    /// Through-holes along (roughly) the viewing axis.
    pub through_holes: usize,
    /// Blind pockets from the front.
    pub pockets: usize,
}

/// A procedural solid drawn from a seed; [`ProceduralShape::mesh`] meshes it.
#[derive(Clone, Debug)]
pub struct ProceduralShape {
    seed: u64,
    parts: Vec<Superquadric>,
    bumps: Vec<Bump>,
    blocks: Vec<BoxShape>,
    terraces: Option<Terraces>,
    cuts: Vec<Cut>,
    features: ProceduralFeatures,
}

impl ProceduralShape {
    /// Draws the shape of `seed`.
    pub fn from_seed(seed: u64) -> ProceduralShape {
        let mut rng = Rng::new(seed);
        let mut f = ProceduralFeatures::default();

        // Body: main superquadric, mostly facing the rig.
        let main_r = Vector3::new(
            rng.range(0.05, 0.08),
            rng.range(0.05, 0.08),
            rng.range(0.035, 0.065),
        );
        let main_rot = Rotation3::from_euler_angles(
            rng.range(-0.25, 0.25),
            rng.range(-0.25, 0.25),
            rng.range(-PI, PI),
        );
        let main_c = Vector3::new(
            rng.range(-0.005, 0.005),
            rng.range(-0.005, 0.005),
            rng.range(-0.005, 0.005),
        );
        let mut parts = vec![Superquadric::new(
            main_c,
            main_rot,
            main_r,
            2.0 / rng.range(0.3, 1.1),
            2.0 / rng.range(0.3, 1.1),
            0.0,
        )];
        // On (or inside) the main body at local direction `u`, depth factor `s`.
        let on_body = |u: Vector3<f64>, s: f64| main_c + main_rot * u.component_mul(&main_r) * s;
        for _ in 0..rng.int(2, 5) {
            let c = on_body(rng.direction(), rng.range(0.5, 0.95));
            let r = Vector3::new(
                rng.range(0.018, 0.05),
                rng.range(0.018, 0.05),
                rng.range(0.018, 0.05),
            );
            let rot = rng.rotation();
            let (e1, e2) = (rng.range(0.25, 1.3), rng.range(0.25, 1.3));
            let blend = if rng.chance(0.3) {
                f.sharp_unions += 1;
                0.0
            } else {
                rng.range(0.004, 0.025)
            };
            parts.push(Superquadric::new(c, rot, r, 2.0 / e1, 2.0 / e2, blend));
        }
        f.parts = parts.len();

        // Displacement: waves / ridges with a bounded total slope, domes.
        let mut bumps = Vec::new();
        let n_waves = rng.int(1, 3);
        for _ in 0..n_waves {
            let k = 2.0 * PI / rng.range(0.03, 0.09);
            let slope = rng.range(0.1, 0.35) / n_waves as f64;
            bumps.push(Bump::Wave {
                k: (rng.direction() * k).into(),
                phase: rng.range(0.0, 2.0 * PI),
                amp: slope / k,
                ridge: rng.chance(0.4),
            });
        }
        for _ in 0..rng.int(0, 3) {
            let sigma = rng.range(0.01, 0.03);
            let sign = if rng.chance(0.6) { 1.0 } else { -1.0 };
            let c = on_body(rng.direction(), 1.0);
            bumps.push(Bump::Dome {
                c: c.into(),
                inv_s2: 1.0 / (sigma * sigma),
                amp: sign * rng.range(0.2, 0.5) * sigma,
            });
        }
        f.bumps = bumps.len();

        // Feature draws; at least one discontinuity per shape.
        let want_blocks = rng.chance(0.45);
        let mut want_terraces = rng.chance(0.5);
        let mut want_holes = rng.chance(0.5);
        let want_pockets = rng.chance(0.5);
        if !(want_blocks || want_terraces || want_holes || want_pockets) {
            if rng.chance(0.5) {
                want_terraces = true;
            } else {
                want_holes = true;
            }
        }

        let mut blocks = Vec::new();
        if want_blocks {
            for _ in 0..rng.int(1, 2) {
                let mut u = rng.direction();
                if rng.chance(0.7) {
                    u.z = -u.z.abs();
                }
                let c = on_body(u, rng.range(0.7, 1.0));
                let rot = if rng.chance(0.5) {
                    Rotation3::from_axis_angle(&Vector3::z_axis(), rng.range(-PI, PI))
                } else {
                    rng.rotation()
                };
                let half = [
                    rng.range(0.008, 0.025),
                    rng.range(0.008, 0.025),
                    rng.range(0.008, 0.025),
                ];
                blocks.push(BoxShape {
                    frame: Frame::new(c, rot),
                    half,
                });
            }
        }
        f.step_blocks = blocks.len();

        let r_small = main_r.x.min(main_r.y);
        let terraces = want_terraces.then(|| {
            let steps = rng.int(2, 4);
            let rot = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.range(-PI, PI));
            let tilt = tilt_rotation(&mut rng, 10f64.to_radians());
            let mut edges = vec![main_r.x * rng.range(-0.6, 0.2)];
            let mut depths = vec![main_c.z - main_r.z * rng.range(0.35, 0.75)];
            for _ in 1..steps {
                let (x, d) = (edges[edges.len() - 1], depths[depths.len() - 1]);
                edges.push(x + rng.range(0.012, 0.03));
                depths.push(d + rng.range(0.006, 0.016));
            }
            // The last tread runs out of the body, or ends in a riser.
            let last = edges[edges.len() - 1];
            edges.push(if rng.chance(0.5) {
                1.0
            } else {
                last + rng.range(0.012, 0.03)
            });
            // Across the whole body, or a notch 30–80 mm wide.
            let (half_width, offset) = if rng.chance(0.4) {
                (1.0, 0.0)
            } else {
                (rng.range(0.015, 0.04), rng.range(-0.3, 0.3) * r_small)
            };
            let rot = tilt * rot;
            Terraces {
                frame: Frame::new(rot * Vector3::new(0.0, offset, 0.0), rot),
                edges,
                depths,
                half_width,
            }
        });
        f.terrace_steps = terraces.as_ref().map_or(0, |t| t.depths.len());

        let mut cuts = Vec::new();
        if want_holes {
            for _ in 0..rng.int(1, 2) {
                let o = Vector3::new(
                    main_c.x + rng.range(-0.35, 0.35) * r_small,
                    main_c.y + rng.range(-0.35, 0.35) * r_small,
                    0.0,
                );
                let spin = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.range(-PI, PI));
                let frame = Frame::new(o, tilt_rotation(&mut rng, 15f64.to_radians()) * spin);
                cuts.push(if rng.chance(0.7) {
                    Cut::Cylinder {
                        frame,
                        r: rng.range(0.008, 0.28 * r_small),
                    }
                } else {
                    Cut::Slot {
                        frame,
                        half: [rng.range(0.008, 0.25 * r_small), rng.range(0.004, 0.012)],
                    }
                });
                f.through_holes += 1;
            }
        }
        if want_pockets {
            const LEN: f64 = 0.3;
            for _ in 0..rng.int(1, 3) {
                let bottom = Vector3::new(
                    main_c.x + rng.range(-0.6, 0.6) * main_r.x,
                    main_c.y + rng.range(-0.6, 0.6) * main_r.y,
                    main_c.z + main_r.z * rng.range(-0.3, 0.4),
                );
                let spin = Rotation3::from_axis_angle(&Vector3::z_axis(), rng.range(-PI, PI));
                let rot = tilt_rotation(&mut rng, 20f64.to_radians()) * spin;
                let axis = rot * Vector3::z();
                cuts.push(if rng.chance(0.6) {
                    Cut::Capped {
                        frame: Frame::new(bottom - axis * LEN, rot),
                        r: rng.range(0.005, 0.016),
                        len: LEN,
                    }
                } else {
                    Cut::Block(BoxShape {
                        frame: Frame::new(bottom - axis * (LEN / 2.0), rot),
                        half: [rng.range(0.005, 0.018), rng.range(0.005, 0.018), LEN / 2.0],
                    })
                });
                f.pockets += 1;
            }
        }

        ProceduralShape {
            seed,
            parts,
            bumps,
            blocks,
            terraces,
            cuts,
            features: f,
        }
    }

    /// The seed this shape was drawn from.
    pub fn seed(&self) -> u64 {
        self.seed
    }

    /// What the shape is made of.
    pub fn features(&self) -> ProceduralFeatures {
        self.features
    }

    /// Signed-distance estimate at an object-frame point (metres, negative inside).
    /// Exact near the cuts and blocks; elsewhere an estimate with the right sign.
    pub fn sdf(&self, p: &Point3<f64>) -> f64 {
        self.eval(&[p.x, p.y, p.z])
    }

    /// The grid cell (metres) [`ProceduralShape::mesh`] uses: the one that gives
    /// about 170 k triangles, within [`MIN_CELL_M`]–[`MAX_CELL_M`].
    pub fn cell_m(&self) -> f64 {
        let quads = Contour::new(self, COARSE_CELL_M).count_quads();
        let coarse_triangles = (2 * quads).max(1) as f64;
        (COARSE_CELL_M * (coarse_triangles / TARGET_TRIANGLES).sqrt()).clamp(MIN_CELL_M, MAX_CELL_M)
    }

    /// The mesh, at the cell size of [`ProceduralShape::cell_m`] (coarser if that
    /// gave more than [`MAX_TRIANGLES`] triangles).
    pub fn mesh(&self) -> Mesh {
        let mut cell = self.cell_m();
        loop {
            let m = self.mesh_with_cell(cell);
            let n = m.triangles.len();
            if n <= MAX_TRIANGLES || cell >= MAX_CELL_M {
                return m;
            }
            cell = (cell * (n as f64 / TARGET_TRIANGLES).sqrt()).min(MAX_CELL_M);
        }
    }

    /// The mesh on a grid of `cell_m` cells (metres; clamped to 0.3–20 mm).
    pub fn mesh_with_cell(&self, cell_m: f64) -> Mesh {
        Contour::new(self, cell_m.clamp(0.0003, 0.02)).mesh()
    }

    fn eval<T: Real>(&self, p: &[T; 3]) -> T {
        let pv = [p[0].val(), p[1].val(), p[2].val()];
        let mut d = self.parts[0].dist(p);
        for part in &self.parts[1..] {
            // Parts too far to change the (smooth) minimum are skipped exactly.
            if part.lower_bound(&pv) >= d.val() + part.blend_m {
                continue;
            }
            d = if part.blend_m > 0.0 {
                smin(d, part.dist(p), part.blend_m)
            } else {
                d.min(part.dist(p))
            };
        }
        for b in &self.bumps {
            d = d - b.eval(p);
        }
        for b in &self.blocks {
            d = d.min(b.dist(p));
        }
        if let Some(t) = &self.terraces {
            d = d.max(-t.removed_dist(p));
        }
        for c in &self.cuts {
            d = d.max(-c.dist(p));
        }
        d.max(norm3(p).add_c(-BOUND_RADIUS_M))
    }
}

// ---------------------------------------------------------------- random draws

/// SplitMix64 stream.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        Rng(hash64(seed ^ 0x7072_6f63_6564_7572))
    }
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        hash64(self.0)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// Uniform integer in `lo..=hi`.
    fn int(&mut self, lo: usize, hi: usize) -> usize {
        lo + (self.next() % (hi - lo + 1) as u64) as usize
    }
    fn direction(&mut self) -> Vector3<f64> {
        let z = self.range(-1.0, 1.0);
        let phi = self.range(0.0, 2.0 * PI);
        let s = (1.0 - z * z).max(0.0).sqrt();
        Vector3::new(s * phi.cos(), s * phi.sin(), z)
    }
    /// Uniformly distributed rotation (Shoemake).
    fn rotation(&mut self) -> Rotation3<f64> {
        let (u1, u2, u3) = (self.unit(), self.unit(), self.unit());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let q = nalgebra::Quaternion::new(
            b * (2.0 * PI * u3).cos(),
            a * (2.0 * PI * u2).sin(),
            a * (2.0 * PI * u2).cos(),
            b * (2.0 * PI * u3).sin(),
        );
        nalgebra::UnitQuaternion::from_quaternion(q).to_rotation_matrix()
    }
}

/// A rotation tilting +z by up to `max_rad` towards a random direction.
fn tilt_rotation(rng: &mut Rng, max_rad: f64) -> Rotation3<f64> {
    let phi = rng.range(0.0, 2.0 * PI);
    let axis = Unit::new_normalize(Vector3::new(phi.cos(), phi.sin(), 0.0));
    Rotation3::from_axis_angle(&axis, rng.range(0.0, max_rad))
}

// ------------------------------------------- values with optional gradients

/// Scalars the distance function is written over: `f64`, or [`Dual`] for the
/// value with its gradient.
trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    fn cst(x: f64) -> Self;
    fn val(self) -> f64;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `self^p` for `self ≥ 0`.
    fn powf(self, p: f64) -> Self;
    fn sin(self) -> Self;
    fn exp(self) -> Self;
    fn scale(self, k: f64) -> Self;
    fn add_c(self, k: f64) -> Self;
    fn min(self, o: Self) -> Self {
        if self.val() <= o.val() {
            self
        } else {
            o
        }
    }
    fn max(self, o: Self) -> Self {
        if self.val() >= o.val() {
            self
        } else {
            o
        }
    }
}

impl Real for f64 {
    fn cst(x: f64) -> f64 {
        x
    }
    fn val(self) -> f64 {
        self
    }
    fn sqrt(self) -> f64 {
        f64::sqrt(self)
    }
    fn abs(self) -> f64 {
        f64::abs(self)
    }
    fn powf(self, p: f64) -> f64 {
        f64::powf(self, p)
    }
    fn sin(self) -> f64 {
        f64::sin(self)
    }
    fn exp(self) -> f64 {
        f64::exp(self)
    }
    fn scale(self, k: f64) -> f64 {
        self * k
    }
    fn add_c(self, k: f64) -> f64 {
        self + k
    }
}

/// A value with its gradient (forward-mode automatic differentiation).
#[derive(Clone, Copy, Debug)]
struct Dual {
    v: f64,
    g: [f64; 3],
}

impl Dual {
    fn var(v: f64, axis: usize) -> Dual {
        let mut g = [0.0; 3];
        g[axis] = 1.0;
        Dual { v, g }
    }
    fn chain(self, v: f64, dv: f64) -> Dual {
        Dual {
            v,
            g: self.g.map(|x| x * dv),
        }
    }
}

impl Add for Dual {
    type Output = Dual;
    fn add(self, o: Dual) -> Dual {
        Dual {
            v: self.v + o.v,
            g: [self.g[0] + o.g[0], self.g[1] + o.g[1], self.g[2] + o.g[2]],
        }
    }
}
impl Sub for Dual {
    type Output = Dual;
    fn sub(self, o: Dual) -> Dual {
        Dual {
            v: self.v - o.v,
            g: [self.g[0] - o.g[0], self.g[1] - o.g[1], self.g[2] - o.g[2]],
        }
    }
}
impl Mul for Dual {
    type Output = Dual;
    #[allow(clippy::suspicious_arithmetic_impl)] // product rule
    fn mul(self, o: Dual) -> Dual {
        Dual {
            v: self.v * o.v,
            g: [0, 1, 2].map(|i| self.g[i] * o.v + o.g[i] * self.v),
        }
    }
}
impl Div for Dual {
    type Output = Dual;
    fn div(self, o: Dual) -> Dual {
        let inv = 1.0 / o.v;
        Dual {
            v: self.v * inv,
            g: [0, 1, 2].map(|i| (self.g[i] * o.v - o.g[i] * self.v) * inv * inv),
        }
    }
}
impl Neg for Dual {
    type Output = Dual;
    fn neg(self) -> Dual {
        Dual {
            v: -self.v,
            g: self.g.map(|x| -x),
        }
    }
}

impl Real for Dual {
    fn cst(x: f64) -> Dual {
        Dual { v: x, g: [0.0; 3] }
    }
    fn val(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Dual {
        let s = self.v.sqrt();
        self.chain(s, if s > 1e-300 { 0.5 / s } else { 0.0 })
    }
    fn abs(self) -> Dual {
        if self.v < 0.0 {
            -self
        } else {
            self
        }
    }
    fn powf(self, p: f64) -> Dual {
        let r = self.v.powf(p);
        self.chain(r, if self.v > 1e-300 { p * r / self.v } else { 0.0 })
    }
    fn sin(self) -> Dual {
        self.chain(self.v.sin(), self.v.cos())
    }
    fn exp(self) -> Dual {
        let e = self.v.exp();
        self.chain(e, e)
    }
    fn scale(self, k: f64) -> Dual {
        self.chain(self.v * k, k)
    }
    fn add_c(self, k: f64) -> Dual {
        Dual {
            v: self.v + k,
            g: self.g,
        }
    }
}

fn norm3<T: Real>(p: &[T; 3]) -> T {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

/// Polynomial smooth minimum with blend width `k > 0`; equals `min` when the two
/// differ by `k` or more.
fn smin<T: Real>(a: T, b: T, k: f64) -> T {
    let h = (T::cst(k) - (a - b).abs()).max(T::cst(0.0)).scale(1.0 / k);
    a.min(b) - (h * h).scale(k * 0.25)
}

/// Distance to a 3-D box given the per-axis offsets `|q| − half`.
fn box3<T: Real>(a: [T; 3]) -> T {
    let m = a[0].max(a[1]).max(a[2]);
    if m.val() <= 0.0 {
        m
    } else {
        let z = T::cst(0.0);
        let o = a.map(|x| x.max(z));
        (o[0] * o[0] + o[1] * o[1] + o[2] * o[2]).sqrt()
    }
}

/// Distance to a 2-D box given the per-axis offsets `|q| − half`.
fn box2<T: Real>(x: T, y: T) -> T {
    let m = x.max(y);
    if m.val() <= 0.0 {
        m
    } else {
        let z = T::cst(0.0);
        let (x, y) = (x.max(z), y.max(z));
        (x * x + y * y).sqrt()
    }
}

// ------------------------------------------------------------------ primitives

/// A local frame: origin and axes (unit, in object coordinates).
#[derive(Clone, Debug)]
struct Frame {
    c: [f64; 3],
    axes: [[f64; 3]; 3],
}

impl Frame {
    /// Frame at `c` whose axes are the columns of `rot` (local → object).
    fn new(c: Vector3<f64>, rot: Rotation3<f64>) -> Frame {
        let m: &Matrix3<f64> = rot.matrix();
        Frame {
            c: c.into(),
            axes: [0, 1, 2].map(|j| [m[(0, j)], m[(1, j)], m[(2, j)]]),
        }
    }
    fn local<T: Real>(&self, p: &[T; 3]) -> [T; 3] {
        let d = [
            p[0].add_c(-self.c[0]),
            p[1].add_c(-self.c[1]),
            p[2].add_c(-self.c[2]),
        ];
        self.axes
            .map(|a| d[0].scale(a[0]) + d[1].scale(a[1]) + d[2].scale(a[2]))
    }
}

/// Superquadric `((|x/a|^p + |y/b|^p)^(q/p) + |z/c|^q)^(1/q) = 1`; distance
/// estimate `(n − 1)·min(a, b, c)`.
#[derive(Clone, Debug)]
struct Superquadric {
    frame: Frame,
    inv_r: [f64; 3],
    r_min: f64,
    r_max: f64,
    p_xy: f64,
    p_z: f64,
    /// Smooth-blend width with the parts before it (0: sharp union).
    blend_m: f64,
}

impl Superquadric {
    fn new(
        c: Vector3<f64>,
        rot: Rotation3<f64>,
        r: Vector3<f64>,
        p_xy: f64,
        p_z: f64,
        blend_m: f64,
    ) -> Superquadric {
        Superquadric {
            frame: Frame::new(c, rot),
            inv_r: [1.0 / r.x, 1.0 / r.y, 1.0 / r.z],
            r_min: r.min(),
            r_max: r.max(),
            p_xy,
            p_z,
            blend_m,
        }
    }

    fn dist<T: Real>(&self, p: &[T; 3]) -> T {
        let q = self.frame.local(p);
        let ax = q[0].scale(self.inv_r[0]).abs().powf(self.p_xy);
        let ay = q[1].scale(self.inv_r[1]).abs().powf(self.p_xy);
        let az = q[2].scale(self.inv_r[2]).abs().powf(self.p_z);
        let n = ((ax + ay).powf(self.p_z / self.p_xy) + az).powf(1.0 / self.p_z);
        n.add_c(-1.0).scale(self.r_min)
    }

    /// A lower bound of [`Superquadric::dist`]: `n ≥ ‖q‖∞ ≥ |p − c| / (√3 r_max)`.
    fn lower_bound(&self, p: &[f64; 3]) -> f64 {
        let c = self.frame.c;
        let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
        (d / (3f64.sqrt() * self.r_max) - 1.0) * self.r_min
    }
}

/// Surface displacement (positive: outward).
#[derive(Clone, Debug)]
enum Bump {
    /// `amp·sin(k·p + phase)`, or a ridge `amp·(1 − 2|sin((k·p + phase)/2)|)`
    /// with sharp crests.
    Wave {
        k: [f64; 3],
        phase: f64,
        amp: f64,
        ridge: bool,
    },
    /// Gaussian dome (or dent, `amp < 0`).
    Dome { c: [f64; 3], inv_s2: f64, amp: f64 },
}

impl Bump {
    fn eval<T: Real>(&self, p: &[T; 3]) -> T {
        match self {
            Bump::Wave {
                k,
                phase,
                amp,
                ridge,
            } => {
                let s = (p[0].scale(k[0]) + p[1].scale(k[1]) + p[2].scale(k[2])).add_c(*phase);
                if *ridge {
                    (T::cst(1.0) - s.scale(0.5).sin().abs().scale(2.0)).scale(*amp)
                } else {
                    s.sin().scale(*amp)
                }
            }
            Bump::Dome { c, inv_s2, amp } => {
                let d = [p[0].add_c(-c[0]), p[1].add_c(-c[1]), p[2].add_c(-c[2])];
                let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                (-d2.scale(*inv_s2)).exp().scale(*amp)
            }
        }
    }
}

/// Box with half extents along its frame's axes (exact distance).
#[derive(Clone, Debug)]
struct BoxShape {
    frame: Frame,
    half: [f64; 3],
}

impl BoxShape {
    fn dist<T: Real>(&self, p: &[T; 3]) -> T {
        let q = self.frame.local(p);
        box3([0, 1, 2].map(|i| q[i].abs().add_c(-self.half[i])))
    }
}

/// Staircase removed from the front: over local `x ∈ [edges[i], edges[i+1]]`,
/// `|y| ≤ half_width`, everything with local `z < depths[i]`.
#[derive(Clone, Debug)]
struct Terraces {
    frame: Frame,
    edges: Vec<f64>,
    depths: Vec<f64>,
    half_width: f64,
}

impl Terraces {
    fn removed_dist<T: Real>(&self, p: &[T; 3]) -> T {
        let q = self.frame.local(p);
        let dy = q[1].abs().add_c(-self.half_width);
        let mut d = T::cst(1.0);
        for (i, (x, &depth)) in self.edges.windows(2).zip(&self.depths).enumerate() {
            let dx = (-q[0]).add_c(x[0]).max(q[0].add_c(-x[1]));
            let di = box3([dx, dy, q[2].add_c(-depth)]);
            d = if i == 0 { di } else { d.min(di) };
        }
        d
    }
}

/// Material removed by a hole or pocket (exact distances).
#[derive(Clone, Debug)]
enum Cut {
    /// Infinite cylinder along the frame's z axis.
    Cylinder { frame: Frame, r: f64 },
    /// Infinite slot (rectangular prism) along the frame's z axis.
    Slot { frame: Frame, half: [f64; 2] },
    /// Cylinder along the frame's z axis from its origin to `len`.
    Capped { frame: Frame, r: f64, len: f64 },
    /// Rectangular pocket.
    Block(BoxShape),
}

impl Cut {
    fn dist<T: Real>(&self, p: &[T; 3]) -> T {
        match self {
            Cut::Cylinder { frame, r } => {
                let q = frame.local(p);
                (q[0] * q[0] + q[1] * q[1]).sqrt().add_c(-r)
            }
            Cut::Slot { frame, half } => {
                let q = frame.local(p);
                box2(q[0].abs().add_c(-half[0]), q[1].abs().add_c(-half[1]))
            }
            Cut::Capped { frame, r, len } => {
                let q = frame.local(p);
                let rho = (q[0] * q[0] + q[1] * q[1]).sqrt().add_c(-r);
                let along = q[2].add_c(-len / 2.0).abs().add_c(-len / 2.0);
                box2(rho, along)
            }
            Cut::Block(b) => b.dist(p),
        }
    }
}

// ------------------------------------------------------------- dual contouring

/// Bricks of 8³ grid points: a sparse array over the grid.
const BRICK: i64 = 8;

struct Sparse<T: Copy> {
    /// Bricks per axis.
    nb: i64,
    /// Brick number in `bricks` per brick position (`u32::MAX`: none yet).
    table: Vec<u32>,
    bricks: Vec<[T; 512]>,
    empty: T,
}

impl<T: Copy> Sparse<T> {
    /// Over grid points `0..=n` per axis, every entry `empty`.
    fn new(n: i64, empty: T) -> Sparse<T> {
        let nb = n / BRICK + 1;
        Sparse {
            nb,
            table: vec![u32::MAX; (nb * nb * nb) as usize],
            bricks: Vec::new(),
            empty,
        }
    }
    fn slot(&self, p: [i64; 3]) -> (usize, usize) {
        let b = p.map(|i| i / BRICK);
        let l = p.map(|i| i % BRICK);
        (
            ((b[2] * self.nb + b[1]) * self.nb + b[0]) as usize,
            ((l[2] * BRICK + l[1]) * BRICK + l[0]) as usize,
        )
    }
    fn get(&self, p: [i64; 3]) -> T {
        if p.iter().any(|&i| i < 0 || i / BRICK >= self.nb) {
            return self.empty;
        }
        let (b, l) = self.slot(p);
        match self.table[b] {
            u32::MAX => self.empty,
            id => self.bricks[id as usize][l],
        }
    }
    fn get_mut(&mut self, p: [i64; 3]) -> &mut T {
        let (b, l) = self.slot(p);
        if self.table[b] == u32::MAX {
            self.table[b] = self.bricks.len() as u32;
            self.bricks.push([self.empty; 512]);
        }
        &mut self.bricks[self.table[b] as usize][l]
    }
}

/// Corner offsets of a cell; corner `b` has offset `(b & 1, b >> 1 & 1, b >> 2 & 1)`.
const CORNERS: [[i64; 3]; 8] = [
    [0, 0, 0],
    [1, 0, 0],
    [0, 1, 0],
    [1, 1, 0],
    [0, 0, 1],
    [1, 0, 1],
    [0, 1, 1],
    [1, 1, 1],
];

/// The cell holding grid points `p` and `q`, neighbours along direction `d`.
fn seed_cell(p: [i64; 3], q: [i64; 3], d: [i64; 3]) -> [i64; 3] {
    [0, 1, 2].map(|i| if d[i] == 0 { p[i] } else { p[i].min(q[i]) })
}

/// One grid edge crossed by the surface.
struct Crossing {
    /// Lower grid point and axis.
    lower: [i64; 3],
    axis: usize,
    lower_inside: bool,
    /// Crossing point by linear interpolation.
    point: Vector3<f64>,
    /// Tangent plane there: a point on it and its unit normal.
    plane_point: Vector3<f64>,
    normal: Vector3<f64>,
}

/// The surface-following dual-contouring mesher over one grid.
struct Contour<'a> {
    shape: &'a ProceduralShape,
    h: f64,
    origin: f64,
    /// Cells per axis (grid points `0..=n`).
    n: i64,
    /// Distance values at grid points (NaN: not evaluated yet).
    values: Sparse<f64>,
    /// Index in `cell_list` of each crossed cell (by its lowest corner).
    cells: Sparse<u32>,
    cell_list: Vec<[i64; 3]>,
}

impl<'a> Contour<'a> {
    fn new(shape: &'a ProceduralShape, h: f64) -> Contour<'a> {
        let half = BOUND_RADIUS_M + 3.0 * h;
        let n = 2 * (half / h).ceil() as i64;
        Contour {
            shape,
            h,
            origin: -(n as f64) * h * 0.5,
            n,
            values: Sparse::new(n, f64::NAN),
            cells: Sparse::new(n, u32::MAX),
            cell_list: Vec::new(),
        }
    }

    fn pos(&self, p: [i64; 3]) -> [f64; 3] {
        p.map(|i| self.origin + i as f64 * self.h)
    }

    fn value(&mut self, p: [i64; 3]) -> f64 {
        let shape = self.shape;
        let x = self.pos(p);
        let v = self.values.get_mut(p);
        if v.is_nan() {
            *v = shape.eval(&x);
        }
        *v
    }

    fn corner_values(&mut self, c: [i64; 3]) -> [f64; 8] {
        CORNERS.map(|o| self.value([c[0] + o[0], c[1] + o[1], c[2] + o[2]]))
    }

    fn add_cell(&mut self, c: [i64; 3]) {
        if c.iter().any(|&i| i < 0 || i >= self.n) {
            return;
        }
        let next = self.cell_list.len() as u32;
        let slot = self.cells.get_mut(c);
        if *slot == u32::MAX {
            *slot = next;
            self.cell_list.push(c);
        }
    }

    /// Finds every cell crossed by the surface pieces met along the 26 grid
    /// lines from the centre (the body and all connected to it).
    fn trace(&mut self) {
        let m = self.n / 2;
        for dx in -1i64..=1 {
            for dy in -1i64..=1 {
                for dz in -1i64..=1 {
                    if (dx, dy, dz) == (0, 0, 0) {
                        continue;
                    }
                    let d = [dx, dy, dz];
                    let mut prev: Option<([i64; 3], f64)> = None;
                    for k in 0.. {
                        let p = [m + k * dx, m + k * dy, m + k * dz];
                        if p.iter().any(|&i| i < 0 || i > self.n) {
                            break;
                        }
                        let v = self.value(p);
                        if let Some((q, w)) = prev {
                            if (v < 0.0) != (w < 0.0) {
                                self.add_cell(seed_cell(p, q, d));
                            }
                        }
                        prev = Some((p, v));
                    }
                }
            }
        }
        // Breadth-first over faces the surface crosses.
        let mut head = 0;
        while head < self.cell_list.len() {
            let c = self.cell_list[head];
            head += 1;
            let v = self.corner_values(c);
            for a in 0..3 {
                for s in 0..2 {
                    let inside = CORNERS
                        .iter()
                        .zip(&v)
                        .filter(|(o, &x)| o[a] == s && x < 0.0)
                        .count();
                    if inside != 0 && inside != 4 {
                        let mut nb = c;
                        nb[a] += if s == 1 { 1 } else { -1 };
                        self.add_cell(nb);
                    }
                }
            }
        }
    }

    /// Quads the full mesh would have (crossed edges), without computing them.
    fn count_quads(&mut self) -> usize {
        self.trace();
        let mut count = 0;
        for ci in 0..self.cell_list.len() {
            let c = self.cell_list[ci];
            let v0 = self.value(c);
            for a in 0..3 {
                let mut p = c;
                p[a] += 1;
                if (self.value(p) < 0.0) != (v0 < 0.0) {
                    count += 1;
                }
            }
        }
        count
    }

    fn crossing(&self, lower: [i64; 3], axis: usize, v0: f64, v1: f64) -> Crossing {
        let t = (v0 / (v0 - v1)).clamp(0.0, 1.0);
        let mut x = self.pos(lower);
        x[axis] += t * self.h;
        let d = self
            .shape
            .eval(&[Dual::var(x[0], 0), Dual::var(x[1], 1), Dual::var(x[2], 2)]);
        let point = Vector3::from(x);
        let g = Vector3::from(d.g);
        let gn = g.norm();
        let lower_inside = v0 < 0.0;
        let (plane_point, normal) = if gn > 1e-9 && gn.is_finite() {
            let n = g / gn;
            (point - n * (d.v / gn).clamp(-self.h, self.h), n)
        } else {
            let mut n = Vector3::zeros();
            n[axis] = if lower_inside { 1.0 } else { -1.0 };
            (point, n)
        };
        Crossing {
            lower,
            axis,
            lower_inside,
            point,
            plane_point,
            normal,
        }
    }

    fn mesh(&mut self) -> Mesh {
        self.trace();
        // Crossed edges, each owned by the cell at its lower end.
        let mut crossings = Vec::new();
        let mut owned = vec![[u32::MAX; 3]; self.cell_list.len()];
        for (ci, own) in owned.iter_mut().enumerate() {
            let c = self.cell_list[ci];
            let v0 = self.value(c);
            for (a, slot) in own.iter_mut().enumerate() {
                let mut p = c;
                p[a] += 1;
                let v1 = self.value(p);
                if (v1 < 0.0) != (v0 < 0.0) {
                    *slot = crossings.len() as u32;
                    crossings.push(self.crossing(c, a, v0, v1));
                }
            }
        }
        // One vertex per crossed cell: least squares to the tangent planes,
        // regularised towards the mean crossing, kept in the cell.
        let mut vertices = Vec::with_capacity(self.cell_list.len());
        for ci in 0..self.cell_list.len() {
            let c = self.cell_list[ci];
            let v = self.corner_values(c);
            let mut planes: Vec<&Crossing> = Vec::with_capacity(12);
            for a in 0..3usize {
                for (b0, o) in CORNERS.iter().enumerate() {
                    if o[a] != 0 {
                        continue;
                    }
                    let b1 = b0 | (1 << a);
                    if (v[b0] < 0.0) == (v[b1] < 0.0) {
                        continue;
                    }
                    let lower = [c[0] + o[0], c[1] + o[1], c[2] + o[2]];
                    let owner = self.cells.get(lower);
                    if let Some(e) = owned
                        .get(owner as usize)
                        .and_then(|o| crossings.get(o[a] as usize))
                    {
                        planes.push(e);
                    }
                }
            }
            let lo = Vector3::from(self.pos(c));
            let hi = lo.add_scalar(self.h);
            let x = if planes.is_empty() {
                (lo + hi) * 0.5
            } else {
                let mass =
                    planes.iter().map(|p| p.point).sum::<Vector3<f64>>() / planes.len() as f64;
                let mut ata = Matrix3::identity() * (0.05 * planes.len() as f64);
                let mut atb = Vector3::zeros();
                for p in &planes {
                    ata += p.normal * p.normal.transpose();
                    atb += p.normal * p.normal.dot(&(p.plane_point - mass));
                }
                let y = ata.try_inverse().map_or(Vector3::zeros(), |inv| inv * atb);
                (mass + y).sup(&lo).inf(&hi)
            };
            vertices.push(Point3::from(x));
        }
        // One quad per crossed edge, from the four cells around it.
        let mut triangles = Vec::with_capacity(2 * crossings.len());
        for e in &crossings {
            let (u, w) = ((e.axis + 1) % 3, (e.axis + 2) % 3);
            let around = [(1, 1), (0, 1), (0, 0), (1, 0)].map(|(du, dw)| {
                let mut c = e.lower;
                c[u] -= du;
                c[w] -= dw;
                Some(self.cells.get(c)).filter(|&i| i != u32::MAX)
            });
            let [Some(a), Some(b), Some(c), Some(d)] = around else {
                continue;
            };
            let q = if e.lower_inside {
                [a, b, c, d]
            } else {
                [d, c, b, a]
            };
            let p = q.map(|i| vertices[i as usize]);
            let flatness = |t1: [usize; 3], t2: [usize; 3]| {
                let n = |t: [usize; 3]| (p[t[1]] - p[t[0]]).cross(&(p[t[2]] - p[t[0]]));
                let (n1, n2) = (n(t1), n(t2));
                let l = n1.norm() * n2.norm();
                if l > 0.0 {
                    n1.dot(&n2) / l
                } else {
                    -2.0
                }
            };
            if flatness([0, 1, 2], [0, 2, 3]) >= flatness([0, 1, 3], [1, 2, 3]) {
                triangles.push([q[0], q[1], q[2]]);
                triangles.push([q[0], q[2], q[3]]);
            } else {
                triangles.push([q[0], q[1], q[3]]);
                triangles.push([q[1], q[2], q[3]]);
            }
        }
        Mesh {
            vertices_m: vertices,
            triangles,
            uvs: None,
        }
        .without_degenerate()
    }
}
