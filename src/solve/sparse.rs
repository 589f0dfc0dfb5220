//! Sparse Jacobians: their pattern in compressed sparse columns, and a SUNDIALS linear
//! solver backed by faer's sparse LU. The symbolic factorisation (fill-reducing order and
//! elimination structure) is computed at the first setup and reused by every later one;
//! only the numbers are factorised again.

use super::sundials::guarded;
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::lu::{factorize_symbolic_lu, LuRef, NumericLu, SymbolicLu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};
use std::ffi::{c_int, c_void};
use sundials_sys as sun;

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

    /// Whether a SUNDIALS CSC matrix has exactly this pattern.
    fn matches(&self, col_ptr: &[sun::sunindextype], row_idx: &[sun::sunindextype]) -> bool {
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

/// A new `SUNSparseMatrix` in CSC form with room for `pattern`.
///
/// # Safety
/// `ctx` must be a valid SUNDIALS context.
pub unsafe fn matrix(pattern: &Pattern, ctx: sun::SUNContext) -> sun::SUNMatrix {
    let n = pattern.n as sun::sunindextype;
    // SAFETY: guaranteed by the caller.
    unsafe {
        sun::SUNSparseMatrix(
            n,
            n,
            pattern.nnz() as sun::sunindextype,
            sun::CSC_MAT as c_int,
            ctx,
        )
    }
}

/// Writes a Jacobian into a CSC `SUNSparseMatrix`: the pattern, zeros, then
/// `fill(add)` calls `add(row, column, value)`, adding to the entry; entries outside the
/// pattern are dropped (the pattern comes from the same expressions, so there are none).
///
/// # Safety
/// `jac` must be a valid CSC sparse matrix made by [`matrix`] for `pattern`.
pub unsafe fn write(
    jac: sun::SUNMatrix,
    pattern: &Pattern,
    fill: impl FnOnce(&mut dyn FnMut(usize, usize, f64)),
) {
    let nnz = pattern.nnz();
    // SAFETY: guaranteed by the caller: the index pointers have n + 1 slots and the row
    // indices and values at least nnz (its capacity is the pattern's size).
    let (col_ptr, row_idx, values) = unsafe {
        (
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_IndexPointers(jac), pattern.n + 1),
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_IndexValues(jac), nnz),
            std::slice::from_raw_parts_mut(sun::SUNSparseMatrix_Data(jac), nnz),
        )
    };
    for (to, from) in col_ptr.iter_mut().zip(&pattern.col_ptr) {
        *to = *from as sun::sunindextype;
    }
    for (to, from) in row_idx.iter_mut().zip(&pattern.row_idx) {
        *to = *from as sun::sunindextype;
    }
    values.fill(0.0);
    fill(&mut |i, j, v| {
        if let Some(k) = pattern.slot(i, j) {
            values[k] += v;
        }
    });
}

/// What the linear solver keeps between calls.
struct FaerLu {
    /// The pattern the symbolic factorisation is for.
    pattern: Pattern,
    symbolic: Option<SymbolicLu<usize>>,
    numeric: NumericLu<usize, f64>,
    /// Workspace for factorising and solving, sized once.
    scratch: MemBuffer,
}

impl FaerLu {
    /// Factorises the CSC matrix `a` (its arrays as SUNDIALS holds them).
    fn setup(
        &mut self,
        col_ptr: &[sun::sunindextype],
        row_idx: &[sun::sunindextype],
        values: &[f64],
    ) -> Result<(), ()> {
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
    fn solve(&mut self, x: &mut [f64]) {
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

/// A `SUNLinearSolver` of type "direct" whose setup and solve are faer's sparse LU on
/// CSC matrices of `pattern`. Freed by `SUNLinSolFree`.
///
/// # Safety
/// `ctx` must be a valid SUNDIALS context.
pub unsafe fn solver(pattern: &Pattern, ctx: sun::SUNContext) -> sun::SUNLinearSolver {
    // SAFETY: guaranteed by the caller; checked for null before use.
    let s = unsafe { sun::SUNLinSolNewEmpty(ctx) };
    if s.is_null() {
        return s;
    }
    let content = Box::new(FaerLu {
        pattern: pattern.clone(),
        symbolic: None,
        numeric: NumericLu::new(),
        scratch: MemBuffer::new(StackReq::EMPTY),
    });
    // SAFETY: `s` is a fresh solver with an empty operations table; the content is
    // owned by the solver from here on and released by `free`.
    unsafe {
        (*s).content = Box::into_raw(content).cast();
        let ops = &mut *(*s).ops;
        ops.gettype = Some(solver_type);
        ops.setup = Some(setup);
        ops.solve = Some(solve);
        ops.free = Some(free);
    }
    s
}

unsafe extern "C" fn solver_type(_: sun::SUNLinearSolver) -> sun::SUNLinearSolver_Type {
    sun::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

/// The solver's content.
///
/// # Safety
/// `s` must be a solver made by [`solver`] and not yet freed.
unsafe fn content<'a>(s: sun::SUNLinearSolver) -> &'a mut FaerLu {
    // SAFETY: guaranteed by the caller.
    unsafe { &mut *(*s).content.cast::<FaerLu>() }
}

unsafe extern "C" fn setup(s: sun::SUNLinearSolver, a: sun::SUNMatrix) -> c_int {
    guarded(|| {
        // SAFETY: SUNDIALS passes the solver made by `solver` and the CSC matrix given
        // with it, whose arrays hold n + 1 pointers and `col_ptr[n]` entries.
        unsafe {
            let lu = content(s);
            let n = lu.pattern.n;
            let col_ptr = std::slice::from_raw_parts(sun::SUNSparseMatrix_IndexPointers(a), n + 1);
            let nnz = col_ptr[n] as usize;
            let row_idx = std::slice::from_raw_parts(sun::SUNSparseMatrix_IndexValues(a), nnz);
            let values = std::slice::from_raw_parts(sun::SUNSparseMatrix_Data(a), nnz);
            match lu.setup(col_ptr, row_idx, values) {
                Ok(()) => 0,
                // Singular: recoverable, the integrator tries a smaller step.
                Err(()) => sun::SUNLS_LUFACT_FAIL as c_int,
            }
        }
    })
}

unsafe extern "C" fn solve(
    s: sun::SUNLinearSolver,
    _a: sun::SUNMatrix,
    x: sun::N_Vector,
    b: sun::N_Vector,
    _tol: f64,
) -> c_int {
    guarded(|| {
        // SAFETY: SUNDIALS passes the solver made by `solver` and two serial vectors of
        // the problem's length (possibly the same vector).
        unsafe {
            let lu = content(s);
            let n = lu.pattern.n;
            let (x, b) = (sun::N_VGetArrayPointer(x), sun::N_VGetArrayPointer(b));
            if x != b {
                std::ptr::copy_nonoverlapping(b, x, n);
            }
            lu.solve(std::slice::from_raw_parts_mut(x, n));
            0
        }
    })
}

unsafe extern "C" fn free(s: sun::SUNLinearSolver) -> sun::SUNErrCode {
    if s.is_null() {
        return 0;
    }
    // SAFETY: the content was made by `Box::into_raw` in `solver` and is released once
    // here, before the empty solver itself.
    unsafe {
        let content = (*s).content;
        if !content.is_null() {
            drop(Box::from_raw(content.cast::<FaerLu>()));
            (*s).content = std::ptr::null_mut::<c_void>();
        }
        sun::SUNLinSolFreeEmpty(s);
    }
    0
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
        let mut lu = FaerLu {
            pattern: pattern.clone(),
            symbolic: None,
            numeric: NumericLu::new(),
            scratch: MemBuffer::new(StackReq::EMPTY),
        };
        let ptr: Vec<sun::sunindextype> = pattern.col_ptr.iter().map(|&p| p as _).collect();
        let rows: Vec<sun::sunindextype> = pattern.row_idx.iter().map(|&i| i as _).collect();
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
