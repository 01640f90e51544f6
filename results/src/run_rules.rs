//! The Western Electric run rules on an individuals chart (Montgomery,
//! *Introduction to Statistical Quality Control*, §5.3.6): patterns that say a
//! process has shifted before any value crosses the 3σ limits.
//!
//! | rule | signal at value `i` when |
//! |---|---|
//! | 1 | it lies beyond 3σ of the centre line |
//! | 2 | it and at least one of the two before it lie beyond 2σ, on its side |
//! | 3 | it and at least three of the four before it lie beyond 1σ, on its side |
//! | 4 | it and the seven before it lie on one side of the centre line |
//!
//! A signal is reported at the value that completes the pattern; that value
//! is itself beyond the zone, on the same side as the others counted.
//!
//! ```
//! use results::run_rules::{western_electric, RuleSignal};
//! // Centre 0, σ 1: eight values just above the centre line trip rule 4 at the eighth.
//! let v = [0.5; 8];
//! assert_eq!(western_electric(&v, 0.0, 1.0), vec![RuleSignal { rule: 4, index: 7 }]);
//! ```

use serde::Serialize;

/// One rule tripped at one value (time order index).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct RuleSignal {
    pub rule: u8,
    pub index: usize,
}

/// (count needed, window length, zone in σ) of rules 2 and 3.
const ZONE_RULES: [(u8, usize, usize, f64); 2] = [(2, 2, 3, 2.0), (3, 4, 5, 1.0)];
/// Run length of rule 4.
const RUN: usize = 8;

/// Every signal of the four rules over `values` in time order, for an I chart
/// with centre line `cl` and standard deviation `sigma`, sorted by index then
/// rule. Nothing when `sigma` is not a positive number.
pub fn western_electric(values: &[f64], cl: f64, sigma: f64) -> Vec<RuleSignal> {
    if !(sigma.is_finite() && sigma > 0.0 && cl.is_finite()) {
        return Vec::new();
    }
    // Each value in units of σ from the centre line.
    let z: Vec<f64> = values.iter().map(|v| (v - cl) / sigma).collect();
    let side = |x: f64| {
        if x > 0.0 {
            1
        } else if x < 0.0 {
            -1
        } else {
            0
        }
    };
    let mut out = Vec::new();
    for (i, &zi) in z.iter().enumerate() {
        if !zi.is_finite() {
            continue;
        }
        if zi.abs() > 3.0 {
            out.push(RuleSignal { rule: 1, index: i });
        }
        let s = side(zi);
        for (rule, need, window, zone) in ZONE_RULES {
            if i + 1 < window || zi.abs() <= zone {
                continue;
            }
            let beyond = z[i + 1 - window..=i]
                .iter()
                .filter(|x| side(**x) == s && x.abs() > zone)
                .count();
            if beyond >= need {
                out.push(RuleSignal { rule, index: i });
            }
        }
        if s != 0 && i + 1 >= RUN && z[i + 1 - RUN..=i].iter().all(|x| side(*x) == s) {
            out.push(RuleSignal { rule: 4, index: i });
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rules_at(s: &[RuleSignal], i: usize) -> Vec<u8> {
        s.iter().filter(|x| x.index == i).map(|x| x.rule).collect()
    }

    #[test]
    fn a_value_beyond_three_sigma_trips_rule_one_only() {
        let s = western_electric(&[0.0, 3.5, 0.0, -3.01], 0.0, 1.0);
        assert_eq!(rules_at(&s, 1), vec![1]);
        assert_eq!(rules_at(&s, 3), vec![1]);
        assert_eq!(s.len(), 2);
    }

    #[test]
    fn two_of_three_beyond_two_sigma_on_one_side_trip_rule_two() {
        // Values 1 and 3 beyond +2σ with an ordinary one between: rule 2 at 3.
        let s = western_electric(&[0.0, 2.5, 0.3, 2.2], 0.0, 1.0);
        assert_eq!(s, vec![RuleSignal { rule: 2, index: 3 }]);
        // On opposite sides it does not.
        assert!(western_electric(&[0.0, 2.5, 0.3, -2.2], 0.0, 1.0).is_empty());
        // Three apart (outside one window of three) it does not either.
        assert!(western_electric(&[2.5, 0.0, 0.0, 2.2], 0.0, 1.0).is_empty());
    }

    #[test]
    fn four_of_five_beyond_one_sigma_trip_rule_three() {
        let s = western_electric(&[1.5, 1.2, 0.2, 1.1, 1.8], 0.0, 1.0);
        assert_eq!(s, vec![RuleSignal { rule: 3, index: 4 }]);
        // Three of five: nothing.
        assert!(western_electric(&[1.5, 1.2, 0.2, 0.1, 1.8], 0.0, 1.0).is_empty());
    }

    #[test]
    fn eight_on_one_side_trip_rule_four_and_a_value_on_the_line_breaks_the_run() {
        let mut v = vec![-0.1; 8];
        assert_eq!(
            western_electric(&v, 0.0, 1.0),
            vec![RuleSignal { rule: 4, index: 7 }]
        );
        v[3] = 0.0;
        assert!(western_electric(&v, 0.0, 1.0).is_empty());
    }

    #[test]
    fn the_centre_and_sigma_scale_the_zones() {
        // cl 10, σ 0.5: 11.1 is 2.2σ above, 10.2 is 0.4σ.
        let s = western_electric(&[11.1, 10.2, 11.2], 10.0, 0.5);
        assert_eq!(s, vec![RuleSignal { rule: 2, index: 2 }]);
        assert!(western_electric(&[11.1, 10.2, 11.2], 10.0, f64::NAN).is_empty());
        assert!(western_electric(&[11.1, 10.2, 11.2], 10.0, 0.0).is_empty());
    }
}
