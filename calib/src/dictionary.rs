//! The marker dictionary of the ChArUco-like board: 4×4-bit codes, each printed
//! inside a black border one cell wide (6×6 cells in all).
//!
//! **Bit layout.** Bit `(r, c)` of a code (row `r` along the board's y, column `c`
//! along its x, both 0–3 from the marker's corner nearest the board origin) is bit
//! `15 − (4r + c)` of the `u16`; a set bit is printed white, a clear one black.
//!
//! **Generation** (deterministic, no table to ship): every one of the 65 536 4×4
//! words is visited once, in the order of increasing SplitMix64 hash
//! ([`crate::poses::mix64`]) of the word; a word is kept when
//! - it has 4–12 white bits, i.e. it is at least [`MIN_DISTANCE`] bits from the
//!   all-black word (a black square, or a marker's border seen alone) and the
//!   all-white one (a blank white square), which are reserved;
//! - it differs from its own three rotations by at least [`MIN_DISTANCE`] bits (the
//!   marker's orientation is never ambiguous);
//! - it differs from every rotation of every word already kept by at least
//!   [`MIN_DISTANCE`] bits.
//!
//! The pass keeps 140 codes; code `k` is marker id `k`, so a board may have up
//! to 140 white squares. A board uses the first ones.
//!
//! **Decoding** ([`decode`]): a read word is compared with all four rotations of
//! every code. With minimum distance 4, a word with one wrong bit is still
//! nearest to its own code (distance 1, every other at least 3) and is
//! corrected; a word with two wrong bits is at distance 2 from its code and at
//! least 2 from any other, so it is rejected, never mis-read; only three or more
//! wrong bits can give a wrong id.
//!
//! ```
//! use calib::dictionary::{decode, dictionary, rotate, MIN_DISTANCE};
//! let d = dictionary();
//! // Marker 5 seen turned by a quarter turn, with its bit 3 misread:
//! let seen = rotate(d[5], 1) ^ (1 << 3);
//! let m = decode(seen).unwrap();
//! assert_eq!((m.id, m.rotation, m.bit_errors), (5, 1, 1));
//! // Two misread bits are refused, not mis-identified.
//! assert_eq!(decode(d[5] ^ 0b11), None);
//! assert_eq!(MIN_DISTANCE, 4);
//! ```

use std::sync::OnceLock;

use crate::poses::mix64;

/// Bits per marker side.
pub const MARKER_BITS: usize = 4;
/// Cells per marker side: the bits and a black border one cell wide each side.
pub const MARKER_CELLS: usize = MARKER_BITS + 2;
/// Least Hamming distance between any two codes in any rotations, and between a
/// code and its own rotations or the reserved all-black / all-white words.
pub const MIN_DISTANCE: u32 = 4;
/// Bit errors a decode corrects: `(MIN_DISTANCE − 1) / 2` would be 1 for distance
/// 3 or 4; with 4, two errors are detected rather than mis-corrected.
pub const MAX_CORRECTED_BITS: u32 = 1;

/// Bit `(r, c)` of `code` (`true`: white).
pub fn bit(code: u16, r: usize, c: usize) -> bool {
    (code >> (15 - (MARKER_BITS * r + c))) & 1 == 1
}

/// `code` as its marker would read after turning the marker `quarter_turns` × 90°
/// clockwise in the image (rows down, columns right): the bit read at `(r, c)` is
/// the original's `(3 − c, r)` for one quarter turn.
pub fn rotate(code: u16, quarter_turns: usize) -> u16 {
    let mut c = code;
    for _ in 0..quarter_turns % 4 {
        let mut out = 0u16;
        for r in 0..MARKER_BITS {
            for col in 0..MARKER_BITS {
                if bit(c, MARKER_BITS - 1 - col, r) {
                    out |= 1 << (15 - (MARKER_BITS * r + col));
                }
            }
        }
        c = out;
    }
    c
}

fn distance(a: u16, b: u16) -> u32 {
    (a ^ b).count_ones()
}

/// The codes, marker id order (see the module doc for how they are chosen).
pub fn dictionary() -> &'static [u16] {
    static CODES: OnceLock<Vec<u16>> = OnceLock::new();
    CODES.get_or_init(|| {
        let mut order: Vec<u16> = (0..=u16::MAX).collect();
        order.sort_by_key(|w| (mix64(u64::from(*w)), *w));
        let mut kept: Vec<u16> = Vec::new();
        let mut rotations: Vec<u16> = Vec::new();
        for w in order {
            let white = w.count_ones();
            if !(MIN_DISTANCE..=16 - MIN_DISTANCE).contains(&white) {
                continue;
            }
            if (1..4).any(|q| distance(w, rotate(w, q)) < MIN_DISTANCE) {
                continue;
            }
            let turned: Vec<u16> = (0..4).map(|q| rotate(w, q)).collect();
            if rotations
                .iter()
                .any(|r| turned.iter().any(|t| distance(*r, *t) < MIN_DISTANCE))
            {
                continue;
            }
            kept.push(w);
            rotations.extend(turned);
        }
        kept
    })
}

/// A decoded marker.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Decoded {
    /// Marker id (index into [`dictionary()`]).
    pub id: usize,
    /// Quarter turns: the word read equals `rotate(code, rotation)` up to the
    /// corrected bits.
    pub rotation: usize,
    /// Bits that differed from the code and were corrected (0 or 1).
    pub bit_errors: u32,
}

/// The code `word` reads as, or `None` when it is more than
/// [`MAX_CORRECTED_BITS`] from every rotation of every code (not a marker, or too
/// damaged to be sure).
pub fn decode(word: u16) -> Option<Decoded> {
    static TURNED: OnceLock<Vec<[u16; 4]>> = OnceLock::new();
    let turned = TURNED.get_or_init(|| {
        dictionary()
            .iter()
            .map(|&c| std::array::from_fn(|q| rotate(c, q)))
            .collect()
    });
    let mut best: Option<Decoded> = None;
    for (id, codes) in turned.iter().enumerate() {
        for (rotation, &code) in codes.iter().enumerate() {
            let e = distance(word, code);
            if e <= MAX_CORRECTED_BITS && best.is_none_or(|b| e < b.bit_errors) {
                best = Some(Decoded {
                    id,
                    rotation,
                    bit_errors: e,
                });
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dictionary_keeps_its_distances() {
        let d = dictionary();
        // The same pass written independently in Python (SplitMix64, the rules of
        // the module doc) keeps 140 codes, the first three 0x9caa, 0xb1b3, 0x1c9e.
        assert_eq!(d.len(), 140);
        assert_eq!(d[..3], [0x9caa, 0xb1b3, 0x1c9e]);
        for (i, &a) in d.iter().enumerate() {
            let w = a.count_ones();
            assert!((MIN_DISTANCE..=16 - MIN_DISTANCE).contains(&w), "code {i}");
            for q in 1..4 {
                assert!(
                    distance(a, rotate(a, q)) >= MIN_DISTANCE,
                    "code {i} vs itself"
                );
            }
            for &b in &d[i + 1..] {
                for q in 0..4 {
                    assert!(distance(a, rotate(b, q)) >= MIN_DISTANCE);
                }
            }
        }
        // Deterministic: the same first codes on every call and machine (the
        // generator is integer-only).
        assert_eq!(dictionary(), d);
    }

    #[test]
    fn four_quarter_turns_are_the_identity_and_one_moves_the_corner_bit() {
        let top_left = 1u16 << 15; // bit (0, 0)
                                   // A clockwise quarter turn takes the top-left cell to the top-right.
        assert_eq!(rotate(top_left, 1), 1 << (15 - 3));
        for &c in &dictionary()[..20] {
            assert_eq!(rotate(c, 4), c);
            assert_eq!(rotate(rotate(c, 1), 3), c);
        }
    }

    #[test]
    fn every_rotation_decodes_to_its_id() {
        for (id, &c) in dictionary().iter().enumerate() {
            for q in 0..4 {
                let m = decode(rotate(c, q)).unwrap();
                assert_eq!((m.id, m.rotation, m.bit_errors), (id, q, 0));
            }
        }
    }

    #[test]
    fn one_flipped_bit_is_corrected() {
        for (id, &c) in dictionary().iter().enumerate() {
            for q in 0..4 {
                for b in 0..16 {
                    let m = decode(rotate(c, q) ^ (1 << b)).unwrap();
                    assert_eq!((m.id, m.rotation, m.bit_errors), (id, q, 1));
                }
            }
        }
    }

    #[test]
    fn two_flipped_bits_are_rejected_never_misread() {
        for &c in dictionary() {
            for q in 0..4 {
                for a in 0..16 {
                    for b in a + 1..16 {
                        let w = rotate(c, q) ^ (1 << a) ^ (1 << b);
                        assert_eq!(decode(w), None, "{w:#06x}");
                    }
                }
            }
        }
    }

    #[test]
    fn blank_squares_are_not_markers() {
        // All black (a black square, a border alone) and all white, and one bit off them.
        for w in [0u16, u16::MAX] {
            assert_eq!(decode(w), None);
            for b in 0..16 {
                assert_eq!(decode(w ^ (1 << b)), None);
            }
        }
    }
}
