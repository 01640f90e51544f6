//! The deviation histogram of an inspection, as an SVG (written as
//! `histogram.svg` and inlined in `report.html`): bars coloured as the
//! deviation map, counts on a log scale (a defect is a few hundred points
//! beside tens of thousands of nominal ones), the tolerance band shaded and
//! its limits dashed.

use std::fmt::Write;

use crate::output::deviation_colour;
use crate::spec::Band;

/// Bars of the histogram.
pub const BINS: usize = 64;

/// The binned deviations.
#[derive(Clone, Debug, PartialEq)]
pub struct Histogram {
    /// Left edge of the first bin, mm.
    pub lo_mm: f64,
    /// Right edge of the last bin, mm.
    pub hi_mm: f64,
    pub counts: Vec<usize>,
    /// Points below `lo_mm` / above `hi_mm`, counted in the first / last bin.
    pub below: usize,
    pub above: usize,
}

fn quantile(sorted: &[f64], q: f64) -> f64 {
    let k = ((q * (sorted.len() - 1) as f64).round() as usize).min(sorted.len() - 1);
    sorted[k]
}

impl Histogram {
    /// Bins the finite deviations over the 0.1 %–99.9 % quantiles widened to at
    /// least 1.5× the band (so the band always shows with room beside it);
    /// values beyond go into the end bins. `None` without finite deviations.
    ///
    /// ```
    /// use inspect::{histogram::Histogram, spec::Band};
    /// let h = Histogram::new(&[-0.05, 0.0, 0.0, 0.05, f64::NAN], Band::symmetric(0.1)).unwrap();
    /// assert!((h.lo_mm + 0.15).abs() < 1e-12 && (h.hi_mm - 0.15).abs() < 1e-12);
    /// assert_eq!(h.counts.iter().sum::<usize>(), 4);
    /// assert_eq!((h.below, h.above), (0, 0));
    /// ```
    pub fn new(dev_mm: &[f64], band: Band) -> Option<Histogram> {
        let mut v: Vec<f64> = dev_mm.iter().copied().filter(|d| d.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        v.sort_by(f64::total_cmp);
        let lo_mm = quantile(&v, 0.001).min(1.5 * band.lower_mm);
        let hi_mm = quantile(&v, 0.999).max(1.5 * band.upper_mm);
        let width = (hi_mm - lo_mm).max(f64::MIN_POSITIVE);
        let mut counts = vec![0usize; BINS];
        let (mut below, mut above) = (0, 0);
        for d in &v {
            below += usize::from(*d < lo_mm);
            above += usize::from(*d > hi_mm);
            let k = (((d - lo_mm) / width) * BINS as f64).floor();
            counts[(k.max(0.0) as usize).min(BINS - 1)] += 1;
        }
        Some(Histogram {
            lo_mm,
            hi_mm,
            counts,
            below,
            above,
        })
    }

    fn bin_centre_mm(&self, k: usize) -> f64 {
        self.lo_mm + (k as f64 + 0.5) * (self.hi_mm - self.lo_mm) / BINS as f64
    }
}

/// A "nice" tick step (1, 2 or 5 × 10^k) giving about `n` ticks over `range`.
///
/// ```
/// assert_eq!(inspect::histogram::nice_step(0.6, 6), 0.1);
/// assert_eq!(inspect::histogram::nice_step(1.1, 6), 0.2);
/// ```
pub fn nice_step(range: f64, n: usize) -> f64 {
    let raw = range / n.max(1) as f64;
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let f = if m < 1.5 {
        1.0
    } else if m < 3.5 {
        2.0
    } else if m < 7.5 {
        5.0
    } else {
        10.0
    };
    // Round away the binary noise of powers of ten (0.1 × 1 = 0.1, not 0.1000…02).
    let s = f * p;
    let digits = (-s.log10().floor()).max(0.0) as i32 + 1;
    let k = 10f64.powi(digits);
    (s * k).round() / k
}

const W: f64 = 640.0;
const H: f64 = 260.0;
const LEFT: f64 = 56.0;
const RIGHT: f64 = 16.0;
const TOP: f64 = 30.0;
const BOTTOM: f64 = 44.0;

/// The histogram as a standalone SVG document (also valid inline in HTML).
/// `half_band_mm` sets the bar colours (the deviation map's scale).
pub fn svg(h: &Histogram, band: Band, half_band_mm: f64) -> String {
    let pw = W - LEFT - RIGHT;
    let ph = H - TOP - BOTTOM;
    let x_of = |mm: f64| LEFT + (mm - h.lo_mm) / (h.hi_mm - h.lo_mm) * pw;
    let cmax = h.counts.iter().copied().max().unwrap_or(1).max(1) as f64;
    let y_of = |c: f64| TOP + ph * (1.0 - (1.0 + c).log10() / (1.0 + cmax).log10());
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" id=\"histogram\" viewBox=\"0 0 {W} {H}\" width=\"{W}\" height=\"{H}\" \
         font-family=\"sans-serif\" font-size=\"11\">\n<title>Deviation histogram</title>\n\
         <rect x=\"0\" y=\"0\" width=\"{W}\" height=\"{H}\" fill=\"white\"/>\n"
    );
    // The tolerance band.
    let (bl, bu) = (x_of(band.lower_mm), x_of(band.upper_mm));
    let _ = writeln!(
        s,
        "<rect class=\"band\" x=\"{bl:.1}\" y=\"{TOP}\" width=\"{:.1}\" height=\"{ph}\" fill=\"#2a9d2a\" fill-opacity=\"0.12\"/>",
        bu - bl
    );
    let bw = pw / BINS as f64;
    for (k, &c) in h.counts.iter().enumerate() {
        if c == 0 {
            continue;
        }
        let [r, g, b] = deviation_colour(h.bin_centre_mm(k), half_band_mm);
        let y = y_of(c as f64);
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{y:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"rgb({r},{g},{b})\" stroke=\"#333\" stroke-width=\"0.3\"><title>{c} points</title></rect>",
            LEFT + k as f64 * bw,
            bw,
            TOP + ph - y
        );
    }
    for (x, v) in [(bl, band.lower_mm), (bu, band.upper_mm)] {
        let _ = writeln!(
            s,
            "<line class=\"limit\" x1=\"{x:.1}\" y1=\"{TOP}\" x2=\"{x:.1}\" y2=\"{:.1}\" stroke=\"#1b5e20\" stroke-width=\"1.5\" stroke-dasharray=\"5,3\"/>\n\
             <text x=\"{x:.1}\" y=\"{:.1}\" text-anchor=\"middle\" fill=\"#1b5e20\">{v:+.3}</text>",
            TOP + ph,
            TOP - 5.0
        );
    }
    // Axes and ticks.
    let _ = writeln!(
        s,
        "<line x1=\"{LEFT}\" y1=\"{0:.1}\" x2=\"{1:.1}\" y2=\"{0:.1}\" stroke=\"black\"/>\n<line x1=\"{LEFT}\" y1=\"{TOP}\" x2=\"{LEFT}\" y2=\"{0:.1}\" stroke=\"black\"/>",
        TOP + ph,
        LEFT + pw
    );
    let step = nice_step(h.hi_mm - h.lo_mm, 8);
    let mut t = (h.lo_mm / step).ceil() * step;
    while t <= h.hi_mm + 1e-12 {
        let x = x_of(t);
        let _ = writeln!(
            s,
            "<line x1=\"{x:.1}\" y1=\"{0:.1}\" x2=\"{x:.1}\" y2=\"{1:.1}\" stroke=\"black\"/><text x=\"{x:.1}\" y=\"{2:.1}\" text-anchor=\"middle\">{3}</text>",
            TOP + ph,
            TOP + ph + 4.0,
            TOP + ph + 16.0,
            trim_number(t, step)
        );
        t += step;
    }
    let mut c = 1.0;
    while c <= cmax {
        let y = y_of(c);
        let _ = writeln!(
            s,
            "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{LEFT}\" y2=\"{y:.1}\" stroke=\"black\"/><text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\">{c}</text>",
            LEFT - 4.0,
            LEFT - 6.0,
            y + 4.0
        );
        c *= 10.0;
    }
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">signed deviation, mm (shaded: tolerance band)</text>\n\
         <text transform=\"translate(14,{:.1}) rotate(-90)\" text-anchor=\"middle\">points (log scale)</text>",
        LEFT + pw / 2.0,
        H - 8.0,
        TOP + ph / 2.0
    );
    if h.below + h.above > 0 {
        let _ = writeln!(
            s,
            "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"end\" fill=\"#555\">{} below, {} above the range (in the end bars)</text>",
            LEFT + pw,
            12.0,
            h.below,
            h.above
        );
    }
    s += "</svg>\n";
    s
}

/// `t` with as many decimals as `step` needs.
fn trim_number(t: f64, step: f64) -> String {
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let t = if t.abs() < step * 1e-6 { 0.0 } else { t };
    format!("{t:.decimals$}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outliers_go_to_the_end_bins_and_the_band_is_drawn() {
        // 1000 nominal points in ±0.05 and one far outlier each side: the
        // quantile range keeps them out, the end bins count them.
        let mut d: Vec<f64> = (0..1000).map(|i| -0.05 + 0.1 * i as f64 / 999.0).collect();
        d.push(-5.0);
        d.push(7.0);
        let band = Band::symmetric(0.1);
        let h = Histogram::new(&d, band).unwrap_or_else(|| panic!("finite"));
        assert!((h.lo_mm + 0.15).abs() < 1e-12 && (h.hi_mm - 0.15).abs() < 1e-12);
        assert_eq!((h.below, h.above), (1, 1));
        assert_eq!(h.counts.iter().sum::<usize>(), 1002);
        assert!(h.counts[0] >= 1 && h.counts[BINS - 1] >= 1);
        let s = svg(&h, band, 0.1);
        assert_eq!(s.matches("class=\"limit\"").count(), 2);
        assert!(s.contains("-0.100") && s.contains("+0.100"), "{s}");
        assert!(s.contains("1 below, 1 above"));
        assert!(Histogram::new(&[f64::NAN], band).is_none());
    }
}
