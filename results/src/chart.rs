//! The individuals and moving-range (I-MR) control chart of one feature as a
//! PNG: values in time order with the centre line, the 3-sigma control
//! limits (red, dashed), the specification limits (orange, dashed), points
//! beyond the control limits in red (Western Electric rule 1), points that
//! complete a run-rule pattern (rules 2–4, [`crate::run_rules`]) in purple with
//! the rule numbers above them; below, the moving ranges with their centre line
//! and UCL. Labels in an 8×8 bitmap font (font8x8), drawn ×2.

use image::{Rgb, RgbImage};

use crate::spc::FeatureStats;

const W: u32 = 1000;
const H: u32 = 620;
const LEFT: f64 = 110.0;
const RIGHT: f64 = 170.0;

const BLACK: Rgb<u8> = Rgb([0, 0, 0]);
const GREY: Rgb<u8> = Rgb([200, 200, 200]);
const BLUE: Rgb<u8> = Rgb([25, 80, 200]);
const RED: Rgb<u8> = Rgb([210, 30, 30]);
const GREEN: Rgb<u8> = Rgb([30, 140, 50]);
const ORANGE: Rgb<u8> = Rgb([230, 130, 0]);
const PURPLE: Rgb<u8> = Rgb([140, 40, 170]);

struct Canvas(RgbImage);

impl Canvas {
    fn dot(&mut self, x: i64, y: i64, c: Rgb<u8>) {
        if x >= 0 && y >= 0 && (x as u32) < self.0.width() && (y as u32) < self.0.height() {
            self.0.put_pixel(x as u32, y as u32, c);
        }
    }

    /// A line `width` pixels thick; `dash` = (on, off) pixels.
    fn line(
        &mut self,
        a: (f64, f64),
        b: (f64, f64),
        c: Rgb<u8>,
        width: i64,
        dash: Option<(f64, f64)>,
    ) {
        let len = ((b.0 - a.0).powi(2) + (b.1 - a.1).powi(2)).sqrt();
        let steps = (len * 2.0).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            if let Some((on, off)) = dash {
                if (t * len) % (on + off) > on {
                    continue;
                }
            }
            let (x, y) = (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1));
            for dx in 0..width {
                for dy in 0..width {
                    self.dot(
                        x.round() as i64 + dx - width / 2,
                        y.round() as i64 + dy - width / 2,
                        c,
                    );
                }
            }
        }
    }

    fn square(&mut self, x: f64, y: f64, r: i64, c: Rgb<u8>) {
        for dx in -r..=r {
            for dy in -r..=r {
                self.dot(x.round() as i64 + dx, y.round() as i64 + dy, c);
            }
        }
    }

    /// Text with its top-left corner at (x, y), each font pixel `scale` pixels.
    fn text(&mut self, x: f64, y: f64, s: &str, c: Rgb<u8>, scale: i64) {
        for (i, ch) in s.chars().enumerate() {
            let code = ch as usize;
            let glyph = if code < 128 {
                font8x8::legacy::BASIC_LEGACY[code]
            } else {
                font8x8::legacy::BASIC_LEGACY['?' as usize]
            };
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        for sx in 0..scale {
                            for sy in 0..scale {
                                self.dot(
                                    x as i64 + (i as i64 * 8 + col) * scale + sx,
                                    y as i64 + row as i64 * scale + sy,
                                    c,
                                );
                            }
                        }
                    }
                }
            }
        }
    }
}

/// Text width in pixels at `scale`.
fn text_w(s: &str, scale: i64) -> f64 {
    (s.chars().count() as i64 * 8 * scale) as f64
}

/// A number with 4 significant digits.
///
/// ```
/// assert_eq!(results::chart::sig4(0.0123456), "0.01235");
/// assert_eq!(results::chart::sig4(-12.0), "-12.00");
/// ```
pub fn sig4(v: f64) -> String {
    if !v.is_finite() {
        return "-".into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let d = (3 - v.abs().log10().floor() as i64).clamp(0, 9) as usize;
    format!("{v:.d$}")
}

struct Panel {
    top: f64,
    bottom: f64,
    lo: f64,
    hi: f64,
}

impl Panel {
    fn y(&self, v: f64) -> f64 {
        self.bottom - (v - self.lo) / (self.hi - self.lo) * (self.bottom - self.top)
    }
}

fn panel(c: &mut Canvas, p: &Panel, title: &str) {
    let (x0, x1) = (LEFT, W as f64 - RIGHT);
    c.line((x0, p.top), (x0, p.bottom), BLACK, 1, None);
    c.line((x0, p.bottom), (x1, p.bottom), BLACK, 1, None);
    let step = nice_step(p.hi - p.lo, 5);
    let mut t = (p.lo / step).ceil() * step;
    while t <= p.hi + 1e-12 * step.abs() {
        let y = p.y(t);
        c.line((x0 + 1.0, y), (x1, y), GREY, 1, Some((2.0, 4.0)));
        c.line((x0 - 5.0, y), (x0, y), BLACK, 1, None);
        let decimals = (-step.log10().floor()).max(0.0) as usize;
        let s = format!("{:.decimals$}", if t.abs() < step * 1e-6 { 0.0 } else { t });
        c.text(x0 - 8.0 - text_w(&s, 1), y - 4.0, &s, BLACK, 1);
        t += step;
    }
    c.text(x0, p.top - 22.0, title, BLACK, 2);
}

type Label = (f64, String, Rgb<u8>);

/// A horizontal line across the plot at `v`; its label is drawn by [`draw_labels`].
fn hline(
    c: &mut Canvas,
    p: &Panel,
    labels: &mut Vec<Label>,
    v: f64,
    col: Rgb<u8>,
    dash: Option<(f64, f64)>,
    label: &str,
) {
    if v.is_finite() {
        let y = p.y(v);
        c.line((LEFT, y), (W as f64 - RIGHT, y), col, 2, dash);
        labels.push((y, format!("{label} {}", sig4(v)), col));
    }
}

/// The labels at the lines' right ends, pushed apart where lines lie close.
fn draw_labels(c: &mut Canvas, labels: &mut Vec<Label>) {
    labels.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut last = f64::NEG_INFINITY;
    for (y, text, col) in labels.drain(..) {
        let y = y.max(last + 11.0);
        c.text(W as f64 - RIGHT + 6.0, y - 4.0, &text, col, 1);
        last = y;
    }
}

fn nice_step(range: f64, n: usize) -> f64 {
    let raw = (range / n as f64).max(f64::MIN_POSITIVE);
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    p * if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    }
}

fn range_of(vals: impl IntoIterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let pad = if hi > lo {
        0.08 * (hi - lo)
    } else {
        lo.abs().max(1e-3) * 0.1
    };
    (lo - pad, hi + pad)
}

/// The I-MR chart of `f`.
pub fn control_chart(f: &FeatureStats, subtitle: &str) -> RgbImage {
    let mut c = Canvas(RgbImage::from_pixel(W, H, Rgb([255, 255, 255])));
    let n = f.values.len();
    let (x0, x1) = (LEFT, W as f64 - RIGHT);
    let x_of = |i: usize| {
        if n > 1 {
            x0 + 10.0 + (x1 - x0 - 20.0) * i as f64 / (n - 1) as f64
        } else {
            (x0 + x1) / 2.0
        }
    };
    c.text(
        12.0,
        10.0,
        &format!("I-MR chart: {} ({})", f.name, f.unit),
        BLACK,
        2,
    );
    c.text(12.0, 32.0, subtitle, BLACK, 1);
    let cap = |v: Option<f64>| v.map_or("-".to_string(), |x| format!("{x:.2}"));
    let summary = format!(
        "n {}   mean {}   sigma {}   sigma_within {}   Cp {}   Cpk {}   yield {:.1} %",
        f.n,
        sig4(f.mean),
        sig4(f.sigma),
        sig4(f.sigma_within),
        cap(f.cp),
        cap(f.cpk),
        100.0 * f.yield_share
    );
    c.text(12.0, 46.0, &summary, BLACK, 1);

    // Individuals.
    let spec: Vec<f64> = [f.lsl, f.usl].into_iter().flatten().collect();
    let (lo, hi) = range_of(
        f.values
            .iter()
            .copied()
            .chain([f.i_ucl, f.i_lcl])
            .chain(spec.iter().copied()),
    );
    let pi = Panel {
        top: 100.0,
        bottom: 380.0,
        lo,
        hi,
    };
    panel(&mut c, &pi, "Individuals");
    let mut labels = Vec::new();
    hline(&mut c, &pi, &mut labels, f.i_cl, GREEN, None, "CL");
    hline(
        &mut c,
        &pi,
        &mut labels,
        f.i_ucl,
        RED,
        Some((8.0, 5.0)),
        "UCL",
    );
    hline(
        &mut c,
        &pi,
        &mut labels,
        f.i_lcl,
        RED,
        Some((8.0, 5.0)),
        "LCL",
    );
    if let Some(u) = f.usl {
        hline(&mut c, &pi, &mut labels, u, ORANGE, Some((3.0, 3.0)), "USL");
    }
    if let Some(l) = f.lsl {
        hline(&mut c, &pi, &mut labels, l, ORANGE, Some((3.0, 3.0)), "LSL");
    }
    for i in 1..n {
        c.line(
            (x_of(i - 1), pi.y(f.values[i - 1])),
            (x_of(i), pi.y(f.values[i])),
            BLUE,
            1,
            None,
        );
    }
    for (i, v) in f.values.iter().enumerate() {
        let rules = run_rules_at(f, i);
        let (col, r) = if f.out_of_control.contains(&i) {
            (RED, 4)
        } else if !rules.is_empty() {
            (PURPLE, 4)
        } else {
            (BLUE, 3)
        };
        c.square(x_of(i), pi.y(*v), r, col);
        if !rules.is_empty() {
            let x = x_of(i) - text_w(&rules, 1) / 2.0;
            c.text(x, pi.y(*v) - 16.0, &rules, PURPLE, 1);
        }
    }
    c.text(
        x0,
        384.0,
        "red: beyond the control limits (rule 1); purple: run rules 2-4 (Western Electric), numbered",
        BLACK,
        1,
    );

    draw_labels(&mut c, &mut labels);

    // Moving ranges.
    let mr: Vec<f64> = f.values.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let (_, mhi) = range_of(mr.iter().copied().chain([f.mr_ucl, 0.0]));
    let pm = Panel {
        top: 440.0,
        bottom: 580.0,
        lo: 0.0,
        hi: mhi,
    };
    panel(&mut c, &pm, "Moving range");
    hline(&mut c, &pm, &mut labels, f.mr_cl, GREEN, None, "MR");
    hline(
        &mut c,
        &pm,
        &mut labels,
        f.mr_ucl,
        RED,
        Some((8.0, 5.0)),
        "UCL",
    );
    draw_labels(&mut c, &mut labels);
    for i in 1..mr.len() {
        c.line(
            (x_of(i), pm.y(mr[i - 1])),
            (x_of(i + 1), pm.y(mr[i])),
            BLUE,
            1,
            None,
        );
    }
    for (i, v) in mr.iter().enumerate() {
        let col = if *v > f.mr_ucl { RED } else { BLUE };
        c.square(x_of(i + 1), pm.y(*v), 3, col);
    }
    let first = format!("1: {}", f.scan_ids.first().map_or("", String::as_str));
    c.text(x0, 592.0, &first, BLACK, 1);
    c.text(x0, 604.0, &f.first, BLACK, 1);
    let last = format!("{n}: {}", f.scan_ids.last().map_or("", String::as_str));
    c.text(x1 - text_w(&last, 1), 592.0, &last, BLACK, 1);
    c.text(x1 - text_w(&f.last, 1), 604.0, &f.last, BLACK, 1);
    c.text(
        (x0 + x1) / 2.0 - text_w("part, in inspection order", 1) / 2.0,
        598.0,
        "part, in inspection order",
        BLACK,
        1,
    );
    c.0
}

/// The run rules 2–4 that value `i` of `f` completes, as "2,4" (empty when none).
fn run_rules_at(f: &FeatureStats, i: usize) -> String {
    f.run_rule_signals
        .iter()
        .filter(|s| s.index == i && s.rule > 1)
        .map(|s| s.rule.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// A feature name as a file name (`region.step.coverage` → `region.step.coverage`;
/// anything but letters, digits, `.`, `-` and `_` becomes `_`).
pub fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || ".-_".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Writes `spc.json`, `spc.csv` and `chart_<feature>.png` per feature into
/// `dir` (which must exist); returns the chart paths.
pub fn write_spc_outputs(
    dir: &std::path::Path,
    stats: &[FeatureStats],
    subtitle: &str,
) -> crate::Result<Vec<std::path::PathBuf>> {
    use crate::Error;
    let json = serde_json::json!({ "selection": subtitle, "features": stats });
    let p = dir.join("spc.json");
    let text = serde_json::to_string_pretty(&json)
        .map_err(|e| Error::invalid("spc figures", e.to_string()))?;
    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    let p = dir.join("spc.csv");
    std::fs::write(&p, crate::spc::csv(stats)).map_err(|e| Error::io(&p, e))?;
    let mut charts = Vec::new();
    for f in stats {
        let p = dir.join(format!("chart_{}.png", file_stem(&f.name)));
        control_chart(f, subtitle)
            .save(&p)
            .map_err(|e| Error::io(&p, std::io::Error::other(e.to_string())))?;
        charts.push(p);
    }
    Ok(charts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spc::all_stats;
    use crate::store::FeatureRow;

    fn rows(values: &[f64]) -> Vec<FeatureRow> {
        values
            .iter()
            .enumerate()
            .map(|(i, v)| FeatureRow {
                part_id: i as i64,
                scan_id: format!("p{i}"),
                run_id: String::new(),
                inspected_at: format!("2025-01-0{}T00:00:00Z", i + 1),
                inspected_unix_s: i as f64,
                verdict: "pass".into(),
                name: "max_mm".into(),
                value: *v,
                unit: "mm".into(),
                lsl: Some(-0.1),
                usl: Some(0.1),
            })
            .collect()
    }

    fn count(img: &RgbImage, c: Rgb<u8>) -> usize {
        img.pixels().filter(|p| **p == c).count()
    }

    #[test]
    fn limits_and_points_are_drawn_in_their_colours() {
        let s = &all_stats(&rows(&[0.05, 0.06, 0.04, 0.07, 0.30]))[0];
        let img = control_chart(s, "test");
        assert_eq!(img.dimensions(), (W, H));
        // CL and MR centre lines (green), UCL/LCL (red), USL/LSL (orange),
        // the values (blue): each colour is on the picture.
        for col in [GREEN, RED, ORANGE, BLUE] {
            assert!(count(&img, col) > 100, "{col:?}: {}", count(&img, col));
        }
        // No run rule 2-4 trips on these five values: nothing is purple.
        assert!(s.run_rule_signals.iter().all(|r| r.rule == 1));
        assert_eq!(count(&img, PURPLE), 0);
    }

    #[test]
    fn a_run_on_one_side_is_marked_purple_with_its_rule_number() {
        // Mean 0.25; moving ranges 7 × 1.0, 0.2, 7 × 0.4, so σ_within =
        // (10 / 15) / 1.128 = 0.591 and every |z| < 1.3: no rule 1, 2 or 3.
        // Values 7..=15 all lie above the mean, so rule 4 (eight in a row on
        // one side) trips at 14 (7..=14) and 15, and nowhere else.
        let v = [
            -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, 0.3, 0.7, 0.3, 0.7, 0.3, 0.7, 0.3, 0.7,
        ];
        let s = &all_stats(&rows(&v))[0];
        assert!(s.out_of_control.is_empty(), "{:?}", s.out_of_control);
        let marked: Vec<(u8, usize)> = s
            .run_rule_signals
            .iter()
            .map(|r| (r.rule, r.index))
            .collect();
        assert_eq!(marked, vec![(4, 14), (4, 15)]);
        assert_eq!(run_rules_at(s, 14), "4");
        assert_eq!(run_rules_at(s, 13), "");
        let img = control_chart(s, "test");
        // A 9×9 purple square per marked value, and its rule number above it.
        assert!(count(&img, PURPLE) >= 2 * 81, "{}", count(&img, PURPLE));
    }
}
