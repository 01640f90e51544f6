//! LineMatch inspection against CAD, without DDS.
//!
//! | module | role |
//! |---|---|
//! | [`reference`] | load the CAD (STL/PLY/OBJ), unit given or detected; signed closest points (parry BVH) |
//! | [`basis`] | an orthonormal basis of the plane normal to a direction |
//! | [`align`] | coarse starts (pose guess or many rotations), point-to-plane ICP, Tukey kernel, trimming |
//! | [`region_map`] | which spec region a point is in: boxes, CAD face groups, mask meshes |
//! | [`rps`] | RPS (3-2-1) alignment on datum regions after the best fit |
//! | [`deviation`] | signed deviation of every scan point, statistics |
//! | [`spec_file`] | the spec file as written (serde structs, unknown fields refused) |
//! | [`spec`] | the tolerance spec (YAML): bands, regions, critical coverage, decision rule |
//! | [`filter`] | moving-average filter of the deviations before defect detection |
//! | [`defects`] | connected out-of-tolerance regions on the scan mesh |
//! | [`flatness`] | a region's flatness (least-squares plane, residual range) |
//! | [`hole`] | a hole's presence, diameter and true position from its rim |
//! | [`coverage`] | share of the reference surface measured |
//! | [`verdict`] | pass / fail / uncertain (ISO 14253-1 guard bands) |
//! | [`inspection`] | all of the above in order: [`inspection::inspect`] |
//! | [`output`] | `inspection.json`, `deviation.ply`, `report.md`, `report.html` |
//! | [`histogram`] | the deviation histogram (SVG, tolerance band marked) |
//! | [`render`] | the deviation map picture (orthographic, z-buffered PNG) |
//! | [`report_html`] | the supervisor's self-contained HTML page |
//! | [`defect`] | simulated dents and bumps for tests, and [`defect::Defect`], any `--defect` |
//! | [`scale_error`] | a simulated scale error (shrinkage) of the whole part |
//! | [`missing_hole`] | a simulated missing hole (the bore capped) |
//! | [`bend`] | a simulated bent flange (vertices rotated about a hinge) |
//! | [`synthetic`] | parts and scans with answers known by construction |

pub mod align;
pub mod basis;
pub mod bend;
pub mod coverage;
pub mod defect;
mod defect_spec;
pub mod defects;
pub mod deviation;
mod error;
pub mod filter;
pub mod flatness;
pub mod histogram;
pub mod hole;
pub mod inspection;
pub mod missing_hole;
pub mod output;
pub mod reference;
pub mod region_map;
pub mod render;
pub mod report_html;
pub mod rps;
pub mod scale_error;
pub mod spec;
pub mod spec_file;
pub mod synthetic;
pub mod verdict;

pub use error::{Error, Result};
pub use inspection::{inspect, InspectOptions, Inspection};
