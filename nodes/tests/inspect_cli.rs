#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `linematch inspect` on real simulated scans of a CAD-like part: a stepped
//! block (60 × 40 × 30 mm, step at 15 mm) written as an STL in millimetres,
//! scanned by `linematch scan` at scale 0.25 (spacetime matching), nominal and
//! with a 0.5 mm dent; and bad input.
//!
//! Tolerance, derived from the scan's measured noise: a calibration scan of the
//! nominal part (another noise seed) is inspected once with a loose band; its
//! filtered deviations (those defects are found on) have a robust sigma σ_f
//! (measured 0.033 mm). The band is ±6 σ_f (≈ 0.20 mm): the scanner's noise is
//! heavy-tailed and spatially correlated (single excursions reach 7 σ_f), and at
//! ±5 σ_f = 0.15 mm one nominal scan shows a 15 mm² noise region.
//!
//! Defect position bound: at 0.7 m a pixel of the Table 1 rig (3.63 µm, 8 mm
//! lens) covers 0.32 mm at full size, 1.27 mm at scale 0.25; the centre must lie
//! within 3 such pixels (3.8 mm) of the true dent centre.

use std::path::Path;
use std::process::{Command, Output};

use inspect::synthetic::{box_mesh, stepped_block};
use nalgebra::Point3;
use scan::io::{write_mesh, MeshFormat};
use scan::scene::Mesh;

const POSE: &str = "0,0,0.7,25,150,0";
const DENT: &str = "dent:centre_mm=15,20,30,radius_mm=10,depth_mm=0.5";

fn linematch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write_mm(path: &Path, m: &Mesh) {
    // The synthetic parts are built in metres; the CAD file is in millimetres.
    let mm = Mesh {
        vertices_m: m
            .vertices_m
            .iter()
            .map(|p| Point3::from(p.coords * 1e3))
            .collect(),
        ..m.clone()
    };
    write_mesh(path, &mm, MeshFormat::Stl).unwrap();
}

fn scan(cad: &Path, out: &Path, seed: &str, defect: Option<&str>) {
    let mut args = vec![
        "scan",
        "--mesh",
        cad.to_str().unwrap(),
        "--mesh-scale",
        "0.001",
        "--scale",
        "0.25",
        "--pose",
        POSE,
        "--method",
        "spacetime",
        "--seed",
        seed,
        "--out",
        out.to_str().unwrap(),
    ];
    if let Some(d) = defect {
        args.extend(["--defect", d]);
    }
    let o = linematch(&args);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn inspect(
    scan: &Path,
    reference: &Path,
    tol_mm: f64,
    out: &Path,
) -> (Output, Option<serde_json::Value>) {
    let t = format!("{tol_mm}");
    let o = linematch(&[
        "inspect",
        "--scan",
        scan.to_str().unwrap(),
        "--reference",
        reference.to_str().unwrap(),
        "--tolerance",
        &t,
        "--out",
        out.to_str().unwrap(),
    ]);
    let json = std::fs::read(out.join("inspection.json"))
        .ok()
        .map(|b| serde_json::from_slice(&b).unwrap());
    (o, json)
}

#[test]
fn nominal_part_passes_dented_part_fails_at_the_dent_other_part_does_not_pass() {
    let t = tempfile::tempdir().unwrap();
    let cad = t.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));

    // Calibration: the noise of the filtered deviations on a nominal scan.
    scan(&cad, &t.path().join("cal"), "2", None);
    let (o, j) = inspect(&t.path().join("cal"), &cad, 1.0, &t.path().join("i_cal"));
    assert!(o.status.success(), "{}", stderr(&o));
    let j = j.unwrap();
    let sigma_f = j["filtered_deviation"]["robust_sigma_mm"].as_f64().unwrap();
    let tol = 6.0 * sigma_f;
    eprintln!("filtered sigma {sigma_f:.4} mm → tolerance ±{tol:.3} mm");
    // The band must leave the dent well out: filtered, its depth is ≥ 0.45 mm.
    assert!(tol > 0.05 && tol < 0.3, "tolerance {tol}");
    assert!(
        stderr(&o).contains(
            "results/spacetime/mesh.ply (the spacetime result; no refined result in results/)"
        ),
        "{}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("millimetres"),
        "the unit warning: {}",
        stderr(&o)
    );

    scan(&cad, &t.path().join("nominal"), "1", None);
    let (o, j) = inspect(
        &t.path().join("nominal"),
        &cad,
        tol,
        &t.path().join("i_nominal"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j = j.unwrap();
    assert_eq!(j["verdict"], "pass", "{}", j["reason"]);
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("PASS: "));
    for k in ["rms_mm", "overlap", "converged", "reference_from_scan"] {
        assert!(!j["alignment"][k].is_null(), "alignment.{k}");
    }
    assert!(
        j["alignment"]["overlap"].as_f64().unwrap() > 0.9,
        "{}",
        j["alignment"]
    );
    for k in [
        "mean_mm",
        "min_mm",
        "max_mm",
        "p95_abs_mm",
        "in_tolerance_share",
    ] {
        assert!(j["deviation"][k].is_number(), "deviation.{k}");
    }
    assert_eq!(
        j["alignment"]["reference_from_scan"]
            .as_array()
            .unwrap()
            .len(),
        4
    );
    assert!(j["coverage"]["reference_share"].as_f64().unwrap() > 0.2);
    for f in ["deviation.ply", "report.md"] {
        assert!(t.path().join("i_nominal").join(f).is_file(), "{f}");
    }

    scan(&cad, &t.path().join("dented"), "1", Some(DENT));
    let (o, j) = inspect(
        &t.path().join("dented"),
        &cad,
        tol,
        &t.path().join("i_dented"),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let j = j.unwrap();
    assert_eq!(j["verdict"], "fail", "{}", j["reason"]);
    let defects = j["defects"].as_array().unwrap();
    let near: Vec<_> = defects
        .iter()
        .filter(|d| {
            let c: Vec<f64> = d["centre_reference_m"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap() * 1e3)
                .collect();
            let off =
                ((c[0] - 15.0).powi(2) + (c[1] - 20.0).powi(2) + (c[2] - 30.0).powi(2)).sqrt();
            eprintln!(
                "defect at {c:?} mm, {off:.2} mm from the dent, peak {} mm, {} mm²",
                d["peak_mm"], d["area_mm2"]
            );
            off < 3.0 * 1.27
        })
        .collect();
    assert_eq!(near.len(), 1, "{defects:?}");
    assert!(near[0]["peak_mm"].as_f64().unwrap() < -tol);

    // The nominal scan against another part (the block without its step).
    let other = t.path().join("other.stl");
    write_mm(&other, &box_mesh([0.06, 0.04, 0.03]));
    let (o, j) = inspect(
        &t.path().join("nominal"),
        &other,
        tol,
        &t.path().join("i_other"),
    );
    match j {
        Some(j) => assert_eq!(j["verdict"], "fail", "{}", j["reason"]),
        None => {
            assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
            assert!(!t.path().join("i_other").exists());
        }
    }
}

#[test]
fn bad_input_exits_2_naming_the_cause_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let cad = t.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    // A "scan": the part itself in metres, 0.7 m ahead.
    let mut part = stepped_block(0.06, 0.04, 0.03, 0.015);
    part.vertices_m.iter_mut().for_each(|p| p.z += 0.7);
    let good = t.path().join("scan.ply");
    write_mesh(&good, &part, MeshFormat::PlyBinary).unwrap();
    let nan = t.path().join("nan.ply");
    let mut m = part.clone();
    m.vertices_m
        .iter_mut()
        .for_each(|p| *p = Point3::new(f64::NAN, f64::NAN, f64::NAN));
    write_mesh(&nan, &m, MeshFormat::PlyBinary).unwrap();
    let empty = t.path().join("empty.ply");
    write_mesh(&empty, &Mesh::default(), MeshFormat::PlyBinary).unwrap();
    let spec = t.path().join("spec.yaml");
    std::fs::write(&spec, "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nregions:\n  - name: a\n    box: {min: [0, 0, 0], max: [1, 1]}\n").unwrap();
    let out = t.path().join("out");
    let o = out.to_str().unwrap();
    let (c, g, n, e, s) = (
        cad.to_str().unwrap(),
        good.to_str().unwrap(),
        nan.to_str().unwrap(),
        empty.to_str().unwrap(),
        spec.to_str().unwrap(),
    );
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["--scan", n, "--reference", c, "--tolerance", "0.1"],
            "not finite",
        ),
        (
            vec!["--scan", e, "--reference", c, "--tolerance", "0.1"],
            "no triangles",
        ),
        (
            vec![
                "--scan",
                g,
                "--reference",
                c,
                "--reference-scale",
                "1",
                "--tolerance",
                "0.1",
            ],
            "wrong unit",
        ),
        (
            vec!["--scan", g, "--reference", c, "--spec", s],
            "regions[0].box",
        ),
        (
            vec![
                "--scan",
                g,
                "--reference",
                c,
                "--tolerance",
                "0.1",
                "--pose-guess",
                "0.3,0,0,0,0,0",
            ],
            "does not overlap",
        ),
        (
            vec!["--scan", g, "--reference", c, "--tolerance", "-1"],
            "--tolerance",
        ),
        (
            vec![
                "--scan",
                t.path().to_str().unwrap(),
                "--reference",
                c,
                "--tolerance",
                "0.1",
            ],
            "neither mesh.ply",
        ),
    ];
    for (args, cause) in cases {
        let mut all = vec!["inspect"];
        all.extend(args.iter());
        all.extend(["--out", o]);
        let r = linematch(&all);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", stderr(&r));
        assert!(
            stderr(&r).contains(cause),
            "{args:?}: `{cause}` not in {}",
            stderr(&r)
        );
        assert!(!out.exists(), "{args:?} left {}", out.display());
        let left: Vec<_> = std::fs::read_dir(t.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert!(
            !left.iter().any(|f| f.to_string_lossy().contains("partial")),
            "{left:?}"
        );
    }
    // The exact part at the right place passes with ±0.01 mm.
    let r = linematch(&[
        "inspect",
        "--scan",
        g,
        "--reference",
        c,
        "--reference-scale",
        "0.001",
        "--tolerance",
        "0.01",
        "--pose-guess",
        "0,0,0.7,0,0,0",
        "--out",
        o,
    ]);
    assert!(r.status.success(), "{}", stderr(&r));
    assert!(String::from_utf8_lossy(&r.stdout).starts_with("PASS"));
}

#[test]
fn scan_folders_resolve_to_the_refined_mesh_or_the_folders_mesh() {
    let t = tempfile::tempdir().unwrap();
    let cad = t.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    let mut part = stepped_block(0.06, 0.04, 0.03, 0.015);
    part.vertices_m.iter_mut().for_each(|p| p.z += 0.7);
    // A `linematch scan` folder: its top-level mesh.ply is the ground truth
    // (here unreadable, to prove it is not used).
    let s = t.path().join("scan");
    for m in ["paper", "paper-refined", "spacetime"] {
        std::fs::create_dir_all(s.join("results").join(m)).unwrap();
        write_mesh(
            &s.join("results").join(m).join("mesh.ply"),
            &part,
            MeshFormat::PlyBinary,
        )
        .unwrap();
    }
    std::fs::write(s.join("mesh.ply"), b"not a mesh").unwrap();
    std::fs::write(s.join("meta.json"), br#"{"rough_flow_method": "paper"}"#).unwrap();
    // A mesh_publisher scan_NNNN/ folder.
    let p = t.path().join("scan_0001");
    std::fs::create_dir_all(&p).unwrap();
    write_mesh(&p.join("mesh.ply"), &part, MeshFormat::PlyBinary).unwrap();
    for (dir, says) in [
        (&s, "paper-refined/mesh.ply (the refined result)"),
        (&p, "scan_0001/mesh.ply (the scan folder's mesh)"),
    ] {
        let out = t.path().join("out");
        let r = linematch(&[
            "inspect",
            "--scan",
            dir.to_str().unwrap(),
            "--reference",
            cad.to_str().unwrap(),
            "--tolerance",
            "0.01",
            "--out",
            out.to_str().unwrap(),
            "--force",
        ]);
        assert!(r.status.success(), "{}", stderr(&r));
        assert!(stderr(&r).contains(says), "`{says}` not in {}", stderr(&r));
    }
}

#[test]
fn spec_rules_critical_coverage_and_guard_bands_decide_uncertain_or_pass() {
    let t = tempfile::tempdir().unwrap();
    let cad = t.path().join("part.stl");
    write_mm(&cad, &stepped_block(0.06, 0.04, 0.03, 0.015));
    scan(&cad, &t.path().join("nominal"), "1", None);
    let head = "units: mm\ntolerance: {minus: 0.25, plus: 0.25}\n";
    let cases = [
        // The bottom face (z = 0) faces away from the rig: never covered (the
        // box also takes the sides' lowest 0.5 mm, a few % of its area).
        (
            format!("{head}regions:\n  - name: bottom\n    box: {{min: [-1, -1, -1], max: [61, 41, 0.5]}}\n    critical: true\n    min_coverage: 0.5\n"),
            "uncertain",
            "below its minimum 50.0 %",
        ),
        // U = 0.3 mm ≥ half the band: the conformance zone is empty.
        (format!("{head}decision_rule: guard_banded\nuncertainty: 0.3\n"), "uncertain", "cannot resolve"),
        // U = 0.02 mm: the band shrunk to ±0.23 mm still holds the filtered noise.
        (format!("{head}decision_rule: guard_banded\nuncertainty: 0.02\n"), "pass", "shrunk by U = 0.020 mm"),
    ];
    for (i, (yaml, verdict, reason)) in cases.iter().enumerate() {
        let spec = t.path().join(format!("spec{i}.yaml"));
        std::fs::write(&spec, yaml).unwrap();
        let out = t.path().join(format!("out{i}"));
        let o = linematch(&[
            "inspect",
            "--scan",
            t.path().join("nominal").to_str().unwrap(),
            "--reference",
            cad.to_str().unwrap(),
            "--spec",
            spec.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let j: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join("inspection.json")).unwrap()).unwrap();
        assert_eq!(j["verdict"], *verdict, "{yaml}: {}", j["reason"]);
        assert!(
            j["reason"].as_str().unwrap().contains(reason),
            "{yaml}: {}",
            j["reason"]
        );
    }
}

/// The per-point σ that `mesh_publisher` writes into mesh.ply (vertex property
/// `uncertainty`, metres) reaches the guard-banded rule through the command: the
/// library's case (inspect/tests/synthetic_parts.rs) of a 0.2 mm dent against
/// ±0.1 mm with U = 0.02 mm, FAIL; with σ = 0.1 mm on every point, U = 2σ =
/// 0.2 mm and the dent lies in the zone the measurement cannot decide:
/// UNCERTAIN. The same mesh without the property, or with σ = 0.005 mm
/// (2σ below the spec's U), FAILs. A negative σ is refused naming the vertex.
#[test]
fn a_ply_scans_uncertainty_property_turns_an_unprovable_fail_into_uncertain() {
    use inspect::defect::SimDefect;
    use inspect::synthetic::ortho_scan;
    use scan::io::write_mesh_with_uncertainty;
    let t = tempfile::tempdir().unwrap();
    let part = stepped_block(0.06, 0.04, 0.03, 0.015);
    let cad = t.path().join("part.stl");
    write_mm(&cad, &part);
    let dent = SimDefect::parse("dent:centre=0.012,0.022,0.03,radius_mm=8,depth_mm=0.2").unwrap();
    let scan = ortho_scan(
        &dent.apply(&part),
        nalgebra::Vector3::new(0.3, 0.4, -1.0),
        0.0005,
    );
    let n = scan.vertices_m.len();
    let spec = t.path().join("spec.yaml");
    std::fs::write(
        &spec,
        "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ndecision_rule: guard_banded\nuncertainty: 0.02\n",
    )
    .unwrap();
    // `linematch inspect` of the PLY `ply` into `out`, and its inspection.json.
    let inspect_ply = |ply: &Path, out: &Path| {
        let o = linematch(&[
            "inspect",
            "--scan",
            ply.to_str().unwrap(),
            "--reference",
            cad.to_str().unwrap(),
            "--spec",
            spec.to_str().unwrap(),
            "--no-db",
            "--out",
            out.to_str().unwrap(),
        ]);
        let json: Option<serde_json::Value> = std::fs::read(out.join("inspection.json"))
            .ok()
            .map(|b| serde_json::from_slice(&b).unwrap());
        (o, json)
    };
    let run = |name: &str, sigma_m: Option<f32>| {
        let ply = t.path().join(format!("{name}.ply"));
        let s = sigma_m.map(|s| vec![s; n]);
        write_mesh_with_uncertainty(&ply, &scan, MeshFormat::PlyBinary, s.as_deref()).unwrap();
        inspect_ply(&ply, &t.path().join(format!("out_{name}")))
    };
    for (name, sigma_m, verdict) in [
        ("plain", None, "fail"),
        ("small_sigma", Some(5e-6), "fail"),
        ("large_sigma", Some(1e-4), "uncertain"),
    ] {
        let (o, json) = run(name, sigma_m);
        assert!(o.status.success(), "{name}: {}", stderr(&o));
        let json = json.unwrap();
        assert_eq!(json["verdict"], verdict, "{name}: {}", json["reason"]);
        assert_eq!(
            stderr(&o).contains("per-point uncertainty: the scan's `uncertainty` property"),
            sigma_m.is_some(),
            "{name}: {}",
            stderr(&o)
        );
    }
    // Our writer refuses a negative σ; another tool's file may hold one.
    let bad = t.path().join("negative.ply");
    std::fs::write(
        &bad,
        "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nproperty float uncertainty\nelement face 1\n\
         property list uchar int vertex_indices\nend_header\n\
         0 0 0.03 -0.0001\n0.01 0 0.03 0.0001\n0 0.01 0.03 0.0001\n3 0 1 2\n",
    )
    .unwrap();
    let out = t.path().join("out_negative");
    let (o, _) = inspect_ply(&bad, &out);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("vertex 0's uncertainty is -0.0000999"),
        "{}",
        stderr(&o)
    );
    assert!(!out.exists());
}
