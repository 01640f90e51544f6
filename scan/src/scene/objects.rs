//! Built-in procedural objects, named after the paper's test objects, plus plain
//! shapes. Each is given in its object frame (metres, x right, y down, front
//! facing −z towards the rig) with a default material and pose.

use std::f64::consts::PI;

use nalgebra::{Point3, Vector3};

use super::{Material, Mesh, Pattern, Pose};

/// The built-in objects.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BuiltinObject {
    /// Flat 280×210 mm board with circular targets.
    TestField,
    /// Surface of revolution, 240 mm tall, painted and lettered.
    Vase,
    /// Blobby figure: body, head, pointed hat, nose.
    Gnome,
    /// Bas-relief height field of a face profile (in the spirit of Nefertiti).
    Relief,
    /// Head-and-shoulders shape (in the spirit of David).
    Bust,
    /// Random blobby shape (training variety); its seed picks the shape.
    Blob,
    /// 300×300 mm plane.
    Plane,
    /// 100 mm radius sphere.
    Sphere,
    /// 160 mm cube.
    Box,
}

impl BuiltinObject {
    pub const ALL: [BuiltinObject; 9] = [
        BuiltinObject::TestField,
        BuiltinObject::Vase,
        BuiltinObject::Gnome,
        BuiltinObject::Relief,
        BuiltinObject::Bust,
        BuiltinObject::Blob,
        BuiltinObject::Plane,
        BuiltinObject::Sphere,
        BuiltinObject::Box,
    ];

    pub fn name(self) -> &'static str {
        match self {
            BuiltinObject::TestField => "test-field",
            BuiltinObject::Vase => "vase",
            BuiltinObject::Gnome => "gnome",
            BuiltinObject::Relief => "relief",
            BuiltinObject::Bust => "bust",
            BuiltinObject::Blob => "blob",
            BuiltinObject::Plane => "plane",
            BuiltinObject::Sphere => "sphere",
            BuiltinObject::Box => "box",
        }
    }

    pub fn from_name(s: &str) -> Option<BuiltinObject> {
        BuiltinObject::ALL.into_iter().find(|o| o.name() == s)
    }

    /// Names of all built-in objects, comma separated (for messages and `--help`).
    pub fn names() -> String {
        BuiltinObject::ALL.map(|o| o.name()).join(", ")
    }

    /// The default pattern of this object's material.
    pub fn default_pattern(self) -> Pattern {
        match self {
            BuiltinObject::TestField => Pattern::Targets,
            BuiltinObject::Vase => Pattern::Mixed,
            BuiltinObject::Gnome => Pattern::Patches,
            BuiltinObject::Relief => Pattern::Noise,
            BuiltinObject::Bust => Pattern::Strokes,
            BuiltinObject::Blob => Pattern::Mixed,
            BuiltinObject::Plane => Pattern::Uniform,
            BuiltinObject::Sphere => Pattern::Checkers,
            BuiltinObject::Box => Pattern::Strokes,
        }
    }

    /// The default pose: centred 700 mm in front of the rig (the convergence
    /// point), turned so that more than one face is seen where that matters.
    pub fn default_pose(self) -> Pose {
        let mut pose = Pose::at_distance(0.7);
        match self {
            BuiltinObject::Box => {
                pose.yaw_deg = 35.0;
                pose.pitch_deg = -20.0;
            }
            BuiltinObject::TestField => pose.yaw_deg = 10.0,
            BuiltinObject::Plane => pose.yaw_deg = 15.0,
            _ => {}
        }
        pose
    }

    /// The object's mesh in its own frame. `seed` only changes [`BuiltinObject::Blob`].
    pub fn mesh(self, seed: u64) -> Mesh {
        match self {
            BuiltinObject::Plane => plate(0.30, 0.30, 8, 8),
            BuiltinObject::TestField => plate(0.28, 0.21, 8, 6),
            BuiltinObject::Sphere => star_shaped(Point3::origin(), 192, 96, |_| 0.1),
            BuiltinObject::Box => cube(0.16),
            BuiltinObject::Vase => vase(),
            BuiltinObject::Gnome => star_shaped(Point3::origin(), 384, 192, gnome_radius),
            BuiltinObject::Bust => bust(),
            BuiltinObject::Blob => {
                let bumps = blob_bumps(seed);
                star_shaped(Point3::origin(), 288, 144, move |d| blob_radius(&bumps, d))
            }
            BuiltinObject::Relief => relief(),
        }
    }

    /// Default material of this object.
    pub fn material(self, seed: u64) -> Material {
        Material::matte(self.default_pattern(), seed)
    }
}

/// A flat plate in the object z = 0 plane, facing −z.
fn plate(w: f64, h: f64, ns: usize, nt: usize) -> Mesh {
    Mesh::grid(ns, nt, |s, t| {
        Point3::new((s - 0.5) * w, (t - 0.5) * h, 0.0)
    })
}

/// Closed cube of side `a` centred on the origin.
fn cube(a: f64) -> Mesh {
    let h = a / 2.0;
    let mut m = Mesh {
        uvs: Some(Vec::new()),
        ..Default::default()
    };
    // Each face: origin corner and two edge vectors (u × v points outward).
    let faces: [([f64; 3], [f64; 3], [f64; 3]); 6] = [
        ([-h, -h, -h], [a, 0.0, 0.0], [0.0, a, 0.0]), // front (−z)
        ([-h, -h, h], [0.0, a, 0.0], [a, 0.0, 0.0]),
        ([-h, -h, -h], [0.0, a, 0.0], [0.0, 0.0, a]),
        ([h, -h, -h], [0.0, 0.0, a], [0.0, a, 0.0]),
        ([-h, -h, -h], [0.0, 0.0, a], [a, 0.0, 0.0]),
        ([-h, h, -h], [a, 0.0, 0.0], [0.0, 0.0, a]),
    ];
    for (o, u, v) in faces {
        let mut f = Mesh::grid(8, 8, |s, t| {
            Point3::new(
                o[0] + s * u[0] + t * v[0],
                o[1] + s * u[1] + t * v[1],
                o[2] + s * u[2] + t * v[2],
            )
        });
        let n = Vector3::from(u).cross(&Vector3::from(v));
        let centre = Vector3::new(o[0], o[1], o[2]) + (Vector3::from(u) + Vector3::from(v)) * 0.5;
        if n.dot(&centre) < 0.0 {
            for t in &mut f.triangles {
                t.swap(1, 2);
            }
        }
        m.append(&f);
    }
    m
}

/// A closed star-shaped surface around `centre`: radius `r(direction)` on a
/// latitude/longitude grid of `n_lon × n_lat` quads.
fn star_shaped(
    centre: Point3<f64>,
    n_lon: usize,
    n_lat: usize,
    r: impl Fn(&Vector3<f64>) -> f64,
) -> Mesh {
    let mut m = Mesh::grid(n_lon, n_lat, |s, t| {
        let lon = 2.0 * PI * s;
        let lat = PI * t; // 0 at the top (−y), π at the bottom
        let d = Vector3::new(lat.sin() * lon.sin(), -lat.cos(), -lat.sin() * lon.cos());
        centre + d * r(&d)
    });
    // Seam and poles duplicate vertices; orient outward.
    for t in &mut m.triangles {
        t.swap(1, 2);
    }
    let m = m.without_degenerate();
    orient_outward(m, centre)
}

fn orient_outward(mut m: Mesh, centre: Point3<f64>) -> Mesh {
    let v = &m.vertices_m;
    let mut flips = 0i64;
    for t in &m.triangles {
        let [a, b, c] = t.map(|i| v[i as usize]);
        let n = (b - a).cross(&(c - a));
        flips += if n.dot(&(a - centre)) < 0.0 { 1 } else { -1 };
    }
    if flips > 0 {
        for t in &mut m.triangles {
            t.swap(1, 2);
        }
    }
    m
}

/// Smooth maximum of two radii (blend width `k`, metres).
fn smax(a: f64, b: f64, k: f64) -> f64 {
    let h = (0.5 + 0.5 * (a - b) / k).clamp(0.0, 1.0);
    b + (a - b) * h + k * h * (1.0 - h)
}

/// Far distance from the origin along unit `d` to the ellipsoid with centre `c`
/// and radii `r` (0 where the ray misses it).
fn ellipsoid_exit(d: &Vector3<f64>, c: Vector3<f64>, r: Vector3<f64>) -> f64 {
    let o = -c.component_div(&r);
    let dd = d.component_div(&r);
    let a = dd.dot(&dd);
    let b = 2.0 * o.dot(&dd);
    let cc = o.dot(&o) - 1.0;
    let disc = b * b - 4.0 * a * cc;
    if disc < 0.0 {
        return 0.0;
    }
    ((-b + disc.sqrt()) / (2.0 * a)).max(0.0)
}

fn gnome_radius(d: &Vector3<f64>) -> f64 {
    // Body, head, hat (a stretched ellipsoid), nose, beard bulge.
    let body = ellipsoid_exit(
        d,
        Vector3::new(0.0, 0.04, 0.0),
        Vector3::new(0.075, 0.085, 0.065),
    );
    let head = ellipsoid_exit(
        d,
        Vector3::new(0.0, -0.05, -0.005),
        Vector3::new(0.05, 0.048, 0.05),
    );
    let hat = ellipsoid_exit(
        d,
        Vector3::new(0.0, -0.10, 0.01),
        Vector3::new(0.035, 0.06, 0.035),
    );
    let nose = ellipsoid_exit(
        d,
        Vector3::new(0.0, -0.045, -0.05),
        Vector3::new(0.014, 0.012, 0.014),
    );
    let beard = ellipsoid_exit(
        d,
        Vector3::new(0.0, -0.005, -0.04),
        Vector3::new(0.04, 0.04, 0.03),
    );
    let r = smax(body, head, 0.01);
    let r = smax(r, hat, 0.008);
    let r = smax(r, beard, 0.008);
    smax(r, nose, 0.004).max(0.02)
}

/// Head-and-shoulders: a union of three closed star-shaped parts (head with
/// nose, chin and brow; neck; chest and shoulders). Parts interpenetrate; only the
/// outer surface is ever seen.
fn bust() -> Mesh {
    let head_c = Vector3::new(0.0, -0.075, 0.0);
    let mut m = star_shaped(Point3::from(head_c), 288, 144, |d| {
        let base = ellipsoid_exit(d, Vector3::zeros(), Vector3::new(0.052, 0.065, 0.06));
        let bump = |dir: Vector3<f64>, amp: f64, width: f64| {
            amp * ((d.dot(&dir.normalize()) - 1.0) / width).exp()
        };
        base + bump(Vector3::new(0.0, 0.05, -1.0), 0.016, 0.01) // nose
            + bump(Vector3::new(0.0, 0.8, -0.6), 0.006, 0.02) // chin
            + bump(Vector3::new(0.35, -0.35, -1.0), 0.004, 0.03) // brows
            + bump(Vector3::new(-0.35, -0.35, -1.0), 0.004, 0.03)
    });
    m.append(&star_shaped(Point3::new(0.0, 0.0, 0.008), 96, 48, |d| {
        ellipsoid_exit(d, Vector3::zeros(), Vector3::new(0.03, 0.06, 0.032))
    }));
    m.append(&star_shaped(Point3::new(0.0, 0.075, 0.0), 288, 144, |d| {
        let r = ellipsoid_exit(d, Vector3::zeros(), Vector3::new(0.13, 0.06, 0.07));
        r + 0.012 * ((d.dot(&Vector3::new(0.0, 0.3, -1.0).normalize()) - 1.0) / 0.08).exp()
    }));
    m
}

fn blob_bumps(seed: u64) -> Vec<(Vector3<f64>, f64, f64)> {
    let u = |k: u64| {
        (super::texture::hash64(seed.wrapping_mul(31).wrapping_add(k)) >> 11) as f64
            / (1u64 << 53) as f64
    };
    (0..6)
        .map(|i| {
            let k = i * 4;
            let z = 2.0 * u(k) - 1.0;
            let phi = 2.0 * PI * u(k + 1);
            let s = (1.0 - z * z).sqrt();
            let dir = Vector3::new(s * phi.cos(), s * phi.sin(), z);
            (dir, 0.015 + 0.03 * u(k + 2), 0.5 + 0.8 * u(k + 3))
        })
        .collect()
}

fn blob_radius(bumps: &[(Vector3<f64>, f64, f64)], d: &Vector3<f64>) -> f64 {
    let mut r = 0.075;
    for (dir, amp, width) in bumps {
        let c = dir.dot(d);
        r += amp * ((c - 1.0) / (width * 0.25)).exp();
    }
    r
}

/// Surface of revolution about the vertical (y) axis, open at the top.
fn vase() -> Mesh {
    let height = 0.24;
    let profile = |t: f64| {
        // t = 0 at the top rim, 1 at the foot.
        0.045
            + 0.028 * (PI * (t * 1.3 + 0.1)).sin().max(0.0)
            + 0.02 * (1.0 - t).powi(6)
            + 0.012 * (t * 9.0).sin() * t
    };
    let m = Mesh::grid(320, 160, |s, t| {
        let a = 2.0 * PI * s;
        let r = profile(t);
        Point3::new(r * a.sin(), (t - 0.5) * height, -r * a.cos())
    });
    let mut m = m.without_degenerate();
    for t in &mut m.triangles {
        t.swap(1, 2);
    }
    orient_outward(m, Point3::origin())
}

/// Bas-relief: a face profile raised up to 40 mm from a 240×300 mm plate.
fn relief() -> Mesh {
    let (w, h) = (0.24, 0.30);
    let bump = |x: f64, y: f64, cx: f64, cy: f64, rx: f64, ry: f64| {
        let q = ((x - cx) / rx).powi(2) + ((y - cy) / ry).powi(2);
        if q < 1.0 {
            (1.0 - q).powf(1.5)
        } else {
            0.0
        }
    };
    Mesh::grid(240, 300, |s, t| {
        let (x, y) = ((s - 0.5) * w, (t - 0.5) * h);
        // Profile facing left: skull, face, nose, lips, chin, neck, crown.
        let mut z = 0.025 * bump(x, y, 0.01, -0.03, 0.07, 0.08);
        z += 0.015 * bump(x, y, -0.045, -0.01, 0.03, 0.05);
        z += 0.012 * bump(x, y, -0.075, -0.005, 0.012, 0.02);
        z += 0.006 * bump(x, y, -0.065, 0.035, 0.012, 0.01);
        z += 0.010 * bump(x, y, -0.045, 0.06, 0.025, 0.02);
        z += 0.012 * bump(x, y, 0.0, 0.10, 0.035, 0.05);
        z += 0.015 * bump(x, y, 0.03, -0.09, 0.06, 0.045);
        z += 0.002 * (x * 300.0).sin() * bump(x, y, 0.03, -0.09, 0.06, 0.045);
        Point3::new(x, y, -z)
    })
}
