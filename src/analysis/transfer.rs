//! Transfer functions by the Faddeev–LeVerrier recursion (numeric and symbolic), poles,
//! zeros and modes.

use super::linear::{Linear, Numeric};
use crate::solve::eigenvalues;
use crate::symbolic::{simplify, Expr};
use nalgebra::{Complex, DMatrix};

/// `H(s) = num(s)/den(s)`, coefficients from the constant term up.
#[derive(Clone, Debug)]
pub struct TransferFunction {
    pub numerator: Vec<f64>,
    pub denominator: Vec<f64>,
    pub symbolic: Option<(Vec<Expr>, Vec<Expr>)>,
    /// A's eigenvalues.
    pub poles: Vec<Complex<f64>>,
    /// The eigenvalues of the zero dynamics: the dynamics that hold the output at zero.
    pub zeros: Vec<Complex<f64>>,
    /// H(0), or infinite when the system integrates.
    pub gain: f64,
    /// How far the polynomials' ratio is from `C (sI − A)⁻¹ B + D` at frequencies across
    /// the modes, relative to the response's size there: the recursion's coefficients
    /// lose their digits as the order grows.
    pub coefficient_error: f64,
}

/// The most states a transfer function or the modes are worked out for: both cost n⁴.
pub const MAX_MODAL_STATES: usize = 400;

/// A usage error for a model with more states than [`MAX_MODAL_STATES`].
pub fn modal_limit(states: usize, what: &str) -> Result<(), crate::diagnostics::Diagnostic> {
    state_limit(states, MAX_MODAL_STATES, what, "their cost grows as the fourth power of the states: `bgl bode` and `bgl step` evaluate the response directly, and `bgl linear` gives A, B, C, D")
}

/// The most states a symbolic transfer function is worked out for: its recursion is n⁴
/// operations on expressions that grow with each (a 20-mass chain, 40 states, took 27 s
/// and 130 MB; 12 masses 2.2 s).
pub const MAX_SYMBOLIC_STATES: usize = 24;

/// A usage error for `--symbolic` on more states than [`MAX_SYMBOLIC_STATES`].
pub fn symbolic_limit(states: usize) -> Result<(), crate::diagnostics::Diagnostic> {
    state_limit(states, MAX_SYMBOLIC_STATES, "symbolic transfer functions", "leave out --symbolic for the numeric transfer function, or take `bgl linear --symbolic` for A, B, C and D in the parameters")
}

/// A usage error for more than `most` states, for `what`.
fn state_limit(
    states: usize,
    most: usize,
    what: &str,
    help: &str,
) -> Result<(), crate::diagnostics::Diagnostic> {
    use crate::diagnostics::{code, Diagnostic};
    if states <= most {
        return Ok(());
    }
    Err(Diagnostic::error(
        code::USAGE,
        format!(
            "the model has {states} states, more than the {most} that {what} are worked out for"
        ),
    )
    .help(help))
}

/// The largest relative distance between a transfer function's polynomials and the
/// response they stand for that is not worth a warning: a millionth.
pub const COEFFICIENT_TOLERANCE: f64 = 1e-6;

/// The warning for a transfer function whose polynomials have lost their accuracy.
pub fn inaccurate(tf: &TransferFunction) -> Option<crate::diagnostics::Diagnostic> {
    use crate::diagnostics::{code, Diagnostic};
    if tf.coefficient_error <= COEFFICIENT_TOLERANCE {
        return None;
    }
    let warning = Diagnostic::warning(
        code::INACCURATE_POLYNOMIALS,
        format!(
            "the polynomials of this transfer function of order {} are {} off the response they stand for",
            tf.denominator.len().saturating_sub(1),
            if tf.coefficient_error.is_finite() {
                format!("{:.1e} (relative)", tf.coefficient_error)
            } else {
                "entirely".to_string()
            }
        ),
    )
    .help("their coefficients lose digits as the order grows: the poles (A's eigenvalues) and the zeros (of the zero dynamics) are computed apart and hold; `bgl bode` gives the response itself");
    Some(warning)
}

/// The usage error for eigenvalues that did not converge.
pub fn unconverged() -> crate::diagnostics::Diagnostic {
    use crate::diagnostics::{code, Diagnostic};
    Diagnostic::error(code::USAGE, "the eigenvalues of A did not converge")
        .help("check A with `bgl linear` for entries of very different sizes (units that differ by many orders of magnitude)")
}

/// The characteristic polynomial's coefficients c_0..c_n (c_n = 1) and, for each M_k of
/// adj(sI − A) = Σ M_k s^(n−k), `C M_k B` for one input and output, by Faddeev–LeVerrier
/// (the matrices themselves are not kept: n of them would be n³ numbers).
fn leverrier(
    a: &DMatrix<f64>,
    c_row: &nalgebra::RowDVector<f64>,
    b_col: &nalgebra::DVector<f64>,
) -> (Vec<f64>, Vec<f64>) {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let mut cmb = Vec::with_capacity(n);
    let mut m = DMatrix::<f64>::zeros(n, n);
    for k in 1..=n {
        m = a * &m + DMatrix::identity(n, n) * c[n - k + 1];
        let am = a * &m;
        c[n - k] = -am.trace() / k as f64;
        cmb.push((c_row * &m * b_col)[(0, 0)]);
    }
    (c, cmb)
}

/// The transmission zeros of one input and output: with the relative degree r (the first
/// Markov parameter C Aʳ⁻¹ B that is not zero), the eigenvalues of
/// A − B (C Aʳ⁻¹ B)⁻¹ C Aʳ, the dynamics that hold the output at zero, but the r at the
/// origin that the feedback adds (the output and its first r − 1 rates); with a direct
/// term D, those of A − B C / D. `None` when an eigenvalue problem does not converge.
fn zeros(num: &Numeric, input: usize, output: usize) -> Option<Vec<Complex<f64>>> {
    let a = &num.a;
    let b = num.b.column(input).into_owned();
    let c = num.c.row(output).into_owned();
    let d = num.d[(output, input)];
    if d != 0.0 {
        return eigenvalues(&(a - &b * &c / d));
    }
    let Some(r) = super::frequency::relative_degree(num, input, output) else {
        return Some(Vec::new());
    };
    let c_power = (1..r).fold(c, |row, _| row * a);
    let markov = (&c_power * &b)[(0, 0)];
    let mut e = eigenvalues(&(a - &b * (&c_power * a) / markov))?;
    e.sort_by(|p, q| p.norm().total_cmp(&q.norm()));
    // The feedback's r eigenvalues at the origin are a ring of round-off about it; zeros
    // there too would be the ring's farthest (a grounded chain's far end had one at
    // −0.5), so they are counted apart and put at 0 exactly.
    let at_origin = zeros_at_origin(num, input, output, a.nrows().saturating_sub(r));
    let mut kept = e.split_off((r + at_origin).min(e.len()));
    kept.extend(std::iter::repeat_n(Complex::new(0.0, 0.0), at_origin));
    Some(kept)
}

/// The multiplicity of s = 0 as a zero, up to `most`: H(s) − D = −Σₖ C A⁻⁽ᵏ⁺¹⁾ B sᵏ
/// about the origin, so it is the number of leading moments C A⁻⁽ᵏ⁺¹⁾ B that are zero
/// (below 1e-10 of |C| |A⁻⁽ᵏ⁺¹⁾ B|, round-off). 0 when A is singular: a pole at the
/// origin, which such a zero would cancel.
fn zeros_at_origin(num: &Numeric, input: usize, output: usize, most: usize) -> usize {
    let lu = num.a.clone().lu();
    let c = num.c.row(output);
    let mut x = num.b.column(input).into_owned();
    for k in 0..most {
        let Some(next) = lu.solve(&x) else {
            return 0;
        };
        x = next;
        let scale = x.norm();
        if !(scale > 0.0 && scale.is_finite()) {
            return 0;
        }
        x /= scale;
        if (c * &x)[(0, 0)].abs() > 1e-10 * c.norm() {
            return k;
        }
    }
    most
}

/// The largest distance between the polynomials' ratio and the response itself at
/// frequencies over the modes' range, relative to the largest response there.
fn coefficient_error(
    num: &Numeric,
    (input, output): (usize, usize),
    (numerator, denominator): (&[f64], &[f64]),
    poles: &[Complex<f64>],
) -> f64 {
    let n = num.a.nrows();
    if n == 0 {
        return 0.0;
    }
    let (low, high) = super::frequency::range_of(poles);
    let polynomial = |p: &[f64], s: Complex<f64>| {
        p.iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, c| acc * s + c)
    };
    let response = super::frequency::Response::of(num, input, output);
    let (mut worst, mut size) = (0.0_f64, 0.0_f64);
    for k in 0..7 {
        let omega = low * (high / low).powf(k as f64 / 6.0);
        let s = Complex::new(0.0, omega);
        let direct = response.at(s);
        if !direct.norm().is_finite() {
            continue;
        }
        let ratio = polynomial(numerator, s) / polynomial(denominator, s);
        let distance = (ratio - direct).norm();
        // Coefficients that overflowed are as far off as can be.
        worst = if distance.is_nan() {
            f64::INFINITY
        } else {
            worst.max(distance)
        };
        size = size.max(direct.norm());
    }
    if size > 0.0 {
        worst / size
    } else if worst > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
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

/// The transfer function from `input` to `output`: its polynomials (and with `symbolic`
/// theirs on expressions), poles, zeros and static gain; a usage error for more states
/// than [`MAX_MODAL_STATES`] (or [`MAX_SYMBOLIC_STATES`] with `symbolic`), or when an
/// eigenvalue problem does not converge.
pub fn transfer_function(
    lin: &Linear,
    num: &Numeric,
    input: usize,
    output: usize,
    symbolic: bool,
) -> Result<TransferFunction, crate::diagnostics::Diagnostic> {
    modal_limit(num.a.nrows(), "transfer functions")?;
    if symbolic {
        symbolic_limit(num.a.nrows())?;
    }
    let poles = eigenvalues(&num.a).ok_or_else(unconverged)?;
    let zeros = zeros(num, input, output).ok_or_else(unconverged)?;
    let n = num.a.nrows();
    let c_row = num.c.row(output).into_owned();
    let b_col = num.b.column(input).into_owned();
    let (den, cmb) = leverrier(&num.a, &c_row, &b_col);
    let d = num.d[(output, input)];
    // num(s) = Σ_k (C M_k B)_yu s^(n−k) + D_yu den(s)
    let mut numerator: Vec<f64> = den.iter().map(|c| c * d).collect();
    for (k, v) in cmb.iter().enumerate() {
        numerator[n - (k + 1)] += v;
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
    Ok(TransferFunction {
        coefficient_error: coefficient_error(num, (input, output), (&numerator, &den), &poles),
        poles,
        zeros,
        numerator,
        denominator: den,
        symbolic,
        gain,
    })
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

/// A's modes, slowest first; `None` when its eigenvalues do not converge.
pub fn modes(a: &DMatrix<f64>) -> Option<Vec<Mode>> {
    let n = a.nrows();
    if n == 0 {
        return Some(Vec::new());
    }
    let ac: DMatrix<Complex<f64>> = a.map(|v| Complex::new(v, 0.0));
    let act = ac.transpose();
    let mut eigenvalues = eigenvalues(a)?;
    eigenvalues.sort_by(|x, y| x.norm().total_cmp(&y.norm()).then(x.im.total_cmp(&y.im)));
    let modes = eigenvalues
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
        .collect();
    Some(modes)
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
