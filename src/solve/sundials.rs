//! The SUNDIALS objects bgl owns: the context, vectors, matrices and linear solvers (faer's
//! sparse LU among them, behind SUNDIALS' solver table), each freed on drop; slices over
//! them; the Jacobian writer; flag names.

use super::sparse::{FaerLu, Pattern};
use super::{Failure, Matrix};
use std::ffi::{c_int, c_long, c_void, CStr};
use sundials_sys as sun;

/// A SUNDIALS context, freed on drop, with SUNDIALS' own error printing switched off
/// (bgl reports failures itself).
pub struct Context(pub sun::SUNContext);

impl Context {
    pub fn new() -> Result<Context, Failure> {
        let mut ctx: sun::SUNContext = std::ptr::null_mut();
        // SAFETY: creates a context into a local out-pointer; checked before use.
        let flag = unsafe { sun::SUNContext_Create(sun::SUN_COMM_NULL, &mut ctx) };
        if flag < 0 || ctx.is_null() {
            return Err(setup_failure("a context", flag, None));
        }
        // SAFETY: `ctx` is a valid context.
        unsafe { sun::SUNContext_ClearErrHandlers(ctx) };
        Ok(Context(ctx))
    }

    /// A serial vector holding `values`, freed on drop.
    pub fn vector(&self, values: &[f64]) -> Result<Vector, Failure> {
        // SAFETY: a new vector in a valid context; checked for null before use.
        let v = unsafe { sun::N_VNew_Serial(values.len() as i64, self.0) };
        if v.is_null() {
            return Err(setup_failure("a vector", -1, None));
        }
        let mut vector = Vector(v, values.len());
        vector.slice_mut().copy_from_slice(values);
        Ok(vector)
    }
}

impl Drop for Context {
    fn drop(&mut self) {
        // SAFETY: created by SUNContext_Create, freed once; everything made in it is
        // dropped first (every owner declares its context last).
        unsafe { sun::SUNContext_Free(&mut self.0) };
    }
}

/// A matrix and the direct solver over it (dense, band or sparse), freed on drop.
pub struct DirectSolver {
    pub matrix: sun::SUNMatrix,
    pub linear: sun::SUNLinearSolver,
}

impl Context {
    /// A direct solver for the vectors like `y`, over the matrix chosen.
    pub fn direct_solver(&self, y: &Vector, kind: &Matrix) -> Result<DirectSolver, Failure> {
        let n = y.1 as i64;
        // SAFETY: a new matrix in a valid context; checked for null before use.
        let matrix = unsafe {
            match kind {
                Matrix::Dense => sun::SUNDenseMatrix(n, n, self.0),
                Matrix::Band(mu, ml) => sun::SUNBandMatrix(n, *mu as i64, *ml as i64, self.0),
                Matrix::Sparse(pattern) => sparse_matrix(pattern, self.0),
            }
        };
        if matrix.is_null() {
            return Err(setup_failure("the matrix", -1, None));
        }
        // SAFETY: a solver for a valid vector and matrix of matching size.
        let linear = unsafe {
            match kind {
                Matrix::Dense => sun::SUNLinSol_Dense(y.0, matrix, self.0),
                Matrix::Band(..) => sun::SUNLinSol_Band(y.0, matrix, self.0),
                Matrix::Sparse(pattern) => sparse_solver(pattern, self.0),
            }
        };
        let solver = DirectSolver { matrix, linear };
        if linear.is_null() {
            return Err(setup_failure("the linear solver", -1, None));
        }
        Ok(solver)
    }
}

impl Drop for DirectSolver {
    fn drop(&mut self) {
        // SAFETY: created in `direct_solver`, freed once, the solver before its matrix;
        // null pointers are skipped.
        unsafe {
            if !self.linear.is_null() {
                sun::SUNLinSolFree(self.linear);
            }
            sun::SUNMatDestroy(self.matrix);
        }
    }
}

/// The entries of an `n`×`n` dense matrix, zeroed, column after column: entry (i, j)
/// is at `j * n + i`. No allocation, so the Jacobian callbacks allocate nothing.
///
/// # Safety
/// `jac` must be a valid dense SUNMatrix with `n` columns of `n` reals, not otherwise
/// borrowed while the slice lives.
pub unsafe fn zeroed_dense<'a>(jac: sun::SUNMatrix, n: usize) -> &'a mut [f64] {
    // SAFETY: guaranteed by the caller; a dense matrix keeps its columns contiguous.
    let data = unsafe { std::slice::from_raw_parts_mut(sun::SUNDenseMatrix_Data(jac), n * n) };
    data.fill(0.0);
    data
}

/// Writes a Jacobian into a dense, banded or sparse matrix: zeroed, then `fill(add)`
/// calls `add(row, column, value)`, which adds the value to the entry.
///
/// # Safety
/// `jac` must be a valid `n`×`n` matrix of the kind given, made by
/// [`Context::direct_solver`]; every entry `fill` sets lies inside a band matrix's bands.
pub unsafe fn write_jacobian(
    jac: sun::SUNMatrix,
    n: usize,
    kind: &Matrix,
    fill: impl FnOnce(&mut dyn FnMut(usize, usize, f64)),
) {
    match kind {
        // SAFETY: guaranteed by the caller; a band column pointer addresses the diagonal.
        Matrix::Band(..) => unsafe {
            sun::SUNMatZero(jac);
            fill(&mut |i, j, v| {
                *sun::SUNBandMatrix_Column(jac, j as i64).offset(i as isize - j as isize) += v
            });
        },
        // SAFETY: guaranteed by the caller.
        Matrix::Sparse(pattern) => unsafe { write_sparse(jac, pattern, fill) },
        Matrix::Dense => {
            // SAFETY: guaranteed by the caller.
            let data = unsafe { zeroed_dense(jac, n) };
            fill(&mut |i, j, v| data[j * n + i] += v);
        }
    }
}

/// A new `SUNSparseMatrix` in CSC form with room for `pattern`.
///
/// # Safety
/// `ctx` must be a valid SUNDIALS context.
unsafe fn sparse_matrix(pattern: &Pattern, ctx: sun::SUNContext) -> sun::SUNMatrix {
    let n = pattern.n as sun::sunindextype;
    let nnz = pattern.nnz() as sun::sunindextype;
    // SAFETY: guaranteed by the caller.
    unsafe { sun::SUNSparseMatrix(n, n, nnz, sun::CSC_MAT as c_int, ctx) }
}

/// Writes a Jacobian into a CSC `SUNSparseMatrix`: the pattern, zeros, then
/// `fill(add)`; entries outside the pattern are dropped (the pattern comes from the same
/// expressions, so there are none).
///
/// # Safety
/// `jac` must be a valid CSC sparse matrix made by [`sparse_matrix`] for `pattern`.
unsafe fn write_sparse(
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

/// A `SUNLinearSolver` of type "direct" whose setup and solve are faer's sparse LU on
/// CSC matrices of `pattern`. Freed by `SUNLinSolFree`.
///
/// # Safety
/// `ctx` must be a valid SUNDIALS context.
unsafe fn sparse_solver(pattern: &Pattern, ctx: sun::SUNContext) -> sun::SUNLinearSolver {
    // SAFETY: guaranteed by the caller; checked for null before use.
    let s = unsafe { sun::SUNLinSolNewEmpty(ctx) };
    if s.is_null() {
        return s;
    }
    let content = Box::new(FaerLu::new(pattern));
    // SAFETY: `s` is a fresh solver with an empty operations table; the content is
    // owned by the solver from here on and released by `free_lu`.
    unsafe {
        (*s).content = Box::into_raw(content).cast();
        let ops = &mut *(*s).ops;
        ops.gettype = Some(lu_type);
        ops.setup = Some(setup_lu);
        ops.solve = Some(solve_lu);
        ops.free = Some(free_lu);
    }
    s
}

unsafe extern "C" fn lu_type(_: sun::SUNLinearSolver) -> sun::SUNLinearSolver_Type {
    sun::SUNLinearSolver_Type_SUNLINEARSOLVER_DIRECT
}

/// The sparse solver's content.
///
/// # Safety
/// `s` must be a solver made by [`sparse_solver`] and not yet freed.
unsafe fn lu<'a>(s: sun::SUNLinearSolver) -> &'a mut FaerLu {
    // SAFETY: guaranteed by the caller.
    unsafe { &mut *(*s).content.cast::<FaerLu>() }
}

unsafe extern "C" fn setup_lu(s: sun::SUNLinearSolver, a: sun::SUNMatrix) -> c_int {
    guarded(|| {
        // SAFETY: SUNDIALS passes the solver made by `sparse_solver` and the CSC matrix
        // given with it, whose arrays hold n + 1 pointers and `col_ptr[n]` entries.
        unsafe {
            let lu = lu(s);
            let n = lu.n();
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

unsafe extern "C" fn solve_lu(
    s: sun::SUNLinearSolver,
    _a: sun::SUNMatrix,
    x: sun::N_Vector,
    b: sun::N_Vector,
    _tol: f64,
) -> c_int {
    guarded(|| {
        // SAFETY: SUNDIALS passes the solver made by `sparse_solver` and two serial
        // vectors of the problem's length (possibly the same vector).
        unsafe {
            let lu = lu(s);
            let n = lu.n();
            let (x, b) = (sun::N_VGetArrayPointer(x), sun::N_VGetArrayPointer(b));
            if x != b {
                std::ptr::copy_nonoverlapping(b, x, n);
            }
            lu.solve(std::slice::from_raw_parts_mut(x, n));
            0
        }
    })
}

unsafe extern "C" fn free_lu(s: sun::SUNLinearSolver) -> sun::SUNErrCode {
    if s.is_null() {
        return 0;
    }
    // SAFETY: the content was made by `Box::into_raw` in `sparse_solver` and is released
    // once here, before the empty solver itself.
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

/// A serial N_Vector and its length, freed on drop.
pub struct Vector(pub sun::N_Vector, pub usize);

impl Vector {
    pub fn slice(&self) -> &[f64] {
        // SAFETY: a valid serial vector of this length, alive as long as `self`.
        unsafe { slice(self.0, self.1) }
    }

    pub fn slice_mut(&mut self) -> &mut [f64] {
        // SAFETY: as above, and `&mut self` rules out another borrow through `self`.
        unsafe { slice(self.0, self.1) }
    }
}

impl Drop for Vector {
    fn drop(&mut self) {
        // SAFETY: created by N_VNew_Serial, destroyed once.
        unsafe { sun::N_VDestroy(self.0) };
    }
}

/// Borrows an N_Vector's data.
///
/// # Safety
/// `v` must be a valid serial N_Vector of length `n` that outlives the slice and is not
/// aliased mutably elsewhere while it is used.
pub unsafe fn slice<'a>(v: sun::N_Vector, n: usize) -> &'a mut [f64] {
    // SAFETY: guaranteed by the caller.
    unsafe { std::slice::from_raw_parts_mut(sun::N_VGetArrayPointer(v), n) }
}

extern "C" {
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}

/// The name of a solver flag, from CVodeGetReturnFlagName or IDAGetReturnFlagName.
pub fn flag_name(
    flag: c_int,
    name_of: unsafe extern "C" fn(c_long) -> *mut std::ffi::c_char,
) -> String {
    // SAFETY: the name functions return a freshly malloc'd NUL-terminated string (or
    // null), which is copied and then freed here.
    unsafe {
        let p = name_of(flag.into());
        if p.is_null() {
            return format!("flag {flag}");
        }
        let name = CStr::from_ptr(p).to_string_lossy().into_owned();
        libc_free(p.cast());
        name
    }
}

/// A set-up call failed: bgl handed the solver something it rejects.
pub fn setup_failure(what: &str, flag: c_int, name: Option<String>) -> Failure {
    Failure {
        time: 0.0,
        step: 0.0,
        flag: name.unwrap_or_else(|| format!("flag {flag}")),
        cause: format!("SUNDIALS rejected {what}"),
        state: None,
        residual: None,
        point: None,
    }
}

/// The variable with the largest weighted local error, if the estimate says anything.
pub fn largest_weighted(errors: &[f64], weights: &[f64]) -> Option<usize> {
    errors
        .iter()
        .zip(weights)
        .map(|(e, w)| (e * w).abs())
        .enumerate()
        .filter(|(_, v)| v.is_finite() && *v > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// Why a run stopped whose root callback failed.
pub const ROOT_FAILED: &str = "a relation's condition (a comparison in an `if`, a `when` or an `assert`) is not a number here (a division by zero, or a function outside its domain)";

/// What a root callback answers: failure (the run stops with the solver's "root function
/// failed") where a gap is not a number or the time is not finite. The solvers' root
/// search, given either, never narrows its interval and would not return.
pub fn root_status(t: f64, gaps: &[f64]) -> c_int {
    if t.is_finite() && !gaps.iter().any(|g| g.is_nan()) {
        0
    } else {
        1
    }
}

/// Error weights scaled by each variable's largest magnitude so far:
/// `1/(rtol·max|y_i| + atol)`. A state that lives at 1e-4 is then held to `rtol` of its
/// own size, not to an absolute tolerance larger than a tenth of it.
pub struct Weights {
    pub rtol: f64,
    pub atol: f64,
    pub peak: Vec<f64>,
}

impl Weights {
    pub fn new(settings: &super::Settings, n: usize) -> Option<Weights> {
        settings.scaled_atol.then(|| Weights {
            rtol: settings.rtol,
            atol: settings.atol,
            peak: vec![0.0; n],
        })
    }

    pub fn fill(&mut self, y: &[f64], ewt: &mut [f64]) {
        for ((p, y), w) in self.peak.iter_mut().zip(y).zip(ewt) {
            *p = p.max(y.abs());
            *w = 1.0 / (self.rtol * *p + self.atol);
        }
    }
}

/// Runs a callback body, turning a panic into SUNDIALS' "unrecoverable" flag.
pub fn guarded(body: impl FnOnce() -> c_int) -> c_int {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(body)).unwrap_or(-1)
}

/// While alive, the thread's floating point flushes subnormal numbers to zero (x86-64's
/// FTZ and DAZ); dropped, it restores the previous mode. A long chain whose far end is
/// still at rest holds states of 1e-320 that would otherwise make every vector operation
/// on them about a hundred times slower; values that small mean nothing physically.
pub struct FlushSubnormals {
    #[cfg(target_arch = "x86_64")]
    saved: u32,
}

#[cfg(target_arch = "x86_64")]
#[allow(deprecated)] // `_mm_getcsr`/`_mm_setcsr`: std offers no other way short of asm.
impl FlushSubnormals {
    const FTZ_DAZ: u32 = 0x8040;

    pub fn new() -> FlushSubnormals {
        use std::arch::x86_64::{_mm_getcsr, _mm_setcsr};
        // SAFETY: reads and writes this thread's SSE control register; FTZ and DAZ only
        // change how subnormal results and operands are treated.
        let saved = unsafe { _mm_getcsr() };
        // SAFETY: as above.
        unsafe { _mm_setcsr(saved | Self::FTZ_DAZ) };
        FlushSubnormals { saved }
    }
}

#[cfg(target_arch = "x86_64")]
#[allow(deprecated)]
impl Drop for FlushSubnormals {
    fn drop(&mut self) {
        // SAFETY: restores the control register read in `new`.
        unsafe { std::arch::x86_64::_mm_setcsr(self.saved) };
    }
}

#[cfg(not(target_arch = "x86_64"))]
impl FlushSubnormals {
    pub fn new() -> FlushSubnormals {
        FlushSubnormals {}
    }
}

#[cfg(all(test, target_arch = "x86_64"))]
mod tests {
    use super::FlushSubnormals;
    use std::hint::black_box;

    #[test]
    fn subnormals_flush_while_the_guard_lives_and_not_after() {
        let tiny = black_box(1e-310_f64);
        {
            let _flush = FlushSubnormals::new();
            assert_eq!(black_box(tiny * 1.0), 0.0);
        }
        assert_eq!(black_box(tiny * 1.0), 1e-310);
    }
}
