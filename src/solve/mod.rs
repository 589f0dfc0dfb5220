//! Time integration: CVODE for ODEs and IDA for DAEs, through sundials-sys (the only
//! `unsafe` code in bgl), driven by one loop for output times and events.

mod clock;
mod cvode;
mod driver;
mod eigen;
mod ida;
mod integrator;
mod newton;
mod sensitivity;
mod sparse;
mod sundials;
mod system;

use crate::compile::Program;
pub use clock::NOTHING_TO_INTEGRATE;
pub use eigen::eigenvalues;
pub use sensitivity::run_sensitive;
pub use sparse::Pattern;
pub use system::{DaeSystem, HybridSystem, OdeSystem};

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

/// The linear solver of CVODE's or IDA's Newton iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum LinearSolver {
    /// Dense for small models; for large ones banded when the state order makes the
    /// Jacobian narrow, sparse otherwise.
    #[default]
    Auto,
    Dense,
    Band,
    /// faer's sparse LU on the Jacobian's pattern.
    Sparse,
}

/// The matrix of the linear solver, as chosen for a model.
#[derive(Clone, Debug, PartialEq)]
pub enum Matrix {
    Dense,
    /// Banded, with (upper, lower) bandwidths.
    Band(usize, usize),
    Sparse(Pattern),
}

impl std::fmt::Display for Matrix {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match self {
            Matrix::Dense => write!(f, "dense"),
            Matrix::Band(mu, ml) => write!(f, "band ({mu} above, {ml} below)"),
            Matrix::Sparse(p) => write!(f, "sparse ({} non-zeros)", p.nnz()),
        }
    }
}

/// Models with fewer states than this stay dense: LAPACK-free dense LU is fastest there.
const SPARSE_FROM: usize = 64;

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
    /// The absolute tolerance; with `scaled_atol`, the floor under `rtol` times each
    /// variable's largest magnitude so far.
    pub atol: f64,
    pub scaled_atol: bool,
    pub max_steps: i64,
    /// The largest step the integrator may take, for inputs it cannot foresee.
    pub max_step: Option<f64>,
    /// A failed limit (`assert`) ends the run, as Modelica's error level does.
    pub stop_on_limit: bool,
    /// Output times given one by one (measurements' times), increasing, after the start
    /// and up to the stop, instead of every interval.
    pub times: Option<Vec<f64>>,
}

impl Settings {
    /// The output times: the start, then every interval and stop itself, or the times
    /// given.
    pub fn output_times(&self) -> Vec<f64> {
        if let Some(times) = &self.times {
            let within = |t: &f64| *t > self.start && *t <= self.stop;
            let after = times.iter().copied().filter(within);
            return std::iter::once(self.start).chain(after).collect();
        }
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

impl std::ops::Add for Stats {
    type Output = Stats;
    fn add(self, b: Stats) -> Stats {
        Stats {
            steps: self.steps + b.steps,
            rhs_evals: self.rhs_evals + b.rhs_evals,
            jacobian_evals: self.jacobian_evals + b.jacobian_evals,
        }
    }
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
    /// The integrator and its linear solver, as `-v` names them ("CVODE, band (2 above,
    /// 2 below)").
    pub solver: String,
    pub events: Vec<Event>,
    /// When a `stop when` condition ended the run.
    pub stopped: Option<f64>,
    /// When the caller's record callback stopped the run.
    pub interrupted: Option<f64>,
    /// What became of each limit (`assert`).
    pub limits: Vec<LimitRecord>,
}

/// A limit over a run: when it first failed, and its least margin (negative where it
/// failed), seen at the output times, the events and the solver's stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LimitRecord {
    pub failed: Option<f64>,
    pub worst: f64,
    pub worst_time: f64,
}

impl Default for LimitRecord {
    fn default() -> LimitRecord {
        LimitRecord {
            failed: None,
            worst: f64::INFINITY,
            worst_time: f64::NAN,
        }
    }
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
    /// Where a value was not finite: `y` (solver order) at that evaluation.
    pub point: Option<Box<[f64]>>,
}

/// The linear solver's matrix for an `n`-state Jacobian with non-zero `entries` (row,
/// column): as asked, or (auto) dense below a size, banded when the band is narrow, and
/// sparse otherwise.
pub fn matrix_for(n: usize, entries: &[(usize, usize)], choice: LinearSolver) -> Matrix {
    let within = entries.iter().copied().filter(|&(i, j)| i < n && j < n);
    let (mu, ml) = crate::compile::bandwidths(within.clone());
    let sparse = || Matrix::Sparse(Pattern::new(n, within.clone()));
    match choice {
        LinearSolver::Dense => Matrix::Dense,
        LinearSolver::Band => Matrix::Band(mu, ml),
        LinearSolver::Sparse => sparse(),
        LinearSolver::Auto if n < SPARSE_FROM => Matrix::Dense,
        LinearSolver::Auto if 4 * (mu + ml + 1) <= n => Matrix::Band(mu, ml),
        LinearSolver::Auto => sparse(),
    }
}

/// Where a system's Jacobian may be non-zero, read off one evaluation at rest (every
/// entry of the pattern is set, zero or not).
pub fn jacobian_pattern<S: OdeSystem>(system: &mut S) -> Vec<(usize, usize)> {
    let n = system.n();
    let mut entries = Vec::new();
    system.jacobian(0.0, &vec![0.0; n], &mut |i, j, _| entries.push((i, j)));
    entries
}

/// Integrates a system without events to the stop time on CVODE, with a direct linear
/// solver over the matrix given: the same path for a model and for hand-written
/// equations, so that benchmarks compare like with like. Returns the final state.
pub fn integrate<S: OdeSystem>(
    system: &mut S,
    y0: &[f64],
    settings: &Settings,
    matrix: &Matrix,
) -> Result<(Vec<f64>, Stats), Failure> {
    let _flush = sundials::FlushSubnormals::new();
    let mut cvode = cvode::Cvode::new(system, y0, settings, matrix.clone())?;
    for tout in settings.output_times().into_iter().skip(1) {
        cvode.advance(tout, false)?;
    }
    Ok((cvode.y().to_vec(), cvode.stats()))
}

/// The settings with the largest step an input's period allows, unless one is given.
pub(crate) fn limit_step<'s>(
    settings: &'s Settings,
    program: &Program,
) -> std::borrow::Cow<'s, Settings> {
    match (settings.max_step, program.shortest_input_period()) {
        (None, Some(period)) => std::borrow::Cow::Owned(Settings {
            max_step: Some(period / crate::compile::STEPS_PER_INPUT_PERIOD),
            ..settings.clone()
        }),
        _ => std::borrow::Cow::Borrowed(settings),
    }
}

/// `y = [x, z]` at time `t` and the states `x` (in the solver's order): a DAE's algebraic
/// variables settled from zero, as a run starts; `None` where they do not settle.
pub fn settled(program: &mut Program, t: f64, x: &[f64]) -> Option<Vec<f64>> {
    let mut y = x.to_vec();
    y.resize(program.width(), 0.0);
    program.init_modes(t, &y, 0.0);
    if program.m > 0 {
        newton::settle(program, t, &mut y).ok()?;
    }
    Some(y)
}

/// The states' rates at time `t` and the states `x` (in the solver's order), a DAE's
/// algebraic variables settled first ([`settled`]); `None` where they do not settle.
pub fn rates_at(program: &mut Program, t: f64, x: &[f64]) -> Option<Vec<f64>> {
    let y = settled(program, t, x)?;
    let mut rates = vec![0.0; program.n];
    program.rhs(t, &y, &mut rates);
    Some(rates)
}

/// Integrates `program` from the states `y0`, calling `record(t, row)` at every output
/// time and at a stop, with the states and then the outputs in `row`; `record` answering
/// `false` ends the run there.
pub fn run(
    program: &mut Program,
    y0: &[f64],
    settings: &Settings,
    mut record: impl FnMut(f64, &[f64]) -> bool,
) -> Result<Run, Failure> {
    let settings = &*limit_step(settings, program);
    let mut y = y0.to_vec();
    y.resize(program.width(), 0.0);
    program.init_modes(settings.start, &y, 1e-9 * (settings.stop - settings.start));
    if program.width() == 0 {
        // A model of sources and resistors only.
        return clock::run_on_clock(program, settings, &mut record);
    }
    let _flush = sundials::FlushSubnormals::new();
    let dae = program.m > 0 || settings.solver == Solver::Ida;
    let (mut stepper, solver): (Box<dyn driver::Stepper + '_>, String) = if dae {
        // Rows of F = y' − f, then of the residuals g, over y = [x, z].
        let n = program.n;
        let entries: Vec<(usize, usize)> = program
            .jacobian_pattern()
            .iter()
            .copied()
            .chain(
                program
                    .residual_jacobian_pattern()
                    .iter()
                    .map(|&(k, j)| (n + k, j)),
            )
            .collect();
        let matrix = matrix_for(program.width(), &entries, settings.linear);
        let name = format!("IDA, {matrix}");
        (
            Box::new(ida::Ida::new(program, &y, settings, matrix)?),
            name,
        )
    } else {
        let matrix = matrix_for(program.n, program.jacobian_pattern(), settings.linear);
        let name = format!("CVODE, {matrix}");
        (
            Box::new(cvode::Cvode::new(program, &y, settings, matrix)?),
            name,
        )
    };
    let mut run = driver::drive(stepper.as_mut(), settings, &mut record)?;
    run.solver = solver;
    Ok(run)
}
