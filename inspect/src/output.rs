//! Output files of an inspection: `inspection.json`, the deviation-coloured
//! scan (`deviation.ply`, binary, vertex colours, reference frame), a short
//! `report.md`, and the supervisor's page `report.html` with its pictures
//! (`deviation_map.png`, `histogram.svg`; embedded in the page too).

use std::io::{BufWriter, Write};
use std::path::Path;

use nalgebra::Vector3;
use scan::scene::Mesh;

use crate::histogram::{self, Histogram};
use crate::inspection::{Inspection, PointResults};
use crate::render;
use crate::report_html::{report_html, HtmlInputs};
use crate::{Error, Result};

/// Colour of a deviation: green at 0, blue below, red above, saturating at
/// twice `half_band_mm`; grey when not measured.
///
/// ```
/// use inspect::output::deviation_colour;
/// assert_eq!(deviation_colour(0.0, 0.1), [0, 255, 0]);
/// assert_eq!(deviation_colour(-0.5, 0.1), [0, 0, 255]);
/// assert_eq!(deviation_colour(0.2, 0.1), [255, 0, 0]);
/// assert_eq!(deviation_colour(f64::NAN, 0.1), [128, 128, 128]);
/// ```
pub fn deviation_colour(dev_mm: f64, half_band_mm: f64) -> [u8; 3] {
    if !dev_mm.is_finite() {
        return [128, 128, 128];
    }
    let x = (dev_mm / (2.0 * half_band_mm)).clamp(-1.0, 1.0);
    let g = (255.0 * (1.0 - x.abs())).round() as u8;
    let hot = (255.0 * x.abs()).round() as u8;
    if x >= 0.0 {
        [hot, g, 0]
    } else {
        [0, g, hot]
    }
}

/// Writes the scan in the reference frame with deviation colours.
pub fn write_deviation_ply(
    path: &Path,
    scan: &Mesh,
    points: &PointResults,
    half_band_mm: f64,
) -> Result<()> {
    let f = std::fs::File::create(path).map_err(|e| Error::io(path, e))?;
    let mut w = BufWriter::new(f);
    let r = (|| -> std::io::Result<()> {
        write!(
            w,
            "ply\nformat binary_little_endian 1.0\ncomment LineMatch inspection: scan in the reference frame, metres; \
             colour = signed deviation (blue below, green nominal, red above, saturating at {:.3} mm)\n\
             element vertex {}\nproperty float x\nproperty float y\nproperty float z\nproperty float deviation_mm\n\
             property uchar red\nproperty uchar green\nproperty uchar blue\nelement face {}\n\
             property list uchar int vertex_indices\nend_header\n",
            2.0 * half_band_mm,
            points.points_reference_m.len(),
            scan.triangles.len()
        )?;
        for (p, d) in points.points_reference_m.iter().zip(&points.deviation_mm) {
            for c in [p.x, p.y, p.z, *d] {
                w.write_all(&(c as f32).to_le_bytes())?;
            }
            w.write_all(&deviation_colour(*d, half_band_mm))?;
        }
        for t in &scan.triangles {
            w.write_all(&[3u8])?;
            for i in t {
                w.write_all(&(*i as i32).to_le_bytes())?;
            }
        }
        w.flush()
    })();
    r.map_err(|e| Error::io(path, e))
}

/// The short Markdown report.
pub fn report_markdown(r: &Inspection, scan_name: &str, reference_name: &str) -> String {
    let a = &r.alignment;
    let d = &r.deviation;
    let mut md = format!(
        "# Inspection: {}\n\n{}\n\nScan `{scan_name}` against reference `{reference_name}`; band [{:+.3}, {:+.3}] mm, \
         rule {:?}{}.\n\n| quantity | value |\n|---|---|\n\
         | alignment rms | {:.4} mm |\n| overlap | {:.1} % |\n| converged | {} ({} iterations, {} starts) |\n\
         | deviation mean / min / max | {:+.4} / {:+.4} / {:+.4} mm |\n| p95 of abs deviation | {:.4} mm |\n\
         | in tolerance | {:.2} % of {} points |\n| reference covered | {:.1} % (radius {:.2} mm) |\n\
         | defects found on | deviations averaged over {:.2} mm, regions ≥ {:.1} mm² |\n",
        r.verdict,
        r.reason,
        r.spec.band.lower_mm,
        r.spec.band.upper_mm,
        r.spec.rule,
        if r.spec.uncertainty_mm > 0.0 {
            format!(", U = {:.3} mm", r.spec.uncertainty_mm)
        } else {
            String::new()
        },
        a.rms_mm,
        100.0 * a.overlap,
        a.converged,
        a.iterations,
        a.starts,
        d.mean_mm,
        d.min_mm,
        d.max_mm,
        d.p95_abs_mm,
        100.0 * d.in_tolerance_share,
        d.measured_points,
        100.0 * r.coverage.reference_share,
        r.coverage.radius_mm,
        r.filter_radius_mm,
        r.min_defect_area_mm2,
    );
    if !a.datums.is_empty() {
        md += &format!(
            "| then aligned on datums (RPS) | {} |\n",
            crate::report_html::datums_cell(a)
        );
    }
    if !r.defects.is_empty() {
        md += "\n## Defects\n\n| # | decision | centre (mm, reference) | peak (mm) | area (mm²) | region |\n|---|---|---|---|---|---|\n";
        for (i, x) in r.defects.iter().enumerate() {
            let c = x.centre_reference_m.map(|v| v * 1e3);
            md += &format!(
                "| {} | {:?} | {:.1}, {:.1}, {:.1} | {:+.3} | {:.1} | {} |\n",
                i + 1,
                x.decision,
                c[0],
                c[1],
                c[2],
                x.peak_mm,
                x.area_mm2,
                x.region.as_deref().unwrap_or("-")
            );
        }
    }
    if !r.regions.is_empty() {
        md += "\n## Regions\n\n| region | critical | coverage | minimum | in tolerance | flatness / tolerance | U median / max (k = 2) |\n|---|---|---|---|---|---|---|\n";
        for x in &r.regions {
            md += &format!(
                "| {} | {} | {} | {} | {} | {} | {} |\n",
                x.name,
                x.critical,
                x.coverage
                    .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c)),
                x.min_coverage
                    .map_or("-".into(), |c| format!("{:.1} %", 100.0 * c)),
                x.in_tolerance_share
                    .map_or("-".into(), |c| format!("{:.2} %", 100.0 * c)),
                crate::report_html::flatness_cell(x),
                crate::report_html::uncertainty_cell(x),
            );
        }
    }
    if !r.features.is_empty() {
        md += "\n## Features\n\n| feature | decision | diameter (mm) | nominal and band (mm) | position / tolerance (mm) | rim sectors |\n|---|---|---|---|---|---|\n";
        for h in &r.features {
            let c = crate::report_html::hole_cells(h);
            md += &format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                c[0], c[1], c[2], c[3], c[4], c[5]
            );
        }
    }
    for w in &r.warnings {
        md += &format!("\nWarning: {w}\n");
    }
    md += "\n`deviation.ply`: the scan in the reference frame, coloured by deviation (blue below, green nominal, red above).\n";
    md
}

/// The files [`write_outputs`] writes into its folder.
pub const OUTPUT_FILES: [&str; 6] = [
    "inspection.json",
    "deviation.ply",
    "report.md",
    "report.html",
    "deviation_map.png",
    "histogram.svg",
];

fn write_file(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Writes `inspection.json`, `deviation.ply`, `report.md`, `report.html`,
/// `deviation_map.png` and `histogram.svg` into `dir`. `reference` is the
/// reference mesh in its frame, metres (the grey of the deviation map).
pub fn write_outputs(
    dir: &Path,
    r: &Inspection,
    scan: &Mesh,
    points: &PointResults,
    reference: &Mesh,
    scan_name: &str,
    reference_name: &str,
) -> Result<()> {
    let json = serde_json::to_string_pretty(r)
        .map_err(|e| Error::invalid("inspection result", e.to_string()))?;
    write_file(&dir.join("inspection.json"), json.as_bytes())?;
    let half = r.spec.band.half_width_mm();
    write_deviation_ply(&dir.join("deviation.ply"), scan, points, half)?;
    write_file(
        &dir.join("report.md"),
        report_markdown(r, scan_name, reference_name).as_bytes(),
    )?;
    // The scanner looks along its +z (image down = +y), mapped into the reference frame.
    let rot = r.alignment.reference_from_scan.rotation;
    let map = render::render(
        reference,
        scan,
        &points.points_reference_m,
        &points.deviation_mm,
        half,
        &r.defects,
        rot * Vector3::z(),
        rot * Vector3::y(),
    );
    let png = match &map {
        Some(m) => {
            let mut buf = std::io::Cursor::new(Vec::new());
            m.image
                .write_to(&mut buf, image::ImageFormat::Png)
                .map_err(|e| Error::invalid("deviation map", e.to_string()))?;
            let bytes = buf.into_inner();
            write_file(&dir.join("deviation_map.png"), &bytes)?;
            Some((bytes, m.image.dimensions(), &m.rings_px))
        }
        None => None,
    };
    let hist_svg = Histogram::new(&points.deviation_mm, r.spec.band)
        .map(|h| histogram::svg(&h, r.spec.band, half));
    if let Some(svg) = &hist_svg {
        write_file(&dir.join("histogram.svg"), svg.as_bytes())?;
    }
    let html = report_html(
        r,
        &HtmlInputs {
            scan_name,
            reference_name,
            map_png: png
                .as_ref()
                .map(|(b, (w, h), rings)| (b.as_slice(), [*w, *h], rings.as_slice())),
            histogram_svg: hist_svg.as_deref(),
        },
    );
    write_file(&dir.join("report.html"), html.as_bytes())
}
