//! The order in which the step solve (step_solve.rs) takes the rows of the factor L: rows of
//! two independent subtrees of the elimination tree interleaved, so that the processor runs two
//! chains of dependent rows side by side instead of one after the other.
//!
//! Why: a substitution is latency-bound (sparse.rs) — on a track, L's rows form long chains in
//! which each row waits on the row just before it (the seed's moving-force model: 8 958 rows, 7 494
//! of them depending on the row before, the longest chain 3 205 rows; AMD splits the line into
//! two subtrees of 4 233 and 4 707 rows below a short separator). Row i of L y = b needs only
//! the rows of its own subtree (the pattern of row i of L lies in the subtree of i), and column
//! j of Lᵀ z = y only its ancestors, so any order in which every row comes after its
//! descendants serves the forward substitution and its reverse the backward one; each row's
//! arithmetic is unchanged (the same entries subtracted in the same order), so the result is
//! the same bits as in factor order.

/// The rows 0..n of L (by columns: `col_ptr`, `row_idx`, each column's diagonal first and the
/// rows below it increasing, as `Cholesky::parts` gives them) in an order in which every row
/// comes after each row it depends on: the two largest subtrees below the node whose second
/// largest child subtree is largest, merged in proportion (each in increasing order), then
/// every other row in increasing order. Factor order when no subtree pair has `MIN_ROWS` rows
/// each.
pub fn interleaved(col_ptr: &[usize], row_idx: &[usize]) -> Vec<u32> {
    let n = col_ptr.len().saturating_sub(1);
    let parent = |j: usize| (col_ptr[j + 1] > col_ptr[j] + 1).then(|| row_idx[col_ptr[j] + 1]);
    // Subtree sizes (a parent comes after its children) and, per node, its two largest children.
    let mut size = vec![1usize; n];
    let mut best: Vec<[(usize, usize); 2]> = vec![[(0, usize::MAX); 2]; n]; // (size, child)
    for j in 0..n {
        if let Some(p) = parent(j) {
            size[p] += size[j];
            let b = &mut best[p];
            if size[j] > b[0].0 {
                b[1] = b[0];
                b[0] = (size[j], j);
            } else if size[j] > b[1].0 {
                b[1] = (size[j], j);
            }
        }
    }
    let identity = || (0..n as u32).collect();
    let Some(s) = (0..n).max_by_key(|&j| best[j][1].0) else { return identity() };
    let [(_, c1), (second, c2)] = best[s];
    if second < MIN_ROWS {
        return identity();
    }
    // Which of the two subtrees each row is in (0: neither); a parent is labelled before its
    // children (descending order).
    let mut label = vec![0u8; n];
    for j in (0..n).rev() {
        label[j] = if j == c1 {
            1
        } else if j == c2 {
            2
        } else {
            parent(j).map_or(0, |p| label[p])
        };
    }
    let pick = |l: u8| (0..n).filter(|&j| label[j] == l).map(|j| j as u32).collect::<Vec<_>>();
    let (a, b, rest) = (pick(1), pick(2), pick(0));
    let mut order = Vec::with_capacity(n);
    let (mut ia, mut ib) = (0, 0);
    while ia < a.len() || ib < b.len() {
        // Proportional merge: the two lists end together.
        if ib >= b.len() || (ia < a.len() && ia * b.len() <= ib * a.len()) {
            order.push(a[ia]);
            ia += 1;
        } else {
            order.push(b[ib]);
            ib += 1;
        }
    }
    order.extend(rest);
    order
}

/// The fewest rows each of the two subtrees must have for the interleaving to be worth it.
pub const MIN_ROWS: usize = 64;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fe::sparse::Cholesky;

    /// Every row after each row it depends on (L's pattern, checked entry by entry), every row
    /// exactly once; on a line of two chains joined in the middle, the chains interleaved.
    #[test]
    fn the_order_is_topological_and_interleaves_two_chains() {
        // A path graph 0 - 1 - ... - (n-1), numbered so that the factor sees it as two chains
        // meeting at the last row: the left half ascending, the right half descending.
        let n = 301;
        let mut t = Vec::new();
        for i in 0..n {
            t.push((i, i, 4.0));
            if i + 1 < n {
                t.push((i, i + 1, -1.0));
                t.push((i + 1, i, -1.0));
            }
        }
        let chol = Cholesky::factor(n, &t, "test").unwrap();
        let (cp, ri, _, _) = chol.parts();
        let order = interleaved(cp, ri);
        let mut pos = vec![usize::MAX; n];
        for (k, &r) in order.iter().enumerate() {
            assert_eq!(pos[r as usize], usize::MAX, "row {r} twice");
            pos[r as usize] = k;
        }
        assert!(pos.iter().all(|&p| p < n), "every row");
        for j in 0..n {
            for &i in &ri[cp[j] + 1..cp[j + 1]] {
                assert!(pos[j] < pos[i], "row {i} depends on row {j}: it must come after it");
            }
        }
        // The tree of a path ordered by AMD: if it has two subtrees of MIN_ROWS rows or more,
        // consecutive rows of the order alternate between them for most of it.
        let switches = order.windows(2).filter(|w| w[0] + 1 != w[1]).count();
        let sizes = {
            let mut s = vec![1usize; n];
            for j in 0..n {
                if cp[j + 1] > cp[j] + 1 {
                    s[ri[cp[j] + 1]] += s[j];
                }
            }
            s
        };
        let split = (0..n).any(|p| {
            (0..p).filter(|&c| cp[c + 1] > cp[c] + 1 && ri[cp[c] + 1] == p && sizes[c] >= MIN_ROWS).count() >= 2
        });
        if split {
            assert!(switches > n / 2, "two chains interleaved: {switches} switches");
        } else {
            assert_eq!(order, (0..n as u32).collect::<Vec<_>>());
        }
    }

    /// No split worth it: factor order.
    #[test]
    fn a_small_tree_keeps_factor_order() {
        let n = 10;
        let t: Vec<_> =
            (0..n).map(|i| (i, i, 2.0)).chain((0..n - 1).flat_map(|i| [(i, i + 1, -0.5), (i + 1, i, -0.5)])).collect();
        let chol = Cholesky::factor(n, &t, "test").unwrap();
        let (cp, ri, _, _) = chol.parts();
        assert_eq!(interleaved(cp, ri), (0..n as u32).collect::<Vec<_>>());
    }
}
