//! The tolerance spec file as written (YAML, parsed strictly: unknown fields
//! are errors), before [`crate::spec::Spec::parse`] validates it and converts
//! it to millimetres and metres. The format is documented in [`crate::spec`].

use serde::{Deserialize, Serialize};

use crate::spec::DecisionRule;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Units {
    Mm,
    M,
}

impl Units {
    pub(crate) fn mm(self) -> f64 {
        match self {
            Units::Mm => 1.0,
            Units::M => 1000.0,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BandFile {
    pub minus: f64,
    pub plus: f64,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxFile {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FacesFile {
    pub seed: [f64; 3],
    /// Neighbouring faces join across edges whose dihedral angle is at most
    /// this, degrees (default 10).
    #[serde(default)]
    pub max_angle: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionFile {
    pub name: String,
    #[serde(rename = "box", default)]
    pub bounds: Option<BoxFile>,
    #[serde(default)]
    pub faces: Option<FacesFile>,
    /// A mesh file (STL, PLY, OBJ) in reference coordinates and `units`,
    /// relative to the spec file's folder.
    #[serde(default)]
    pub mask: Option<std::path::PathBuf>,
    #[serde(default)]
    pub mask_distance: Option<f64>,
    #[serde(default)]
    pub tolerance: Option<BandFile>,
    #[serde(default)]
    pub critical: bool,
    #[serde(default)]
    pub min_coverage: Option<f64>,
    /// Flatness tolerance of the region's points (GD&T-lite), in `units`.
    #[serde(default)]
    pub flatness: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HoleFile {
    pub name: String,
    pub centre: [f64; 3],
    #[serde(default)]
    pub axis: Option<[f64; 3]>,
    pub diameter: f64,
    pub diameter_tolerance: BandFile,
    #[serde(default)]
    pub position_tolerance: Option<f64>,
}

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlignmentFile {
    pub datums: Vec<String>,
}

/// The file as written.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpecFile {
    pub units: Units,
    pub tolerance: BandFile,
    #[serde(default)]
    pub decision_rule: DecisionRule,
    #[serde(default)]
    pub uncertainty: Option<f64>,
    #[serde(default)]
    pub min_defect_area: Option<f64>,
    #[serde(default)]
    pub coverage_radius: Option<f64>,
    #[serde(default)]
    pub filter_radius: Option<f64>,
    #[serde(default)]
    pub regions: Vec<RegionFile>,
    #[serde(default)]
    pub holes: Vec<HoleFile>,
    #[serde(default)]
    pub alignment: Option<AlignmentFile>,
}
