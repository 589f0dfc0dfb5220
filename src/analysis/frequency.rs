//! Frequency response: H(jω) = C (jωI − A)⁻¹ B + D on a logarithmic grid.

use super::linear::Numeric;
use nalgebra::{Complex, DMatrix};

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
    let speeds: Vec<f64> = super::eigenvalues(&num.a)
        .unwrap_or_default()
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

/// The first frequency where the response is not a finite number.
pub fn first_non_finite(points: &[BodePoint]) -> Option<f64> {
    points
        .iter()
        .find(|p| !(p.omega.is_finite() && p.magnitude_db.is_finite() && p.phase_deg.is_finite()))
        .map(|p| p.omega)
}

/// Whether the output responds to the input at all: through D, or through A and B.
pub fn responds(num: &Numeric, input: usize, output: usize) -> bool {
    num.d[(output, input)] != 0.0 || relative_degree(num, input, output).is_some()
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

/// The response of one output to one input, H(s) = C (sI − A)⁻¹ B + D.
pub struct Response {
    a: DMatrix<Complex<f64>>,
    b: DMatrix<Complex<f64>>,
    c: DMatrix<Complex<f64>>,
    d: f64,
}

impl Response {
    pub fn of(num: &Numeric, input: usize, output: usize) -> Response {
        let complex = |v: &f64| Complex::new(*v, 0.0);
        Response {
            a: num.a.map(|v| complex(&v)),
            b: DMatrix::from_iterator(num.a.nrows(), 1, num.b.column(input).iter().map(complex)),
            c: DMatrix::from_iterator(1, num.a.nrows(), num.c.row(output).iter().map(complex)),
            d: num.d[(output, input)],
        }
    }

    /// H(s); infinite at a pole. Without states it is the direct term alone.
    pub fn at(&self, s: Complex<f64>) -> Complex<f64> {
        let n = self.a.nrows();
        if n == 0 {
            return Complex::new(self.d, 0.0);
        }
        let shifted = DMatrix::<Complex<f64>>::identity(n, n) * s - &self.a;
        match shifted.lu().solve(&self.b) {
            Some(x) => (&self.c * x)[(0, 0)] + self.d,
            None => Complex::new(f64::INFINITY, 0.0),
        }
    }
}

pub fn bode(
    num: &Numeric,
    input: usize,
    output: usize,
    from: f64,
    to: f64,
    points: usize,
) -> Vec<BodePoint> {
    let response = Response::of(num, input, output);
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
    out
}
