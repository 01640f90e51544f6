//! The verdict: pass, fail or uncertain, with a one-line reason, after
//! ISO 14253-1's decision rules (conformance proven only within the
//! specification zone shrunk by the expanded uncertainty U).

use serde::Serialize;

use crate::defects::{Defect, DefectDecision};
use crate::hole::HoleReport;
use crate::spec::{DecisionRule, Spec};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Decision {
    Pass,
    Fail,
    Uncertain,
}

impl std::fmt::Display for Decision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Decision::Pass => "PASS",
            Decision::Fail => "FAIL",
            Decision::Uncertain => "UNCERTAIN",
        })
    }
}

/// What the verdict needs of one region: its coverage and its flatness.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct RegionCheck {
    pub name: String,
    pub critical: bool,
    /// Covered share of the region's reference area (`None`: no reference
    /// surface inside the box).
    pub coverage: Option<f64>,
    pub min_coverage: Option<f64>,
    /// The spec's flatness tolerance, mm (`None`: not checked).
    pub flatness_tolerance_mm: Option<f64>,
    /// The measured flatness, mm (`None`: too few points to span a plane).
    pub flatness_mm: Option<f64>,
}

/// How a region's measured flatness `f` compares with its tolerance `t` under
/// the rule (U the expanded uncertainty): out beyond t + U (or beyond t, simple
/// rule) fails; within U of t is uncertain under guard bands.
fn flatness_decision(spec: &Spec, f: f64, t: f64) -> Decision {
    let u = match spec.rule {
        DecisionRule::GuardBanded => spec.uncertainty_mm,
        DecisionRule::Simple => 0.0,
    };
    if f > t + u {
        Decision::Fail
    } else if f > t - u {
        Decision::Uncertain
    } else {
        Decision::Pass
    }
}

fn flatness_words(r: &RegionCheck, f: f64, t: f64) -> String {
    format!(
        "region `{}`: flatness {f:.3} mm against its tolerance {t:.3} mm",
        r.name
    )
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Verdict {
    pub decision: Decision,
    pub reason: String,
}

fn where_(d: &Defect) -> String {
    let c = d.centre_reference_m.map(|v| v * 1e3);
    format!(
        "peak {:+.3} mm over {:.1} mm² at ({:.1}, {:.1}, {:.1}) mm{}",
        d.peak_mm,
        d.area_mm2,
        c[0],
        c[1],
        c[2],
        d.region
            .as_ref()
            .map(|r| format!(" in region `{r}`"))
            .unwrap_or_default()
    )
}

/// Decides. Order: a missing hole fails the part, then a proven defect, a
/// flatness or a hole out of tolerance; then an uncertainty the
/// band cannot accommodate (U ≥ half the band: the conformance zone is empty),
/// short coverage of a critical region, or a defect only in the uncertainty
/// zone, or a flatness or hole within its uncertainty of a limit (or not
/// measured) make it uncertain; otherwise it passes.
///
/// ```
/// use inspect::{spec::Spec, verdict::{decide, Decision}};
/// let s = Spec::parse("units: mm\ntolerance: {minus: 0.02, plus: 0.02}\ndecision_rule: guard_banded\nuncertainty: 0.03\n").unwrap();
/// let v = decide(&s, &[], &[], &[], 4.0);
/// assert_eq!(v.decision, Decision::Uncertain);
/// assert!(v.reason.contains("cannot resolve"), "{}", v.reason);
/// let v = decide(&Spec::symmetric(0.1).unwrap(), &[], &[], &[], 4.0);
/// assert_eq!(v.decision, Decision::Pass);
/// ```
/// `min_area_mm2` is the minimum defect area the defects were found with.
pub fn decide(
    spec: &Spec,
    defects: &[Defect],
    regions: &[RegionCheck],
    holes: &[HoleReport],
    min_area_mm2: f64,
) -> Verdict {
    let failed_hole = |missing: bool| {
        holes.iter().find(|h| {
            h.decision == Decision::Fail && (h.measured.present == Some(false)) == missing
        })
    };
    if let Some(h) = failed_hole(true) {
        return Verdict {
            decision: Decision::Fail,
            reason: h.reason.clone(),
        };
    }
    let fails: Vec<&Defect> = defects
        .iter()
        .filter(|d| d.decision == DefectDecision::Fail)
        .collect();
    if let Some(worst) = fails
        .iter()
        .max_by(|a, b| a.peak_mm.abs().total_cmp(&b.peak_mm.abs()))
    {
        return Verdict {
            decision: Decision::Fail,
            reason: format!(
                "{} defect{} out of tolerance; worst: {}",
                fails.len(),
                if fails.len() == 1 { "" } else { "s" },
                where_(worst)
            ),
        };
    }
    for r in regions {
        if let (Some(t), Some(f)) = (r.flatness_tolerance_mm, r.flatness_mm) {
            if flatness_decision(spec, f, t) == Decision::Fail {
                return Verdict {
                    decision: Decision::Fail,
                    reason: format!("{}: out of tolerance", flatness_words(r, f, t)),
                };
            }
        }
    }
    if let Some(h) = failed_hole(false) {
        return Verdict {
            decision: Decision::Fail,
            reason: h.reason.clone(),
        };
    }
    if spec.rule == DecisionRule::GuardBanded {
        let u = spec.uncertainty_mm;
        let bands = std::iter::once(("global".to_string(), spec.band)).chain(
            spec.regions
                .iter()
                .map(|r| (format!("region `{}`", r.name), r.band)),
        );
        for (name, b) in bands {
            if u >= b.half_width_mm() {
                return Verdict {
                    decision: Decision::Uncertain,
                    reason: format!(
                        "the measurement uncertainty U = {u:.3} mm cannot resolve the {name} band \
                         [{:+.3}, {:+.3}] mm: the conformance zone shrunk by U is empty",
                        b.lower_mm, b.upper_mm
                    ),
                };
            }
        }
    }
    for r in regions.iter().filter(|r| r.critical) {
        let need = r.min_coverage.unwrap_or(0.0);
        let got = r.coverage.unwrap_or(0.0);
        if got < need {
            return Verdict {
                decision: Decision::Uncertain,
                reason: format!(
                    "critical region `{}` is {:.1} % covered, below its minimum {:.1} %",
                    r.name,
                    100.0 * got,
                    100.0 * need
                ),
            };
        }
    }
    for r in regions {
        match (r.flatness_tolerance_mm, r.flatness_mm) {
            (Some(t), None) => {
                return Verdict {
                    decision: Decision::Uncertain,
                    reason: format!(
                        "region `{}`: flatness not measured (its points span no plane) against its tolerance {t:.3} mm",
                        r.name
                    ),
                }
            }
            (Some(t), Some(f)) if flatness_decision(spec, f, t) == Decision::Uncertain => {
                return Verdict {
                    decision: Decision::Uncertain,
                    reason: format!(
                        "{}: within the uncertainty U = {:.3} mm of it",
                        flatness_words(r, f, t),
                        spec.uncertainty_mm
                    ),
                }
            }
            _ => {}
        }
    }
    if let Some(h) = holes.iter().find(|h| h.decision == Decision::Uncertain) {
        return Verdict {
            decision: Decision::Uncertain,
            reason: h.reason.clone(),
        };
    }
    if let Some(d) = defects.first() {
        return Verdict {
            decision: Decision::Uncertain,
            reason: format!(
                "{} region{} within the uncertainty U = {:.3} mm of the limits; largest: {}",
                defects.len(),
                if defects.len() == 1 { "" } else { "s" },
                spec.uncertainty_mm,
                where_(d)
            ),
        };
    }
    Verdict {
        decision: Decision::Pass,
        reason: format!(
            "no region of {:.1} mm² or more beyond the band [{:+.3}, {:+.3}] mm{}",
            min_area_mm2,
            spec.band.lower_mm,
            spec.band.upper_mm,
            if spec.rule == DecisionRule::GuardBanded {
                format!(" shrunk by U = {:.3} mm", spec.uncertainty_mm)
            } else {
                String::new()
            }
        ),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn defect(decision: DefectDecision, peak: f64) -> Defect {
        Defect {
            centre_reference_m: [0.01, 0.02, 0.03],
            peak_mm: peak,
            area_mm2: 10.0,
            sign: -1,
            points: 10,
            decision,
            region: None,
        }
    }

    #[test]
    fn fail_beats_uncertain_and_coverage_gates_pass() {
        let s = Spec::symmetric(0.1).unwrap();
        let v = decide(&s, &[defect(DefectDecision::Fail, -0.5)], &[], &[], 4.0);
        assert_eq!(v.decision, Decision::Fail);
        assert!(
            v.reason.contains("-0.500 mm") && v.reason.contains("(10.0, 20.0, 30.0) mm"),
            "{}",
            v.reason
        );
        let short = RegionCheck {
            name: "boss".into(),
            critical: true,
            coverage: Some(0.4),
            min_coverage: Some(0.9),
            ..Default::default()
        };
        let v = decide(&s, &[], std::slice::from_ref(&short), &[], 4.0);
        assert_eq!(v.decision, Decision::Uncertain);
        assert!(
            v.reason.contains("`boss` is 40.0 % covered"),
            "{}",
            v.reason
        );
        // A proven defect still fails a part with short coverage.
        let v = decide(&s, &[defect(DefectDecision::Fail, 0.3)], &[short], &[], 4.0);
        assert_eq!(v.decision, Decision::Fail);
        let v = decide(
            &s,
            &[defect(DefectDecision::Uncertain, 0.11)],
            &[],
            &[],
            4.0,
        );
        assert_eq!(v.decision, Decision::Uncertain);
    }

    #[test]
    fn flatness_fails_beyond_its_tolerance_and_is_uncertain_within_u_of_it() {
        let flat = |f: Option<f64>| RegionCheck {
            name: "top".into(),
            flatness_tolerance_mm: Some(0.05),
            flatness_mm: f,
            ..Default::default()
        };
        let simple = Spec::symmetric(0.1).unwrap();
        let v = decide(&simple, &[], &[flat(Some(0.06))], &[], 4.0);
        assert_eq!(v.decision, Decision::Fail);
        assert!(
            v.reason
                .contains("region `top`: flatness 0.060 mm against its tolerance 0.050 mm"),
            "{}",
            v.reason
        );
        assert_eq!(
            decide(&simple, &[], &[flat(Some(0.04))], &[], 4.0).decision,
            Decision::Pass
        );
        // Too few points to measure it: the part cannot be passed.
        let v = decide(&simple, &[], &[flat(None)], &[], 4.0);
        assert_eq!(v.decision, Decision::Uncertain);
        assert!(v.reason.contains("not measured"), "{}", v.reason);
        // Guard bands, U = 0.02 mm: 0.06 lies in (0.03, 0.07], uncertain;
        // 0.08 beyond it fails; 0.02 within 0.05 - U passes.
        let guarded = Spec::parse(
            "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ndecision_rule: guard_banded\nuncertainty: 0.02\n",
        )
        .unwrap();
        assert_eq!(
            decide(&guarded, &[], &[flat(Some(0.06))], &[], 4.0).decision,
            Decision::Uncertain
        );
        assert_eq!(
            decide(&guarded, &[], &[flat(Some(0.08))], &[], 4.0).decision,
            Decision::Fail
        );
        assert_eq!(
            decide(&guarded, &[], &[flat(Some(0.02))], &[], 4.0).decision,
            Decision::Pass
        );
        // A region without a flatness tolerance is not checked.
        let unchecked = RegionCheck {
            flatness_tolerance_mm: None,
            ..flat(Some(9.0))
        };
        assert_eq!(
            decide(&simple, &[], &[unchecked], &[], 4.0).decision,
            Decision::Pass
        );
    }
}
