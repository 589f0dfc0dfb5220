//! The step response of the linear model, integrated by the same solver as a simulation.

use super::linear::Numeric;
use crate::compile::{Program, Source};
use crate::solve::{self, Failure, LinearSolver, Method, Settings, Solver};
use crate::symbolic::{Expr, Sym};

/// `(t, y(t))` for a unit step in `input` at t = 0, from rest.
pub fn step_response(
    num: &Numeric,
    input: usize,
    output: usize,
    (stop, interval): (f64, f64),
    (rtol, atol): (f64, f64),
) -> Result<Vec<(f64, f64)>, Failure> {
    let n = num.a.nrows();
    let x = |j: usize| Expr::Sym(Sym(j as u32));
    let rhs: Vec<Expr> = (0..n)
        .map(|i| {
            Expr::Add(
                (0..n)
                    .map(|j| Expr::Num(num.a[(i, j)]) * x(j))
                    .chain([Expr::Num(num.b[(i, input)])])
                    .collect(),
            )
        })
        .collect();
    let y = Expr::Add(
        (0..n)
            .map(|j| Expr::Num(num.c[(output, j)]) * x(j))
            .chain([Expr::Num(num.d[(output, input)])])
            .collect(),
    );
    let states: Vec<Sym> = (0..n).map(|j| Sym(j as u32)).collect();
    let names: Vec<String> = (0..n).map(|j| format!("x{j}")).collect();
    let mut program = Program::new(&Source {
        rhs: &rhs,
        algebraic: &[],
        algebraic_names: &[],
        residuals: &[],
        outputs: std::slice::from_ref(&y),
        stops: &[],
        limits: &[],
        margins: &[],
        asserts: 0,
        values: &[],
        parameters: &[],
        parameter_names: &[],
        states: &states,
        state_names: &names,
        time: Sym(n as u32),
        sensitivity: false,
    });
    let settings = Settings {
        method: Method::Bdf,
        solver: Solver::Auto,
        linear: LinearSolver::Auto,
        start: 0.0,
        stop,
        interval,
        rtol,
        atol,
        scaled_atol: false,
        max_steps: 100_000,
        max_step: None,
        stop_on_limit: false,
        times: None,
    };
    let mut out = Vec::new();
    solve::run(&mut program, &vec![0.0; n], &settings, |t, row| {
        out.push((t, row[n]));
        true
    })?;
    Ok(out)
}
