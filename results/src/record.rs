//! One inspected part as the database holds it: the part row (ids, time,
//! verdict, reason, the headline figures, where its files are), its features
//! (each value with the tolerance limits it was judged against, so SPC needs no
//! spec file), its defects and its files.

use chrono::{DateTime, Utc};
use inspect::inspection::Inspection;
use serde::Serialize;

/// One feature value with its specification limits (None: that side has none).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Feature {
    pub name: String,
    pub value: f64,
    pub unit: String,
    /// Lower / upper specification limit, in the feature's unit.
    pub lsl: Option<f64>,
    pub usl: Option<f64>,
}

/// One defect of a part.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DefectRow {
    pub decision: String,
    pub sign: i64,
    pub centre_reference_m: [f64; 3],
    pub peak_mm: f64,
    pub area_mm2: f64,
    pub region: Option<String>,
}

/// One inspected part.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PartRecord {
    /// The part / scan id (the scan folder's name, or the scan's id on DDS).
    pub scan_id: String,
    /// The production run or batch this part belongs to ("" when not given).
    pub run_id: String,
    pub inspected_at: DateTime<Utc>,
    /// "pass" | "fail" | "uncertain".
    pub verdict: String,
    pub reason: String,
    pub reference: String,
    pub scan_path: String,
    /// The report folder (inspection.json, report.html, …), "" when none was written.
    pub report_dir: String,
    pub features: Vec<Feature>,
    pub defects: Vec<DefectRow>,
    /// (name, path) of each file written for the part.
    pub files: Vec<(String, String)>,
    /// The whole `inspection.json`.
    pub inspection_json: String,
}

fn feature(name: &str, value: f64, unit: &str, lsl: Option<f64>, usl: Option<f64>) -> Feature {
    Feature {
        name: name.into(),
        value,
        unit: unit.into(),
        lsl,
        usl,
    }
}

/// The features of an inspection, with their limits from the spec:
/// `min_mm`, `max_mm`, `mean_mm` against the global band; `p95_abs_mm`
/// against the larger half of the band (upper only); `filtered_min_mm`,
/// `filtered_max_mm` (the filtered deviations defects are found on) against
/// the band; `in_tolerance_share`,
/// `robust_sigma_mm`, `alignment_rms_mm`, `overlap`, `coverage`, `defects`
/// without limits; per region `region.NAME.max_abs_mm` (upper: its band's
/// larger half), `region.NAME.coverage` (lower: its minimum coverage) and,
/// with a flatness tolerance, `region.NAME.flatness_mm` (upper: the tolerance);
/// per hole `hole.NAME.present` (1 or 0; lower: 1), `hole.NAME.diameter_mm`
/// (limits: nominal + its band) and `hole.NAME.position_mm` (upper: its
/// tolerance), where measured.
pub fn features(r: &Inspection) -> Vec<Feature> {
    let b = r.spec.band;
    let half_max = b.upper_mm.max(-b.lower_mm);
    let d = &r.deviation;
    let mut f = vec![
        feature("max_mm", d.max_mm, "mm", Some(b.lower_mm), Some(b.upper_mm)),
        feature("min_mm", d.min_mm, "mm", Some(b.lower_mm), Some(b.upper_mm)),
        feature(
            "mean_mm",
            d.mean_mm,
            "mm",
            Some(b.lower_mm),
            Some(b.upper_mm),
        ),
        feature("p95_abs_mm", d.p95_abs_mm, "mm", None, Some(half_max)),
        // The filtered deviations defects are found on (the verdict's basis;
        // the raw extremes above are single noisy points).
        feature(
            "filtered_min_mm",
            r.filtered_deviation.min_mm,
            "mm",
            Some(b.lower_mm),
            Some(b.upper_mm),
        ),
        feature(
            "filtered_max_mm",
            r.filtered_deviation.max_mm,
            "mm",
            Some(b.lower_mm),
            Some(b.upper_mm),
        ),
        feature("in_tolerance_share", d.in_tolerance_share, "1", None, None),
        feature("robust_sigma_mm", d.robust_sigma_mm, "mm", None, None),
        feature("alignment_rms_mm", r.alignment.rms_mm, "mm", None, None),
        feature("overlap", r.alignment.overlap, "1", None, None),
        feature("coverage", r.coverage.reference_share, "1", None, None),
        feature("defects", r.defects.len() as f64, "1", None, None),
    ];
    for g in &r.regions {
        if let Some(m) = g.max_abs_mm {
            let h = g.band.upper_mm.max(-g.band.lower_mm);
            f.push(feature(
                &format!("region.{}.max_abs_mm", g.name),
                m,
                "mm",
                None,
                Some(h),
            ));
        }
        if let Some(c) = g.coverage {
            f.push(feature(
                &format!("region.{}.coverage", g.name),
                c,
                "1",
                g.min_coverage,
                None,
            ));
        }
        if let Some(fl) = g.flatness_mm {
            f.push(feature(
                &format!("region.{}.flatness_mm", g.name),
                fl,
                "mm",
                None,
                g.flatness_tolerance_mm,
            ));
        }
    }
    for h in &r.features {
        if let Some(p) = h.measured.present {
            f.push(feature(
                &format!("hole.{}.present", h.name),
                if p { 1.0 } else { 0.0 },
                "1",
                Some(1.0),
                None,
            ));
        }
        if let Some(d) = h.measured.diameter_mm {
            f.push(feature(
                &format!("hole.{}.diameter_mm", h.name),
                d,
                "mm",
                Some(h.nominal_diameter_mm + h.diameter_band.lower_mm),
                Some(h.nominal_diameter_mm + h.diameter_band.upper_mm),
            ));
        }
        if let Some(p) = h.measured.position_mm {
            f.push(feature(
                &format!("hole.{}.position_mm", h.name),
                p,
                "mm",
                None,
                h.position_tolerance_mm,
            ));
        }
    }
    f.retain(|x| x.value.is_finite());
    f
}

impl PartRecord {
    /// The record of an inspection. `report_dir` is where its files went
    /// (None: not written); the files listed are those of
    /// [`inspect::output::OUTPUT_FILES`] present there.
    pub fn from_inspection(
        r: &Inspection,
        scan_id: &str,
        run_id: &str,
        inspected_at: DateTime<Utc>,
        scan_path: &str,
        reference: &str,
        report_dir: Option<&std::path::Path>,
    ) -> PartRecord {
        let files = report_dir
            .map(|d| {
                inspect::output::OUTPUT_FILES
                    .iter()
                    .map(|n| (n.to_string(), d.join(n)))
                    .filter(|(_, p)| p.is_file())
                    .map(|(n, p)| (n, p.display().to_string()))
                    .collect()
            })
            .unwrap_or_default();
        PartRecord {
            scan_id: scan_id.into(),
            run_id: run_id.into(),
            inspected_at,
            verdict: r.verdict.to_string().to_lowercase(),
            reason: r.reason.clone(),
            reference: reference.into(),
            scan_path: scan_path.into(),
            report_dir: report_dir
                .map(|d| d.display().to_string())
                .unwrap_or_default(),
            features: features(r),
            defects: r
                .defects
                .iter()
                .map(|d| DefectRow {
                    decision: format!("{:?}", d.decision).to_lowercase(),
                    sign: d.sign as i64,
                    centre_reference_m: d.centre_reference_m,
                    peak_mm: d.peak_mm,
                    area_mm2: d.area_mm2,
                    region: d.region.clone(),
                })
                .collect(),
            files,
            inspection_json: serde_json::to_string(r).unwrap_or_default(),
        }
    }

    /// The record of a part that could not be inspected (aborted scan, no
    /// rig, no alignment): verdict `uncertain` with the reason, no features,
    /// so it counts in the parts and their verdicts but in no feature's SPC.
    pub fn not_inspected(
        scan_id: &str,
        run_id: &str,
        inspected_at: DateTime<Utc>,
        reference: &str,
        reason: &str,
    ) -> PartRecord {
        PartRecord {
            scan_id: scan_id.into(),
            run_id: run_id.into(),
            inspected_at,
            verdict: "uncertain".into(),
            reason: reason.into(),
            reference: reference.into(),
            scan_path: String::new(),
            report_dir: String::new(),
            features: Vec::new(),
            defects: Vec::new(),
            files: Vec::new(),
            inspection_json: String::new(),
        }
    }

    /// The value of a feature, if recorded.
    pub fn feature(&self, name: &str) -> Option<f64> {
        self.features
            .iter()
            .find(|f| f.name == name)
            .map(|f| f.value)
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;
    use inspect::synthetic::{ortho_scan, plate_with_hole};

    fn hole_features(part: &scan::scene::Mesh) -> Vec<Feature> {
        let plate = plate_with_hole(0.06, 0.04, 0.005, 0.01, 128);
        let reference = inspect::reference::Reference::from_mesh(plate).unwrap();
        let spec = inspect::spec::Spec::parse(
            "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nholes:\n  - {name: bore, centre: [30, 20, 5], \
             diameter: 10, diameter_tolerance: {minus: 0.5, plus: 0.4}, position_tolerance: 1}\n",
        )
        .unwrap();
        let scan = ortho_scan(part, nalgebra::Vector3::new(0.3, 0.4, -1.0), 2e-4);
        let opt = inspect::InspectOptions {
            reference_from_scan_guess: Some(nalgebra::Isometry3::identity()),
            ..Default::default()
        };
        let (r, _) = inspect::inspect(&scan, &reference, &spec, &opt).unwrap();
        features(&r)
            .into_iter()
            .filter(|f| f.name.starts_with("hole."))
            .collect()
    }

    #[test]
    fn a_holes_figures_are_features_with_the_specs_limits() {
        let f = hole_features(&plate_with_hole(0.06, 0.04, 0.005, 0.01, 128));
        let names: Vec<&str> = f.iter().map(|x| x.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "hole.bore.present",
                "hole.bore.diameter_mm",
                "hole.bore.position_mm"
            ]
        );
        assert_eq!((f[0].value, f[0].lsl, f[0].usl), (1.0, Some(1.0), None));
        // Limits: nominal 10 mm with its band [-0.5, +0.4].
        assert_eq!((f[1].lsl, f[1].usl), (Some(9.5), Some(10.4)));
        assert!((f[1].value - 10.0).abs() < 0.7, "{:?}", f[1]);
        assert_eq!((f[2].lsl, f[2].usl), (None, Some(1.0)));
        // Capped: present 0, and nothing measured beyond that.
        let capped =
            inspect::defect::Defect::parse("missing_hole:centre_mm=30,20,5,diameter_mm=10")
                .unwrap()
                .apply(&plate_with_hole(0.06, 0.04, 0.005, 0.01, 128));
        let f = hole_features(&capped);
        assert_eq!(f.len(), 1, "{f:?}");
        assert_eq!((f[0].name.as_str(), f[0].value), ("hole.bore.present", 0.0));
    }
}
