//! Time integration: CVODE for ODEs and IDA for DAEs, through sundials-sys (the only
//! `unsafe` code in bgl), driven by one loop for output times and events.

mod cvode;
mod driver;
mod ida;
mod newton;
mod sundials;

use crate::compile::Program;

/// CVODE's linear multistep method.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Method {
    /// Backward differentiation formulas: for stiff models (the default).
    #[default]
    Bdf,
    /// Adams–Moulton: for smooth, non-stiff models.
    Adams,
}

/// Which SUNDIALS solver.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Solver {
    /// CVODE for an explicit ODE, IDA for a DAE.
    #[default]
    Auto,
    Cvode,
    Ida,
}

/// CVODE's linear solver for the Newton iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinearSolver {
    /// Banded when the state order makes the Jacobian narrow and the model is large,
    /// dense otherwise.
    #[default]
    Auto,
    Dense,
    Band,
}

/// Models with fewer states than this stay dense: LAPACK-free dense LU is fastest there.
const BAND_FROM: usize = 64;

/// How to integrate.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    pub method: Method,
    pub solver: Solver,
    pub linear: LinearSolver,
    pub start: f64,
    pub stop: f64,
    pub interval: f64,
    pub rtol: f64,
    pub atol: f64,
    pub max_steps: i64,
}

impl Settings {
    /// The output times: every interval from start, and stop itself.
    pub fn output_times(&self) -> Vec<f64> {
        let span = self.stop - self.start;
        let count = (span / self.interval * (1.0 + 1e-12)).floor() as usize;
        let mut times: Vec<f64> = (0..=count)
            .map(|k| self.start + k as f64 * self.interval)
            .collect();
        if let Some(last) = times.last_mut() {
            if (self.stop - *last).abs() <= 1e-9 * self.interval {
                *last = self.stop;
            } else {
                times.push(self.stop);
            }
        }
        times
    }
}

/// What the solver did, for `-v`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stats {
    pub steps: i64,
    pub rhs_evals: i64,
    pub jacobian_evals: i64,
}

/// A relation changed its truth at an event.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub time: f64,
    /// Which relation, as numbered by the program.
    pub relation: usize,
    pub value: bool,
}

/// A finished integration.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Run {
    pub stats: Stats,
    pub events: Vec<Event>,
    /// When a `stop when` condition ended the run.
    pub stopped: Option<f64>,
}

/// Why integration stopped early.
#[derive(Clone, Debug, PartialEq)]
pub struct Failure {
    /// The time reached.
    pub time: f64,
    /// The last step size tried.
    pub step: f64,
    /// The solver's return flag, by name.
    pub flag: String,
    /// What that flag means here and what usually causes it.
    pub cause: String,
    /// The state most responsible (largest weighted error, or the one that was not finite).
    pub state: Option<usize>,
    /// The algebraic equation furthest from holding, and its residual.
    pub residual: Option<(usize, f64)>,
}

/// Integrates `program` from the states `y0`, calling `record(t, row)` at every output
/// time and at a stop, with the states and then the outputs in `row`.
pub fn run(
    program: &mut Program,
    y0: &[f64],
    settings: &Settings,
    mut record: impl FnMut(f64, &[f64]),
) -> Result<Run, Failure> {
    if program.width() == 0 {
        // Nothing to integrate: a model of sources and resistors only.
        let mut row = vec![0.0; program.output_count()];
        for t in settings.output_times() {
            program.outputs(t, &[], &mut row);
            record(t, &row);
        }
        return Ok(Run::default());
    }
    let mut y = y0.to_vec();
    y.resize(program.width(), 0.0);
    program.init_modes(settings.start, &y, 1e-9 * (settings.stop - settings.start));
    let dae = program.m > 0 || settings.solver == Solver::Ida;
    let (mu, ml) = program.bandwidths();
    let band = match settings.linear {
        LinearSolver::Band => Some((mu, ml)),
        LinearSolver::Auto if program.n >= BAND_FROM && 4 * (mu + ml + 1) <= program.n => {
            Some((mu, ml))
        }
        _ => None,
    };
    let mut stepper: Box<dyn driver::Stepper + '_> = if dae {
        Box::new(ida::Ida::new(program, &y, settings)?)
    } else {
        Box::new(cvode::Cvode::new(program, &y, settings, band)?)
    };
    driver::drive(stepper.as_mut(), settings, &mut record)
}
