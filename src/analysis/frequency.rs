//! Frequency response: H(jω) = C (jωI − A)⁻¹ B + D on a logarithmic grid.

use super::linear::Numeric;
use crate::diagnostics::{code, Diagnostic};
use nalgebra::Complex;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodePoint {
    /// rad/s
    pub omega: f64,
    pub magnitude_db: f64,
    /// Degrees, unwrapped along the grid.
    pub phase_deg: f64,
}

/// Bode's default range: a decade below the slowest pole and above the fastest, or
/// 0.1 … 100 rad/s when the model has no oscillating or decaying mode.
pub fn default_range(num: &Numeric) -> (f64, f64) {
    range_of(&super::eigenvalues(&num.a).unwrap_or_default())
}

/// The same range from the poles.
pub fn range_of(poles: &[Complex<f64>]) -> (f64, f64) {
    let speeds: Vec<f64> = poles
        .iter()
        .map(|l| l.norm())
        .filter(|w| *w > 0.0)
        .collect();
    let slow = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let fast = speeds.iter().copied().fold(0.0, f64::max);
    (
        if slow.is_finite() { slow / 10.0 } else { 0.1 },
        if fast > 0.0 { fast * 10.0 } else { 100.0 },
    )
}

/// The first point where the response is not a finite number.
pub fn first_non_finite(points: &[BodePoint]) -> Option<&BodePoint> {
    points
        .iter()
        .find(|p| !(p.omega.is_finite() && p.magnitude_db.is_finite() && p.phase_deg.is_finite()))
}

/// Whether the output responds to the input at all: through D, or through A and B. The
/// states the input reaches through A's pattern must include one the output reads; up
/// to [`MAX_MODAL_STATES`](super::MAX_MODAL_STATES) states a Markov parameter must also
/// be non-zero, which finds paths that cancel. Beyond that A's powers are n³ each, and
/// their entries span more than a double holds (a long chain's far end is 2⁻ⁿ of the
/// largest), so the pattern alone decides.
pub fn responds(num: &Numeric, input: usize, output: usize) -> bool {
    num.d[(output, input)] != 0.0
        || (reaches(num, input, output)
            && (num.a.nrows() > super::MAX_MODAL_STATES
                || relative_degree(num, input, output).is_some()))
}

/// Whether a state the input drives leads, through A's non-zero entries, to a state the
/// output reads.
fn reaches(num: &Numeric, input: usize, output: usize) -> bool {
    let n = num.a.nrows();
    let mut seen: Vec<bool> = (0..n).map(|i| num.b[(i, input)] != 0.0).collect();
    let mut todo: Vec<usize> = (0..n).filter(|&i| seen[i]).collect();
    while let Some(j) = todo.pop() {
        if num.c[(output, j)] != 0.0 {
            return true;
        }
        // State j drives the derivatives of the states in column j.
        for (i, seen) in seen.iter_mut().enumerate() {
            if !*seen && num.a[(i, j)] != 0.0 {
                *seen = true;
                todo.push(i);
            }
        }
    }
    false
}

/// The relative degree of one input and output: the first r whose Markov parameter
/// C Aʳ⁻¹ B is not zero, compared with the same product taken in absolute values so
/// that round-off is not a response; `None` when the first n all are, and then
/// H(s) = D (Cayley–Hamilton). Aᵏ B is rescaled at each step so that neither overflows.
pub fn relative_degree(num: &Numeric, input: usize, output: usize) -> Option<usize> {
    let c = num.c.row(output);
    let c_abs = c.abs();
    let a_abs = num.a.abs();
    let mut x = num.b.column(input).into_owned();
    let mut x_abs = x.abs();
    for r in 1..=num.a.nrows() {
        let scale = x_abs.max();
        if scale == 0.0 || !scale.is_finite() {
            return (!scale.is_finite()).then_some(r);
        }
        x /= scale;
        x_abs /= scale;
        let markov = (c * &x)[(0, 0)];
        if markov.abs() > 1e-10 * (&c_abs * &x_abs)[(0, 0)] {
            return Some(r);
        }
        x = &num.a * x;
        x_abs = &a_abs * x_abs;
    }
    None
}

/// The most work a Bode plot is given, in [`Band::work`]'s units (a few nanoseconds
/// each): some seconds.
pub const MAX_BODE_WORK: f64 = 1e9;

/// H(jω) at `points` frequencies spaced evenly on the log scale from `from` to `to`; a
/// usage error when that is more work than [`MAX_BODE_WORK`].
pub fn bode(
    num: &Numeric,
    input: usize,
    output: usize,
    from: f64,
    to: f64,
    points: usize,
) -> Result<Vec<BodePoint>, Diagnostic> {
    let response = Response::of(num, input, output);
    let each = response.band().work();
    if each * points as f64 > MAX_BODE_WORK {
        let Band { n, lower, upper } = response.band();
        let most = (MAX_BODE_WORK / each).floor() as usize;
        let help = if most >= 2 {
            format!("ask for at most {most} frequencies (--points {most}), or a model with fewer states")
        } else {
            "even two frequencies are too many: linearise a smaller model, or simulate this one"
                .to_string()
        };
        return Err(Diagnostic::error(
            code::USAGE,
            format!(
                "{points} frequencies of a model of {n} states (A's bandwidths {lower} below and {upper} above) are {:.1e} operations, more than the {MAX_BODE_WORK:.0e} `bgl bode` does",
                each * points as f64
            ),
        )
        .help(help));
    }
    let mut out: Vec<BodePoint> = Vec::with_capacity(points);
    let steps = points.max(2) - 1;
    for k in 0..points.max(2) {
        let omega = from * (to / from).powf(k as f64 / steps as f64);
        let h = response.at(Complex::new(0.0, omega));
        let mut phase = h.arg().to_degrees();
        if let Some(prev) = out.last() {
            while phase - prev.phase_deg > 180.0 {
                phase -= 360.0;
            }
            while phase - prev.phase_deg < -180.0 {
                phase += 360.0;
            }
        }
        out.push(BodePoint {
            omega,
            magnitude_db: 20.0 * h.norm().log10(),
            phase_deg: phase,
        });
    }
    Ok(out)
}

/// The response of one output to one input, H(s) = C (sI − A)⁻¹ B + D. The states are
/// put in reverse Cuthill–McKee order, so that sI − A is banded: each frequency then
/// costs an LU of n·kl·(kl + ku) work (a bond graph's A is sparse), not n³, and the
/// elimination is dense LU's with the zeros outside the band skipped, as accurate
/// entry by entry (a long chain's far end, hundreds of dB down, stays right).
pub struct Response {
    /// A's entries in the new order: (row, column, value).
    entries: Vec<(usize, usize, f64)>,
    b: Vec<f64>,
    c: Vec<f64>,
    d: f64,
    band: Band,
}

/// The shape of a band matrix: its size and its bandwidths below and above.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Band {
    pub n: usize,
    pub lower: usize,
    pub upper: usize,
}

impl Band {
    /// The multiplications and additions of one LU and solve, within a constant.
    pub fn work(&self) -> f64 {
        let (n, kl, ku) = (self.n as f64, self.lower as f64, self.upper as f64);
        n * (kl + 1.0) * (kl + ku + 1.0)
    }
}

impl Response {
    pub fn of(num: &Numeric, input: usize, output: usize) -> Response {
        let n = num.a.nrows();
        let depends: Vec<Vec<usize>> = (0..n)
            .map(|i| (0..n).filter(|&j| num.a[(i, j)] != 0.0).collect())
            .collect();
        let order = crate::compile::reverse_cuthill_mckee(&depends);
        let mut entries = Vec::new();
        for (i, &oi) in order.iter().enumerate() {
            for (j, &oj) in order.iter().enumerate() {
                let v = num.a[(oi, oj)];
                if v != 0.0 {
                    entries.push((i, j, v));
                }
            }
        }
        let (upper, lower) = crate::compile::bandwidths(entries.iter().map(|(i, j, _)| (*i, *j)));
        Response {
            b: order.iter().map(|&o| num.b[(o, input)]).collect(),
            c: order.iter().map(|&o| num.c[(output, o)]).collect(),
            d: num.d[(output, input)],
            entries,
            band: Band { n, lower, upper },
        }
    }

    pub fn band(&self) -> Band {
        self.band
    }

    /// H(s); infinite at a pole. Without states it is the direct term alone.
    pub fn at(&self, s: Complex<f64>) -> Complex<f64> {
        match band_solve(self.band, &self.entries, s, &self.b) {
            Some(x) => {
                self.c
                    .iter()
                    .zip(&x)
                    .map(|(c, x)| x * *c)
                    .sum::<Complex<f64>>()
                    + self.d
            }
            None => Complex::new(f64::INFINITY, 0.0),
        }
    }
}

/// x with (sI − A) x = b, A given by its entries within `band`: Gaussian elimination with
/// partial pivoting (LAPACK's gbtrf and gbtrs), the rows' exchanges widening the upper
/// band by the lower. `None` when sI − A is singular.
fn band_solve(
    band: Band,
    entries: &[(usize, usize, f64)],
    s: Complex<f64>,
    b: &[f64],
) -> Option<Vec<Complex<f64>>> {
    let Band { n, lower: kl, .. } = band;
    let ku = band.upper + kl;
    let zero = Complex::new(0.0, 0.0);
    // Row i holds columns i − kl ..= i + ku at i·width + (j + kl − i).
    let width = kl + ku + 1;
    let at = |i: usize, j: usize| i * width + j + kl - i;
    let mut m = vec![zero; n * width];
    for &(i, j, v) in entries {
        m[at(i, j)] = Complex::new(-v, 0.0);
    }
    for i in 0..n {
        m[at(i, i)] += s;
    }
    let mut x: Vec<Complex<f64>> = b.iter().map(|v| Complex::new(*v, 0.0)).collect();
    for k in 0..n {
        let last = (k + kl).min(n - 1);
        let right = (k + ku).min(n - 1);
        let p = (k..=last)
            .max_by(|&r, &q| m[at(r, k)].norm_sqr().total_cmp(&m[at(q, k)].norm_sqr()))
            .unwrap_or(k);
        if p != k {
            for j in k..=right {
                m.swap(at(k, j), at(p, j));
            }
            x.swap(k, p);
        }
        let pivot = m[at(k, k)];
        if pivot == zero {
            return None;
        }
        for r in k + 1..=last {
            let l = m[at(r, k)] / pivot;
            if l == zero {
                continue;
            }
            // Row k's columns k+1 ..= right, and row r's, are runs of memory.
            let (top, bottom) = m.split_at_mut(at(r, k + 1));
            let above = &top[at(k, k + 1)..at(k, right) + 1];
            for (x, a) in bottom[..above.len()].iter_mut().zip(above) {
                *x -= l * a;
            }
            let xk = x[k];
            x[r] -= l * xk;
        }
    }
    for k in (0..n).rev() {
        let right = (k + ku).min(n - 1);
        let row = &m[at(k, k + 1).min(at(k, right) + 1)..at(k, right) + 1];
        let tail: Complex<f64> = row.iter().zip(&x[k + 1..]).map(|(a, x)| a * x).sum();
        x[k] = (x[k] - tail) / m[at(k, k)];
    }
    x.iter()
        .all(|v| v.re.is_finite() && v.im.is_finite())
        .then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// A sparse matrix in a scrambled order, so that reverse Cuthill–McKee has a band to
    /// find: the banded solve against nalgebra's dense LU of the same sI − A, at a pole's
    /// neighbourhood and away from it.
    #[test]
    fn the_banded_solve_is_dense_lus() {
        let n = 40;
        // A ring of couplings and a diagonal, numbered by a stride so the band is hidden.
        let place = |i: usize| (i * 17) % n;
        let mut a = DMatrix::<f64>::zeros(n, n);
        for i in 0..n {
            let (p, q) = (place(i), place((i + 1) % n));
            a[(p, p)] = -1.0 - (i % 3) as f64;
            a[(p, q)] = 2.0 + (i % 5) as f64 * 0.25;
            a[(q, p)] = -0.5 - (i % 7) as f64 * 0.125;
        }
        let b: Vec<f64> = (0..n).map(|i| ((i * 7) % 11) as f64 - 5.0).collect();
        let entries: Vec<(usize, usize, f64)> = (0..n)
            .flat_map(|i| (0..n).map(move |j| (i, j)))
            .filter(|&(i, j)| a[(i, j)] != 0.0)
            .map(|(i, j)| (i, j, a[(i, j)]))
            .collect();
        let depends: Vec<Vec<usize>> = (0..n)
            .map(|i| (0..n).filter(|&j| a[(i, j)] != 0.0).collect())
            .collect();
        let order = crate::compile::reverse_cuthill_mckee(&depends);
        let new_of: Vec<usize> = {
            let mut v = vec![0; n];
            for (k, &o) in order.iter().enumerate() {
                v[o] = k;
            }
            v
        };
        let permuted: Vec<(usize, usize, f64)> = entries
            .iter()
            .map(|&(i, j, v)| (new_of[i], new_of[j], v))
            .collect();
        let (upper, lower) = crate::compile::bandwidths(permuted.iter().map(|(i, j, _)| (*i, *j)));
        assert!(
            upper + lower < n / 4,
            "a band: {lower} below, {upper} above"
        );
        let band = Band { n, lower, upper };
        let b_new: Vec<f64> = order.iter().map(|&o| b[o]).collect();
        for s in [
            Complex::new(0.0, 0.3),
            Complex::new(0.5, 7.0),
            Complex::new(-1.0, 1e-3),
        ] {
            let x = band_solve(band, &permuted, s, &b_new).expect("regular");
            let dense = (DMatrix::<Complex<f64>>::identity(n, n) * s
                - a.map(|v| Complex::new(v, 0.0)))
            .lu()
            .solve(&DMatrix::from_iterator(
                n,
                1,
                b.iter().map(|v| Complex::new(*v, 0.0)),
            ))
            .expect("regular");
            let size = dense.iter().map(|v| v.norm()).fold(0.0, f64::max);
            for (k, &o) in order.iter().enumerate() {
                assert!(
                    (x[k] - dense[o]).norm() <= 1e-12 * size,
                    "at s = {s}: {} against {}",
                    x[k],
                    dense[o]
                );
            }
        }
        // sI − A singular: a zero matrix at s = 0.
        let zero = Band {
            n: 2,
            lower: 0,
            upper: 0,
        };
        assert!(band_solve(zero, &[], Complex::new(0.0, 0.0), &[1.0, 1.0]).is_none());
    }
}
