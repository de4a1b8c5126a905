//! A fill-reducing order for a matrix banded in its own numbering (a moving window's: the line's
//! DOFs are numbered along it) that makes its factor two independent chains below a small
//! separator: the rows before a cut in increasing order, the rows after it in decreasing order,
//! then the rows before the cut coupled across it. Each chain eliminates from its far end
//! toward the cut, so its fill stays in the band, and no row of one chain is coupled to a row of
//! the other: the elimination tree has the two chains as subtrees, which the step solve's walk
//! runs side by side (substitution_order.rs).
//!
//! Why: faer's AMD orders a window (3 500 rows of 16 × 30 m, bandwidth 7 in the line's
//! numbering) as one chain of 3 486 rows, so the walk had no second chain to run beside it (on
//! the full model AMD happens to split the line below a separator). The cost: the order of the
//! band fills more than AMD's (that window's factor 19 600 entries against 17 243). Measured:
//! window/solve.rs.

/// The cut is searched for in the middle `1 / CUT_SPAN` of the rows on either side of n / 2.
const CUT_SPAN: usize = 8;
/// Below this many rows one chain is short enough (the walk's `MIN_ROWS` per subtree).
const MIN_ROWS: usize = 512;

/// The order (position → row) for the symmetric pattern of `entries` (either triangle or both,
/// explicit zeros included) of order n, or None when n is too small or the pattern is not
/// banded enough to have a separator of at most `max_separator` rows near its middle.
pub fn two_chains(n: usize, entries: impl Iterator<Item = (usize, usize)>, max_separator: usize) -> Option<Vec<usize>> {
    if n < 2 * MIN_ROWS {
        return None;
    }
    // reach[i]: the last row coupled to row i (i itself at least).
    let mut reach: Vec<usize> = (0..n).collect();
    for (i, j) in entries {
        let (a, b) = (i.min(j), i.max(j));
        if b >= n {
            return None;
        }
        reach[a] = reach[a].max(b);
    }
    // The separator of a cut before row s: the rows before s coupled to a row from s on, all
    // within `back` rows of it. (A pattern coupled far along is no band: None, without a scan.)
    let back = reach.iter().enumerate().map(|(i, &r)| r - i).max().unwrap_or(0);
    if back > max_separator.max(1) * 64 {
        return None;
    }
    let (mid, span) = (n / 2, n / CUT_SPAN);
    let count = |s: usize| (s.saturating_sub(back)..s).filter(|&i| reach[i] >= s).count();
    let s = (mid - span..=mid + span).min_by_key(|&s| (count(s), s.abs_diff(mid)))?;
    if count(s) > max_separator {
        return None;
    }
    let sep: Vec<usize> = (0..s).filter(|&i| reach[i] >= s).collect();
    let mut order: Vec<usize> = (0..s).filter(|&i| reach[i] < s).collect();
    order.extend((s..n).rev());
    order.extend(sep);
    Some(order)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A banded pattern (bandwidth w) of order n: every (i, j) with |i − j| ≤ w.
    fn band(n: usize, w: usize) -> Vec<(usize, usize)> {
        (0..n).flat_map(|j| (j..(j + w + 1).min(n)).map(move |i| (i, j))).collect()
    }

    #[test]
    fn the_two_chains_are_uncoupled_and_every_row_is_taken_once() {
        let (n, w) = (3000, 7);
        let p = band(n, w);
        let order = two_chains(n, p.iter().copied(), 16).expect("a band has a separator of w rows");
        let mut seen = vec![false; n];
        for &r in &order {
            assert!(!seen[r]);
            seen[r] = true;
        }
        assert!(seen.iter().all(|&s| s));
        // The separator: the last w rows of the order, all before the cut.
        let sep = &order[n - w..];
        let s = order[n - w - 1]; // the last row of the second chain is the cut row
        assert!(sep.iter().all(|&r| r < s && r + w >= s));
        // No entry between a row of the first chain (before the cut) and one of the second.
        for &(i, j) in &p {
            let (a, b) = (i.min(j), i.max(j));
            assert!(!(a < s && b >= s) || sep.contains(&a), "({a}, {b}) couples the chains");
        }
    }

    #[test]
    fn small_or_unbanded_patterns_keep_amd() {
        assert!(two_chains(100, band(100, 3).into_iter(), 16).is_none());
        // Row 0 coupled to every row: no small separator anywhere.
        let star = (0..4000).map(|i| (i, 0));
        assert!(two_chains(4000, band(4000, 3).into_iter().chain(star), 16).is_none());
    }
}
