//! `linematch sim`: render one scan into a sample folder.

use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use scan::dataset::{write_sample, Split};
use scan::io::AtomicDir;
use scan::scene::{load_mesh, Material, Pattern, Pose, Scene};
use scan::sim::Scan;

use super::common::{builtin_object, progress, RenderArgs, RigArgs};

#[derive(Args, Debug)]
pub struct SimArgs {
    /// Built-in object: test-field, vase, gnome, relief, bust, blob, plane, sphere, box.
    #[arg(long, value_name = "NAME", conflicts_with = "mesh")]
    pub object: Option<String>,
    /// Mesh file to scan instead of a built-in object (.obj, .ply, .stl).
    #[arg(long, value_name = "FILE")]
    pub mesh: Option<PathBuf>,
    /// Mesh file units in metres per unit (0.001 for a mesh in millimetres).
    #[arg(long, default_value_t = 1.0, value_name = "M_PER_UNIT")]
    pub mesh_scale: f64,
    /// Simulated defect pressed into --mesh before scanning:
    /// "dent|bump:centre=x,y,z,radius_mm=R,depth_mm=D" (centre in metres in the mesh's
    /// frame after --mesh-scale, or centre_mm=…), or the whole part scaled (shrinkage):
    /// "scale:percent=P[,centre_mm=x,y,z]" (about the bounding box's centre by default),
    /// a hole capped flush with its entry face: "missing_hole:centre_mm=x,y,z,diameter_mm=D[,axis=ax,ay,az]",
    /// or a flange bent about a hinge:
    /// "bend:hinge_mm=x,y,z,axis=ax,ay,az,side=sx,sy,sz,angle_deg=A";
    /// the reference to inspect against stays nominal.
    #[arg(long, value_name = "SPEC", requires = "mesh")]
    pub defect: Option<String>,
    /// Albedo pattern: uniform, strokes, checkers, patches, noise, targets, edge, mixed
    /// (default: the object's own).
    #[arg(long, value_name = "PATTERN")]
    pub texture: Option<String>,
    /// Glossy lobe weight, 0 (matte) to 1.
    #[arg(long, default_value_t = 0.0, value_name = "WEIGHT")]
    pub specular: f64,
    /// Object pose "x,y,z,yaw,pitch,roll" in metres (rig frame) and degrees
    /// (default: the object's own, 0.7 m ahead).
    #[arg(long, value_name = "POSE", allow_hyphen_values = true)]
    pub pose: Option<String>,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Seed of the sensor noise and of procedural textures.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the frame sequences Q_l, Q_r (frames/left_NNNN.png, …): large.
    #[arg(long)]
    pub frames: bool,
    /// Output sample folder (written atomically).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.to_string(),
        reason,
    }
    .into()
}

/// Builds the scene a `sim`-like command asks for.
pub fn scene_from_args(a: &SimArgs) -> anyhow::Result<(Scene, Option<Split>)> {
    let (mut scene, split) = match (&a.object, &a.mesh) {
        (Some(name), None) => {
            let obj = builtin_object(name)?;
            (Scene::builtin(obj, a.seed), Some(Split::of(obj)))
        }
        (None, Some(path)) => {
            let mut mesh = load_mesh(path, a.mesh_scale).context("loading --mesh")?;
            if let Some(d) = &a.defect {
                mesh = inspect::defect::Defect::parse(d)?.apply(&mesh);
            }
            let name = path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            (
                Scene::from_mesh(&name, mesh, Material::matte(Pattern::Strokes, a.seed)),
                None,
            )
        }
        _ => {
            return Err(bad(
                "arguments",
                "give exactly one of --object or --mesh".into(),
            ))
        }
    };
    if let Some(t) = &a.texture {
        let p = Pattern::from_name(t).ok_or_else(|| {
            let known: Vec<_> = Pattern::ALL.iter().map(|p| p.name()).collect();
            bad(
                "--texture",
                format!("unknown pattern `{t}` (known: {})", known.join(", ")),
            )
        })?;
        scene.material.albedo = scan::scene::Albedo::Procedural(p);
    }
    if !(0.0..=1.0).contains(&a.specular) {
        return Err(bad(
            "--specular",
            format!("must be in 0–1, got {}", a.specular),
        ));
    }
    scene.material.specular = a.specular;
    if let Some(p) = &a.pose {
        scene.pose = Pose::parse(p).ok_or_else(|| {
            bad(
                "--pose",
                format!("expected 6 numbers x,y,z,yaw,pitch,roll, got `{p}`"),
            )
        })?;
    }
    Ok((scene, split))
}

pub fn run(a: SimArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let (scene, split) = scene_from_args(&a)?;
    let params = a.render.params(a.seed);
    let out = AtomicDir::new(&a.out, a.force)?;
    eprintln!(
        "rendering {} at {}x{} px ({} rays per pixel)…",
        scene.name,
        rig.left.width_px,
        rig.left.height_px,
        params.supersample * params.supersample
    );
    let scan = Scan::render(&rig, &scene, &params).context("rendering the scan")?;
    let pb = progress(
        if a.frames {
            scan.num_frames() as u64
        } else {
            0
        },
        "frames",
    );
    let meta = write_sample(out.path(), &scan, split, a.frames, &mut || pb.inc(1))?;
    pb.finish_and_clear();
    let dir = out.commit()?;
    println!(
        "wrote {}: {} line positions, {:.1} % of left pixels with ground truth",
        dir.display(),
        meta.line_positions,
        100.0 * meta.valid_fraction
    );
    Ok(())
}
