//! The set of visible light intervals (the paper's section 3.3.5, "remove segments covered by the
//! projection"): a sorted list of disjoint intervals of frame z in [-1, 1], from which each
//! occluder's hidden interval is removed, with the sliver rule that closes the rounding
//! gaps between occluders sharing an edge.

/// Visible intervals shorter than this (in frame z, the light being 2 long) are dropped.
///
/// Two triangles that share an edge project that edge twice, from two computations that
/// differ by a few ulps; the gap between them is a rounding artefact, not a view of the
/// light, and left in place it would defeat the early exit "light completely hidden".
/// 1e-13 is ~450 ulps of 1.0 and 5e-14 of the light's length: far below any real gap the
/// tests can resolve (they compare intervals to 1e-9).
pub const SLIVER: f64 = 1e-13;

/// Removes [lo, hi] from a sorted list of disjoint visible intervals; returns the measure
/// removed (0 when the hidden interval missed every visible one). Pieces left shorter than
/// `SLIVER` are dropped.
#[inline]
pub fn subtract(visible: &mut Vec<[f64; 2]>, lo: f64, hi: f64) -> f64 {
    subtract_within(visible, lo, hi, SLIVER)
}

/// `subtract` with the sliver threshold of the receiver (`LightPlane::sliver`).
#[inline]
pub fn subtract_within(visible: &mut Vec<[f64; 2]>, lo: f64, hi: f64, sliver: f64) -> f64 {
    // The first interval ending after lo: a linear scan, as the lists a query builds are
    // short (a handful of intervals) and the scan's branches predict well.
    let n = visible.len();
    let mut first = 0;
    while first < n && visible[first][1] <= lo {
        first += 1;
    }
    if first == n || visible[first][0] >= hi {
        return 0.0;
    }
    // The intervals first..last (exclusive) overlap [lo, hi]; they are replaced by what is
    // left of the first one's left end and the last one's right end.
    let mut last = first;
    let mut removed = 0.0;
    while last < n && visible[last][0] < hi {
        let [a, b] = visible[last];
        removed += b.min(hi) - a.max(lo);
        last += 1;
    }
    let left = [visible[first][0], lo];
    let right = [hi, visible[last - 1][1]];
    let keep_left = left[1] - left[0] >= sliver;
    let keep_right = right[1] - right[0] >= sliver;
    let kept = keep_left as usize + keep_right as usize;
    let mut at = first;
    if keep_left {
        visible[at] = left;
        at += 1;
    }
    if keep_right {
        if at < last {
            visible[at] = right;
        } else {
            // One interval split in two: the only case that grows the list.
            visible.insert(at, right);
            return removed;
        }
    }
    let gone = (last - first) - kept;
    if gone > 0 {
        visible.drain(first + kept..last);
    }
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subtract_cases() {
        let mut v = vec![[-1.0, 1.0]];
        assert_eq!(subtract(&mut v, 2.0, 3.0), 0.0);
        assert!((subtract(&mut v, -0.5, 0.5) - 1.0).abs() < 1e-15);
        assert_eq!(v, vec![[-1.0, -0.5], [0.5, 1.0]]);
        subtract(&mut v, -2.0, -0.75);
        assert_eq!(v, vec![[-0.75, -0.5], [0.5, 1.0]]);
        subtract(&mut v, -0.6, 0.9);
        assert_eq!(v, vec![[-0.75, -0.6], [0.9, 1.0]]);
        subtract(&mut v, -1.0, 1.0);
        assert!(v.is_empty());
    }

    /// The straightforward form: each overlapped interval split into its two outer parts,
    /// each kept when at least `sliver` long.
    fn subtract_reference(v: &mut Vec<[f64; 2]>, lo: f64, hi: f64, sliver: f64) -> f64 {
        let mut out = Vec::new();
        let mut removed = 0.0;
        for &[a, b] in v.iter() {
            if b <= lo || a >= hi {
                out.push([a, b]);
                continue;
            }
            removed += b.min(hi) - a.max(lo);
            for piece in [[a, lo], [hi, b]] {
                if piece[1] - piece[0] >= sliver {
                    out.push(piece);
                }
            }
        }
        *v = out;
        removed
    }

    #[test]
    fn subtract_agrees_with_the_reference_form() {
        let mut rng = crate::rng::Rng::new(21);
        for _ in 0..20_000 {
            let mut v = vec![[-1.0, 1.0]];
            let mut w = v.clone();
            for _ in 0..rng.below(12) {
                // Endpoints on a coarse grid so that ties and shared ends occur often.
                let a = (rng.range(-1.2, 1.2) * 16.0).round() / 16.0;
                let b = a + (rng.range(0.0, 0.8) * 16.0).round() / 16.0;
                let sliver = if rng.next_f64() < 0.5 { SLIVER } else { 0.07 };
                let r1 = subtract_within(&mut v, a, b, sliver);
                let r2 = subtract_reference(&mut w, a, b, sliver);
                assert_eq!(v, w, "after removing [{a}, {b}]");
                assert_eq!(r1, r2);
            }
        }
    }

    #[test]
    fn slivers_between_adjacent_occluders_close() {
        let mut v = vec![[-1.0, 1.0]];
        subtract(&mut v, -1.0, 0.2);
        subtract(&mut v, 0.2 + 1e-15, 1.0);
        assert!(v.is_empty(), "{v:?}");
    }
}
