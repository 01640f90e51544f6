//! Statistical process control over the recorded parts, per feature, in time
//! order: mean, sigma, Cp/Cpk (within-subgroup sigma from the moving range,
//! as an individuals chart estimates it), Pp/Ppk (overall sigma), yield, and
//! the I-MR control limits (Montgomery, *Introduction to Statistical Quality
//! Control*, §6.4: d2 = 1.128 and D4 = 3.267 for moving ranges of two).

use serde::Serialize;

use crate::store::FeatureRow;

/// d2 for moving ranges of two consecutive values: σ_within = MR̄ / d2.
pub const D2: f64 = 1.128;
/// D4 for moving ranges of two: the MR chart's UCL = D4 · MR̄ (its LCL is 0).
pub const D4: f64 = 3.267;

/// The figures of one feature.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct FeatureStats {
    pub name: String,
    pub unit: String,
    pub n: usize,
    pub mean: f64,
    /// Overall sample standard deviation (n − 1); NaN below 2 values.
    pub sigma: f64,
    /// MR̄ / d2; NaN below 2 values.
    pub sigma_within: f64,
    /// Specification limits (those of the newest row).
    pub lsl: Option<f64>,
    pub usl: Option<f64>,
    /// True when the rows were judged against different limits.
    pub limits_vary: bool,
    /// (USL − LSL) / 6 σ_within; None unless both limits are set.
    pub cp: Option<f64>,
    /// min(USL − mean, mean − LSL) / 3 σ_within over the limits that are set.
    pub cpk: Option<f64>,
    /// As Cp and Cpk with the overall sigma.
    pub pp: Option<f64>,
    pub ppk: Option<f64>,
    /// Share of these parts whose verdict was pass.
    pub yield_share: f64,
    /// Share of values within the specification limits (None: no limits).
    pub in_spec_share: Option<f64>,
    /// Individuals chart: centre line and 3-sigma limits (mean ± 3 MR̄ / d2).
    pub i_cl: f64,
    pub i_ucl: f64,
    pub i_lcl: f64,
    /// Moving-range chart: centre line MR̄ and UCL = D4 MR̄.
    pub mr_cl: f64,
    pub mr_ucl: f64,
    /// Indices (time order) of values beyond the I chart's limits.
    pub out_of_control: Vec<usize>,
    /// The Western Electric rules' signals on the I chart (rule 1 repeats
    /// `out_of_control`), [`crate::run_rules`].
    pub run_rule_signals: Vec<crate::run_rules::RuleSignal>,
    /// First and last inspection time of the rows.
    pub first: String,
    pub last: String,
    /// The values in time order, and their scan ids (for the chart and CSV).
    #[serde(skip)]
    pub values: Vec<f64>,
    #[serde(skip)]
    pub scan_ids: Vec<String>,
}

fn capability(
    lsl: Option<f64>,
    usl: Option<f64>,
    mean: f64,
    sigma: f64,
) -> (Option<f64>, Option<f64>) {
    if !(sigma.is_finite() && sigma > 0.0) {
        return (None, None);
    }
    let cp = match (lsl, usl) {
        (Some(l), Some(u)) => Some((u - l) / (6.0 * sigma)),
        _ => None,
    };
    let sides: Vec<f64> = [usl.map(|u| u - mean), lsl.map(|l| mean - l)]
        .into_iter()
        .flatten()
        .collect();
    let cpk = sides
        .into_iter()
        .reduce(f64::min)
        .map(|d| d / (3.0 * sigma));
    (cp, cpk)
}

/// Statistics of one feature's rows, taken in the given (time) order. `None`
/// for no rows.
pub fn feature_stats(rows: &[&FeatureRow]) -> Option<FeatureStats> {
    let newest = rows.last()?;
    let x: Vec<f64> = rows.iter().map(|r| r.value).collect();
    let n = x.len();
    let mean = x.iter().sum::<f64>() / n as f64;
    let sigma = if n > 1 {
        (x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt()
    } else {
        f64::NAN
    };
    let mr: Vec<f64> = x.windows(2).map(|w| (w[1] - w[0]).abs()).collect();
    let mr_bar = if mr.is_empty() {
        f64::NAN
    } else {
        mr.iter().sum::<f64>() / mr.len() as f64
    };
    let sigma_within = mr_bar / D2;
    let (lsl, usl) = (newest.lsl, newest.usl);
    let limits_vary = rows.iter().any(|r| r.lsl != lsl || r.usl != usl);
    let (cp, cpk) = capability(lsl, usl, mean, sigma_within);
    let (pp, ppk) = capability(lsl, usl, mean, sigma);
    let (i_ucl, i_lcl) = (mean + 3.0 * sigma_within, mean - 3.0 * sigma_within);
    let in_spec_share = (lsl.is_some() || usl.is_some()).then(|| {
        x.iter()
            .filter(|v| lsl.is_none_or(|l| **v >= l) && usl.is_none_or(|u| **v <= u))
            .count() as f64
            / n as f64
    });
    Some(FeatureStats {
        name: newest.name.clone(),
        unit: newest.unit.clone(),
        n,
        mean,
        sigma,
        sigma_within,
        lsl,
        usl,
        limits_vary,
        cp,
        cpk,
        pp,
        ppk,
        yield_share: rows.iter().filter(|r| r.verdict == "pass").count() as f64 / n as f64,
        in_spec_share,
        i_cl: mean,
        i_ucl,
        i_lcl,
        mr_cl: mr_bar,
        mr_ucl: D4 * mr_bar,
        out_of_control: x
            .iter()
            .enumerate()
            .filter(|(_, v)| **v > i_ucl || **v < i_lcl)
            .map(|(i, _)| i)
            .collect(),
        run_rule_signals: crate::run_rules::western_electric(&x, mean, sigma_within),
        first: rows[0].inspected_at.clone(),
        last: newest.inspected_at.clone(),
        values: x,
        scan_ids: rows.iter().map(|r| r.scan_id.clone()).collect(),
    })
}

/// Statistics per feature of rows ordered by feature, then time (as
/// [`crate::Store::feature_rows`] returns them).
pub fn all_stats(rows: &[FeatureRow]) -> Vec<FeatureStats> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=rows.len() {
        if i == rows.len() || rows[i].name != rows[start].name {
            let group: Vec<&FeatureRow> = rows[start..i].iter().collect();
            out.extend(feature_stats(&group));
            start = i;
        }
    }
    out
}

fn opt(v: Option<f64>) -> String {
    v.map_or(String::new(), |x| format!("{x}"))
}

/// The figures as CSV, one line per feature.
pub fn csv(stats: &[FeatureStats]) -> String {
    let mut s = String::from(
        "feature,unit,n,mean,sigma,sigma_within,lsl,usl,cp,cpk,pp,ppk,yield,in_spec_share,i_ucl,i_lcl,mr_cl,mr_ucl,out_of_control,first,last\n",
    );
    for f in stats {
        s += &format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            f.name,
            f.unit,
            f.n,
            f.mean,
            f.sigma,
            f.sigma_within,
            opt(f.lsl),
            opt(f.usl),
            opt(f.cp),
            opt(f.cpk),
            opt(f.pp),
            opt(f.ppk),
            f.yield_share,
            opt(f.in_spec_share),
            f.i_ucl,
            f.i_lcl,
            f.mr_cl,
            f.mr_ucl,
            f.out_of_control.len(),
            f.first,
            f.last
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(value: f64, verdict: &str) -> FeatureRow {
        FeatureRow {
            part_id: 0,
            scan_id: "s".into(),
            run_id: String::new(),
            inspected_at: "t".into(),
            inspected_unix_s: 0.0,
            verdict: verdict.into(),
            name: "max_mm".into(),
            value,
            unit: "mm".into(),
            lsl: Some(0.0),
            usl: Some(8.0),
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    /// x = 1, 3, 2, 4, 5 against LSL 0, USL 8, by hand:
    /// mean = 15 / 5 = 3; squared deviations 4 + 0 + 1 + 1 + 4 = 10, so
    /// σ = √(10 / 4) = 1.5811388301; moving ranges 2, 1, 2, 1, MR̄ = 1.5,
    /// σ_within = 1.5 / 1.128 = 1.3297872340.
    /// Cp = 8 / (6 · 1.5 / 1.128) = 8 · 1.128 / 9 = 1.0026666667;
    /// Cpk = min(8 − 3, 3 − 0) / (3 · 1.5 / 1.128) = 3 · 1.128 / 4.5 = 0.752;
    /// Pp = 8 / (6 σ) = 0.8432740427; Ppk = 3 / (3 σ) = 1 / σ = 0.6324555320;
    /// UCL = 3 + 3 · 1.3297872340 = 6.9893617021, LCL = −0.9893617021;
    /// MR UCL = 3.267 · 1.5 = 4.9005. Verdicts pass, pass, fail, pass, pass:
    /// yield 0.8; every value within [0, 8]: in spec 1.0.
    #[test]
    fn figures_match_the_hand_derived_values() {
        let rows: Vec<FeatureRow> = [1.0, 3.0, 2.0, 4.0, 5.0]
            .iter()
            .zip(["pass", "pass", "fail", "pass", "pass"])
            .map(|(v, d)| row(*v, d))
            .collect();
        let s = all_stats(&rows);
        assert_eq!(s.len(), 1);
        let s = &s[0];
        assert_eq!(s.n, 5);
        assert!(close(s.mean, 3.0));
        assert!(close(s.sigma, 1.5811388301), "{}", s.sigma);
        assert!(close(s.sigma_within, 1.3297872340), "{}", s.sigma_within);
        assert!(close(s.cp.unwrap_or(0.0), 1.0026666667));
        assert!(close(s.cpk.unwrap_or(0.0), 0.752));
        assert!(close(s.pp.unwrap_or(0.0), 0.8432740427));
        assert!(close(s.ppk.unwrap_or(0.0), 0.6324555320));
        assert!(close(s.i_ucl, 6.9893617021) && close(s.i_lcl, -0.9893617021));
        assert!(close(s.mr_cl, 1.5) && close(s.mr_ucl, 4.9005));
        assert!(close(s.yield_share, 0.8));
        assert_eq!(s.in_spec_share, Some(1.0));
        assert!(s.out_of_control.is_empty() && !s.limits_vary);
    }

    /// One-sided (USL 4.5 only) on the same values: Cp undefined,
    /// Cpk = (4.5 − 3) / (3 · 1.3297872340) = 0.376; the 5 is out of spec
    /// (in spec 4 / 5), and a value of 20 appended lies beyond the UCL.
    #[test]
    fn one_sided_limits_and_out_of_control_points() {
        let mut rows: Vec<FeatureRow> = [1.0, 3.0, 2.0, 4.0, 5.0]
            .iter()
            .map(|v| FeatureRow {
                lsl: None,
                usl: Some(4.5),
                ..row(*v, "pass")
            })
            .collect();
        let s = &all_stats(&rows)[0];
        assert_eq!(s.cp, None);
        assert!(close(s.cpk.unwrap_or(0.0), 0.376));
        assert_eq!(s.in_spec_share, Some(0.8));
        // Mean 35/6, MR̄ (2+1+2+1+15)/5 = 4.2: UCL 35/6 + 3·4.2/1.128 = 17.00 < 20.
        rows.push(FeatureRow {
            usl: Some(5.0),
            ..row(20.0, "fail")
        });
        let s = &all_stats(&rows)[0];
        assert_eq!(s.out_of_control, vec![5]);
        assert!(s.limits_vary);
        assert_eq!(s.usl, Some(5.0));
    }

    #[test]
    fn a_single_value_has_no_sigma_and_no_capability() {
        let rows = vec![row(2.0, "pass")];
        let s = &all_stats(&rows)[0];
        assert!(s.sigma.is_nan() && s.sigma_within.is_nan());
        assert_eq!((s.cp, s.cpk), (None, None));
        assert!(all_stats(&[]).is_empty());
    }
}
