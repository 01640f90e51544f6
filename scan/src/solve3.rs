//! The 3 × 3 symmetric solve of the local plane fits (the classical refiner's
//! plane fit of the flow, the uncertainty's local scatter).

/// Solves the symmetric 3 × 3 system `m x = b` by Cramer's rule; `None` when it
/// is singular or ill-conditioned (|det| ≤ 1e-9 of the diagonal's product, e.g. a
/// window whose pixels lie on one line) or not finite.
pub(crate) fn solve3(m: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let d = det(m);
    let scale = m[0][0] * m[1][1] * m[2][2];
    if !(d.is_finite() && scale > 0.0 && d.abs() > 1e-9 * scale) {
        return None;
    }
    let mut out = [0.0; 3];
    for (c, o) in out.iter_mut().enumerate() {
        let mut a = m;
        for r in 0..3 {
            a[r][c] = b[r];
        }
        *o = det(a) / d;
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::solve3;

    /// A system with a known solution gives it back; a singular one (rows of
    /// collinear pixels: the third row the sum of the first two) gives none.
    #[test]
    fn solves_a_known_system_and_refuses_a_singular_one() {
        let m = [[4.0, 1.0, 2.0], [1.0, 3.0, 0.5], [2.0, 0.5, 5.0]];
        let x = [1.0, -2.0, 0.5];
        let b = [0, 1, 2].map(|r| m[r][0] * x[0] + m[r][1] * x[1] + m[r][2] * x[2]);
        let got = solve3(m, b).unwrap();
        for (g, w) in got.iter().zip(x) {
            assert!((g - w).abs() < 1e-12, "{got:?}");
        }
        let singular = [[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [3.0, 6.0, 9.0]];
        assert_eq!(solve3(singular, [1.0, 2.0, 3.0]), None);
        assert_eq!(solve3([[f64::NAN; 3]; 3], [0.0; 3]), None);
    }
}
