//! The calibration board, read from a small YAML file: a printed chessboard
//! (`kind: chessboard`, the default) or a ChArUco-like board (`kind: charuco`),
//! a chessboard with a unique marker in every white square, so that a view of
//! part of the board still names its corners.
//!
//! Board frame: origin at the outer top-left corner of the square grid, x along the
//! `squares_x` direction, y along `squares_y`, z into the board (away from a camera
//! that sees its printed face), metres. Square `(a, b)` (column, row) is black when
//! `a + b` is even. The inner corners — where four squares meet — are the features:
//! corner `(i, j)`, `0 ≤ i < squares_x − 1`, `0 ≤ j < squares_y − 1`, lies at
//! `((i + 1) s, (j + 1) s, 0)` and has index `j (squares_x − 1) + i`.
//!
//! Markers (`kind: charuco`): the white squares, taken row by row (`b`, then `a`),
//! carry markers 0, 1, 2, … of [`crate::dictionary`]. Marker `k`'s square `(a, b)`
//! holds a black-bordered 6×6-cell marker of side `m = marker_size_mm`, centred in
//! the square and aligned with the board axes: its cell `(r, c)` (row along y,
//! column along x, 0–5) spans `x ∈ [a s + g + c m/6, …+ m/6)`,
//! `y ∈ [b s + g + r m/6, …)` with `g = (s − m)/2`; the outer ring of cells is
//! black and inner cell `(r, c)` shows bit `(r − 1, c − 1)` of the code (white when
//! set). The white gap `g` around the marker is at least one cell, so the marker's
//! black border never touches a black square. Each inner corner touches two white
//! squares, so two markers name it.
//!
//! ```
//! use calib::board::{parse_board, BoardKind};
//! let b = parse_board(
//!     "kind: charuco\nsquares_x: 8\nsquares_y: 6\nsquare_size_mm: 30\nmarker_size_mm: 18\n",
//!     std::path::Path::new("b.yaml"),
//! )
//! .unwrap();
//! assert_eq!(b.kind, BoardKind::Charuco);
//! assert_eq!(b.num_markers(), 24); // half of the 48 squares are white
//! // Square (1, 0) is the first white square: marker 0. Inner corner 0, at (s, s),
//! // is named by the markers of squares (1, 0) and (0, 1): 0 and 4.
//! assert_eq!(b.marker_square(0), Some((1, 0)));
//! assert_eq!(b.corner_markers(0), [0, 4]);
//! ```

use std::path::Path;

use nalgebra::Point3;
use serde::{Deserialize, Serialize};

use crate::dictionary::{bit, dictionary, MARKER_CELLS};
use crate::{Error, Result};

/// Reflectance of the printed black squares (matte toner).
pub const BLACK_ALBEDO: f64 = 0.05;
/// Reflectance of the white squares and the margin (matte paper).
pub const WHITE_ALBEDO: f64 = 0.85;
/// Reflectance of what is around the board (a grey fixture in the board's plane).
pub const SURROUND_ALBEDO: f64 = 0.25;

/// Which pattern the board carries.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BoardKind {
    /// A plain chessboard: detection needs the whole grid.
    #[default]
    Chessboard,
    /// A chessboard with a unique marker in each white square: any part counts.
    Charuco,
}

/// Board geometry.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Board {
    /// The pattern (YAML `kind`, default `chessboard`).
    #[serde(default)]
    pub kind: BoardKind,
    /// Squares along the board's x axis.
    pub squares_x: u32,
    /// Squares along the board's y axis.
    pub squares_y: u32,
    /// Side of one square, millimetres.
    pub square_size_mm: f64,
    /// White margin around the square grid, millimetres.
    #[serde(default = "default_margin_mm")]
    pub margin_mm: f64,
    /// Side of each marker including its black border, millimetres (`charuco` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub marker_size_mm: Option<f64>,
}

fn default_margin_mm() -> f64 {
    10.0
}

impl Board {
    /// The default board: 9×6 squares of 20 mm, 10 mm margin
    /// (`calib/boards/chessboard_9x6_20mm.yaml`).
    pub fn standard() -> Board {
        Board {
            kind: BoardKind::Chessboard,
            squares_x: 9,
            squares_y: 6,
            square_size_mm: 20.0,
            margin_mm: 10.0,
            marker_size_mm: None,
        }
    }

    /// The default ChArUco-like board: 9×6 squares of 30 mm with 18 mm markers,
    /// 10 mm margin (`calib/boards/charuco_9x6_30mm.yaml`). At the paper rig's half
    /// size (f ≈ 1100 px) and 0.6–0.8 m a marker cell (3 mm) is 4.1–5.5 px wide
    /// frontally.
    pub fn standard_charuco() -> Board {
        Board {
            kind: BoardKind::Charuco,
            squares_x: 9,
            squares_y: 6,
            square_size_mm: 30.0,
            margin_mm: 10.0,
            marker_size_mm: Some(18.0),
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
        if self.kind == BoardKind::Chessboard && (self.squares_x + self.squares_y).is_multiple_of(2)
        {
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
        self.validate_markers()
    }

    fn validate_markers(&self) -> Result<()> {
        let Some(m) = self.marker_size_mm else {
            return match self.kind {
                BoardKind::Chessboard => Ok(()),
                BoardKind::Charuco => Err(Error::invalid(
                    "board `marker_size_mm`",
                    "a `kind: charuco` board needs its marker side (millimetres, including the \
                     black border)",
                )),
            };
        };
        if self.kind == BoardKind::Chessboard {
            return Err(Error::invalid(
                "board `marker_size_mm`",
                "only a `kind: charuco` board has markers",
            ));
        }
        let s = self.square_size_mm;
        // Gap g = (s − m)/2 ≥ one cell m/6  ⇔  m ≤ 3s/4. Below m = s/2 the cells
        // (m/6) shrink for no gain: the gap is already half a marker.
        if !(m.is_finite() && m >= 0.5 * s && m <= 0.75 * s) {
            return Err(Error::invalid(
                "board `marker_size_mm`",
                format!(
                    "must be half to three quarters of the square ({} – {} mm), got {m}: the \
                     white gap around a marker must be at least one of its {MARKER_CELLS} cells",
                    0.5 * s,
                    0.75 * s
                ),
            ));
        }
        let codes = dictionary().len();
        if self.num_markers() > codes {
            return Err(Error::invalid(
                "board `squares_x`/`squares_y`",
                format!(
                    "{}×{} squares need {} markers, the dictionary has {codes}",
                    self.squares_x,
                    self.squares_y,
                    self.num_markers()
                ),
            ));
        }
        Ok(())
    }

    /// Number of white squares, i.e. of markers on a `charuco` board.
    pub fn num_markers(&self) -> usize {
        (self.squares_x * self.squares_y / 2) as usize
    }

    /// Square `(a, b)` of marker `id`, `None` past the last white square.
    pub fn marker_square(&self, id: usize) -> Option<(usize, usize)> {
        if id >= self.num_markers() {
            return None;
        }
        // Row b holds the white squares a ≡ b + 1 (mod 2).
        let sx = self.squares_x as usize;
        let (mut k, mut b) = (id, 0usize);
        loop {
            let first = (b + 1) % 2;
            let in_row = (sx - first).div_ceil(2);
            if k < in_row {
                return Some((first + 2 * k, b));
            }
            k -= in_row;
            b += 1;
        }
    }

    /// Marker id of white square `(a, b)`; `None` for a black square or outside.
    pub fn square_marker(&self, a: usize, b: usize) -> Option<usize> {
        let (sx, sy) = (self.squares_x as usize, self.squares_y as usize);
        if a >= sx || b >= sy || (a + b).is_multiple_of(2) {
            return None;
        }
        // White squares in the rows above: each pair of rows holds sx of them.
        let above = (b / 2) * sx + if b % 2 == 1 { sx / 2 } else { 0 };
        Some(above + a / 2)
    }

    /// The two markers that touch inner corner `index`: those of its two white
    /// neighbouring squares, lower id first.
    pub fn corner_markers(&self, index: usize) -> [usize; 2] {
        let (i, j) = (index % self.corners_x(), index / self.corners_x());
        let mut ids: Vec<usize> = [(i, j), (i + 1, j), (i, j + 1), (i + 1, j + 1)]
            .into_iter()
            .filter_map(|(a, b)| self.square_marker(a, b))
            .collect();
        ids.sort_unstable();
        [ids[0], ids[1]]
    }

    /// Side of a marker, metres (`None` on a chessboard).
    pub fn marker_m(&self) -> Option<f64> {
        self.marker_size_mm.map(|m| m * 1e-3)
    }

    /// The corners of marker `id` in the board frame, metres, in the order
    /// (min x, min y), (max x, min y), (max x, max y), (min x, max y).
    pub fn marker_corners_board_m(&self, id: usize) -> Option<[Point3<f64>; 4]> {
        let (a, b) = self.marker_square(id)?;
        let (s, m) = (self.square_m(), self.marker_m()?);
        let (x0, y0) = (a as f64 * s + 0.5 * (s - m), b as f64 * s + 0.5 * (s - m));
        Some([
            Point3::new(x0, y0, 0.0),
            Point3::new(x0 + m, y0, 0.0),
            Point3::new(x0 + m, y0 + m, 0.0),
            Point3::new(x0, y0 + m, 0.0),
        ])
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
            return BLACK_ALBEDO;
        }
        match (self.kind, self.marker_m()) {
            (BoardKind::Charuco, Some(m)) => {
                // Cell of the marker centred in this white square, if any.
                let g = 0.5 * (s - m);
                let cell = m / MARKER_CELLS as f64;
                let u = (x_m - a as f64 * s - g) / cell;
                let v = (y_m - b as f64 * s - g) / cell;
                let n = MARKER_CELLS as f64;
                if !(0.0..n).contains(&u) || !(0.0..n).contains(&v) {
                    return WHITE_ALBEDO;
                }
                let (c, r) = (u as usize, v as usize);
                let border = c == 0 || r == 0 || c == MARKER_CELLS - 1 || r == MARKER_CELLS - 1;
                let code = self
                    .square_marker(a as usize, b as usize)
                    .and_then(|id| dictionary().get(id));
                match code {
                    Some(&code) if !border && bit(code, r - 1, c - 1) => WHITE_ALBEDO,
                    Some(_) => BLACK_ALBEDO,
                    None => WHITE_ALBEDO,
                }
            }
            _ => WHITE_ALBEDO,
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
            "not a board file ({e}); expected [kind: chessboard | charuco,] squares_x, \
             squares_y, square_size_mm [, margin_mm] [, marker_size_mm (charuco)]"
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
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("boards/charuco_9x6_30mm.yaml");
        assert_eq!(load_board(&path).unwrap(), Board::standard_charuco());
    }

    #[test]
    fn a_board_without_kind_is_a_chessboard_and_round_trips() {
        let b = parse("squares_x: 9\nsquares_y: 6\nsquare_size_mm: 20\n").unwrap();
        assert_eq!(b.kind, BoardKind::Chessboard);
        assert_eq!(b.marker_size_mm, None);
        for b in [Board::standard(), Board::standard_charuco()] {
            assert_eq!(parse(&b.to_yaml()).unwrap(), b);
        }
    }

    #[test]
    fn bad_charuco_boards_are_refused_naming_the_field() {
        let base = "squares_x: 8\nsquares_y: 6\nsquare_size_mm: 30\n";
        let e = parse(&format!("kind: charuco\n{base}")).unwrap_err();
        assert!(e.to_string().contains("marker_size_mm"), "{e}");
        let e = parse("squares_x: 9\nsquares_y: 6\nsquare_size_mm: 30\nmarker_size_mm: 18\n")
            .unwrap_err();
        assert!(e.to_string().contains("only a `kind: charuco`"), "{e}");
        // 25 of 30 mm leaves a 2.5 mm gap, less than one 4.17 mm cell.
        let e = parse(&format!("kind: charuco\n{base}marker_size_mm: 25\n")).unwrap_err();
        assert!(e.to_string().contains("gap"), "{e}");
        let e = parse(&format!("kind: chequers\n{base}")).unwrap_err();
        assert!(e.to_string().contains("chequers"), "{e}");
        // More white squares than codes.
        let e = parse(
            "kind: charuco\nsquares_x: 40\nsquares_y: 40\nsquare_size_mm: 30\nmarker_size_mm: 18\n",
        )
        .unwrap_err();
        assert!(e.to_string().contains("800 markers"), "{e}");
        // An even × even charuco board is fine: the markers fix its orientation.
        assert!(parse(&format!("kind: charuco\n{base}marker_size_mm: 18\n")).is_ok());
    }

    #[test]
    fn markers_fill_the_white_squares_in_order() {
        let b = Board::standard_charuco();
        let mut seen = 0;
        for row in 0..6 {
            for col in 0..9 {
                match b.square_marker(col, row) {
                    Some(id) => {
                        // Row by row, in order, only on white squares.
                        assert_eq!(id, seen);
                        assert_eq!((col + row) % 2, 1);
                        assert_eq!(b.marker_square(id), Some((col, row)));
                        seen += 1;
                    }
                    None => assert_eq!((col + row) % 2, 0),
                }
            }
        }
        assert_eq!(seen, b.num_markers());
        assert_eq!(b.marker_square(seen), None);
        // Each inner corner's two markers are the white squares diagonal at it.
        for k in 0..b.num_corners() {
            let p = b.corner_board_m(k);
            for id in b.corner_markers(k) {
                let c = b.marker_corners_board_m(id).unwrap();
                let centre = (c[0].coords + c[2].coords) / 2.0;
                let d = (centre - p.coords).abs();
                let h = 0.5 * b.square_m();
                assert!(
                    (d.x - h).abs() < 1e-12 && (d.y - h).abs() < 1e-12,
                    "corner {k}"
                );
            }
        }
    }

    #[test]
    fn a_marker_is_printed_with_its_border_and_bits() {
        let b = Board::standard_charuco();
        // Marker 0 in square (1, 0): 30 mm square, 18 mm marker, gap 6 mm, cell 3 mm.
        let code = dictionary()[0];
        let cell = |r: usize, c: usize| {
            b.albedo(
                0.030 + 0.006 + (c as f64 + 0.5) * 0.003,
                0.006 + (r as f64 + 0.5) * 0.003,
            )
        };
        for k in 0..6 {
            for (r, c) in [(0, k), (5, k), (k, 0), (k, 5)] {
                assert_eq!(cell(r, c), BLACK_ALBEDO, "border cell {r} {c}");
            }
        }
        for r in 0..4 {
            for c in 0..4 {
                let want = if bit(code, r, c) {
                    WHITE_ALBEDO
                } else {
                    BLACK_ALBEDO
                };
                assert_eq!(cell(r + 1, c + 1), want, "bit {r} {c}");
            }
        }
        // The gap around it is white.
        assert_eq!(b.albedo(0.030 + 0.003, 0.015), WHITE_ALBEDO);
        assert_eq!(b.albedo(0.045, 0.027), WHITE_ALBEDO);
    }
}
