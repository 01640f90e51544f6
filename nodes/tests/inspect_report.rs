#![allow(clippy::unwrap_used, clippy::expect_used)]
//! `linematch inspect`'s report.html, rendered in headless Chromium (Debian's
//! `chromium`; .ci/run installs it): the DOM after scripts ran holds the
//! verdict, one row per defect of inspection.json and images that loaded, and
//! a screenshot shows the verdict banner in its colour.
//!
//! The scans are synthetic (an orthographic 1 mm grid of a stepped block,
//! inspect::synthetic), so the answers are known by construction: the nominal
//! scan lies on the CAD (PASS at ±0.1 mm), the dented one carries a 0.5 mm
//! dent of radius 8 mm (FAIL, one defect).

use std::path::{Path, PathBuf};
use std::process::Command;

use inspect::defect::SimDefect;
use inspect::synthetic::{ortho_scan, stepped_block};
use nalgebra::{Isometry3, Point3, Vector3};
use scan::io::{write_mesh, MeshFormat};
use scan::scene::Mesh;

fn chromium() -> PathBuf {
    for c in ["/usr/bin/chromium", "/usr/bin/chromium-browser"] {
        if Path::new(c).is_file() {
            return c.into();
        }
    }
    panic!("chromium is required for this test: apt-get install -y chromium (.ci/run installs it)");
}

/// Runs headless Chromium on `page` with `extra` arguments; returns stdout.
fn run_chromium(page: &Path, extra: &[&str]) -> String {
    let profile = tempfile::tempdir().unwrap();
    let o = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            // Let the page's load handler run before the DOM is dumped.
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "chromium: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn write_cad_mm(path: &Path, m: &Mesh) {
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

/// The part seen along (0.3, 0.4, −1) on a 1 mm grid, placed 0.7 m ahead.
fn write_scan(path: &Path, part: &Mesh) {
    let s = ortho_scan(part, Vector3::new(0.3, 0.4, -1.0), 0.001);
    let pose = Isometry3::new(Vector3::new(0.02, -0.01, 0.7), Vector3::new(0.2, 2.5, -0.4));
    write_mesh(path, &s.transformed(&pose), MeshFormat::PlyBinary).unwrap();
}

fn inspect(dir: &Path, scan: &Path, cad: &Path, out: &str) -> (PathBuf, serde_json::Value) {
    let out = dir.join(out);
    let o = Command::new(env!("CARGO_BIN_EXE_linematch"))
        .args(["inspect", "--scan"])
        .arg(scan)
        .arg("--reference")
        .arg(cad)
        .args(["--reference-scale", "0.001", "--tolerance", "0.1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let j = serde_json::from_slice(&std::fs::read(out.join("inspection.json")).unwrap()).unwrap();
    (out, j)
}

#[test]
fn report_html_renders_the_verdict_the_defects_and_its_pictures() {
    let t = tempfile::tempdir().unwrap();
    let part = stepped_block(0.06, 0.04, 0.03, 0.015);
    let cad = t.path().join("part.stl");
    write_cad_mm(&cad, &part);
    let dent = SimDefect::parse("dent:centre=0.012,0.022,0.03,radius_mm=8,depth_mm=0.5").unwrap();
    write_scan(&t.path().join("dented.ply"), &dent.apply(&part));
    write_scan(&t.path().join("nominal.ply"), &part);

    let (out, j) = inspect(t.path(), &t.path().join("dented.ply"), &cad, "i_dented");
    assert_eq!(j["verdict"], "fail", "{}", j["reason"]);
    let defects = j["defects"].as_array().unwrap();
    assert_eq!(defects.len(), 1, "{defects:?}");
    for f in ["report.html", "deviation_map.png", "histogram.svg"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let page = out.join("report.html");
    let dom = run_chromium(&page, &["--dump-dom"]);
    assert!(dom.contains("data-verdict=\"fail\""), "{dom}");
    assert!(
        dom.contains("data-images-loaded=\"true\""),
        "an image did not load"
    );
    assert!(dom.contains("<div id=\"verdict\" class=\"banner fail\">FAIL</div>"));
    let reason = j["reason"].as_str().unwrap();
    assert!(
        dom.contains(&reason.replace('<', "&lt;")),
        "reason `{reason}` not on the page"
    );
    assert_eq!(dom.matches("<tr class=\"defect\">").count(), defects.len());
    // The defect row shows the centre of inspection.json, in mm with one decimal.
    let c: Vec<String> = defects[0]["centre_reference_m"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| format!("{:.1}", v.as_f64().unwrap() * 1e3))
        .collect();
    assert!(dom.contains(&c.join(", ")), "centre {c:?}");
    assert!(dom.contains("id=\"histogram\""));
    assert_eq!(
        dom.matches("class=\"limit\"").count(),
        2,
        "tolerance limits"
    );

    // Screenshot: the FAIL banner's red (#c62828) fills at least its CSS
    // minimum width × the 40 px font's line box (260 × 40 px).
    let shot = t.path().join("shot.png");
    run_chromium(
        &page,
        &[
            "--window-size=1100,1400",
            &format!("--screenshot={}", shot.display()),
        ],
    );
    let img = image::open(&shot).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (1100, 1400));
    let red = img.pixels().filter(|p| p.0 == [198, 40, 40]).count();
    assert!(red > 260 * 40, "banner red pixels: {red}");

    // The nominal part: PASS, no defect rows, the "none" row instead.
    let (out, j) = inspect(t.path(), &t.path().join("nominal.ply"), &cad, "i_nominal");
    assert_eq!(j["verdict"], "pass", "{}", j["reason"]);
    let dom = run_chromium(&out.join("report.html"), &["--dump-dom"]);
    assert!(dom.contains("data-verdict=\"pass\""));
    assert!(dom.contains("data-images-loaded=\"true\""));
    assert_eq!(dom.matches("<tr class=\"defect\">").count(), 0);
    assert!(dom.contains("<tr class=\"none\">"));
}
