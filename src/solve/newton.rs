//! Consistent algebraic variables: Newton's method with backtracking on `g(t, x, z) = 0`,
//! before IDA starts, after every event and at every output time.

use super::system::DaeSystem;
use nalgebra::{DMatrix, DVector};

const MAX_ITERATIONS: usize = 500;

/// An algebraic variable whose equation would not settle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unsettled {
    pub variable: usize,
    pub residual: f64,
}

fn norm(g: &[f64]) -> f64 {
    g.iter().map(|v| v * v).sum::<f64>().sqrt()
}

fn worst(g: &[f64]) -> Unsettled {
    let (variable, residual) = g
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map_or((0, 0.0), |(k, v)| (k, *v));
    Unsettled { variable, residual }
}

/// Solves for the algebraic part of `y` (after the `n` states), starting from its value.
pub fn settle<S: DaeSystem + ?Sized>(
    program: &mut S,
    t: f64,
    y: &mut [f64],
) -> Result<(), Unsettled> {
    let (n, m) = (program.n(), program.m());
    let mut g = vec![0.0; m];
    // Converged when the residuals vanish in the variables' own scale, or when a Newton
    // step no longer moves the variables (a residual in other units, such as a pressure
    // in an implicit flow law, stays at rounding size).
    let mut still = false;
    for _ in 0..MAX_ITERATIONS {
        program.residuals(t, y, &mut g);
        let small = g
            .iter()
            .zip(&y[n..])
            .all(|(r, z)| r.abs() <= 1e-12 * (1.0 + z.abs()));
        if small || still {
            return Ok(());
        }
        if g.iter().any(|v| !v.is_finite()) {
            return Err(worst(&g));
        }
        let mut jacobian = DMatrix::<f64>::zeros(m, m);
        program.residual_jacobian(t, y, &mut |i, j, v| {
            if j >= n {
                jacobian[(i, j - n)] = v;
            }
        });
        let Some(step) = jacobian.lu().solve(&-DVector::from_column_slice(&g)) else {
            // A singular Jacobian (f*abs(f) at f = 0): nudge the guess off the point.
            for z in &mut y[n..] {
                *z += 1e-6 * (1.0 + z.abs());
            }
            continue;
        };
        // Halve the step until the residual falls (exponential laws overshoot wildly).
        let start = y[n..].to_vec();
        let before = norm(&g);
        let mut lambda = 1.0;
        loop {
            for (k, z) in y[n..].iter_mut().enumerate() {
                *z = start[k] + lambda * step[k];
            }
            program.residuals(t, y, &mut g);
            let after = norm(&g);
            if (after.is_finite() && after < (1.0 - 1e-4 * lambda) * before) || lambda < 1e-12 {
                break;
            }
            lambda *= 0.5;
        }
        still = step
            .iter()
            .zip(&start)
            .all(|(d, z)| d.abs() <= 1e-13 * (1.0 + z.abs()));
    }
    program.residuals(t, y, &mut g);
    Err(worst(&g))
}
