//! The calibration board: a printed chessboard, read from a small YAML file.
//!
//! Board frame: origin at the outer top-left corner of the square grid, x along the
//! `squares_x` direction, y along `squares_y`, z into the board (away from a camera
//! that sees its printed face), metres. Square `(a, b)` (column, row) is black when
//! `a + b` is even. The inner corners — where four squares meet — are the features:
//! corner `(i, j)`, `0 ≤ i < squares_x − 1`, `0 ≤ j < squares_y − 1`, lies at
//! `((i + 1) s, (j + 1) s, 0)` and has index `j (squares_x − 1) + i`.

use std::path::Path;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Reflectance of the printed black squares (matte toner).
pub const BLACK_ALBEDO: f64 = 0.05;
/// Reflectance of the white squares and the margin (matte paper).
pub const WHITE_ALBEDO: f64 = 0.85;
/// Reflectance of what is around the board (a grey fixture in the board's plane).
pub const SURROUND_ALBEDO: f64 = 0.25;

/// Chessboard geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Board {
    /// Squares along the board's x axis.
    pub squares_x: u32,
    /// Squares along the board's y axis.
    pub squares_y: u32,
    /// Side of one square, millimetres.
    pub square_size_mm: f64,
    /// White margin around the square grid, millimetres.
    #[serde(default = "default_margin_mm")]
    pub margin_mm: f64,
}

fn default_margin_mm() -> f64 {
    10.0
}

impl Board {
    /// The default board: 9×6 squares of 20 mm, 10 mm margin
    /// (`calib/boards/chessboard_9x6_20mm.yaml`).
    pub fn standard() -> Board {
        Board {
            squares_x: 9,
            squares_y: 6,
            square_size_mm: 20.0,
            margin_mm: 10.0,
        }
    }

    /// Checks the geometry; the error names the field and the reason.
    pub fn validate(&self) -> Result<()> {
        for (field, n) in [("squares_x", self.squares_x), ("squares_y", self.squares_y)] {
            if !(3..=60).contains(&n) {
                return Err(Error::invalid(
                    format!("board `{field}`"),
                    format!("must be 3–60 squares, got {n}"),
                ));
            }
        }
        if (self.squares_x + self.squares_y).is_multiple_of(2) {
            return Err(Error::invalid(
                "board `squares_x`/`squares_y`",
                format!(
                    "{}×{} squares: one count must be even and the other odd, or the board looks \
                     the same turned by 180° and its corners cannot be numbered",
                    self.squares_x, self.squares_y
                ),
            ));
        }
        if !(self.square_size_mm.is_finite() && (1.0..=500.0).contains(&self.square_size_mm)) {
            return Err(Error::invalid(
                "board `square_size_mm`",
                format!("must be 1–500 mm, got {}", self.square_size_mm),
            ));
        }
        if !(self.margin_mm.is_finite()
            && self.margin_mm >= 0.25 * self.square_size_mm
            && self.margin_mm <= 500.0)
        {
            return Err(Error::invalid(
                "board `margin_mm`",
                format!(
                    "must be at least a quarter square ({} mm) and at most 500 mm, got {} \
                     (the outer squares' corners need white around them)",
                    0.25 * self.square_size_mm,
                    self.margin_mm
                ),
            ));
        }
        Ok(())
    }

    /// Inner corners along x.
    pub fn corners_x(&self) -> usize {
        self.squares_x as usize - 1
    }

    /// Inner corners along y.
    pub fn corners_y(&self) -> usize {
        self.squares_y as usize - 1
    }

    /// Number of inner corners.
    pub fn num_corners(&self) -> usize {
        self.corners_x() * self.corners_y()
    }

    /// Side of one square, metres.
    pub fn square_m(&self) -> f64 {
        self.square_size_mm * 1e-3
    }

    /// Inner corner `index` in the board frame, metres.
    pub fn corner_board_m(&self, index: usize) -> Point3<f64> {
        let (i, j) = (index % self.corners_x(), index / self.corners_x());
        let s = self.square_m();
        Point3::new((i + 1) as f64 * s, (j + 1) as f64 * s, 0.0)
    }

    /// The centre of the square grid in the board frame, metres.
    pub fn centre_board_m(&self) -> Point3<f64> {
        let s = self.square_m();
        Point3::new(
            f64::from(self.squares_x) * s / 2.0,
            f64::from(self.squares_y) * s / 2.0,
            0.0,
        )
    }

    /// Reflectance at a board-frame point `(x, y)` (metres) of the board plane.
    pub fn albedo(&self, x_m: f64, y_m: f64) -> f64 {
        let s = self.square_m();
        let m = self.margin_mm * 1e-3;
        let (w, h) = (f64::from(self.squares_x) * s, f64::from(self.squares_y) * s);
        if x_m < -m || y_m < -m || x_m > w + m || y_m > h + m {
            return SURROUND_ALBEDO;
        }
        if x_m < 0.0 || y_m < 0.0 || x_m >= w || y_m >= h {
            return WHITE_ALBEDO;
        }
        let (a, b) = ((x_m / s).floor() as i64, (y_m / s).floor() as i64);
        if (a + b) % 2 == 0 {
            BLACK_ALBEDO
        } else {
            WHITE_ALBEDO
        }
    }

    /// Serialises the board to YAML.
    pub fn to_yaml(&self) -> String {
        serde_yaml_ng::to_string(self).unwrap_or_default()
    }
}

/// Parses and validates board YAML; `path` is only used in error messages.
pub fn parse_board(text: &str, path: &Path) -> Result<Board> {
    let board: Board = serde_yaml_ng::from_str(text).map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        reason: format!(
            "not a board file ({e}); expected squares_x, squares_y, square_size_mm [, margin_mm]"
        ),
    })?;
    board.validate().map_err(|e| Error::Parse {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    Ok(board)
}

/// Reads and validates a board file.
pub fn load_board(path: &Path) -> Result<Board> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    parse_board(&text, path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Board> {
        parse_board(s, Path::new("b.yaml"))
    }

    #[test]
    fn a_valid_board_parses_and_numbers_its_corners() {
        let b = parse("squares_x: 9\nsquares_y: 6\nsquare_size_mm: 20\n").unwrap();
        assert_eq!(b.num_corners(), 8 * 5);
        assert_eq!(b.margin_mm, 10.0);
        // Corner 9 = (1, 1): two squares in along both axes... one plus one.
        let p = b.corner_board_m(9);
        assert!((p.x - 0.04).abs() < 1e-12 && (p.y - 0.04).abs() < 1e-12);
        // Square (0, 0) is black, (1, 0) white, the margin white, beyond it the surround.
        assert_eq!(b.albedo(0.01, 0.01), BLACK_ALBEDO);
        assert_eq!(b.albedo(0.03, 0.01), WHITE_ALBEDO);
        assert_eq!(b.albedo(-0.005, 0.01), WHITE_ALBEDO);
        assert_eq!(b.albedo(-0.02, 0.01), SURROUND_ALBEDO);
    }

    #[test]
    fn bad_boards_are_refused_naming_the_field() {
        let e = parse("squares_x: 8\nsquares_y: 6\nsquare_size_mm: 20\n").unwrap_err();
        assert!(e.to_string().contains("180°"), "{e}");
        let e = parse("squares_x: 2\nsquares_y: 5\nsquare_size_mm: 20\n").unwrap_err();
        assert!(e.to_string().contains("squares_x"), "{e}");
        let e = parse("squares_x: 9\nsquares_y: 6\nsquare_size_mm: -1\n").unwrap_err();
        assert!(e.to_string().contains("square_size_mm"), "{e}");
        let e =
            parse("squares_x: 9\nsquares_y: 6\nsquare_size_mm: 20\nmargin_mm: 1\n").unwrap_err();
        assert!(e.to_string().contains("margin_mm"), "{e}");
        let e = parse("squares_x: 9\nsquares_y: 6\nsquare: 20\n").unwrap_err();
        assert!(e.to_string().contains("b.yaml"), "{e}");
    }

    #[test]
    fn the_shipped_board_file_is_the_standard_board() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("boards/chessboard_9x6_20mm.yaml");
        assert_eq!(load_board(&path).unwrap(), Board::standard());
    }
}
