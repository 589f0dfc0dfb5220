//! A state order that makes the Jacobian banded: reverse Cuthill–McKee on the symmetric
//! pattern of which state derivative depends on which state.

use std::collections::VecDeque;

/// `depends[i]` lists the states that derivative i depends on. Returns the new order:
/// `order[k]` is the old index of the k-th state.
pub fn reverse_cuthill_mckee(depends: &[Vec<usize>]) -> Vec<usize> {
    let n = depends.len();
    let mut adjacent: Vec<Vec<usize>> = vec![Vec::new(); n];
    for (i, ds) in depends.iter().enumerate() {
        for &j in ds {
            if i != j && j < n {
                adjacent[i].push(j);
                adjacent[j].push(i);
            }
        }
    }
    for a in &mut adjacent {
        a.sort_unstable();
        a.dedup();
    }
    let degree: Vec<usize> = adjacent.iter().map(Vec::len).collect();
    let mut seen = vec![false; n];
    let mut order = Vec::with_capacity(n);
    let mut by_degree: Vec<usize> = (0..n).collect();
    by_degree.sort_by_key(|&i| degree[i]);
    for &start in &by_degree {
        if seen[start] {
            continue;
        }
        seen[start] = true;
        let mut queue = VecDeque::from([start]);
        while let Some(v) = queue.pop_front() {
            order.push(v);
            let mut next: Vec<usize> = adjacent[v].iter().copied().filter(|&w| !seen[w]).collect();
            next.sort_by_key(|&w| degree[w]);
            for w in next {
                seen[w] = true;
                queue.push_back(w);
            }
        }
    }
    order.reverse();
    order
}

/// The (upper, lower) bandwidths of a pattern given as (row, column) pairs.
pub fn bandwidths(entries: impl IntoIterator<Item = (usize, usize)>) -> (usize, usize) {
    entries.into_iter().fold((0, 0), |(mu, ml), (i, j)| {
        if j > i {
            (mu.max(j - i), ml)
        } else {
            (mu, ml.max(i - j))
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scrambled_chain_becomes_a_narrow_band() {
        // A path 0-1-2-…-9 numbered in a scrambled order.
        let label = [7, 2, 9, 0, 5, 3, 8, 1, 6, 4];
        let mut depends = vec![Vec::new(); 10];
        for k in 0..9 {
            depends[label[k]].push(label[k + 1]);
            depends[label[k + 1]].push(label[k]);
        }
        let order = reverse_cuthill_mckee(&depends);
        let mut position = [0; 10];
        for (k, &old) in order.iter().enumerate() {
            position[old] = k;
        }
        let entries = depends
            .iter()
            .enumerate()
            .flat_map(|(i, ds)| ds.iter().map(move |&j| (i, j)));
        let (mu, ml) = bandwidths(entries.map(|(i, j)| (position[i], position[j])));
        assert_eq!((mu, ml), (1, 1));
    }
}
