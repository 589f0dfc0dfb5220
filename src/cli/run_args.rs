//! The solver's settings, as `bgl simulate` and `bgl sweep` take them.

use super::progress::Bar;
use crate::pipeline::SimulationOptions;
use crate::solve::{LinearSolver, Method, Solver};
use clap::ValueEnum;

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Stop time [default: experiment(stop), else 1]
    #[arg(long, allow_hyphen_values = true)]
    stop: Option<f64>,
    /// Output interval [default: experiment(interval), else (stop - start)/500]
    #[arg(long, allow_hyphen_values = true)]
    interval: Option<f64>,
    /// Relative tolerance [default: experiment(tolerance), else 1e-6]
    #[arg(long, visible_alias = "tolerance", allow_hyphen_values = true)]
    rtol: Option<f64>,
    /// Absolute tolerance [default: rtol times each variable's largest magnitude so far,
    /// and at least 1e-3 rtol]
    #[arg(long, allow_hyphen_values = true)]
    atol: Option<f64>,
    /// The largest step the integrator may take [default: experiment(maxStep), else none]
    #[arg(long, allow_hyphen_values = true)]
    max_step: Option<f64>,
    /// End the run where a limit (`assert`) first fails, rather than recording it and
    /// going on
    #[arg(long)]
    stop_on_limit: bool,
    /// CVODE's method: bdf for stiff models, adams for smooth non-stiff ones
    #[arg(long, value_enum, default_value_t = MethodArg::Bdf)]
    method: MethodArg,
    /// The solver: auto takes CVODE for an ODE and IDA for a DAE
    #[arg(long, value_enum, default_value_t = SolverArg::Auto)]
    solver: SolverArg,
    /// The Newton iteration's linear solver: auto takes dense below 64 variables, band
    /// for a narrow Jacobian, sparse (faer's LU) otherwise
    #[arg(long, value_enum, default_value_t = LinearArg::Auto)]
    linear_solver: LinearArg,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum LinearArg {
    Auto,
    Dense,
    Band,
    Sparse,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum SolverArg {
    Auto,
    Cvode,
    Ida,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum MethodArg {
    Bdf,
    Adams,
}

impl RunArgs {
    /// The options of a run, its progress told to `bar`.
    pub fn options(&self, bar: &Bar) -> SimulationOptions {
        SimulationOptions {
            progress: bar.progress(),
            stop_on_limit: self.stop_on_limit,
            stop: self.stop,
            interval: self.interval,
            rtol: self.rtol,
            atol: self.atol,
            max_step: self.max_step,
            cancel: Some(super::cancel_flag()),
            overrides: Vec::new(),
            times: None,
            method: match self.method {
                MethodArg::Bdf => Method::Bdf,
                MethodArg::Adams => Method::Adams,
            },
            solver: match self.solver {
                SolverArg::Auto => Solver::Auto,
                SolverArg::Cvode => Solver::Cvode,
                SolverArg::Ida => Solver::Ida,
            },
            linear: match self.linear_solver {
                LinearArg::Auto => LinearSolver::Auto,
                LinearArg::Dense => LinearSolver::Dense,
                LinearArg::Band => LinearSolver::Band,
                LinearArg::Sparse => LinearSolver::Sparse,
            },
        }
    }
}
