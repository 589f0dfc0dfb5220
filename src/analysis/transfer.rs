//! Transfer functions by the Faddeev–LeVerrier recursion (numeric and symbolic), poles,
//! zeros and modes.

use super::linear::{Linear, Numeric};
use crate::symbolic::{simplify, Expr};
use nalgebra::{Complex, DMatrix};

/// `H(s) = num(s)/den(s)`, coefficients from the constant term up.
#[derive(Clone, Debug)]
pub struct TransferFunction {
    pub numerator: Vec<f64>,
    pub denominator: Vec<f64>,
    pub symbolic: Option<(Vec<Expr>, Vec<Expr>)>,
    pub poles: Vec<Complex<f64>>,
    pub zeros: Vec<Complex<f64>>,
    /// H(0), or infinite when the system integrates.
    pub gain: f64,
}

/// The characteristic polynomial coefficients c_0..c_n (c_n = 1) and the matrices M_k of
/// adj(sI − A) = Σ M_k s^(n−k), by Faddeev–LeVerrier.
fn leverrier(a: &DMatrix<f64>) -> (Vec<f64>, Vec<DMatrix<f64>>) {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let mut ms = Vec::with_capacity(n);
    let mut m = DMatrix::<f64>::zeros(n, n);
    for k in 1..=n {
        m = a * &m + DMatrix::identity(n, n) * c[n - k + 1];
        let am = a * &m;
        c[n - k] = -am.trace() / k as f64;
        ms.push(m.clone());
    }
    (c, ms)
}

type SymbolicMatrix = Vec<Vec<Expr>>;

fn sym_mul(x: &SymbolicMatrix, y: &SymbolicMatrix) -> SymbolicMatrix {
    let (rows, inner, cols) = (x.len(), y.len(), y.first().map_or(0, Vec::len));
    (0..rows)
        .map(|i| {
            (0..cols)
                .map(|j| {
                    simplify(&Expr::Add(
                        (0..inner)
                            .map(|k| x[i][k].clone() * y[k][j].clone())
                            .collect(),
                    ))
                })
                .collect()
        })
        .collect()
}

/// The same recursion on expressions.
fn leverrier_symbolic(a: &SymbolicMatrix) -> (Vec<Expr>, Vec<SymbolicMatrix>) {
    let n = a.len();
    let mut c = vec![Expr::zero(); n + 1];
    c[n] = Expr::one();
    let mut ms = Vec::with_capacity(n);
    let mut m: SymbolicMatrix = vec![vec![Expr::zero(); n]; n];
    for k in 1..=n {
        let mut next = sym_mul(a, &m);
        for (i, row) in next.iter_mut().enumerate() {
            row[i] = simplify(&(row[i].clone() + c[n - k + 1].clone()));
        }
        m = next;
        let am = sym_mul(a, &m);
        let trace = Expr::Add((0..n).map(|i| am[i][i].clone()).collect());
        c[n - k] = simplify(&(Expr::Num(-1.0 / k as f64) * trace));
        ms.push(m.clone());
    }
    (c, ms)
}

/// Roots of a polynomial given from the constant term up (leading zeros trimmed).
fn roots(coefficients: &[f64]) -> Vec<Complex<f64>> {
    let scale = coefficients.iter().fold(0.0_f64, |m, c| m.max(c.abs()));
    let mut c = coefficients.to_vec();
    while c.len() > 1 && c.last().is_some_and(|v| v.abs() <= 1e-12 * scale) {
        c.pop();
    }
    let degree = c.len() - 1;
    if degree == 0 {
        return Vec::new();
    }
    let lead = c[degree];
    let companion = DMatrix::from_fn(degree, degree, |i, j| {
        if i == 0 {
            -c[degree - 1 - j] / lead
        } else if i == j + 1 {
            1.0
        } else {
            0.0
        }
    });
    companion.complex_eigenvalues().iter().copied().collect()
}

pub fn transfer_function(
    lin: &Linear,
    num: &Numeric,
    input: usize,
    output: usize,
    symbolic: bool,
) -> TransferFunction {
    let n = num.a.nrows();
    let (den, ms) = leverrier(&num.a);
    let d = num.d[(output, input)];
    // num(s) = Σ_k (C M_k B)_yu s^(n−k) + D_yu den(s)
    let mut numerator: Vec<f64> = den.iter().map(|c| c * d).collect();
    for (k, m) in ms.iter().enumerate() {
        let cmb = (num.c.row(output) * m * num.b.column(input))[(0, 0)];
        numerator[n - (k + 1)] += cmb;
    }
    let symbolic = symbolic.then(|| {
        let (den, ms) = leverrier_symbolic(&lin.a);
        let mut numerator: Vec<Expr> = den
            .iter()
            .map(|c| simplify(&(c.clone() * lin.d[output][input].clone())))
            .collect();
        for (k, m) in ms.iter().enumerate() {
            let c_row = vec![lin.c[output].clone()];
            let b_col: SymbolicMatrix = lin.b.iter().map(|r| vec![r[input].clone()]).collect();
            let cmb = sym_mul(&sym_mul(&c_row, m), &b_col)[0][0].clone();
            numerator[n - (k + 1)] = simplify(&(numerator[n - (k + 1)].clone() + cmb));
        }
        (numerator, den)
    });
    let gain = if den[0] != 0.0 {
        numerator[0] / den[0]
    } else {
        f64::INFINITY
    };
    TransferFunction {
        poles: roots(&den),
        zeros: roots(&numerator),
        numerator,
        denominator: den,
        symbolic,
        gain,
    }
}

/// One eigenvalue of A and how much each state takes part in it.
#[derive(Clone, Debug)]
pub struct Mode {
    pub eigenvalue: Complex<f64>,
    /// |λ| in rad/s.
    pub natural_frequency: f64,
    /// −Re λ / |λ|.
    pub damping: f64,
    /// Each state's participation factor `|l_i r_i| / Σ_j |l_j r_j|` (`r` and `l` the
    /// right and left eigenvectors): its share of the mode, summing to 1, and the same
    /// whatever units the states are in (an undamped oscillator's two states take half
    /// each).
    pub participation: Vec<f64>,
}

pub fn modes(a: &DMatrix<f64>) -> Vec<Mode> {
    let n = a.nrows();
    if n == 0 {
        return Vec::new();
    }
    let ac: DMatrix<Complex<f64>> = a.map(|v| Complex::new(v, 0.0));
    let act = ac.transpose();
    let mut eigenvalues: Vec<Complex<f64>> = a.complex_eigenvalues().iter().copied().collect();
    eigenvalues.sort_by(|x, y| x.norm().total_cmp(&y.norm()).then(x.im.total_cmp(&y.im)));
    eigenvalues
        .into_iter()
        .map(|l| {
            let right = eigenvector(&ac, l);
            // Aᵀ·w = λ·w: the left eigenvector.
            let left = eigenvector(&act, l);
            let products: Vec<f64> = right
                .iter()
                .zip(&left)
                .map(|(r, w)| (r * w).norm())
                .collect();
            let total: f64 = products.iter().sum();
            let participation = if total > 0.0 && total.is_finite() {
                products.iter().map(|p| p / total).collect()
            } else {
                // A defective eigenvalue (no left eigenvector that meets the right one):
                // the right eigenvector's shape.
                let largest = right
                    .iter()
                    .fold(0.0_f64, |m, z| m.max(z.norm()))
                    .max(f64::MIN_POSITIVE);
                right.iter().map(|z| z.norm() / largest).collect()
            };
            let norm = l.norm();
            Mode {
                eigenvalue: l,
                natural_frequency: norm,
                damping: if norm > 0.0 { -l.re / norm } else { 0.0 },
                participation,
            }
        })
        .collect()
}

/// The eigenvector of `a` for its eigenvalue `l`, by inverse iteration just beside it,
/// scaled to a largest component of 1.
fn eigenvector(a: &DMatrix<Complex<f64>>, l: Complex<f64>) -> nalgebra::DVector<Complex<f64>> {
    let n = a.nrows();
    let shift = l + Complex::new(1e-9 * (1.0 + l.norm()), 1e-9 * (1.0 + l.norm()));
    let lu = (a - DMatrix::<Complex<f64>>::identity(n, n) * shift).lu();
    let mut v = nalgebra::DVector::from_element(n, Complex::new(1.0, 0.0));
    for _ in 0..3 {
        if let Some(next) = lu.solve(&v) {
            let norm = next.iter().fold(0.0_f64, |m, z| m.max(z.norm()));
            v = if norm > 0.0 && norm.is_finite() {
                next / Complex::new(norm, 0.0)
            } else {
                next
            };
        }
    }
    v
}
