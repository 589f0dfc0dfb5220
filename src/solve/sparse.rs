//! Sparse Jacobians: their pattern in compressed sparse columns, and faer's sparse LU on
//! them. The symbolic factorisation (fill-reducing order and elimination structure) is
//! computed at the first setup and reused by every later one; only the numbers are
//! factorised again. SUNDIALS is not seen here: `sundials.rs` wraps this as its linear
//! solver.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

/// Where an n×n matrix may be non-zero, column by column, rows sorted. The diagonal is
/// always in it, so that the solvers' `I − γJ` keeps the pattern.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pattern {
    pub n: usize,
    /// Column j's entries are `row_idx[col_ptr[j]..col_ptr[j + 1]]`.
    pub col_ptr: Vec<usize>,
    pub row_idx: Vec<usize>,
}

impl Pattern {
    /// The pattern of `entries` (row, column), plus the diagonal.
    pub fn new(n: usize, entries: impl IntoIterator<Item = (usize, usize)>) -> Pattern {
        let mut by_column: Vec<(usize, usize)> = entries
            .into_iter()
            .filter(|&(i, j)| i < n && j < n)
            .map(|(i, j)| (j, i))
            .chain((0..n).map(|k| (k, k)))
            .collect();
        by_column.sort_unstable();
        by_column.dedup();
        let mut col_ptr = vec![0; n + 1];
        for &(j, _) in &by_column {
            col_ptr[j + 1] += 1;
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        Pattern {
            n,
            col_ptr,
            row_idx: by_column.into_iter().map(|(_, i)| i).collect(),
        }
    }

    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Where entry (i, j) sits among the values, if it is in the pattern.
    pub fn slot(&self, i: usize, j: usize) -> Option<usize> {
        let (start, end) = (self.col_ptr[j], self.col_ptr[j + 1]);
        let k = self.row_idx[start..end].binary_search(&i).ok()?;
        Some(start + k)
    }

    fn symbolic(&self) -> SymbolicSparseColMatRef<'_, usize> {
        SymbolicSparseColMatRef::new_checked(self.n, self.n, &self.col_ptr, None, &self.row_idx)
    }

    /// Whether a CSC matrix with these index arrays has exactly this pattern.
    fn matches(&self, col_ptr: &[i64], row_idx: &[i64]) -> bool {
        col_ptr.len() == self.col_ptr.len()
            && row_idx.len() == self.row_idx.len()
            && col_ptr
                .iter()
                .zip(&self.col_ptr)
                .all(|(a, b)| *a as usize == *b)
            && row_idx
                .iter()
                .zip(&self.row_idx)
                .all(|(a, b)| *a as usize == *b)
    }
}

/// What the linear solver keeps between calls.
pub struct FaerLu {
    /// The pattern the symbolic factorisation is for.
    pattern: Pattern,
    symbolic: Option<SymbolicLu<usize>>,
    numeric: NumericLu<usize, f64>,
    /// Workspace for factorising and solving, sized once.
    scratch: MemBuffer,
}

impl FaerLu {
    /// A solver for matrices of `pattern`, with nothing factorised yet.
    pub fn new(pattern: &Pattern) -> FaerLu {
        FaerLu {
            pattern: pattern.clone(),
            symbolic: None,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(StackReq::EMPTY),
        }
    }

    pub fn n(&self) -> usize {
        self.pattern.n
    }

    /// Factorises the CSC matrix with these arrays (64-bit indices, as SUNDIALS holds
    /// them); an error when it is singular.
    pub fn setup(&mut self, col_ptr: &[i64], row_idx: &[i64], values: &[f64]) -> Result<(), ()> {
        if !self.pattern.matches(col_ptr, row_idx) {
            // A solver changed the pattern: start the symbolic work again.
            self.pattern = Pattern {
                n: self.pattern.n,
                col_ptr: col_ptr.iter().map(|&p| p as usize).collect(),
                row_idx: row_idx.iter().map(|&i| i as usize).collect(),
            };
            self.symbolic = None;
        }
        let symbolic = match &mut self.symbolic {
            Some(s) => s,
            none => {
                let s = factorize_symbolic_lu(self.pattern.symbolic(), Default::default())
                    .map_err(|_| ())?;
                let need = StackReq::any_of(&[
                    s.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
                    s.solve_in_place_scratch::<f64>(1, Par::Seq),
                ]);
                self.scratch = MemBuffer::new(need);
                none.insert(s)
            }
        };
        let a = SparseColMatRef::new(self.pattern.symbolic(), values);
        symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                a,
                Par::Seq,
                MemStack::new(&mut self.scratch),
                Default::default(),
            )
            .map(|_| ())
            .map_err(|_| ())
    }

    /// Solves in place with the last factorisation.
    pub fn solve(&mut self, x: &mut [f64]) {
        let Some(symbolic) = &self.symbolic else {
            return;
        };
        let n = x.len();
        LuRef::new_unchecked(symbolic, &self.numeric).solve_in_place_with_conj(
            Conj::No,
            MatMut::from_column_major_slice_mut(x, n, 1),
            Par::Seq,
            MemStack::new(&mut self.scratch),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pattern_holds_the_diagonal_and_finds_entries() {
        let p = Pattern::new(3, [(0, 1), (2, 0), (0, 1)]);
        assert_eq!(p.col_ptr, vec![0, 2, 4, 5]);
        assert_eq!(p.row_idx, vec![0, 2, 0, 1, 2]);
        assert_eq!(p.slot(2, 0), Some(1));
        assert_eq!(p.slot(1, 0), None);
    }

    /// faer's LU through the solver's own setup and solve, against a known solution,
    /// twice on the same pattern (the second reuses the symbolic factorisation).
    #[test]
    fn solves_a_sparse_system_and_refactorises() {
        // [4 1 0; 0 3 1; 2 0 5] x = b for x = (1, 2, 3).
        let pattern = Pattern::new(3, [(0, 1), (1, 2), (2, 0)]);
        let mut lu = FaerLu::new(&pattern);
        let ptr: Vec<i64> = pattern.col_ptr.iter().map(|&p| p as _).collect();
        let rows: Vec<i64> = pattern.row_idx.iter().map(|&i| i as _).collect();
        for scale in [1.0, 2.0] {
            // Columns: (0: 4, 2: 2), (0: 1, 1: 3), (1: 1, 2: 5).
            let values: Vec<f64> = [4.0, 2.0, 1.0, 3.0, 1.0, 5.0]
                .iter()
                .map(|v| v * scale)
                .collect();
            lu.setup(&ptr, &rows, &values).expect("factorises");
            let mut x = vec![6.0 * scale, 9.0 * scale, 17.0 * scale];
            lu.solve(&mut x);
            for (got, want) in x.iter().zip([1.0, 2.0, 3.0]) {
                assert!((got - want).abs() < 1e-12, "{x:?}");
            }
        }
    }
}
