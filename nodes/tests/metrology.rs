#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `linematch metrology`: the VDI/VDE 2634-2 figures on virtual artefacts (a small
//! run at scale 0.25) and on meshes made elsewhere (`--scan-dir`).
//!
//! Bounds, derived rather than read off a run. A flow error of e px moves a point
//! along its ray by z² e / (f b): z = 0.7 m, b = 0.3 m, f = 2204 px × 0.25 = 551 px
//! gives 2.96 mm per px here (0.74 mm per px at full size; the 30° plane reaches
//! 0.75 m, (0.75/0.7)² = 1.15× more). The rough spacetime flow's mean error is
//! 0.02–0.05 px at every scale measured (README); 0.1 px, twice the largest, bounds
//! the systematic part. So:
//! - PS = 2 × the radial bias: |PS| ≤ 2 × 0.1 px × 2.96 mm/px ≈ 0.6 mm;
//! - SD: each fitted centre moves at most by its bias: |SD| ≤ 0.6 mm likewise;
//! - PF and F are ranges of the residuals after 0.3 % rejection, about ±3σ for
//!   Gaussian errors: with σ ≤ 0.1 px, ≤ 6 × 0.1 × 2.96 × 1.15 ≈ 2.0 mm.
//!
//! A scan triangulated in the wrong frame, a wrong scale or a broken fit fails them
//! by far (segmentation would keep no points, or PS would be millimetres).

use std::path::Path;
use std::process::Command;

fn linematch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn mask(path: &Path) -> Vec<bool> {
    scan::io::read_gray_png(path)
        .unwrap()
        .as_raw()
        .iter()
        .map(|&v| v > 127)
        .collect()
}

/// mm of depth per px of flow at scale 0.25 and 0.7 m (see the module comment).
const MM_PER_PX: f64 = 0.7 * 0.7 / (2203.86 * 0.25 * 0.3) * 1e3;
/// Bound of the rough flow's systematic error, px (twice the largest mean measured).
const BIAS_PX: f64 = 0.1;

#[test]
fn metrology_small_run_reports_bounded_figures_and_restricted_refinement() {
    if std::env::var_os("ORT_DYLIB_PATH").is_none_or(|p| p.is_empty()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "ORT_DYLIB_PATH is not set under CI (scripts/test.sh sets it)"
        );
        eprintln!("SKIPPED: ORT_DYLIB_PATH is not set; scripts/test.sh sets it");
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("m");
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/linematchgan.onnx");
    let o = linematch(&[
        "metrology",
        "--out",
        out.to_str().unwrap(),
        "--scale",
        "0.25",
        "--positions",
        "small",
        "--threads",
        "1",
        "--refine",
        model.to_str().unwrap(),
        "--classical",
        "--quadric",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("| PF, probing error form"), "{stdout}");
    assert!(out.join("metrology.md").is_file());
    let j: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrology.json")).unwrap()).unwrap();
    let variants: Vec<&str> = j["variants"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(
        variants,
        [
            "spacetime",
            "spacetime-refined",
            "spacetime-refined-complete",
            "spacetime-planefit",
            "spacetime-quadfit",
            "spacetime-refined-quadfit"
        ]
    );
    let scans = j["scans"].as_array().unwrap();
    assert_eq!(scans.len(), 6, "2 positions of each of 3 artefacts");
    let bound_size_mm = 2.0 * BIAS_PX * MM_PER_PX;
    let bound_range_mm = 6.0 * BIAS_PX * MM_PER_PX * 1.15;
    for s in scans {
        let name = format!(
            "{}_{:02}",
            s["artefact"].as_str().unwrap(),
            s["position"].as_u64().unwrap()
        );
        let vs = s["variants"].as_array().unwrap();
        assert_eq!(vs.len(), 6, "{name}");
        for v in vs {
            let (points, rejected) = (
                v["points"].as_u64().unwrap(),
                v["rejected"].as_u64().unwrap(),
            );
            // At most 0.3 % rejected (per fit: one or two spheres).
            assert!(
                (rejected as f64) <= 0.003 * (points + rejected) as f64 + 1e-9,
                "{name} {v}"
            );
            assert!(points > 100, "{name}: {points} points");
        }
        let rough = &vs[0];
        let figures = rough["figures"].as_object().unwrap();
        for (k, x) in figures {
            let x = x.as_f64().unwrap();
            let bound = if k == "PF_mm" || k == "F_mm" {
                assert!(x > 0.0, "{name} {k} {x}"); // noise always gives a range
                bound_range_mm
            } else {
                bound_size_mm
            };
            assert!(x.abs() <= bound, "{name}: rough {k} = {x} mm > {bound} mm");
        }
        // The restricted refinement publishes only pixels the rough flow has, and
        // exactly the completed output's pixels among them.
        let dir = out.join("scans").join(&name);
        let r = mask(&dir.join("spacetime_valid.png"));
        let f = mask(&dir.join("spacetime-refined_valid.png"));
        let c = mask(&dir.join("spacetime-refined-complete_valid.png"));
        // The plane fit (--classical) too is published on the rough flow's pixels only.
        let p = mask(&dir.join("spacetime-planefit_valid.png"));
        // The quadric fit (--quadric) keeps its input's pixels exactly: the rough
        // flow's, and the restricted refinement's.
        let q = mask(&dir.join("spacetime-quadfit_valid.png"));
        let qr = mask(&dir.join("spacetime-refined-quadfit_valid.png"));
        assert_eq!(
            q, r,
            "{name}: the quadric fit of the rough flow changed its pixels"
        );
        assert_eq!(
            qr, f,
            "{name}: the quadric fit of the refinement changed its pixels"
        );
        for i in 0..r.len() {
            assert_eq!(f[i], r[i] && c[i], "{name}: pixel {i}");
            assert!(
                !p[i] || r[i],
                "{name}: plane fit at pixel {i} without rough flow"
            );
        }
        assert!(vs[3]["valid_pixels"].as_u64().unwrap() > 100, "{name}");
        assert_eq!(
            f.iter().filter(|&&x| x).count() as u64,
            vs[1]["valid_pixels"].as_u64().unwrap()
        );
    }
    for key in ["PF_mm", "PS_mm", "SD_mm", "F_mm"] {
        for v in &variants {
            assert!(j["worst"][key][v]["value_mm"].is_f64(), "worst {key} {v}");
        }
    }
    assert!(!t.path().read_dir().unwrap().any(|e| e
        .unwrap()
        .file_name()
        .to_string_lossy()
        .contains("partial")));
}

#[test]
fn metrology_scan_dir_fits_a_scans_meshes_and_names_bad_input() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sphere");
    // The built-in sphere: radius 100 mm, a 192 × 96 grid (facets ≤ 0.03 mm inside it).
    let o = linematch(&[
        "scan",
        "--object",
        "sphere",
        "--scale",
        "0.25",
        "--method",
        "spacetime",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let fit = |extra: &[&str]| {
        let mut args = vec!["metrology", "--scan-dir", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        linematch(&args)
    };
    let o = fit(&["--artefact", "sphere", "--diameter-mm", "200", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let j: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let meshes = j["meshes"].as_array().unwrap();
    assert_eq!(meshes.len(), 1, "results/spacetime/mesh.ply");
    assert_eq!(meshes[0]["mesh"], "results/spacetime");
    let f = &meshes[0]["figures"];
    // The whole mesh, not segmented: PS within the bias bound of the module comment
    // (the sphere reaches 0.6 m, (0.6/0.7)² < 1, so the 0.7 m figure bounds it).
    let ps = f["size_error_mm"].as_f64().unwrap();
    assert!(ps.abs() <= 2.0 * BIAS_PX * MM_PER_PX, "PS {ps} mm");
    assert!(f["form_error_mm"].as_f64().unwrap() > 0.0);
    // The Markdown table by default.
    let o = fit(&["--artefact", "sphere"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("| results/spacetime |"));
    // Bad input: exit 2, naming the cause.
    let o = fit(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--artefact"), "{}", stderr(&o));
    let o = fit(&["--artefact", "sphere", "--diameter-mm", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--diameter-mm"), "{}", stderr(&o));
    let empty = t.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    let o = linematch(&[
        "metrology",
        "--scan-dir",
        empty.to_str().unwrap(),
        "--artefact",
        "plane",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("no mesh.ply"), "{}", stderr(&o));
    let junk = t.path().join("junk.ply");
    std::fs::write(&junk, "not a mesh").unwrap();
    let o = linematch(&[
        "metrology",
        "--scan-dir",
        junk.to_str().unwrap(),
        "--artefact",
        "plane",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("junk.ply"), "{}", stderr(&o));
    // A simulated run with an impossible option writes nothing.
    let none = t.path().join("none");
    let o = linematch(&["metrology", "--out", none.to_str().unwrap(), "--scale", "9"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(!none.exists());
}
