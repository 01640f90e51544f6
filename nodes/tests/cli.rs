#![allow(clippy::unwrap_used, clippy::expect_used)]
//! The `linematch` binary: outputs, exit codes, atomic folders.

use std::path::Path;
use std::process::Command;

fn linematch(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(args)
        .output()
        .unwrap()
}

/// Whether the ONNX Runtime library is there (`ORT_DYLIB_PATH`, set by
/// scripts/test.sh); outside CI a missing one skips the test, saying so; under CI
/// it fails.
fn have_ort() -> bool {
    if std::env::var_os("ORT_DYLIB_PATH").is_none_or(|p| p.is_empty()) {
        assert!(
            std::env::var_os("CI").is_none(),
            "ORT_DYLIB_PATH is not set under CI (scripts/test.sh sets it)"
        );
        eprintln!("SKIPPED: ORT_DYLIB_PATH is not set; scripts/test.sh sets it");
        return false;
    }
    true
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A 10-sample dataset at scale 0.12 (1 test, 1 val, 8 train samples).
fn generate_small_dataset(out: &Path, seed: &str) {
    let o = linematch(&[
        "dataset",
        "generate",
        "--samples",
        "10",
        "--seed",
        seed,
        "--scale",
        "0.12",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// A sphere sample at scale 0.1 (133×105 px) with `positions` frame pairs on disk.
fn sphere_sample_with_frames(sample: &Path, positions: &str) {
    let o = linematch(&[
        "sim",
        "--object",
        "sphere",
        "--scale",
        "0.1",
        "--line-positions",
        positions,
        "--frames",
        "--out",
        sample.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

fn leftovers(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn sim_writes_a_complete_sample() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("vase");
    let o = linematch(&[
        "sim",
        "--object",
        "vase",
        "--scale",
        "0.15",
        "--frames",
        "--line-positions",
        "12",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "S_l.png",
        "S_r.png",
        "B.exr",
        "B_valid.png",
        "depth.exr",
        "mesh.ply",
        "meta.json",
        "rig.yaml",
        "frames/left_0000.png",
        "frames/right_0011.png",
        "frames/left_white.png",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["object"], "vase");
    assert_eq!(meta["line_positions"], 12);
    assert_eq!(meta["split"], "train");
    // The sample's rig file is a valid rig of the requested size.
    let rig = scan::rig::load_rig(&out.join("rig.yaml")).unwrap();
    assert_eq!(rig.left.width_px, 199);
    // Existing output is not overwritten without --force.
    let o = linematch(&[
        "sim",
        "--object",
        "vase",
        "--scale",
        "0.15",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"));
}

#[test]
fn unknown_object_exits_2_and_writes_nothing() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("x");
    let o = linematch(&["sim", "--object", "teapot", "--out", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown object `teapot`"),
        "{}",
        stderr(&o)
    );
    assert!(leftovers(t.path()).is_empty());
}

/// `--physics-preset` and `--effect` reach the renderer and its record in
/// meta.json; an unknown effect or an out-of-range magnitude is exit 2, naming it,
/// with nothing written.
#[test]
fn physics_preset_and_effects_are_rendered_and_recorded() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("s");
    let o = linematch(&[
        "sim",
        "--object",
        "vase",
        "--scale",
        "0.1",
        "--line-positions",
        "16",
        "--physics-preset",
        "field",
        "--effect",
        "speckle=0.2",
        "--effect",
        "interreflection=0",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    let p = &meta["params"];
    assert_eq!(p["speckle_contrast"], 0.2, "{p}");
    assert_eq!(p["interreflection_rays"], 0, "the effect after the preset wins");
    assert_eq!(p["subsurface_mm"], scan::sim::SimParams::field().subsurface_mm);
    for (effect, says) in [
        ("glare", "unknown effect `glare`; known: subsurface"),
        ("speckle=-1", "magnitude must be a number"),
        ("speckle=2", "speckle_contrast"),
    ] {
        let bad = t.path().join("bad");
        let o = linematch(&[
            "sim",
            "--object",
            "vase",
            "--scale",
            "0.1",
            "--effect",
            effect,
            "--out",
            bad.to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{effect}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{effect}: {}", stderr(&o));
        assert!(!bad.exists(), "{effect}: nothing written");
    }
}

#[test]
fn bad_rig_file_exits_2_naming_file_and_field() {
    let t = tempfile::tempdir().unwrap();
    let rig = t.path().join("rig.yaml");
    let yaml = scan::rig::rig_to_yaml(&scan::rig::Rig::table1()).replacen(
        "f_number: 5.6",
        "f_number: -1.0",
        1,
    );
    std::fs::write(&rig, yaml).unwrap();
    let out = t.path().join("x");
    let o = linematch(&[
        "sim",
        "--object",
        "plane",
        "--rig",
        rig.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("rig.yaml") && e.contains("optics.f_number"),
        "{e}"
    );
    assert_eq!(leftovers(t.path()), vec!["rig.yaml".to_string()]);
}

#[test]
fn malformed_mesh_exits_2_and_leaves_no_partial_output() {
    let t = tempfile::tempdir().unwrap();
    let mesh = t.path().join("broken.stl");
    std::fs::write(
        &mesh,
        b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n",
    )
    .unwrap();
    let out = t.path().join("x");
    let o = linematch(&[
        "sim",
        "--mesh",
        mesh.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("broken.stl"));
    assert_eq!(leftovers(t.path()), vec!["broken.stl".to_string()]);
}

#[test]
fn imported_mesh_in_millimetres_renders() {
    let t = tempfile::tempdir().unwrap();
    let mesh = t.path().join("tile.obj");
    std::fs::write(
        &mesh,
        "v -100 -100 0\nv 100 -100 0\nv 100 100 0\nv -100 100 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    let out = t.path().join("tile");
    let o = linematch(&[
        "sim",
        "--mesh",
        mesh.to_str().unwrap(),
        "--mesh-scale",
        "0.001",
        "--scale",
        "0.15",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    assert!(meta["valid_fraction"].as_f64().unwrap() > 0.1, "{meta}");
}

#[test]
fn dataset_generate_splits_by_object() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("ds");
    generate_small_dataset(&out, "4");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    let samples = manifest["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 10);
    let objects = |split: &str| -> std::collections::BTreeSet<String> {
        samples
            .iter()
            .filter(|s| s["split"] == split)
            .map(|s| s["object"].as_str().unwrap().to_string())
            .collect()
    };
    let (train, test) = (objects("train"), objects("test"));
    assert!(!train.is_empty() && !test.is_empty());
    assert!(train.is_disjoint(&test), "train {train:?} test {test:?}");
    for s in samples {
        assert!(out
            .join(s["path"].as_str().unwrap())
            .join("B.exr")
            .is_file());
    }
    // Same seed, same plan.
    let out2 = t.path().join("ds2");
    generate_small_dataset(&out2, "4");
    let m2: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out2.join("dataset.json")).unwrap()).unwrap();
    assert_eq!(manifest["samples"], m2["samples"]);
    assert_eq!(
        std::fs::read(out.join("test/000009/S_l.png")).unwrap(),
        std::fs::read(out2.join("test/000009/S_l.png")).unwrap()
    );
}

#[test]
fn help_documents_units() {
    let o = linematch(&["sim", "--help"]);
    let h = String::from_utf8_lossy(&o.stdout);
    for s in [
        "projector pixels",
        "metres",
        "--scale",
        "--frames",
        "--seed",
    ] {
        assert!(h.contains(s), "--help lacks `{s}`");
    }
}

#[test]
fn scan_writes_meshes_metrics_and_pictures() {
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("gnome");
    let o = linematch(&[
        "scan",
        "--object",
        "gnome",
        "--scale",
        "0.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for m in ["paper", "spacetime"] {
        for f in [
            "A.exr",
            "A_valid.png",
            "mesh.ply",
            "mesh.stl",
            "metrics.json",
            "flow.png",
            "epe.png",
            "sd.png",
        ] {
            assert!(
                out.join("results").join(m).join(f).is_file(),
                "missing results/{m}/{f}"
            );
        }
    }
    assert!(out.join("A.exr").is_file() && out.join("report.md").is_file());
    let metrics: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("metrics.json")).unwrap()).unwrap();
    let methods = metrics["methods"].as_array().unwrap();
    assert_eq!(methods.len(), 2);
    for m in methods {
        let e = m["epe"]["mean_px"].as_f64().unwrap();
        let sd = m["surface"]["mean_mm"].as_f64().unwrap();
        // Stated tolerance: both matchers are sub-pixel matchers, better than a tenth
        // of a pixel on noise-level errors (the simulator has no calibration error).
        assert!(e > 0.0 && e < 0.1, "EPE {e}");
        // Derived: a flow error of e px moves a point along the ray by at most
        // z² e / (f b) (z 0.7 m, b 0.3 m, f = 2204 px × scale 0.2 = 441 px):
        // 3.7 mm per px here; the mean distance to the surface cannot exceed that
        // for the mean error, with a factor 2 for outliers of the mean.
        let mm_per_px = 0.7 * 0.7 / (441.0 * 0.3) * 1e3;
        assert!(
            sd > 0.0 && sd < 2.0 * mm_per_px * e,
            "SD {sd} mm vs EPE {e} px"
        );
    }
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("meta.json")).unwrap()).unwrap();
    assert_eq!(meta["rough_flow_method"], "paper");
    // The reconstructed mesh opens with an independent reader.
    let mesh = scan::scene::load_mesh(&out.join("results/paper/mesh.stl"), 1.0).unwrap();
    assert!(mesh.triangles.len() > 100);
}

/// What broke: `linematch refine --sample` on a `linematch scan` folder said
/// "A_spacetime.exr: No such file" for a spacetime model, although the scan had written
/// that rough flow as results/spacetime/A.exr.
/// Issue 17: no test checked that the shipped model beats its own classical base.
/// The base is the untrained model of the same preset (`lm-st-base-f1`: its output
/// is the classical fill and plane fit of the spacetime rough flow that the network
/// refines, training/README.md); the requirement is that the trained model's error
/// is below it, on the same pixels (valid in the ground truth and in both outputs,
/// each restricted to the rough flow's pixels as published). A sphere at scale 0.2,
/// an object of no split.
#[test]
fn the_shipped_model_beats_its_classical_base_on_common_pixels() {
    if !have_ort() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let sample = t.path().join("sphere");
    let o = linematch(&[
        "scan",
        "--object",
        "sphere",
        "--scale",
        "0.2",
        "--method",
        "spacetime",
        "--out",
        sample.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models");
    let refined = |model: &str| {
        let out = t.path().join(model.replace('/', "_"));
        let o = linematch(&[
            "refine",
            "--sample",
            sample.to_str().unwrap(),
            "--model",
            models.join(model).to_str().unwrap(),
            "--threads",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{model}: {}", stderr(&o));
        scan::io::read_flow_exr(&out.join("B_hat.exr")).unwrap()
    };
    let truth = scan::io::read_flow_exr(&sample.join("B.exr")).unwrap();
    let (shipped, base) = (
        refined("linematchgan.onnx"),
        refined("ablations/lm-st-base-f1.onnx"),
    );
    let ok = |f: [f32; 2]| f[0].is_finite() && f[1].is_finite();
    let err =
        |f: [f32; 2], t: [f32; 2]| (((f[0] - t[0]).powi(2) + (f[1] - t[1]).powi(2)) as f64).sqrt();
    let (mut n, mut e_shipped, mut e_base) = (0usize, 0.0, 0.0);
    for k in 0..truth.data.len() {
        let (t, s, b) = (truth.data[k], shipped.data[k], base.data[k]);
        if ok(t) && ok(s) && ok(b) {
            n += 1;
            e_shipped += err(s, t);
            e_base += err(b, t);
        }
    }
    assert!(n > 1000, "{n} common pixels"); // a 266x210 px scan of a sphere
    let (e_shipped, e_base) = (e_shipped / n as f64, e_base / n as f64);
    assert!(
        e_shipped < e_base,
        "on {n} common pixels the shipped model's EPE {e_shipped} px is not below its classical base's {e_base} px"
    );
}

#[test]
fn regression_refine_reads_the_rough_flow_of_a_scan_folder() {
    if !have_ort() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sphere");
    let o = linematch(&[
        "scan",
        "--object",
        "sphere",
        "--scale",
        "0.2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.join("A_spacetime.exr").exists() && out.join("results/spacetime/A.exr").is_file());
    // An untrained model of the default preset: its output is the classical base of the
    // spacetime rough flow (training/README.md), a spacetime model small enough for a test.
    let model =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/ablations/lm-st-base-f1.onnx");
    let refine = |extra: &[&str]| {
        let mut args = vec![
            "refine",
            "--sample",
            out.to_str().unwrap(),
            "--model",
            model.to_str().unwrap(),
            "--threads",
            "1",
        ];
        args.extend_from_slice(extra);
        linematch(&args)
    };
    let o = refine(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("results/spacetime-refined/metrics.json")).unwrap(),
    )
    .unwrap();
    let refined = m["epe"]["mean_px"].as_f64().unwrap();
    // Stated tolerance, as for the scan above: a sub-pixel result is better than a tenth
    // of a pixel (the refined flow's own pixels are not the rough flow's, so the two
    // means are not compared). Had refine read no or another flow, it would fail or miss.
    assert!(refined > 0.0 && refined < 0.1, "refined EPE {refined} px");
    assert!(m["epe"]["count"].as_u64().unwrap() > 1000, "{m}"); // a 266x210 px scan of a sphere

    // --valid-threshold: a higher one keeps fewer pixels; a non-finite one is refused
    // with exit 2, naming it, and nothing is written.
    let strict = t.path().join("strict");
    let refine_at = |threshold: &str, dir: &Path| {
        refine(&[
            "--valid-threshold",
            threshold,
            "--out",
            dir.to_str().unwrap(),
        ])
    };
    let o = refine_at("3", &strict);
    assert!(o.status.success(), "{}", stderr(&o));
    let ms: serde_json::Value =
        serde_json::from_slice(&std::fs::read(strict.join("metrics.json")).unwrap()).unwrap();
    let (n0, n3) = (
        m["epe"]["count"].as_u64().unwrap(),
        ms["epe"]["count"].as_u64().unwrap(),
    );
    assert!(n3 < n0, "threshold 3 kept {n3} pixels, threshold 0 {n0}");
    let refused = t.path().join("refused");
    let o = refine_at("nan", &refused);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("validity threshold"), "{}", stderr(&o));
    assert!(
        !refused.exists(),
        "a refused threshold wrote {}",
        refused.display()
    );
}

#[test]
fn eval_prints_table2_and_names_corrupt_files() {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join("ds");
    generate_small_dataset(&ds, "1");
    let o = linematch(&["eval", "--dataset", ds.to_str().unwrap(), "--split", "test"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(table.contains("EPE common (px)"), "{table}");
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ds.join("eval_test.json")).unwrap()).unwrap();
    let rows = json["rows"].as_array().unwrap();
    assert!(!rows.is_empty());
    for row in rows {
        let methods = row["methods"].as_array().unwrap();
        let names: Vec<&str> = methods
            .iter()
            .map(|m| m["method"].as_str().unwrap())
            .collect();
        for want in [
            "paper",
            "spacetime",
            "paper+nc",
            "spacetime+nc",
            "paper+planefit",
            "spacetime+planefit",
            "paper+quadfit",
            "spacetime+quadfit",
        ] {
            assert!(names.contains(&want), "{names:?} lacks {want}");
        }
        // `common` is one pixel set for every method of a row: same count.
        let counts: Vec<u64> = methods
            .iter()
            .map(|m| m["epe_common"]["count"].as_u64().unwrap())
            .collect();
        assert!(
            counts[0] > 0 && counts.iter().all(|&c| c == counts[0]),
            "{counts:?}"
        );
        // Own pixels are a superset of common ones, for every method.
        for m in methods {
            assert!(m["epe_own"]["count"].as_u64().unwrap() >= counts[0]);
        }
    }
    let md = std::fs::read_to_string(ds.join("eval_test.md")).unwrap();
    assert!(
        md.contains("Rig: perfect"),
        "a dataset without true_rig.yaml: {md}"
    );
    // Corrupt one rough flow: a clear error naming the file, exit status 2.
    let sample = std::fs::read_dir(ds.join("test"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    std::fs::write(sample.join("A.exr"), b"not an exr").unwrap();
    let o = linematch(&["eval", "--dataset", ds.to_str().unwrap(), "--split", "test"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("A.exr"), "{}", stderr(&o));
    let o = linematch(&["eval", "--dataset", ds.to_str().unwrap(), "--split", "nope"]);
    assert_eq!(o.status.code(), Some(2));
}

fn same_flow(a: &Path, b: &Path) -> bool {
    let (fa, fb) = (
        scan::io::read_flow_exr(a).unwrap(),
        scan::io::read_flow_exr(b).unwrap(),
    );
    fa.width == fb.width
        && fa.data.iter().zip(&fb.data).all(|(x, y)| {
            (x[0].to_bits() == y[0].to_bits() || (x[0].is_nan() && y[0].is_nan()))
                && (x[1].to_bits() == y[1].to_bits() || (x[1].is_nan() && y[1].is_nan()))
        })
}

#[test]
fn match_on_recorded_frames_equals_the_streamed_scan() {
    let t = tempfile::tempdir().unwrap();
    let sample = t.path().join("vase");
    let args = [
        "--object",
        "vase",
        "--scale",
        "0.15",
        "--line-positions",
        "60",
        "--seed",
        "3",
    ];
    let o = linematch(
        &[
            &["sim", "--frames", "--out", sample.to_str().unwrap()][..],
            &args[..],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let scanned = t.path().join("scanned");
    let o = linematch(&[&["scan", "--out", scanned.to_str().unwrap()][..], &args[..]].concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let o = linematch(&[
        "match",
        "--sample",
        sample.to_str().unwrap(),
        "--mesh-format",
        "ply,obj",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for m in ["paper", "spacetime"] {
        let matched = sample.join("matched").join(m);
        assert!(
            same_flow(
                &matched.join("A.exr"),
                &scanned.join("results").join(m).join("A.exr")
            ),
            "{m}"
        );
        for f in [
            "A_confidence.exr",
            "mesh.ply",
            "mesh.obj",
            "metrics.json",
            "epe.png",
        ] {
            assert!(matched.join(f).is_file(), "missing {m}/{f}");
        }
    }
}

#[test]
fn match_names_bad_frames_and_keeps_nothing_half_written() {
    let t = tempfile::tempdir().unwrap();
    let sample = t.path().join("s");
    sphere_sample_with_frames(&sample, "8");
    let frames = sample.join("frames");
    let run = || linematch(&["match", "--sample", sample.to_str().unwrap(), "--force"]);
    // A colour frame: wrong encoding.
    let good = std::fs::read(frames.join("left_0003.png")).unwrap();
    image::RgbImage::new(133, 105)
        .save(frames.join("left_0003.png"))
        .unwrap();
    let o = run();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("left_0003.png") && stderr(&o).contains("mono8"),
        "{}",
        stderr(&o)
    );
    // A frame of the wrong size.
    image::GrayImage::new(50, 40)
        .save(frames.join("left_0003.png"))
        .unwrap();
    let o = run();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("left_0003.png is 50x40"),
        "{}",
        stderr(&o)
    );
    // Fewer frames than line positions.
    std::fs::write(frames.join("left_0003.png"), good).unwrap();
    std::fs::remove_file(frames.join("right_0005.png")).unwrap();
    let o = run();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("5 complete frame pairs, expected 8")
            && stderr(&o).contains("right_0005.png"),
        "{}",
        stderr(&o)
    );
    assert!(!sample.join("matched").exists());
    assert!(leftovers(&sample).iter().all(|n| !n.contains("partial")));
}

#[test]
fn regression_match_refuses_to_write_over_its_own_input() {
    let t = tempfile::tempdir().unwrap();
    let sample = t.path().join("s");
    sphere_sample_with_frames(&sample, "4");
    for out in [sample.clone(), t.path().to_path_buf()] {
        let o = linematch(&[
            "match",
            "--sample",
            sample.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--force",
        ]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains("input sample"), "{}", stderr(&o));
    }
    assert!(sample.join("frames/left_0000.png").is_file() && sample.join("B.exr").is_file());
    // A missing rig or malformed meta.json is bad input too.
    let o = linematch(&["match", "--sample", "/nonexistent"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    std::fs::write(sample.join("meta.json"), b"{ not json").unwrap();
    let o = linematch(&["match", "--sample", sample.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("meta.json"), "{}", stderr(&o));
}

#[test]
fn dataset_generation_resumes_and_trains_on_user_meshes() {
    let t = tempfile::tempdir().unwrap();
    // Two user meshes (an STL box and a sphere written by the library), millimetres.
    let meshes = t.path().join("parts");
    std::fs::create_dir_all(&meshes).unwrap();
    for (name, obj) in [
        ("bracket", scan::scene::BuiltinObject::Box),
        ("knob", scan::scene::BuiltinObject::Sphere),
    ] {
        let mut m = obj.mesh(1);
        for v in &mut m.vertices_m {
            *v = nalgebra::Point3::from(v.coords * 1000.0);
        }
        scan::io::write_mesh(
            &meshes.join(format!("{name}.stl")),
            &m,
            scan::io::MeshFormat::Stl,
        )
        .unwrap();
    }
    let out = t.path().join("ds");
    let args = |extra: &[&str]| {
        let mut v = vec![
            "dataset",
            "generate",
            "--samples",
            "6",
            "--seed",
            "3",
            "--scale",
            "0.1",
            "--physics",
            "randomised",
            "--mesh-dir",
            meshes.to_str().unwrap(),
            "--mesh-scale",
            "0.001",
            "--out",
            out.to_str().unwrap(),
        ];
        v.extend_from_slice(extra);
        v.into_iter().map(String::from).collect::<Vec<_>>()
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        linematch(&a.iter().map(String::as_str).collect::<Vec<_>>())
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("dataset.json")).unwrap()).unwrap();
    let samples = manifest["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 6);
    for s in samples {
        let object = s["object"].as_str().unwrap();
        match s["split"].as_str().unwrap() {
            // Sorted files: the last 10 % (one of two) is val, the rest train.
            "train" => assert_eq!(object, "bracket"),
            "val" => assert_eq!(object, "knob"),
            _ => assert!(
                ["test-field", "gnome", "bust"].contains(&object),
                "{object}"
            ),
        }
        assert!(s["physics"]["stripe_width_proj_px"].as_f64().unwrap() >= 1.0);
    }
    // An interrupted run: the finished dataset moved back to OUT.partial (its
    // plan.json records the arguments) with two samples removed; --resume
    // regenerates exactly those, bit for bit.
    let partial = t.path().join("ds.partial");
    std::fs::rename(&out, &partial).unwrap();
    let first = partial.join(samples[0]["path"].as_str().unwrap());
    let a_before = scan::io::read_flow_exr(&first.join("A.exr")).unwrap();
    let meta_before = std::fs::read(first.join("meta.json")).unwrap();
    std::fs::remove_dir_all(&first).unwrap();
    std::fs::remove_dir_all(partial.join(samples[5]["path"].as_str().unwrap())).unwrap();
    // Other arguments than the partial run's (another seed): refused, naming --resume.
    let mut other = args(&["--resume"]);
    other[5] = "4".into();
    let o = linematch(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    // Without --resume: refused, the partial run is kept.
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(partial.is_dir());
    let o = run(&["--resume"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("(2 generated now)"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let again = out.join(samples[0]["path"].as_str().unwrap());
    assert_eq!(std::fs::read(again.join("meta.json")).unwrap(), meta_before);
    let a_again = scan::io::read_flow_exr(&again.join("A.exr")).unwrap();
    let same = a_again
        .data
        .iter()
        .zip(&a_before.data)
        .all(|(x, y)| x[0].to_bits() == y[0].to_bits() && x[1].to_bits() == y[1].to_bits());
    assert!(same, "the regenerated sample's rough flow differs");
    assert!(!partial.exists());
}

#[test]
fn eval_bins_a_refiners_completion_error_by_hole_distance() {
    let t = tempfile::tempdir().unwrap();
    let ds = t.path().join("ds");
    generate_small_dataset(&ds, "2");
    // The untrained default preset (its output is the classical base of the spacetime
    // flow): small, and it predicts on every pixel.
    let model =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/ablations/lm-st-base-f1.onnx");
    let o = linematch(&[
        "eval",
        "--dataset",
        ds.to_str().unwrap(),
        "--split",
        "test",
        "--no-classical",
        "--threads",
        "1",
        "--refine",
        model.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("Completion: EPE over `all`"));
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(ds.join("eval_test.json")).unwrap()).unwrap();
    for row in json["rows"].as_array().unwrap() {
        let methods = row["methods"].as_array().unwrap();
        let by = |name: &str| methods.iter().find(|m| m["method"] == name).unwrap();
        let rough = by("spacetime");
        assert!(rough["epe_all_by_hole_distance"]
            .as_array()
            .unwrap()
            .is_empty());
        let refined = by("spacetime+lm-st-base-f1");
        let bins = refined["epe_all_by_hole_distance"].as_array().unwrap();
        let count = |b: &serde_json::Value| b["epe"]["count"].as_u64().unwrap();
        // The bins partition `all` (every ground-truth pixel; the output covers them all)...
        assert_eq!(
            bins.iter().map(count).sum::<u64>(),
            refined["epe_all"]["count"].as_u64().unwrap()
        );
        // ...and distance 0 is exactly the rough input's support on the ground truth:
        // the spacetime flow's `own` pixels.
        assert_eq!(count(&bins[0]), rough["epe_own"]["count"].as_u64().unwrap());
        let edges: Vec<u64> = bins
            .iter()
            .map(|b| b["from_px"].as_u64().unwrap())
            .collect();
        assert_eq!(edges, [0, 1, 2, 4, 8, 16]);
    }
}

/// The pixels of a mask PNG written by the CLI (255 = valid).
fn mask(path: &Path) -> Vec<bool> {
    scan::io::read_gray_png(path)
        .unwrap()
        .as_raw()
        .iter()
        .map(|&v| v > 127)
        .collect()
}

/// What broke: `linematch scan --refine` published the model's completion (pixels
/// the rough flow lacks), whose points are far worse than the rough ones: PF and F of
/// VDI/VDE 2634-2 were 5-10x the rough scan's (issue 17). By default the refined flow
/// is now kept only where the rough flow is valid; `--complete-holes` opts in.
#[test]
fn regression_scan_refine_publishes_no_completed_points_by_default() {
    if !have_ort() {
        return;
    }
    let t = tempfile::tempdir().unwrap();
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/linematchgan.onnx");
    let scan = |name: &str, extra: &[&str]| {
        let out = t.path().join(name);
        let mut args = vec![
            "scan",
            "--object",
            "sphere",
            "--scale",
            "0.25",
            "--method",
            "spacetime",
            "--threads",
            "1",
            "--refine",
            model.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = linematch(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        let rough = mask(&out.join("results/spacetime/A_valid.png"));
        let refined = mask(&out.join("results/spacetime-refined/B_hat_valid.png"));
        assert_eq!(rough.len(), refined.len());
        let outside = rough
            .iter()
            .zip(&refined)
            .filter(|(r, f)| **f && !**r)
            .count();
        let inside = rough
            .iter()
            .zip(&refined)
            .filter(|(r, f)| **f && **r)
            .count();
        (outside, inside)
    };
    let (outside, inside) = scan("default", &[]);
    assert_eq!(
        outside, 0,
        "the default published {outside} completed pixels"
    );
    assert!(inside > 1000, "only {inside} refined pixels"); // a 332x262 px sphere scan
                                                            // The model does complete the sphere's silhouette and holes when asked to, so the
                                                            // zero above is the restriction's doing, not a model that never completes.
    let (outside, inside_complete) = scan("complete", &["--complete-holes"]);
    assert!(outside > 0, "--complete-holes published no completed pixel");
    assert_eq!(
        inside_complete, inside,
        "the restriction changed pixels the rough flow has"
    );
}

#[test]
fn scan_quadric_smooths_each_rough_flow_on_its_own_pixels() {
    // `--quadric`: results/<method>-quadfit/ for every matcher, on exactly the rough
    // flow's pixels, and with a lower EPE on them: on a smooth surface the fit pools
    // the rough flow's noise (its centre value keeps 0.23 of the noise RMS,
    // scan::refine::quadric) while the curvature is in its span.
    let t = tempfile::tempdir().unwrap();
    let out = t.path().join("sphere");
    let o = linematch(&[
        "scan",
        "--object",
        "sphere",
        "--scale",
        "0.2",
        "--quadric",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for method in ["paper", "spacetime"] {
        let epe = |dir: &str| {
            let m: serde_json::Value = serde_json::from_slice(
                &std::fs::read(out.join("results").join(dir).join("metrics.json")).unwrap(),
            )
            .unwrap();
            (
                m["epe"]["mean_px"].as_f64().unwrap(),
                m["epe"]["count"].as_u64().unwrap(),
            )
        };
        let (rough, n_rough) = epe(method);
        let (fitted, n_fitted) = epe(&format!("{method}-quadfit"));
        assert_eq!(n_fitted, n_rough, "{method}: the fit changed the pixel set");
        assert!(
            fitted < rough,
            "{method}: quadric {fitted} px, rough {rough} px"
        );
    }
    // A window outside its range, or a missing number, is refused before any work.
    for bad in ["0.1,0.5,0.1,2,0.6", "2,0.5,0.1", "2,0.5,0.1,2,0.6,3"] {
        let o = linematch(&[
            "scan",
            "--object",
            "sphere",
            "--quadric",
            "--quadric-params",
            bad,
            "--out",
            t.path().join("bad").to_str().unwrap(),
        ]);
        assert_eq!(o.status.code(), Some(2), "{bad}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("--quadric-params"),
            "{bad}: {}",
            stderr(&o)
        );
        assert!(!t.path().join("bad").exists());
    }
}
