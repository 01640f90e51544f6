//! Line (stripe) detection: the sub-pixel centre of the projected line in each
//! image row.

mod detect;

pub use detect::{detect_rows, DetectParams, RowCentre};
