//! `linematch bench detection`: the inspection's detection table, rough and
//! refined flow side by side. A CAD part (default the demo's stepped block) is
//! scanned nominal and with simulated dents and bumps of several depths and
//! radii, at several poses and noise seeds; each scan's rough (spacetime) and
//! refined (shipped model, on the rough flow's pixels, as the CLI and nodes
//! publish) meshes are inspected against the nominal CAD at one tolerance.
//!
//! A defect counts as **detected** when the verdict is FAIL and a defect of the
//! right sign has its centre within `--place-mm` of the true centre. A
//! **false alarm** is a FAIL of a nominal part. UNCERTAIN verdicts are counted
//! with their reasons. Writes `detection.json` and `detection.md` to `--out`.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::Context;
use clap::Args;
use inspect::defect::{DefectKind, SimDefect};
use inspect::reference::Reference;
use inspect::spec::Spec;
use inspect::verdict::Decision;
use inspect::{InspectOptions, Inspection};
use nalgebra::Point3;
use scan::io::{AtomicDir, FlowImage};
use scan::matching::{MatchParams, Method};
use scan::pipeline::match_scan_methods;
use scan::recon::{grid_mesh, triangulate_flow, MeshParams};
use scan::refine::restrict::PublishRule;
use scan::refine::QuadricFitParams;
use scan::scene::{load_mesh, Material, Pattern, Pose, Scene};
use scan::sim::{Scan, Side};
use serde::Serialize;

use super::common::{RenderArgs, RigArgs, SHIPPED_MODEL};

#[derive(Args, Debug)]
pub struct BenchDetectionArgs {
    /// The part's CAD (STL/PLY/OBJ); the reference stays nominal.
    #[arg(
        long,
        default_value = "config/parts/stepped_block.stl",
        value_name = "CAD"
    )]
    pub part: PathBuf,
    /// The part file's unit in metres (0.001: millimetres).
    #[arg(long, default_value_t = 0.001, value_name = "M_PER_UNIT")]
    pub part_scale: f64,
    /// Where the defects are pressed in, in the part's frame, mm (default: the
    /// middle of the stepped block's 30 × 40 mm top face).
    #[arg(long, default_value = "15,20,30", value_name = "X,Y,Z")]
    pub centre_mm: String,
    /// Defect depths, mm.
    #[arg(long, value_delimiter = ',', default_values_t = [0.05, 0.1, 0.2, 0.5], value_name = "MM")]
    pub depths_mm: Vec<f64>,
    /// Defect radii, mm (15 is the largest that fits the 30 mm wide top face).
    #[arg(long, value_delimiter = ',', default_values_t = [5.0, 10.0, 15.0], value_name = "MM")]
    pub radii_mm: Vec<f64>,
    /// Defect kinds: dent, bump.
    #[arg(long, value_delimiter = ',', default_values = ["dent", "bump"], value_name = "KIND")]
    pub kinds: Vec<String>,
    /// Part poses "x,y,z,yaw,pitch,roll" (metres, degrees; repeat the option).
    #[arg(long = "pose", default_values = ["0,0,0.7,25,150,0", "0.03,-0.02,0.68,-20,140,10"], allow_hyphen_values = true, value_name = "POSE")]
    pub poses: Vec<String>,
    /// Sensor-noise seeds (one scan per seed, pose and defect).
    #[arg(long, value_delimiter = ',', default_values_t = [11], value_name = "SEED")]
    pub seeds: Vec<u64>,
    /// The symmetric tolerance band, ± mm (the issue's 0.1 mm).
    #[arg(long, default_value_t = 0.1, value_name = "MM")]
    pub tolerance_mm: f64,
    /// A found defect is at the right place when its centre is within this of the truth, mm.
    #[arg(long, default_value_t = 2.0, value_name = "MM")]
    pub place_mm: f64,
    /// The refiner (ONNX); its output is kept on the rough flow's pixels.
    #[arg(long, default_value = SHIPPED_MODEL, value_name = "MODEL")]
    pub model: PathBuf,
    /// Also inspect the refinement bounded to this correction of each rough pixel (px;
    /// farther: the rough value; `scan::refine::restrict::bounded_to_rough`): a third
    /// column pair, `bounded`.
    #[arg(long, value_name = "PX")]
    pub max_correction_px: Option<f32>,
    /// Also inspect the robust local quadric fit of the rough flow
    /// (`scan::refine::quadric`, default parameters, on the rough flow's pixels): a
    /// column pair `quadric`.
    #[arg(long)]
    pub quadric: bool,
    /// ONNX Runtime threads.
    #[arg(long, default_value_t = 2, value_name = "N")]
    pub threads: usize,
    #[command(flatten)]
    pub rig: RigArgs,
    #[command(flatten)]
    pub render: RenderArgs,
    /// Output folder (detection.json, detection.md), written atomically.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Replace the output folder if it exists.
    #[arg(long)]
    pub force: bool,
}

/// One inspected mesh.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub verdict: String,
    pub reason: String,
    pub defects: usize,
    /// Distance from the true centre to the nearest defect of the right sign, mm.
    pub nearest_mm: Option<f64>,
    /// Peak of that defect, mm.
    pub peak_mm: Option<f64>,
    pub detected: bool,
    pub alignment_rms_mm: f64,
    pub points: usize,
}

/// One scan: its case and both flows' outcomes.
#[derive(Clone, Debug, Serialize)]
pub struct Trial {
    /// `nominal`, or `dent`/`bump`.
    pub kind: String,
    pub depth_mm: f64,
    pub radius_mm: f64,
    pub pose: String,
    pub seed: u64,
    pub rough: Outcome,
    pub refined: Outcome,
    /// The refinement bounded by `--max-correction-px`, when given.
    pub bounded: Option<Outcome>,
    /// The quadric fit of the rough flow (`--quadric`), when asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub quadric: Option<Outcome>,
}

/// The optional column pairs' names, in table order ([`Trial::extras`]).
const EXTRA_COLUMNS: [&str; 2] = ["bounded", "quadric"];

impl Trial {
    /// The optional columns' outcomes, in the order of [`EXTRA_COLUMNS`].
    fn extras(&self) -> [Option<&Outcome>; 2] {
        [self.bounded.as_ref(), self.quadric.as_ref()]
    }
}

fn bad(what: &str, reason: String) -> anyhow::Error {
    scan::Error::Invalid {
        what: what.into(),
        reason,
    }
    .into()
}

fn outcome(r: &Inspection, truth_m: Option<(Point3<f64>, i8)>, place_mm: f64) -> Outcome {
    let nearest = truth_m.and_then(|(c, sign)| {
        r.defects
            .iter()
            .filter(|d| d.sign == sign)
            .map(|d| {
                let p = Point3::from(d.centre_reference_m);
                (1000.0 * (p - c).norm(), d.peak_mm)
            })
            .min_by(|a, b| a.0.total_cmp(&b.0))
    });
    let detected = r.verdict == Decision::Fail && nearest.is_some_and(|(d, _)| d <= place_mm);
    Outcome {
        verdict: r.verdict.to_string(),
        reason: r.reason.clone(),
        defects: r.defects.len(),
        nearest_mm: nearest.map(|n| n.0),
        peak_mm: nearest.map(|n| n.1),
        detected,
        alignment_rms_mm: r.alignment.rms_mm,
        points: r.scan_points,
    }
}

/// The table, one row per defect case (and the nominal row), rough | refined. A
/// defect no deeper than `tolerance_mm` is within tolerance: its case is marked
/// `(conforming)`, where a PASS is the right verdict.
pub fn table_markdown(trials: &[Trial], tolerance_mm: f64) -> String {
    let mut groups: BTreeMap<(String, u64, u64), Vec<&Trial>> = BTreeMap::new();
    for t in trials {
        // Keyed in µm so the map orders numerically; nominal first.
        let kind = if t.kind == "nominal" {
            " nominal".to_string()
        } else {
            t.kind.clone()
        };
        let key = (
            kind,
            (t.depth_mm * 1000.0).round() as u64,
            (t.radius_mm * 1000.0).round() as u64,
        );
        groups.entry(key).or_default().push(t);
    }
    // The optional columns every trial has.
    let extras: Vec<usize> = (0..2)
        .filter(|&i| !trials.is_empty() && trials.iter().all(|t| t.extras()[i].is_some()))
        .collect();
    let mut md = String::from(
        "| case | depth (mm) | radius (mm) | scans | rough: detected | rough: centre error (mm) | refined: detected | refined: centre error (mm) |",
    );
    for &i in &extras {
        let name = EXTRA_COLUMNS[i];
        md += &format!(" {name}: detected | {name}: centre error (mm) |");
    }
    md += "\n|---|---|---|---|---|---|---|---|";
    md += &"---|---|".repeat(extras.len());
    md += "\n";
    let mut uncertain: Vec<String> = Vec::new();
    for ((kind, _, _), ts) in &groups {
        let n = ts.len();
        let cell = |pick: &dyn Fn(&Trial) -> &Outcome| -> (String, String) {
            if kind.trim() == "nominal" {
                let pass = ts.iter().filter(|t| pick(t).verdict == "PASS").count();
                let fail = ts.iter().filter(|t| pick(t).verdict == "FAIL").count();
                let unc = n - pass - fail;
                (
                    format!("{pass} PASS, {fail} false alarm, {unc} UNCERTAIN"),
                    "–".into(),
                )
            } else {
                let hits: Vec<f64> = ts
                    .iter()
                    .filter(|t| pick(t).detected)
                    .filter_map(|t| pick(t).nearest_mm)
                    .collect();
                let err = if hits.is_empty() {
                    "–".to_string()
                } else {
                    let mean = hits.iter().sum::<f64>() / hits.len() as f64;
                    let max = hits.iter().copied().fold(0.0, f64::max);
                    format!("{mean:.2} (max {max:.2})")
                };
                (format!("{} of {n}", hits.len()), err)
            }
        };
        let (rd, re) = cell(&|t| &t.rough);
        let (fd, fe) = cell(&|t| &t.refined);
        let t0 = ts[0];
        let (depth, radius) = if kind.trim() == "nominal" {
            ("–".to_string(), "–".to_string())
        } else {
            (format!("{}", t0.depth_mm), format!("{}", t0.radius_mm))
        };
        let case = if kind.trim() != "nominal" && t0.depth_mm <= tolerance_mm {
            format!("{} (conforming)", kind.trim())
        } else {
            kind.trim().to_string()
        };
        md += &format!("| {case} | {depth} | {radius} | {n} | {rd} | {re} | {fd} | {fe} |");
        for &i in &extras {
            let (bd, be) = cell(&|t| t.extras()[i].unwrap_or(&t.refined));
            md += &format!(" {bd} | {be} |");
        }
        md += "\n";
        for t in ts {
            let extra: Vec<(&str, &Outcome)> = EXTRA_COLUMNS
                .into_iter()
                .zip(t.extras())
                .filter_map(|(name, o)| o.map(|o| (name, o)))
                .collect();
            for (flow, o) in [("rough", &t.rough), ("refined", &t.refined)]
                .into_iter()
                .chain(extra)
            {
                if o.verdict == "UNCERTAIN" {
                    uncertain.push(format!(
                        "- {} {} mm × {} mm, pose `{}`, seed {}, {flow}: {}",
                        kind.trim(),
                        t.depth_mm,
                        t.radius_mm,
                        t.pose,
                        t.seed,
                        o.reason
                    ));
                }
            }
        }
    }
    if !uncertain.is_empty() {
        md += "\nUNCERTAIN verdicts:\n\n";
        md += &uncertain.join("\n");
        md += "\n";
    }
    md
}

pub fn run(a: BenchDetectionArgs) -> anyhow::Result<()> {
    let rig = a.rig.load()?;
    let spec = Spec::symmetric(a.tolerance_mm)?;
    let c: Vec<f64> = a
        .centre_mm
        .split(',')
        .map(|s| s.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|e| bad("--centre-mm", format!("`{}`: {e}", a.centre_mm)))?;
    let [cx, cy, cz] = c[..] else {
        return Err(bad(
            "--centre-mm",
            format!("expected x,y,z, got `{}`", a.centre_mm),
        ));
    };
    let centre_m = Point3::new(cx, cy, cz) * 0.001;
    let mut kinds = Vec::new();
    for k in &a.kinds {
        kinds.push(match k.as_str() {
            "dent" => DefectKind::Dent,
            "bump" => DefectKind::Bump,
            other => {
                return Err(bad(
                    "--kinds",
                    format!("unknown defect kind `{other}` (dent, bump)"),
                ))
            }
        });
    }
    let poses: Vec<Pose> = a
        .poses
        .iter()
        .map(|p| {
            Pose::parse(p).ok_or_else(|| {
                bad(
                    "--pose",
                    format!("expected x,y,z,yaw,pitch,roll, got `{p}`"),
                )
            })
        })
        .collect::<anyhow::Result<_>>()?;
    let mut model = scan::refine::RefineModel::load(&a.model, a.threads)?;
    let nominal = load_mesh(&a.part, a.part_scale).context("loading --part")?;
    let reference = Reference::load(&a.part, Some(a.part_scale))?;
    let out = AtomicDir::new(&a.out, a.force)?;
    // (kind, depth, radius): the nominal case first.
    let mut cases: Vec<Option<SimDefect>> = vec![None];
    for &kind in &kinds {
        for &depth in &a.depths_mm {
            for &radius in &a.radii_mm {
                cases.push(Some(SimDefect {
                    kind,
                    centre_m,
                    radius_m: radius * 0.001,
                    depth_m: depth * 0.001,
                }));
            }
        }
    }
    let total = cases.len() * poses.len() * a.seeds.len();
    eprintln!(
        "{total} scans at {}x{} px (each inspected rough and refined at ±{} mm)",
        rig.left.width_px, rig.left.height_px, a.tolerance_mm
    );
    let started = std::time::Instant::now();
    let mut trials = Vec::new();
    let opt = InspectOptions::default();
    for (pi, pose) in poses.iter().enumerate() {
        for &seed in &a.seeds {
            for case in &cases {
                let mesh = match case {
                    Some(d) => d.apply(&nominal),
                    None => nominal.clone(),
                };
                let mut scene =
                    Scene::from_mesh("part", mesh, Material::matte(Pattern::Uniform, seed));
                scene.pose = *pose;
                let params = a.render.params(seed);
                let sim = Scan::render(&rig, &scene, &params).context("rendering a scan")?;
                let results = match_scan_methods(
                    &sim,
                    &[Method::Spacetime],
                    &MatchParams::default(),
                    false,
                    &mut || {},
                )?;
                let rough = results
                    .into_iter()
                    .next()
                    .map(|r| r.flow)
                    .ok_or_else(|| bad("matching", "no spacetime result".into()))?;
                let refined =
                    model.refine(&rough, &sim.texture(Side::Left), &sim.texture(Side::Right))?;
                let output = scan::refine::RefinerOutput {
                    flow: refined.flow,
                    unmasked: Some(refined.unmasked),
                };
                let publish = |max_correction_px| {
                    let rule = PublishRule {
                        complete_holes: false,
                        max_correction_px,
                    };
                    output.clone().published(&rough, rule).map(|o| o.flow)
                };
                let refined = publish(None)?;
                let bounded = a.max_correction_px.map(|b| publish(Some(b))).transpose()?;
                let quadric = a
                    .quadric
                    .then(|| scan::refine::quadric_fit(&rough, None, &QuadricFitParams::default()));
                let truth = case.map(|d| {
                    (
                        d.centre_m,
                        if d.kind == DefectKind::Dent { -1i8 } else { 1 },
                    )
                });
                let inspect_flow = |flow: &FlowImage| -> anyhow::Result<Outcome> {
                    let cloud = triangulate_flow(&rig, flow, None)?;
                    let mesh = grid_mesh(&cloud, rig.left.fx_px, &MeshParams::default());
                    let (r, _) = inspect::inspect(&mesh, &reference, &spec, &opt)?;
                    Ok(outcome(&r, truth, a.place_mm))
                };
                let t = Trial {
                    kind: match case {
                        None => "nominal".into(),
                        Some(d) if d.kind == DefectKind::Dent => "dent".into(),
                        Some(_) => "bump".into(),
                    },
                    depth_mm: case.map_or(0.0, |d| d.depth_m * 1000.0),
                    radius_mm: case.map_or(0.0, |d| d.radius_m * 1000.0),
                    pose: a.poses[pi].clone(),
                    seed,
                    rough: inspect_flow(&rough)?,
                    refined: inspect_flow(&refined)?,
                    bounded: bounded.as_ref().map(&inspect_flow).transpose()?,
                    quadric: quadric.as_ref().map(&inspect_flow).transpose()?,
                };
                eprintln!(
                    "[{}/{total}] {} {:.2} mm × {:.0} mm, pose {pi}, seed {seed}: rough {}{}, refined {}{}{} ({:.0} s)",
                    trials.len() + 1,
                    t.kind,
                    t.depth_mm,
                    t.radius_mm,
                    t.rough.verdict,
                    if t.rough.detected { " (found)" } else { "" },
                    t.refined.verdict,
                    if t.refined.detected { " (found)" } else { "" },
                    EXTRA_COLUMNS
                        .iter()
                        .zip(t.extras())
                        .filter_map(|(name, o)| o.map(|b| format!(
                            ", {name} {}{}",
                            b.verdict,
                            if b.detected { " (found)" } else { "" }
                        )))
                        .collect::<String>(),
                    started.elapsed().as_secs_f64()
                );
                trials.push(t);
            }
        }
    }
    let md = format!(
        "# Detection table\n\n`linematch bench detection`: {} at {}x{} px, spacetime rough flow and its refinement by `{}` \
         (on the rough flow's pixels{}), perfect rig, default physics, uniform albedo; tolerance ±{} mm; detected = FAIL \
         with a defect of the right sign centred within {} mm of the truth. Poses: {}; seeds {:?}; {:.0} s.\n\n{}",
        a.part.display(),
        rig.left.width_px,
        rig.left.height_px,
        a.model.display(),
        a.max_correction_px.map_or(String::new(), |b| format!(", corrections bounded to {b} px")),
        a.tolerance_mm,
        a.place_mm,
        a.poses.iter().map(|p| format!("`{p}`")).collect::<Vec<_>>().join(", "),
        a.seeds,
        started.elapsed().as_secs_f64(),
        table_markdown(&trials, a.tolerance_mm)
    );
    std::fs::write(out.path().join("detection.md"), &md).context("writing detection.md")?;
    std::fs::write(
        out.path().join("detection.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "part": a.part, "tolerance_mm": a.tolerance_mm, "place_mm": a.place_mm,
            "width_px": rig.left.width_px, "height_px": rig.left.height_px,
            "model": a.model, "max_correction_px": a.max_correction_px,
            "quadric_params": a.quadric.then(QuadricFitParams::default), "trials": trials,
        }))?,
    )
    .context("writing detection.json")?;
    let dir = out.commit()?;
    println!("{md}\nwrote {}", dir.display());
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(verdict: &str, detected: bool, nearest: Option<f64>) -> Outcome {
        Outcome {
            verdict: verdict.into(),
            reason: "r".into(),
            defects: usize::from(nearest.is_some()),
            nearest_mm: nearest,
            peak_mm: None,
            detected,
            alignment_rms_mm: 0.0,
            points: 1,
        }
    }

    #[test]
    fn the_table_counts_detections_false_alarms_and_uncertain_verdicts() {
        let t = |kind: &str, rough: Outcome, refined: Outcome| Trial {
            kind: kind.into(),
            depth_mm: if kind == "nominal" { 0.0 } else { 0.5 },
            radius_mm: if kind == "nominal" { 0.0 } else { 10.0 },
            pose: "p".into(),
            seed: 1,
            rough,
            refined,
            bounded: None,
            quadric: None,
        };
        let md = table_markdown(
            &[
                t(
                    "dent",
                    o("FAIL", true, Some(1.0)),
                    o("FAIL", false, Some(3.0)),
                ),
                t(
                    "dent",
                    o("FAIL", true, Some(0.5)),
                    o("UNCERTAIN", false, None),
                ),
                t("nominal", o("PASS", false, None), o("FAIL", false, None)),
            ],
            0.1,
        );
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[2], "| nominal | – | – | 1 | 1 PASS, 0 false alarm, 0 UNCERTAIN | – | 0 PASS, 1 false alarm, 0 UNCERTAIN | – |");
        assert_eq!(
            lines[3],
            "| dent | 0.5 | 10 | 2 | 2 of 2 | 0.75 (max 1.00) | 0 of 2 | – |"
        );
        assert!(md.contains(
            "UNCERTAIN verdicts:\n\n- dent 0.5 mm × 10 mm, pose `p`, seed 1, refined: r"
        ));
    }

    #[test]
    fn a_defect_within_the_tolerance_is_marked_conforming() {
        let trial = |depth_mm: f64| Trial {
            kind: "bump".into(),
            depth_mm,
            radius_mm: 5.0,
            pose: "p".into(),
            seed: 1,
            rough: o("PASS", false, None),
            refined: o("PASS", false, None),
            bounded: None,
            quadric: None,
        };
        let md = table_markdown(&[trial(0.1), trial(0.2)], 0.1);
        let lines: Vec<&str> = md.lines().collect();
        assert!(
            lines[2].starts_with("| bump (conforming) | 0.1 | 5 |"),
            "{md}"
        );
        assert!(lines[3].starts_with("| bump | 0.2 | 5 |"), "{md}");
    }

    #[test]
    fn a_bounded_refinement_gets_its_own_columns() {
        let trial = Trial {
            kind: "nominal".into(),
            depth_mm: 0.0,
            radius_mm: 0.0,
            pose: "p".into(),
            seed: 1,
            rough: o("PASS", false, None),
            refined: o("FAIL", false, None),
            bounded: Some(o("PASS", false, None)),
            quadric: None,
        };
        let md = table_markdown(&[trial.clone()], 0.1);
        let lines: Vec<&str> = md.lines().collect();
        assert!(lines[0].ends_with("| bounded: detected | bounded: centre error (mm) |"));
        assert_eq!(lines[1].matches("---").count(), 10);
        assert!(lines[2].ends_with(
            "| 0 PASS, 1 false alarm, 0 UNCERTAIN | – | 1 PASS, 0 false alarm, 0 UNCERTAIN | – |"
        ));
        // With the quadric fit too: a fourth pair, after the bounded one.
        let both = Trial {
            quadric: Some(o("FAIL", false, None)),
            ..trial
        };
        let md = table_markdown(&[both], 0.1);
        let lines: Vec<&str> = md.lines().collect();
        assert!(lines[0].ends_with(
            "| bounded: detected | bounded: centre error (mm) | quadric: detected | quadric: centre error (mm) |"
        ));
        assert_eq!(lines[1].matches("---").count(), 12);
        assert!(lines[2].ends_with(
            "| 1 PASS, 0 false alarm, 0 UNCERTAIN | – | 0 PASS, 1 false alarm, 0 UNCERTAIN | – |"
        ));
    }
}
