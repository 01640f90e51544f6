//! The tolerance spec (YAML): units, a global band, per-region bands (a box in
//! reference coordinates, a group of CAD faces, or a mask mesh), critical
//! regions with a minimum coverage, and the decision rule. Parsed strictly (unknown fields are errors) and validated
//! with errors that name the field.
//!
//! ```yaml
//! units: mm                   # mm | m: every length below (areas in units²)
//! tolerance: {minus: 0.1, plus: 0.1}   # deviation must lie in [-minus, +plus]
//! decision_rule: guard_banded # simple (default) | guard_banded
//! uncertainty: 0.02           # expanded measurement uncertainty U (k = 2)
//! min_defect_area: 4          # out-of-tolerance regions smaller than this are ignored
//! coverage_radius: 2          # a reference point is covered with a scan point this near
//! filter_radius: 3            # defects are found on deviations averaged over this radius (0 = raw)
//! regions:                    # first listed region containing a point sets its band
//!   - name: step
//!     box: {min: [25, -1, 10], max: [35, 41, 31]}   # or faces: or mask: (one of the three)
//!     tolerance: {minus: 0.05, plus: 0.05}   # optional, default the global band
//!     critical: true          # needs min_coverage
//!     min_coverage: 0.8       # share of the region's reference area
//!   - name: upper_top
//!     faces: {seed: [15, 20, 30], max_angle: 10}   # the CAD face at the seed, and its neighbours within 10°
//!   - name: pocket
//!     mask: pocket.stl        # a mesh in reference coordinates and `units`, beside the spec file
//!     mask_distance: 1        # points within this of the mask's surface (default 1 mm)
//! alignment:                  # optional: RPS (3-2-1) on datum regions after the best fit
//!   datums: [step]            # region names: primary, then secondary, tertiary (inspect::rps)
//! holes:                      # cylindrical holes (GD&T-lite, see inspect::hole)
//!   - name: bore
//!     centre: [30, 20, 5]     # on the axis, in the entry face
//!     axis: [0, 0, 1]         # optional (default +z): out of the material
//!     diameter: 10
//!     diameter_tolerance: {minus: 0.1, plus: 0.1}
//!     position_tolerance: 0.2 # optional: true position ⌖, a diameter
//! ```

use std::path::Path;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::hole::HoleGeometry;
pub use crate::spec_file::{
    AlignmentFile, BandFile, BoxFile, FacesFile, HoleFile, RegionFile, SpecFile, Units,
};
use crate::{Error, Result};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DecisionRule {
    /// Accept within the band, reject beyond it (uncertainty ignored).
    #[default]
    Simple,
    /// ISO 14253-1: conformance proven within the band shrunk by U,
    /// non-conformance beyond the band grown by U, uncertain between.
    GuardBanded,
}

/// A tolerance band in millimetres: deviation ∈ [lower_mm, upper_mm].
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Band {
    pub lower_mm: f64,
    pub upper_mm: f64,
}

impl Band {
    /// ±`mm`.
    pub fn symmetric(mm: f64) -> Band {
        Band {
            lower_mm: -mm,
            upper_mm: mm,
        }
    }
    pub fn contains(&self, d: f64) -> bool {
        d >= self.lower_mm && d <= self.upper_mm
    }
    /// Half the band's width.
    pub fn half_width_mm(&self) -> f64 {
        0.5 * (self.upper_mm - self.lower_mm)
    }
}

/// Default dihedral angle a face group grows across, degrees.
pub const DEFAULT_FACE_ANGLE_DEG: f64 = 10.0;

/// Default thickness of a mask region about its mesh, mm.
pub const DEFAULT_MASK_DISTANCE_MM: f64 = 1.0;

/// Where a region is, in reference coordinates (metres).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RegionShape {
    /// An axis-aligned box.
    Box { min_m: [f64; 3], max_m: [f64; 3] },
    /// The CAD triangles connected to the one nearest `seed_m` across edges
    /// whose dihedral angle is at most `max_angle_deg` (a face, or a smooth
    /// patch); a point belongs when its closest CAD triangle does
    /// ([`crate::region_map`]).
    Faces {
        seed_m: [f64; 3],
        max_angle_deg: f64,
    },
    /// Points within `distance_m` of a mask mesh's surface.
    Mask {
        path: std::path::PathBuf,
        distance_m: f64,
        #[serde(skip)]
        mesh: std::sync::Arc<scan::scene::Mesh>,
    },
}

/// A region of the spec.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Region {
    pub name: String,
    pub shape: RegionShape,
    pub band: Band,
    pub critical: bool,
    pub min_coverage: Option<f64>,
    /// Flatness tolerance, mm: the region's points must lie within it of their
    /// least-squares plane ([`crate::flatness`]).
    pub flatness_mm: Option<f64>,
}

/// A hole to check: its nominal geometry (reference frame, metres; axis unit),
/// the band of its diameter's deviation from nominal, and its true-position
/// tolerance (a diameter), mm.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HoleSpec {
    pub name: String,
    pub geometry: HoleGeometry,
    pub diameter_band: Band,
    pub position_tolerance_mm: Option<f64>,
}

/// A validated spec, lengths in millimetres, boxes in metres.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Spec {
    pub band: Band,
    pub rule: DecisionRule,
    /// Expanded uncertainty U, mm (0 with the simple rule when not given).
    pub uncertainty_mm: f64,
    pub min_defect_area_mm2: f64,
    /// `None`: derived from the scan's point spacing.
    pub coverage_radius_mm: Option<f64>,
    /// Radius of the deviation filter before defect detection, mm (0: none;
    /// `None`: derived from the scan's point spacing).
    pub filter_radius_mm: Option<f64>,
    pub regions: Vec<Region>,
    pub holes: Vec<HoleSpec>,
    /// RPS datums: indices into `regions`, primary first (empty: best fit only).
    pub datums: Vec<usize>,
}

/// Default minimum defect area, mm².
pub const DEFAULT_MIN_DEFECT_AREA_MM2: f64 = 4.0;

impl Spec {
    /// A global ±`tolerance_mm` band, simple rule, defaults elsewhere.
    pub fn symmetric(tolerance_mm: f64) -> Result<Spec> {
        if !(tolerance_mm.is_finite() && tolerance_mm > 0.0) {
            return Err(Error::invalid(
                "--tolerance",
                format!("must be a positive number of millimetres, got {tolerance_mm}"),
            ));
        }
        Ok(Spec {
            band: Band::symmetric(tolerance_mm),
            rule: DecisionRule::Simple,
            uncertainty_mm: 0.0,
            min_defect_area_mm2: DEFAULT_MIN_DEFECT_AREA_MM2,
            coverage_radius_mm: None,
            filter_radius_mm: None,
            regions: Vec::new(),
            holes: Vec::new(),
            datums: Vec::new(),
        })
    }

    /// Loads and validates a spec file (mask meshes relative to its folder).
    pub fn load(path: &Path) -> Result<Spec> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Spec {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        Spec::parse_in(&text, dir).map_err(|reason| Error::Spec {
            path: path.to_path_buf(),
            reason,
        })
    }

    /// Parses and validates spec YAML; the error names the field.
    ///
    /// ```
    /// let s = inspect::spec::Spec::parse("units: m\ntolerance: {minus: 0.0002, plus: 0.0001}\n").unwrap();
    /// assert_eq!((s.band.lower_mm, s.band.upper_mm), (-0.2, 0.1));
    /// let e = inspect::spec::Spec::parse("units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ncolour: red\n").unwrap_err();
    /// assert!(e.contains("colour"), "{e}");
    /// ```
    pub fn parse(text: &str) -> std::result::Result<Spec, String> {
        Spec::parse_in(text, Path::new("."))
    }

    /// [`Spec::parse`], mask meshes relative to `dir`.
    pub fn parse_in(text: &str, dir: &Path) -> std::result::Result<Spec, String> {
        let f: SpecFile = serde_yaml_ng::from_str(text).map_err(|e| e.to_string())?;
        let u = f.units.mm();
        let band = |b: &BandFile, field: &str| -> std::result::Result<Band, String> {
            for (name, v) in [("minus", b.minus), ("plus", b.plus)] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(format!(
                        "field `{field}.{name}`: must be a finite number ≥ 0 (the band is [-minus, +plus]), got {v}"
                    ));
                }
            }
            if b.minus + b.plus <= 0.0 {
                return Err(format!("field `{field}`: the band has zero width"));
            }
            Ok(Band {
                lower_mm: -b.minus * u,
                upper_mm: b.plus * u,
            })
        };
        let positive = |v: Option<f64>, field: &str| -> std::result::Result<Option<f64>, String> {
            match v {
                Some(x) if !(x.is_finite() && x > 0.0) => Err(format!(
                    "field `{field}`: must be a positive number, got {x}"
                )),
                _ => Ok(v),
            }
        };
        let global = band(&f.tolerance, "tolerance")?;
        let uncertainty = positive(f.uncertainty, "uncertainty")?;
        if f.decision_rule == DecisionRule::GuardBanded && uncertainty.is_none() {
            return Err(
                "field `uncertainty`: decision_rule guard_banded needs the expanded uncertainty U"
                    .into(),
            );
        }
        let mut regions = Vec::new();
        for (i, r) in f.regions.iter().enumerate() {
            let at = format!("regions[{i}]");
            if r.name.trim().is_empty() {
                return Err(format!("field `{at}.name`: empty"));
            }
            if f.regions[..i].iter().any(|o| o.name == r.name) {
                return Err(format!("field `{at}.name`: `{}` is used twice", r.name));
            }
            let shape = match (&r.bounds, &r.faces, &r.mask) {
                (Some(b), None, None) => {
                    if (0..3).any(|k| {
                        !(b.min[k].is_finite() && b.max[k].is_finite() && b.min[k] < b.max[k])
                    }) {
                        return Err(format!(
                            "field `{at}.box`: needs finite min < max on every axis, got min {:?} max {:?}",
                            b.min, b.max
                        ));
                    }
                    RegionShape::Box {
                        min_m: b.min.map(|v| v * u * 1e-3),
                        max_m: b.max.map(|v| v * u * 1e-3),
                    }
                }
                (None, Some(fg), None) => {
                    if !fg.seed.iter().all(|v| v.is_finite()) {
                        return Err(format!(
                            "field `{at}.faces.seed`: not finite, got {:?}",
                            fg.seed
                        ));
                    }
                    let angle = fg.max_angle.unwrap_or(DEFAULT_FACE_ANGLE_DEG);
                    if !(angle.is_finite() && (0.0..90.0).contains(&angle)) {
                        return Err(format!(
                            "field `{at}.faces.max_angle`: must be in [0, 90) degrees, got {angle}"
                        ));
                    }
                    RegionShape::Faces {
                        seed_m: fg.seed.map(|v| v * u * 1e-3),
                        max_angle_deg: angle,
                    }
                }
                (None, None, Some(file)) => {
                    let path = dir.join(file);
                    let mesh = scan::scene::load_mesh(&path, u * 1e-3)
                        .map_err(|e| format!("field `{at}.mask`: {e}"))?;
                    if mesh.triangles.is_empty() {
                        return Err(format!(
                            "field `{at}.mask`: {} has no triangles",
                            path.display()
                        ));
                    }
                    let d = positive(
                        Some(r.mask_distance.unwrap_or(DEFAULT_MASK_DISTANCE_MM / u)),
                        &format!("{at}.mask_distance"),
                    )?
                    .unwrap_or(DEFAULT_MASK_DISTANCE_MM / u);
                    RegionShape::Mask {
                        path,
                        distance_m: d * u * 1e-3,
                        mesh: std::sync::Arc::new(mesh),
                    }
                }
                _ => {
                    return Err(format!(
                        "field `{at}`: give exactly one of `box`, `faces` or `mask`"
                    ))
                }
            };
            if r.mask_distance.is_some() && r.mask.is_none() {
                return Err(format!("field `{at}.mask_distance`: only with `mask`"));
            }
            let min_coverage = match r.min_coverage {
                Some(c) if !(0.0..=1.0).contains(&c) => {
                    return Err(format!("field `{at}.min_coverage`: must be in 0–1, got {c}"))
                }
                Some(c) => Some(c),
                None if r.critical => {
                    return Err(format!(
                        "field `{at}.min_coverage`: region `{}` is critical and needs a minimum coverage (0–1)",
                        r.name
                    ))
                }
                None => None,
            };
            regions.push(Region {
                name: r.name.clone(),
                shape,
                band: match &r.tolerance {
                    Some(t) => band(t, &format!("{at}.tolerance"))?,
                    None => global,
                },
                critical: r.critical,
                min_coverage,
                flatness_mm: positive(r.flatness, &format!("{at}.flatness"))?.map(|f| f * u),
            });
        }
        let mut holes = Vec::new();
        for (i, h) in f.holes.iter().enumerate() {
            let at = format!("holes[{i}]");
            if h.name.trim().is_empty() {
                return Err(format!("field `{at}.name`: empty"));
            }
            if f.holes[..i].iter().any(|o| o.name == h.name) {
                return Err(format!("field `{at}.name`: `{}` is used twice", h.name));
            }
            if !h.centre.iter().all(|v| v.is_finite()) {
                return Err(format!(
                    "field `{at}.centre`: not finite, got {:?}",
                    h.centre
                ));
            }
            let axis = nalgebra::Vector3::from(h.axis.unwrap_or([0.0, 0.0, 1.0]));
            let Some(axis) = axis
                .iter()
                .all(|v| v.is_finite())
                .then(|| axis.try_normalize(1e-12))
                .flatten()
            else {
                return Err(format!(
                    "field `{at}.axis`: needs a finite non-zero direction, got {:?}",
                    h.axis
                ));
            };
            let diameter = positive(Some(h.diameter), &format!("{at}.diameter"))?.unwrap_or(0.0);
            let diameter_band = band(&h.diameter_tolerance, &format!("{at}.diameter_tolerance"))?;
            if diameter_band.lower_mm <= -diameter * u {
                return Err(format!(
                    "field `{at}.diameter_tolerance.minus`: reaches a diameter ≤ 0"
                ));
            }
            holes.push(HoleSpec {
                name: h.name.clone(),
                geometry: HoleGeometry {
                    centre_m: Point3::from(h.centre.map(|v| v * u * 1e-3)),
                    axis,
                    diameter_mm: diameter * u,
                },
                diameter_band,
                position_tolerance_mm: positive(
                    h.position_tolerance,
                    &format!("{at}.position_tolerance"),
                )?
                .map(|t| t * u),
            });
        }
        let mut datums = Vec::new();
        if let Some(a) = &f.alignment {
            if a.datums.is_empty() || a.datums.len() > 3 {
                return Err(format!(
                    "field `alignment.datums`: needs 1 to 3 region names (primary, secondary, tertiary), got {}",
                    a.datums.len()
                ));
            }
            for (i, name) in a.datums.iter().enumerate() {
                let Some(k) = regions.iter().position(|r| &r.name == name) else {
                    return Err(format!(
                        "field `alignment.datums[{i}]`: no region is named `{name}`"
                    ));
                };
                if datums.contains(&k) {
                    return Err(format!(
                        "field `alignment.datums[{i}]`: `{name}` is given twice"
                    ));
                }
                datums.push(k);
            }
        }
        Ok(Spec {
            band: global,
            rule: f.decision_rule,
            uncertainty_mm: uncertainty.unwrap_or(0.0) * u,
            min_defect_area_mm2: positive(f.min_defect_area, "min_defect_area")?
                .map_or(DEFAULT_MIN_DEFECT_AREA_MM2, |a| a * u * u),
            coverage_radius_mm: positive(f.coverage_radius, "coverage_radius")?.map(|r| r * u),
            filter_radius_mm: match f.filter_radius {
                Some(r) if !(r.is_finite() && r >= 0.0) => {
                    return Err(format!(
                        "field `filter_radius`: must be a number ≥ 0, got {r}"
                    ))
                }
                r => r.map(|r| r * u),
            },
            regions,
            holes,
            datums,
        })
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    const FULL: &str = "units: mm\ntolerance: {minus: 0.1, plus: 0.2}\ndecision_rule: guard_banded\n\
        uncertainty: 0.02\nmin_defect_area: 6\nregions:\n  - name: step\n    box: {min: [25, -1, 10], max: [35, 41, 31]}\n\
        \x20   tolerance: {minus: 0.05, plus: 0.05}\n    critical: true\n    min_coverage: 0.8\n";

    #[test]
    fn a_full_spec_parses_into_millimetres_and_metres() {
        let s = Spec::parse(FULL).unwrap();
        assert_eq!(
            s.band,
            Band {
                lower_mm: -0.1,
                upper_mm: 0.2
            }
        );
        assert_eq!(s.rule, DecisionRule::GuardBanded);
        assert_eq!(s.uncertainty_mm, 0.02);
        assert_eq!(s.min_defect_area_mm2, 6.0);
        let r = &s.regions[0];
        assert_eq!(
            r.shape,
            RegionShape::Box {
                min_m: [0.025, -0.001, 0.01],
                max_m: [0.035, 0.041, 0.031]
            }
        );
        assert_eq!(r.band, Band::symmetric(0.05));
    }

    /// A hole whose `diameter_tolerance` has an unknown key (`extra`).
    const HOLE: &str = "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nholes:\n  - {name: bore, centre: [30, 20, 5], \
        diameter: 10, diameter_tolerance: {minus: 0.1, plus: 0.1, extra: 1}}\n";

    #[test]
    fn a_hole_parses_into_millimetres_and_a_unit_axis() {
        let s = Spec::parse(&HOLE.replace(", extra: 1", "").replace(
            "diameter: 10,",
            "diameter: 10, axis: [0, 0, 2], position_tolerance: 0.2,",
        ))
        .unwrap();
        let h = &s.holes[0];
        assert_eq!(h.geometry.centre_m, Point3::new(0.03, 0.02, 0.005));
        assert_eq!(h.geometry.axis, nalgebra::Vector3::z());
        assert_eq!(h.geometry.diameter_mm, 10.0);
        assert_eq!(h.diameter_band, Band::symmetric(0.1));
        assert_eq!(h.position_tolerance_mm, Some(0.2));
    }

    #[test]
    fn broken_specs_name_their_field() {
        let cases = [
            ("units: inch\ntolerance: {minus: 0.1, plus: 0.1}\n", "units"),
            ("units: mm\n", "tolerance"),
            (
                "units: mm\ntolerance: {minus: -0.1, plus: 0.1}\n",
                "tolerance.minus",
            ),
            (
                "units: mm\ntolerance: {minus: 0.1, plus: 0.1, extra: 1}\n",
                "extra",
            ),
            (
                "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ndecision_rule: guard_banded\n",
                "uncertainty",
            ),
            (
                "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\ndecision_rule: maybe\n",
                "decision_rule",
            ),
            (
                &FULL.replace("min_coverage: 0.8", "min_coverage: 1.5"),
                "regions[0].min_coverage",
            ),
            (
                &FULL.replace("    min_coverage: 0.8\n", ""),
                "regions[0].min_coverage",
            ),
            (&FULL.replace("max: [35", "max: [20"), "regions[0].box"),
            (
                &FULL.replace(
                    "box: {min: [25, -1, 10], max: [35, 41, 31]}",
                    "faces: {seed: [1, 2, 3]}\n    box: {min: [0, 0, 0], max: [1, 1, 1]}",
                ),
                "exactly one of",
            ),
            (
                &FULL.replace(
                    "box: {min: [25, -1, 10], max: [35, 41, 31]}",
                    "faces: {seed: [1, 2, 3], max_angle: 95}",
                ),
                "regions[0].faces.max_angle",
            ),
            (
                &FULL.replace(
                    "box: {min: [25, -1, 10], max: [35, 41, 31]}",
                    "mask: no_such_mask.stl",
                ),
                "regions[0].mask",
            ),
            (
                &FULL.replace(
                    "tolerance: {minus: 0.05",
                    "mask_distance: 2\n    tolerance: {minus: 0.05",
                ),
                "regions[0].mask_distance",
            ),
            ("units: mm\ntolerance: [0.1]\n", "tolerance"),
            (
                "units: mm\ntolerance: {minus: 0.1, plus: 0.1}\nfilter_radius: -1\n",
                "filter_radius",
            ),
            ("units: mm\ntolerance: {minus: 0.1, plus: 0.1\n", "line"),
            (HOLE, "extra"),
            (
                &format!("{FULL}alignment: {{datums: [side]}}\n"),
                "alignment.datums[0]",
            ),
            (
                &format!("{FULL}alignment: {{datums: [step, step]}}\n"),
                "alignment.datums[1]",
            ),
            (
                &format!("{FULL}alignment: {{datums: []}}\n"),
                "alignment.datums",
            ),
            (
                &HOLE
                    .replace(", extra: 1", "")
                    .replace("diameter: 10", "diameter: -1"),
                "holes[0].diameter",
            ),
            (
                &HOLE
                    .replace(", extra: 1", "")
                    .replace("diameter: 10", "diameter: 10, axis: [0, 0, 0]"),
                "holes[0].axis",
            ),
            (
                &HOLE.replace(
                    "{minus: 0.1, plus: 0.1, extra: 1}",
                    "{minus: 11, plus: 0.1}",
                ),
                "holes[0].diameter_tolerance.minus",
            ),
        ];
        for (yaml, field) in cases {
            let e = Spec::parse(yaml).unwrap_err();
            assert!(e.contains(field), "`{field}` not in: {e}");
        }
    }
}
