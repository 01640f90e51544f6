//! Options shared by several subcommands.

use std::path::PathBuf;

use anyhow::Context;
use clap::{Args, ValueEnum};
use indicatif::{ProgressBar, ProgressStyle};
use scan::io::MeshFormat;
use scan::matching::Method;
use scan::rig::{load_rig, rig_to_yaml, Rig};
use scan::scene::BuiltinObject;
use scan::sim::{Effect, SimParams};

/// Rig selection.
#[derive(Args, Debug, Clone)]
pub struct RigArgs {
    /// Rig calibration YAML (default: the built-in Table 1 rig, same as config/rig.yaml).
    #[arg(long, value_name = "FILE")]
    pub rig: Option<PathBuf>,
    /// Image scale factor applied to cameras and projector (1.0 = 1328×1048 px;
    /// 0.25 = 332×262 px), range 0.05–2.
    #[arg(long, default_value_t = 1.0, value_name = "FACTOR")]
    pub scale: f64,
}

impl RigArgs {
    pub fn load(&self) -> anyhow::Result<Rig> {
        if !(0.05..=2.0).contains(&self.scale) {
            return Err(scan::Error::Invalid {
                what: "--scale".into(),
                reason: format!("must be in 0.05–2, got {}", self.scale),
            }
            .into());
        }
        let rig = match &self.rig {
            Some(p) => load_rig(p).with_context(|| "loading the rig")?,
            None => Rig::table1(),
        };
        Ok(if self.scale == 1.0 {
            rig
        } else {
            rig.scaled(self.scale)
        })
    }
}

/// Renderer options.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// Camera supersampling per pixel axis (rays per pixel = S²), 1–4.
    #[arg(long, default_value_t = SimParams::default().supersample, value_name = "S")]
    pub supersample: u32,
    /// Number of line positions (frame pairs); 0 = half the projector width (640 at scale 1).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub line_positions: u32,
    /// Width of the projected line, projector pixels.
    #[arg(long, default_value_t = SimParams::default().stripe_width_proj_px, value_name = "PX")]
    pub stripe_width: f64,
    /// Residual projector lens blur at best focus (Gaussian sigma), projector pixels;
    /// defocus away from 0.7 m is added to it (f/1.7 projector lens).
    #[arg(long, default_value_t = SimParams::default().projector_blur_proj_px, value_name = "PX")]
    pub projector_blur: f64,
    /// Uniform ambient light as a fraction of the line's peak irradiance, 0–10.
    #[arg(long, default_value_t = SimParams::default().ambient_fraction, value_name = "FRACTION")]
    pub ambient: f64,
    /// Disable sensor noise (shot + read), e.g. for reference renders.
    #[arg(long)]
    pub no_noise: bool,
    /// Physics preset: `default`, or `field` (every effect of `--effect` at its field
    /// value; docs/simulator.md, "Effects").
    #[arg(long, value_enum, default_value_t = PhysicsPreset::Default, value_name = "PRESET")]
    pub physics_preset: PhysicsPreset,
    /// Adds an effect of a real scanner, at its field value or at MAGNITUDE:
    /// subsurface (mean free path, mm), interreflection (rays per pixel), speckle
    /// (contrast), fixed-pattern (PRNU fraction), black-level (DN), motion (vibration
    /// amplitude, mm). Repeatable; applied after the preset.
    #[arg(long = "effect", value_name = "NAME[=MAGNITUDE]", value_parser = parse_effect)]
    pub effects: Vec<(Effect, Option<f64>)>,
}

/// Physics preset of the simulator.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PhysicsPreset {
    Default,
    Field,
}

fn parse_effect(text: &str) -> Result<(Effect, Option<f64>), String> {
    Effect::parse(text).map_err(|e| e.to_string())
}

impl RenderArgs {
    pub fn params(&self, seed: u64) -> SimParams {
        let base = match self.physics_preset {
            PhysicsPreset::Default => SimParams::default(),
            PhysicsPreset::Field => SimParams::field(),
        };
        let mut params = SimParams {
            supersample: self.supersample,
            line_positions: self.line_positions,
            stripe_width_proj_px: self.stripe_width,
            projector_blur_proj_px: self.projector_blur,
            ambient_fraction: self.ambient,
            noise: !self.no_noise,
            seed,
            ..base
        };
        for (effect, magnitude) in &self.effects {
            effect.apply(&mut params, *magnitude);
        }
        params
    }
}

pub fn print_rig(a: RigArgs) -> anyhow::Result<()> {
    print!("{}", rig_to_yaml(&a.load()?));
    Ok(())
}

/// A progress bar on stderr (hidden when stderr is not a terminal).
pub fn progress(len: u64, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(len);
    if let Ok(style) = ProgressStyle::with_template(
        "{msg:>12} [{elapsed_precise}] {bar:40} {pos}/{len} ({per_sec}, eta {eta})",
    ) {
        pb.set_style(style);
    }
    pb.set_message(what.to_string());
    pb
}

/// Looks up a built-in object by name; the error lists the known names.
pub fn builtin_object(name: &str) -> anyhow::Result<BuiltinObject> {
    BuiltinObject::from_name(name).ok_or_else(|| {
        scan::Error::Invalid {
            what: "--object".into(),
            reason: format!(
                "unknown object `{name}` (known: {})",
                BuiltinObject::names()
            ),
        }
        .into()
    })
}

/// Which line matcher(s) to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MethodArg {
    /// The paper's Algorithm 1 (per-frame line centres, epipolar intersection).
    Paper,
    /// Spacetime temporal-peak matching (Curless & Levoy 1995).
    Spacetime,
    /// Both, paper first.
    All,
}

impl MethodArg {
    pub fn methods(self) -> Vec<Method> {
        match self {
            MethodArg::Paper => vec![Method::Paper],
            MethodArg::Spacetime => vec![Method::Spacetime],
            MethodArg::All => Method::ALL.to_vec(),
        }
    }
}

/// Matching and output options shared by `scan` and `match`.
#[derive(Args, Debug, Clone)]
pub struct MatchOptions {
    /// Line matching method.
    #[arg(long, value_enum, default_value_t = MethodArg::All)]
    pub method: MethodArg,
    /// Reflectance-normalise frames by black/white reference frames before matching.
    #[arg(long)]
    pub normalise: bool,
    /// Mesh files to write per method (comma separated): ply, ply-ascii, stl, obj.
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [MeshFormatArg::Ply, MeshFormatArg::Stl])]
    pub mesh_format: Vec<MeshFormatArg>,
}

impl MatchOptions {
    /// The library formats of `--mesh-format`.
    pub fn mesh_formats(&self) -> Vec<MeshFormat> {
        self.mesh_format
            .iter()
            .map(|f| match f {
                MeshFormatArg::Ply => MeshFormat::PlyBinary,
                MeshFormatArg::PlyAscii => MeshFormat::PlyAscii,
                MeshFormatArg::Stl => MeshFormat::Stl,
                MeshFormatArg::Obj => MeshFormat::Obj,
            })
            .collect()
    }
}

/// A mesh file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum MeshFormatArg {
    /// Binary little-endian PLY (mesh.ply).
    Ply,
    /// ASCII PLY (mesh_ascii.ply).
    PlyAscii,
    /// Binary STL (mesh.stl).
    Stl,
    /// Wavefront OBJ (mesh.obj).
    Obj,
}

/// Reads and parses a JSON file; unreadable or malformed files are bad input naming the file.
pub fn read_json<T: serde::de::DeserializeOwned>(path: &std::path::Path) -> anyhow::Result<T> {
    let bytes = std::fs::read(path).map_err(|e| scan::Error::Parse {
        path: path.to_path_buf(),
        reason: format!("cannot read: {e}"),
    })?;
    serde_json::from_slice(&bytes).map_err(|e| {
        scan::Error::Parse {
            path: path.to_path_buf(),
            reason: e.to_string(),
        }
        .into()
    })
}

/// The shipped model, relative to the repository root.
pub const SHIPPED_MODEL: &str = "models/linematchgan.onnx";

/// `--valid-threshold` of `scan`, `refine` and `eval`.
#[derive(Args, Debug, Clone)]
pub struct ValidThreshold {
    /// Validity threshold, logit: a refined pixel is valid where the model's
    /// validity logit exceeds it (0 = probability 0.5, the training's boundary;
    /// higher = fewer spurious pixels, lower coverage; within ±20).
    #[arg(
        long,
        default_value_t = 0.0,
        value_name = "LOGIT",
        allow_negative_numbers = true
    )]
    pub valid_threshold: f32,
}

impl ValidThreshold {
    /// Sets it on `model` (a value out of range is the library's named error).
    pub fn apply(&self, model: &mut scan::refine::RefineModel) -> scan::Result<()> {
        model.set_valid_threshold_logit(self.valid_threshold)
    }
}

/// `--complete-holes` of `scan`, `refine` and `eval`.
#[derive(Args, Debug, Clone, Copy)]
pub struct CompleteHoles {
    /// Also publish the refiner's completion: pixels the rough flow lacks (holes,
    /// silhouettes, grazing surfaces). Off by default: the refined flow is kept only
    /// where the rough flow is valid, because the completed points are far less
    /// accurate (the shipped model's error over all pixels is 11-17x its error there
    /// at full size) and make the worst VDI/VDE 2634-2 figures 7-9x the rough scan's
    /// (`linematch metrology`, full size).
    #[arg(long)]
    pub complete_holes: bool,
}

impl CompleteHoles {
    /// The flow to publish: `refined` as it is with `--complete-holes`, else
    /// restricted to `rough`'s valid pixels.
    pub fn apply(
        self,
        refined: scan::refine::RefinerOutput,
        rough: &scan::io::FlowImage,
    ) -> scan::Result<scan::refine::RefinerOutput> {
        if self.complete_holes {
            Ok(refined)
        } else {
            refined.restricted_to(rough)
        }
    }
}

/// LineMatchGAN refinement options of `scan`.
#[derive(Args, Debug, Clone)]
pub struct RefineOptions {
    /// Refine the rough flow with a LineMatchGAN ONNX model (without a value: the
    /// shipped models/linematchgan.onnx). Writes results/<method>-refined/, on the
    /// rough flow's pixels only unless --complete-holes.
    #[arg(long, value_name = "MODEL", num_args = 0..=1, default_missing_value = SHIPPED_MODEL)]
    pub refine: Option<PathBuf>,
    /// ONNX Runtime intra-op threads, 0 = its default (all cores).
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    #[command(flatten)]
    pub valid_threshold: ValidThreshold,
    #[command(flatten)]
    pub complete_holes: CompleteHoles,
    /// Bound the refinement of each rough pixel to this correction, px (farther: the
    /// rough value), so a model off its training distribution cannot move a measured
    /// point more; default unbounded.
    #[arg(long, value_name = "PX")]
    pub max_correction_px: Option<f32>,
    /// Also smooth each rough flow with the robust local quadric fit
    /// (scan::refine::quadric, on the rough flow's own pixels, no model): writes
    /// results/<method>-quadfit/.
    #[arg(long)]
    pub quadric: bool,
    #[command(flatten)]
    pub quadric_params: QuadricParamsArg,
}

/// `--quadric-params` of `scan`, `metrology` and `eval`.
#[derive(Args, Debug, Clone, Default)]
pub struct QuadricParamsArg {
    /// Quadric-fit parameters `SIGMA_PX,RANGE_SIGMA_PX,RESIDUAL_SIGMA_PX,ITERATIONS,MIN_SUPPORT[,REFERENCE_WIDTH_PX]`
    /// (scan::refine::QuadricFitParams; default 2,0.5,0.1,2,0.6,1328: SIGMA_PX applies
    /// at 1328 px wide and scales with the image, to at least 1 px; 0 = as given).
    #[arg(long, value_name = "S,R,E,N,M[,W]", value_parser = parse_quadric_params)]
    pub quadric_params: Option<scan::refine::QuadricFitParams>,
}

impl QuadricParamsArg {
    /// The given parameters, or the defaults.
    pub fn get(&self) -> scan::refine::QuadricFitParams {
        self.quadric_params.unwrap_or_default()
    }
}

fn parse_quadric_params(s: &str) -> Result<scan::refine::QuadricFitParams, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|x| x.trim().parse::<f64>().map_err(|e| format!("`{x}`: {e}")))
        .collect::<Result<_, _>>()?;
    let (reference_width_px, v) = match v[..] {
        [.., w] if v.len() == 6 => (w, &v[..5]),
        _ => (scan::refine::quadric::FULL_WIDTH_PX, &v[..]),
    };
    let [sigma_px, range_sigma_px, residual_sigma_px, iterations, min_support] = v[..] else {
        return Err("expected five or six comma-separated numbers".into());
    };
    let positive = |x: f64| x.is_finite() && x > 0.0;
    if !(0.3..=10.0).contains(&sigma_px)
        || !positive(range_sigma_px)
        || !positive(residual_sigma_px)
        || !(0.0..=10.0).contains(&iterations)
        || iterations.fract() != 0.0
        || !(0.0..=1.0).contains(&min_support)
        || !(reference_width_px == 0.0 || (16.0..=100_000.0).contains(&reference_width_px))
    {
        return Err(
            "sigma 0.3–10 px, range and residual sigma > 0 px, iterations 0–10 (whole), support 0–1, reference width 0 or 16–100000 px"
                .into(),
        );
    }
    Ok(scan::refine::QuadricFitParams {
        sigma_px,
        range_sigma_px,
        residual_sigma_px,
        iterations: iterations as usize,
        texture_weight: 0.0,
        min_support,
        reference_width_px,
    })
}

impl RefineOptions {
    /// The published refined flow: completion dropped unless --complete-holes, then
    /// bounded by --max-correction-px when given.
    pub fn publish(
        &self,
        refined: scan::refine::RefinerOutput,
        rough: &scan::io::FlowImage,
    ) -> scan::Result<scan::refine::RefinerOutput> {
        refined.published(
            rough,
            scan::refine::restrict::PublishRule {
                complete_holes: self.complete_holes.complete_holes,
                max_correction_px: self.max_correction_px,
            },
        )
    }

    /// Loads the model, if one was asked for.
    pub fn load(&self) -> anyhow::Result<Option<scan::refine::RefineModel>> {
        match &self.refine {
            None => Ok(None),
            Some(p) => {
                let mut m = scan::refine::RefineModel::load(p, self.threads)?;
                self.valid_threshold.apply(&mut m)?;
                Ok(Some(m))
            }
        }
    }
}

/// `--max-uncertainty-mm` of `scan` and `metrology`.
#[derive(Args, Debug, Clone, Default)]
pub struct UncertaintyOptions {
    /// Publish only the points whose standard uncertainty (k = 1, mm; from the flow's
    /// local scatter, scan::uncertainty) is known and at most this. Applies to the
    /// outputs that have a fitted model (spacetime, spacetime-refined); default off.
    #[arg(long, value_name = "MM")]
    pub max_uncertainty_mm: Option<f64>,
}

impl UncertaintyOptions {
    /// The flow of output `name` (a method, or `<method>-refined`) with its
    /// uncertain pixels removed, when a bound was asked for and the output has a
    /// model; otherwise the flow as it is. `rough` is the rough flow whose
    /// scatter gives σ (for a rough output, the flow itself). Says on stderr how
    /// many were removed.
    pub fn apply(
        &self,
        rig: &scan::rig::Rig,
        name: &str,
        flow: scan::io::FlowImage,
        rough: &scan::io::FlowImage,
    ) -> anyhow::Result<scan::io::FlowImage> {
        let Some(max_mm) = self.max_uncertainty_mm else {
            return Ok(flow);
        };
        if !max_mm.is_finite() || max_mm <= 0.0 {
            anyhow::bail!("--max-uncertainty-mm must be positive, got {max_mm}");
        }
        let Some(model) = scan::uncertainty::UncertaintyModel::for_output(name) else {
            eprintln!("{name}: no uncertainty model fitted, published unbounded");
            return Ok(flow);
        };
        let b =
            scan::uncertainty::bound_flow(rig, &flow, rough, &model, (max_mm * 1e-3) as f32, None)?;
        eprintln!(
            "{name}: {} points above {max_mm} mm or of unknown uncertainty removed",
            b.removed
        );
        Ok(b.flow)
    }
}
