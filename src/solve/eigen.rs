//! Eigenvalues of a real matrix with a bounded QR iteration.

use nalgebra::{Complex, DMatrix};

/// The eigenvalues of `a`, or `None` when the QR iteration does not converge within a
/// bound (nalgebra's unbounded one can go on for ever, as it did on the companion matrix
/// of a transfer function of order 160).
pub fn eigenvalues(a: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    if a.nrows() == 0 {
        return Some(Vec::new());
    }
    let steps = 100 * a.nrows().max(10);
    let schur = nalgebra::linalg::Schur::try_new(a.clone(), f64::EPSILON, steps)?;
    Some(schur.complex_eigenvalues().iter().copied().collect())
}
