//! `report.html`: the page a shift supervisor reads. One self-contained file
//! (pictures embedded as data URIs, the histogram as inline SVG, no external
//! resource): a verdict banner with its reason, the alignment, deviation and
//! coverage tables, the defect table, the deviation map with numbered rings at
//! the defects, and the histogram with the tolerance band.
//!
//! For checking in a browser: `<body data-verdict=…>`, `#verdict`, `#reason`,
//! `tr.defect` rows, and `data-images-loaded="true"` on `<body>` once every
//! `<img>` has loaded with a non-zero natural width (set by a small inline script).

use std::fmt::Write;

use crate::inspection::Inspection;
use crate::verdict::Decision;

/// The deviation map as PNG bytes, its size in pixels and its rings (centre, radius px).
pub type MapPng<'a> = (&'a [u8], [u32; 2], &'a [([f64; 2], f64)]);

/// What the page shows beside the inspection.
pub struct HtmlInputs<'a> {
    /// The part / scan id (title and banner).
    pub scan_name: &'a str,
    pub reference_name: &'a str,
    pub map_png: Option<MapPng<'a>>,
    /// The histogram SVG document.
    pub histogram_svg: Option<&'a str>,
}

/// Escapes text for HTML element content and attribute values.
///
/// ```
/// assert_eq!(inspect::report_html::escape("a<b & \"c\""), "a&lt;b &amp; &quot;c&quot;");
/// ```
pub fn escape(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '<' => o += "&lt;",
            '>' => o += "&gt;",
            '&' => o += "&amp;",
            '"' => o += "&quot;",
            '\'' => o += "&#39;",
            _ => o.push(c),
        }
    }
    o
}

/// Standard base64 (RFC 4648, padded), for the data URIs.
///
/// ```
/// assert_eq!(inspect::report_html::base64(b"Man"), "TWFu");
/// assert_eq!(inspect::report_html::base64(b"Ma"), "TWE=");
/// assert_eq!(inspect::report_html::base64(b"M"), "TQ==");
/// ```
pub fn base64(data: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut o = String::with_capacity(data.len().div_ceil(3) * 4);
    for c in data.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                o.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                o.push('=');
            }
        }
    }
    o
}

const STYLE: &str = "body{font-family:sans-serif;margin:24px;color:#222;max-width:1100px}\
h1{font-size:20px;margin:0 0 12px}h2{font-size:16px;margin:22px 0 8px;border-bottom:1px solid #ccc}\
.banner{font-size:40px;font-weight:bold;color:white;padding:14px 22px;border-radius:6px;display:inline-block;min-width:260px}\
.pass{background:#2e7d32}.fail{background:#c62828}.uncertain{background:#ef8f00}\
#reason{font-size:17px;margin:10px 0 4px}table{border-collapse:collapse;margin:4px 0}\
td,th{border:1px solid #bbb;padding:3px 9px;text-align:left}th{background:#eee}td.n{text-align:right;font-variant-numeric:tabular-nums}\
.grid{display:flex;flex-wrap:wrap;gap:24px;align-items:flex-start}.map{position:relative;display:inline-block}\
.tag{position:absolute;transform:translate(-50%,-50%);background:black;color:white;font-size:12px;font-weight:bold;border-radius:9px;padding:1px 6px}\
.small{color:#555;font-size:13px}.warn{color:#8a4b00}";

fn row(s: &mut String, k: &str, v: &str) {
    let _ = writeln!(
        s,
        "<tr><th>{}</th><td class=\"n\">{}</td></tr>",
        escape(k),
        escape(v)
    );
}

fn pct(x: f64) -> String {
    format!("{:.1} %", 100.0 * x)
}

/// The page.
pub fn report_html(r: &Inspection, inp: &HtmlInputs) -> String {
    let cls = match r.verdict {
        Decision::Pass => "pass",
        Decision::Fail => "fail",
        Decision::Uncertain => "uncertain",
    };
    let mut s = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{} – {}</title><style>{STYLE}</style></head>\n\
         <body data-verdict=\"{cls}\" data-images-loaded=\"false\">\n<h1>Inspection of {}</h1>\n\
         <div id=\"verdict\" class=\"banner {cls}\">{}</div>\n<p id=\"reason\">{}</p>\n",
        r.verdict,
        escape(inp.scan_name),
        escape(inp.scan_name),
        r.verdict,
        escape(&r.reason)
    );
    let band = r.spec.band;
    let _ = writeln!(
        s,
        "<p class=\"small\">Scan <code>{}</code> against reference <code>{}</code>: tolerance [{:+.3}, {:+.3}] mm, decision rule {}{}; {} scan points.</p>",
        escape(inp.scan_name),
        escape(inp.reference_name),
        band.lower_mm,
        band.upper_mm,
        match r.spec.rule {
            crate::spec::DecisionRule::Simple => "simple acceptance",
            crate::spec::DecisionRule::GuardBanded => "guard-banded (ISO 14253-1)",
        },
        if r.spec.uncertainty_mm > 0.0 {
            format!(", U = {:.3} mm", r.spec.uncertainty_mm)
        } else {
            String::new()
        },
        r.scan_points
    );
    for w in &r.warnings {
        let _ = writeln!(s, "<p class=\"warn\">Warning: {}</p>", escape(w));
    }

    // Defects first: what the supervisor acts on.
    s += "<h2>Defects</h2>\n<table id=\"defects\"><tr><th>#</th><th>decision</th><th>kind</th><th>centre x, y, z (mm, reference)</th>\
          <th>peak (mm)</th><th>area (mm²)</th><th>region</th></tr>\n";
    if r.defects.is_empty() {
        let _ = writeln!(
            s,
            "<tr class=\"none\"><td colspan=\"7\">none: no out-of-tolerance region of {:.1} mm² or more</td></tr>",
            r.min_defect_area_mm2
        );
    }
    for (i, d) in r.defects.iter().enumerate() {
        let c = d.centre_reference_m.map(|v| v * 1e3);
        let _ = writeln!(
            s,
            "<tr class=\"defect\"><td>{}</td><td>{}</td><td>{}</td><td class=\"n\">{:.1}, {:.1}, {:.1}</td><td class=\"n\">{:+.3}</td><td class=\"n\">{:.1}</td><td>{}</td></tr>",
            i + 1,
            match d.decision {
                crate::defects::DefectDecision::Fail => "fail",
                crate::defects::DefectDecision::Uncertain => "uncertain",
            },
            if d.sign > 0 { "bump (material above)" } else { "dent (material below)" },
            c[0],
            c[1],
            c[2],
            d.peak_mm,
            d.area_mm2,
            escape(d.region.as_deref().unwrap_or("-"))
        );
    }
    s += "</table>\n";

    s += "<h2>Pictures</h2>\n<div class=\"grid\">\n";
    if let Some((png, [w, h], rings)) = inp.map_png {
        let _ = writeln!(
            s,
            "<figure style=\"margin:0\"><div class=\"map\"><img id=\"deviation-map\" alt=\"deviation map\" width=\"{w}\" height=\"{h}\" src=\"data:image/png;base64,{}\">",
            base64(png)
        );
        for (i, ([x, y], rad)) in rings.iter().enumerate() {
            let (tx, ty) = (x + rad * 0.72, y - rad * 0.72);
            let _ = writeln!(
                s,
                "<span class=\"tag\" style=\"left:{:.2}%;top:{:.2}%\">{}</span>",
                100.0 * tx / w as f64,
                100.0 * ty / h as f64,
                i + 1
            );
        }
        let _ = writeln!(
            s,
            "</div><figcaption class=\"small\">Deviation map, seen along the scanner's axis: blue below, green nominal, red above \
             (saturating at ±{:.3} mm); light grey: reference not measured; rings: defects.</figcaption></figure>",
            2.0 * band.half_width_mm()
        );
    }
    if let Some(svg) = inp.histogram_svg {
        let _ = writeln!(
            s,
            "<figure style=\"margin:0\">{svg}<figcaption class=\"small\">Histogram of the signed deviations of the {} measured points.</figcaption></figure>",
            r.deviation.measured_points
        );
    }
    s += "</div>\n";

    let a = &r.alignment;
    s += "<div class=\"grid\"><div><h2>Alignment</h2>\n<table id=\"alignment\">\n";
    row(&mut s, "rms", &format!("{:.4} mm", a.rms_mm));
    row(&mut s, "overlap", &pct(a.overlap));
    row(
        &mut s,
        "converged",
        &format!(
            "{} ({} iterations, {} starts)",
            if a.converged { "yes" } else { "no" },
            a.iterations,
            a.starts
        ),
    );
    if !a.datums.is_empty() {
        row(
            &mut s,
            "then on datums (RPS)",
            &crate::report_html::datums_cell(a),
        );
    }
    s += "</table></div>\n";

    let d = &r.deviation;
    s += "<div><h2>Deviation</h2>\n<table id=\"deviation\">\n";
    row(&mut s, "mean", &format!("{:+.4} mm", d.mean_mm));
    row(
        &mut s,
        "min / max",
        &format!("{:+.4} / {:+.4} mm", d.min_mm, d.max_mm),
    );
    row(
        &mut s,
        "p95 of |deviation|",
        &format!("{:.4} mm", d.p95_abs_mm),
    );
    row(
        &mut s,
        "robust sigma",
        &format!("{:.4} mm", d.robust_sigma_mm),
    );
    row(
        &mut s,
        "in tolerance",
        &format!(
            "{:.2} % of {} points",
            100.0 * d.in_tolerance_share,
            d.measured_points
        ),
    );
    row(
        &mut s,
        "defects found on",
        &format!(
            "deviations averaged over {:.2} mm, regions ≥ {:.1} mm²",
            r.filter_radius_mm, r.min_defect_area_mm2
        ),
    );
    s += "</table></div>\n";

    s += "<div><h2>Coverage</h2>\n<table id=\"coverage\">\n";
    row(
        &mut s,
        "reference surface measured",
        &format!(
            "{} (within {:.2} mm)",
            pct(r.coverage.reference_share),
            r.coverage.radius_mm
        ),
    );
    s += "</table>\n";
    if !r.regions.is_empty() {
        s += "<table id=\"regions\"><tr><th>region</th><th>critical</th><th>coverage</th><th>minimum</th><th>in tolerance</th><th>max |dev|</th><th>flatness / tolerance</th><th>U median / max</th></tr>\n";
        for x in &r.regions {
            let o = |v: Option<f64>, f: &dyn Fn(f64) -> String| v.map_or("-".to_string(), f);
            let _ = writeln!(
                s,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                escape(&x.name),
                if x.critical { "yes" } else { "no" },
                o(x.coverage, &pct),
                o(x.min_coverage, &pct),
                o(x.in_tolerance_share, &|v| format!("{:.2} %", 100.0 * v)),
                o(x.max_abs_mm, &|v| format!("{v:.3} mm")),
                flatness_cell(x),
                uncertainty_cell(x),
            );
        }
        s += "</table>\n";
    }
    if !r.features.is_empty() {
        s += "<table id=\"features\"><tr><th>feature</th><th>decision</th><th>diameter</th><th>nominal and band</th><th>position / tolerance</th><th>rim sectors</th></tr>\n";
        for h in &r.features {
            let c = hole_cells(h).map(|x| escape(&x));
            let _ = writeln!(
                s,
                "<tr><td>{}</td><td>{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td><td class=\"n\">{}</td></tr>",
                c[0], c[1], c[2], c[3], c[4], c[5]
            );
        }
        s += "</table>\n";
    }
    s += "</div></div>\n<p class=\"small\">Files beside this page: inspection.json (all figures), deviation.ply (the scan in the reference frame, \
          coloured), deviation_map.png, histogram.svg, report.md.</p>\n";
    s += "<script>\nfunction imagesLoaded(){var im=document.images;for(var i=0;i<im.length;i++){if(!im[i].complete||im[i].naturalWidth===0)return false;}return true;}\n\
          function mark(){document.body.setAttribute('data-images-loaded',imagesLoaded()?'true':'false');}\n\
          window.addEventListener('load',mark);mark();\n</script>\n</body></html>\n";
    s
}

/// "measured / tolerance" of a region's flatness; "-" without a tolerance.
pub(crate) fn flatness_cell(x: &crate::inspection::RegionReport) -> String {
    match (x.flatness_mm, x.flatness_tolerance_mm) {
        (_, None) => "-".into(),
        (Some(f), Some(t)) => format!("{f:.3} / {t:.3} mm"),
        (None, Some(t)) => format!("not measured / {t:.3} mm"),
    }
}

/// A hole's report cells: name, decision, measured diameter, nominal and
/// band, position against tolerance, rim sectors seen.
pub(crate) fn hole_cells(h: &crate::hole::HoleReport) -> [String; 6] {
    let m = &h.measured;
    [
        format!("hole {}", h.name),
        h.decision.to_string(),
        match (m.present, m.diameter_mm) {
            (Some(false), _) => "missing".into(),
            (_, Some(d)) => format!("{d:.3}"),
            _ => "not measured".into(),
        },
        format!(
            "{:.3} [{:+.3}, {:+.3}]",
            h.nominal_diameter_mm, h.diameter_band.lower_mm, h.diameter_band.upper_mm
        ),
        match (m.position_mm, h.position_tolerance_mm) {
            (Some(p), Some(t)) => format!("{p:.3} / {t:.3}"),
            (Some(p), None) => format!("{p:.3} / -"),
            _ => "-".into(),
        },
        format!("{} of {}", m.rim_sectors, m.sectors),
    ]
}

/// "A (3 DOF, rms 0.0001 mm), B (2 DOF, …)": the datums the part was aligned on.
pub(crate) fn datums_cell(a: &crate::align::Alignment) -> String {
    a.datums
        .iter()
        .map(|d| {
            format!(
                "{} ({} DOF, {} points, rms {:.4} mm)",
                d.name, d.fixed_dof, d.points, d.rms_mm
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// "median / max mm" of the U the decision applied in a region; "-" without points.
pub(crate) fn uncertainty_cell(x: &crate::inspection::RegionReport) -> String {
    match (x.uncertainty_median_mm, x.uncertainty_max_mm) {
        (Some(m), Some(u)) => format!("{m:.3} / {u:.3} mm"),
        _ => "-".into(),
    }
}
