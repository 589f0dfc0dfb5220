//! The N-mass chain written by hand on the same CVODE path and settings as `bgl simulate
//! chainN.bgl` (BDF, rtol 1e-6, each state held to rtol of its own size, band solver, an
//! output every 0.1 to t = 10): the baseline for timing bgl's whole process,
//! `scripts/process`. Prints the final state's first momentum.

use bgl::generate::HandChain;
use bgl::solve::{self, jacobian_pattern, matrix_for, LinearSolver, Method, Settings, Solver};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1000);
    let mut chain = HandChain { n };
    let settings = Settings {
        method: Method::Bdf,
        solver: Solver::Cvode,
        linear: LinearSolver::Auto,
        start: 0.0,
        stop: 10.0,
        interval: 0.1,
        rtol: 1e-6,
        atol: 1e-6 * bgl::pipeline::ATOL_FLOOR,
        scaled_atol: true,
        max_steps: 100_000,
        max_step: None,
        stop_on_limit: false,
        times: None,
    };
    let pattern = jacobian_pattern(&mut chain);
    let matrix = matrix_for(2 * n, &pattern, LinearSolver::Auto);
    match solve::integrate(&mut chain, &vec![0.0; 2 * n], &settings, &matrix) {
        Ok((y, stats)) => println!(
            "p1 = {}, {} steps, {} rhs evaluations, {} Jacobians",
            y[0], stats.steps, stats.rhs_evals, stats.jacobian_evals
        ),
        Err(f) => {
            eprintln!("failed at t = {}: {}", f.time, f.flag);
            std::process::exit(1);
        }
    }
}
