//! A layered drawing of an undirected graph of boxes, for bond graphs: columns by distance
//! from one end of the longest path (so a chain of junctions runs left to right), rows
//! ordered by their neighbours' rows to keep bonds short and uncrossed, then each box
//! placed level with its neighbours where the boxes above it leave room.

use std::collections::VecDeque;

/// The space between columns and between boxes in a column, in pixels.
const COLUMN_GAP: f64 = 72.0;
const ROW_GAP: f64 = 34.0;

/// The centres of boxes of the given sizes (width, height), every box inside the
/// rectangle from (0, 0) to the size returned.
pub fn layered(sizes: &[(f64, f64)], edges: &[(usize, usize)]) -> (Vec<(f64, f64)>, (f64, f64)) {
    let n = sizes.len();
    let mut neighbours = vec![Vec::new(); n];
    for &(a, b) in edges {
        if a != b {
            neighbours[a].push(b);
            neighbours[b].push(a);
        }
    }
    let mut centres = vec![(0.0, 0.0); n];
    let mut seen = vec![false; n];
    let (mut width, mut top) = (0.0f64, 0.0);
    // Each connected part is drawn below the one before.
    for start in 0..n {
        if seen[start] {
            continue;
        }
        // The ends of a longest path (nearly: two searches), the one declared first on
        // the left.
        let one = farthest(&distances(&neighbours, start));
        let other = farthest(&distances(&neighbours, one));
        let layers = layers(&distances(&neighbours, one.min(other)), n);
        for layer in &layers {
            for &v in layer {
                seen[v] = true;
            }
        }
        let layers = ordered(layers, &neighbours);
        let (w, h) = place(&layers, &neighbours, sizes, top, &mut centres);
        width = width.max(w);
        top += h + ROW_GAP;
    }
    (centres, (width, (top - ROW_GAP).max(0.0)))
}

/// Every vertex reached from `start`, with its distance in edges.
fn distances(neighbours: &[Vec<usize>], start: usize) -> Vec<(usize, usize)> {
    let mut distance = vec![usize::MAX; neighbours.len()];
    let mut queue = VecDeque::from([start]);
    distance[start] = 0;
    let mut reached = Vec::new();
    while let Some(v) = queue.pop_front() {
        reached.push((v, distance[v]));
        for &w in &neighbours[v] {
            if distance[w] == usize::MAX {
                distance[w] = distance[v] + 1;
                queue.push_back(w);
            }
        }
    }
    reached
}

fn farthest(reached: &[(usize, usize)]) -> usize {
    reached
        .iter()
        .max_by_key(|&&(v, d)| (d, usize::MAX - v))
        .map_or(0, |&(v, _)| v)
}

fn layers(reached: &[(usize, usize)], n: usize) -> Vec<Vec<usize>> {
    let depth = reached.iter().map(|&(_, d)| d).max().unwrap_or(0);
    let mut layers = vec![Vec::new(); depth + 1];
    for &(v, d) in reached {
        layers[d].push(v);
    }
    debug_assert!(layers.iter().map(Vec::len).sum::<usize>() <= n);
    layers
}

/// Sweeps down and up the columns, sorting each by the mean row of its neighbours in the
/// column just placed (the barycentre heuristic).
fn ordered(mut layers: Vec<Vec<usize>>, neighbours: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut row = vec![0.0; neighbours.len()];
    let set_rows = |layer: &[usize], row: &mut Vec<f64>| {
        for (i, &v) in layer.iter().enumerate() {
            row[v] = i as f64;
        }
    };
    for layer in &layers {
        set_rows(layer, &mut row);
    }
    let columns = layers.len();
    let mut column = vec![usize::MAX; neighbours.len()];
    for (c, layer) in layers.iter().enumerate() {
        for &v in layer {
            column[v] = c;
        }
    }
    // Down, up and down again: the last sweep orders columns as `place` fills them.
    for sweep in 0..5 {
        let order: Vec<usize> = if sweep % 2 == 0 {
            (1..columns).collect()
        } else {
            (0..columns.saturating_sub(1)).rev().collect()
        };
        for c in order {
            let from = if sweep % 2 == 0 { c - 1 } else { c + 1 };
            let key = |v: usize| {
                let rows: Vec<f64> = neighbours[v]
                    .iter()
                    .filter(|&&w| column[w] == from)
                    .map(|&w| row[w])
                    .collect();
                if rows.is_empty() {
                    row[v]
                } else {
                    rows.iter().sum::<f64>() / rows.len() as f64
                }
            };
            let mut keyed: Vec<(f64, usize)> = layers[c].iter().map(|&v| (key(v), v)).collect();
            keyed.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            layers[c] = keyed.into_iter().map(|(_, v)| v).collect();
            set_rows(&layers[c], &mut row);
        }
    }
    layers
}

/// Coordinates: each column as wide as its widest box; each box as near the mean height
/// of its neighbours in the column before as the boxes above it allow, then the column
/// shifted to sit on those heights on average. Returns the part's width and height.
fn place(
    layers: &[Vec<usize>],
    neighbours: &[Vec<usize>],
    sizes: &[(f64, f64)],
    top: f64,
    centres: &mut [(f64, f64)],
) -> (f64, f64) {
    let mut placed = vec![false; sizes.len()];
    let mut x = 0.0;
    let (mut low, mut high) = (f64::INFINITY, f64::NEG_INFINITY);
    for layer in layers {
        let width = layer.iter().map(|&v| sizes[v].0).fold(0.0, f64::max);
        let wanted: Vec<f64> = layer
            .iter()
            .map(|&v| {
                let ys: Vec<f64> = neighbours[v]
                    .iter()
                    .filter(|&&w| placed[w])
                    .map(|&w| centres[w].1)
                    .collect();
                if ys.is_empty() {
                    f64::NAN
                } else {
                    ys.iter().sum::<f64>() / ys.len() as f64
                }
            })
            .collect();
        // Stack the column downwards, no box closer than ROW_GAP to the one above.
        let mut ys = Vec::with_capacity(layer.len());
        let mut floor = f64::NEG_INFINITY;
        for (i, &v) in layer.iter().enumerate() {
            let half = sizes[v].1 / 2.0;
            let want = if wanted[i].is_nan() {
                floor + half
            } else {
                wanted[i]
            };
            let y = if floor.is_finite() {
                want.max(floor + half)
            } else {
                want
            };
            let y = if y.is_finite() { y } else { 0.0 };
            ys.push(y);
            floor = y + half + ROW_GAP;
        }
        let misses: Vec<f64> = wanted
            .iter()
            .zip(&ys)
            .filter(|(w, _)| !w.is_nan())
            .map(|(w, y)| w - y)
            .collect();
        let shift = if misses.is_empty() {
            0.0
        } else {
            misses.iter().sum::<f64>() / misses.len() as f64
        };
        for (&v, y) in layer.iter().zip(ys) {
            let y = y + shift;
            centres[v] = (x + width / 2.0, y);
            placed[v] = true;
            low = low.min(y - sizes[v].1 / 2.0);
            high = high.max(y + sizes[v].1 / 2.0);
        }
        x += width + COLUMN_GAP;
    }
    // Move the part down so that it starts at `top`.
    for layer in layers {
        for &v in layer {
            centres[v].1 += top - low;
        }
    }
    ((x - COLUMN_GAP).max(0.0), (high - low).max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn overlap(a: ((f64, f64), (f64, f64)), b: ((f64, f64), (f64, f64))) -> bool {
        let ((ax, ay), (aw, ah)) = a;
        let ((bx, by), (bw, bh)) = b;
        (ax - bx).abs() < (aw + bw) / 2.0 && (ay - by).abs() < (ah + bh) / 2.0
    }

    /// A star and a path never put two boxes on each other, and a path runs in a row.
    #[test]
    fn boxes_do_not_overlap_and_a_path_is_straight() {
        let sizes = vec![(60.0, 20.0); 7];
        let star: Vec<_> = (1..7).map(|v| (0, v)).collect();
        let (c, (w, h)) = layered(&sizes, &star);
        for i in 0..7 {
            assert!(c[i].0 >= 0.0 && c[i].0 <= w && c[i].1 >= 0.0 && c[i].1 <= h);
            for j in 0..i {
                assert!(
                    !overlap((c[i], sizes[i]), (c[j], sizes[j])),
                    "{i} and {j}: {c:?}"
                );
            }
        }
        let path: Vec<_> = (0..6).map(|v| (v, v + 1)).collect();
        let (c, _) = layered(&sizes, &path);
        assert!(c.iter().all(|p| (p.1 - c[0].1).abs() < 1e-9), "{c:?}");
        let xs: Vec<f64> = c.iter().map(|p| p.0).collect();
        assert!(xs.windows(2).all(|w| w[0] != w[1]), "{xs:?}");
    }

    /// Two separate parts are stacked, not drawn on each other.
    #[test]
    fn parts_are_stacked() {
        let sizes = vec![(40.0, 20.0); 4];
        let (c, _) = layered(&sizes, &[(0, 1), (2, 3)]);
        assert!(c[2].1 > c[0].1 + 20.0 && c[3].1 > c[1].1 + 20.0, "{c:?}");
    }
}
