//! The stages in order, from text to equations and on to a trajectory; the CLI, the tests
//! and (later) the REPL all go through here.

use crate::causality::{self, Causality};
use crate::compile::{reverse_cuthill_mckee, Program, Source};
use crate::diagnostics::{code, Diagnostic, Result};
use crate::elaborate::{elaborate, Library};
use crate::equations::{self, Equations};
use crate::library;
use crate::model::{Model, Setting};
use crate::solve::{self, LinearSolver, Method, Settings, Solver, Stats};
use crate::source::{FileId, Sources, Span};
use crate::symbolic::format_number;
use crate::symbolic::{Expr, Sym};
use crate::syntax::{ast, parse_file};
use rustc_hash::FxHashMap as HashMap;

/// A model taken through every stage up to its state equations.
#[derive(Clone, Debug)]
pub struct Analysis {
    pub file: FileId,
    /// What is worth knowing about a model that works.
    pub warnings: Vec<Diagnostic>,
    pub model: Model,
    pub causality: Causality,
    pub equations: Equations,
    /// The units of the model's variables, as far as its units say (see [`crate::units`]).
    pub units: crate::units::KnownUnits,
}

/// Adds `text` to `sources` and analyses it, with the standard library.
pub fn analyse(sources: &mut Sources, name: &str, text: &str) -> Result<Analysis> {
    analyse_with(sources, name, text, &[])
}

/// The same, with the component libraries in the folders `lib` too.
pub fn analyse_with(
    sources: &mut Sources,
    name: &str,
    text: &str,
    lib: &[std::path::PathBuf],
) -> Result<Analysis> {
    let libraries = library::load(sources, lib)?;
    let file = sources.add(name, text);
    analyse_file(sources, file, &libraries)
}

/// Analyses the model in `file`, with the parsed component libraries given.
pub fn analyse_file(
    sources: &Sources,
    file: FileId,
    libraries: &[(FileId, ast::File)],
) -> Result<Analysis> {
    let tree = parse_file(sources, file).map_err(|d| in_file_order(d, file))?;
    analyse_tree(&tree, file, libraries)
}

/// Analyses a model file already parsed (`file` is its text's id), with the parsed
/// component libraries given: a session that edits the tree starts here.
pub fn analyse_tree(
    ast: &ast::File,
    file: FileId,
    libraries: &[(FileId, ast::File)],
) -> Result<Analysis> {
    analyse_tree_with(ast, file, libraries, false)
}

/// The same, with the energy audit's outputs and state added when `energy` (see
/// [`crate::audit`]).
pub fn analyse_tree_with(
    ast: &ast::File,
    file: FileId,
    libraries: &[(FileId, ast::File)],
    energy: bool,
) -> Result<Analysis> {
    stages(ast, file, libraries, energy).map_err(|d| in_file_order(d, file))
}

/// In the order of the text, whichever stage found them: the model's own file first,
/// then the others'.
fn in_file_order(mut diags: Vec<Diagnostic>, file: FileId) -> Vec<Diagnostic> {
    diags.sort_by_key(|d| {
        d.labels
            .iter()
            .find(|l| l.primary)
            .map(|l| (l.span.file != file, l.span.file, l.span.start))
    });
    diags
}

fn stages(
    ast: &ast::File,
    file: FileId,
    libraries: &[(FileId, ast::File)],
    energy: bool,
) -> Result<Analysis> {
    // The model's own file may define components too, after the libraries'.
    let components = Library::of(libraries, &ast.components);
    let mut defined: HashMap<&str, Span> = HashMap::default();
    let mut warnings = Vec::new();
    let all = libraries
        .iter()
        .flat_map(|(_, f)| &f.components)
        .chain(&ast.components);
    for (name, c) in all {
        if let Some(first) = defined.insert(name, c.name.span) {
            warnings.push(
                Diagnostic::warning(
                    code::SHADOWED,
                    format!("component `{name}` is defined again: this one is used"),
                )
                .primary(c.name.span, "used from here on")
                .secondary(first, "hidden")
                .help("give your component another name, or put it in a package of your own"),
            );
        }
    }
    // A failure keeps the warnings: a shadowed component may be why.
    let with_warnings = |mut errors: Vec<Diagnostic>| {
        errors.extend(warnings.iter().cloned());
        errors
    };
    let mut model = elaborate(ast, file, &components).map_err(with_warnings)?;
    let (units, known_units) = crate::units::check(ast, file, &components);
    crate::lint::add_table_checks(&mut model);
    if energy {
        crate::audit::add_energy(&mut model);
    }
    let mut causality = causality::assign(&model.graph).map_err(with_warnings)?;
    let mut equations = equations::derive(&model, &causality).map_err(with_warnings)?;
    // A dependent state found by dividing by something that can vanish (a crank-slider's
    // crank at a dead centre): offer those elements integral causality first, and keep
    // that choice when it divides by less.
    let mut risky = equations::vanishing_divisors(&model, &equations);
    if !risky.is_empty() {
        let first: Vec<_> = risky.iter().map(|(n, _)| *n).collect();
        if let Ok(other) = causality::assign_preferring(&model.graph, &first) {
            if let Ok(derived) = equations::derive(&model, &other) {
                let left = equations::vanishing_divisors(&model, &derived);
                if left.len() < risky.len() {
                    (causality, equations, risky) = (other, derived, left);
                }
            }
        }
    }
    for (n, divisor) in &risky {
        warnings.push(equations::divisor_warning(
            &model, &equations, &causality, *n, divisor,
        ));
    }
    warnings.extend(units);
    if let Some(tree) = ast.models.first() {
        warnings.extend(crate::lint::lint(&model, &causality, tree, file));
    }
    warnings.extend(crate::lint::nothing_to_show(&model, equations.states.len()));
    Ok(Analysis {
        file,
        warnings,
        model,
        causality,
        equations,
        units: known_units,
    })
}

/// Settings given on the command line; each overrides `experiment(…)`.
#[derive(Clone, Debug, Default)]
pub struct SimulationOptions {
    pub stop: Option<f64>,
    pub interval: Option<f64>,
    pub rtol: Option<f64>,
    pub atol: Option<f64>,
    /// The largest step the integrator may take.
    pub max_step: Option<f64>,
    /// Set from elsewhere (Ctrl-C, a REPL) to stop the run at the next output time.
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Parameter overrides by index.
    pub overrides: Vec<(usize, f64)>,
    pub method: Method,
    pub solver: Solver,
    pub linear: LinearSolver,
    /// Told at each output time how far the run has come, from 0 to 1.
    pub progress: Progress,
    /// A failed limit (`assert`) ends the run, as Modelica's error level does; by
    /// default it is recorded and the run goes on.
    pub stop_on_limit: bool,
    /// Output times one by one (increasing, after the start), instead of every
    /// interval; the last is the stop time unless `stop` says otherwise.
    pub times: Option<Vec<f64>>,
}

/// A function told how far a run has come (a front end's progress bar), or none.
#[derive(Clone, Default)]
pub struct Progress(pub Option<std::sync::Arc<dyn Fn(f64) + Send + Sync>>);

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.0.is_some() {
            "Progress(..)"
        } else {
            "Progress(none)"
        })
    }
}

/// A relation that changed at an event, in the model's names.
#[derive(Clone, Debug, PartialEq)]
pub struct EventRecord {
    pub time: f64,
    pub relation: String,
    pub value: bool,
}

/// A simulated trajectory: `time`, then every state, then every output.
#[derive(Clone, Debug)]
pub struct Trajectory {
    pub names: Vec<String>,
    pub times: Vec<f64>,
    /// One row per output time, one column per name.
    pub rows: Vec<Vec<f64>>,
    pub stats: Stats,
    /// The integrator and its linear solver.
    pub solver: String,
    pub events: Vec<EventRecord>,
    /// When a `stop when` ended the run.
    pub stopped: Option<f64>,
    /// Things worth knowing that did not stop the run.
    pub warnings: Vec<Diagnostic>,
    pub settings: Settings,
    /// Each limit (`assert`) of the model, held or failed.
    pub limits: Vec<LimitVerdict>,
}

/// A limit (`assert`) over a run.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitVerdict {
    /// The condition as written.
    pub condition: String,
    pub message: Option<String>,
    /// When it first failed (located by root finding, like every event); `None`: held.
    pub failed: Option<f64>,
    /// The least margin (what the condition compares, `b - a` for `a < b`), negative
    /// where it failed, and when, over the output times and events.
    pub worst: f64,
    pub worst_time: f64,
}

impl Trajectory {
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// The same run with only the columns at `columns` (indices into `names`).
    pub fn only(&self, columns: &[usize]) -> Trajectory {
        Trajectory {
            names: columns.iter().map(|&i| self.names[i].clone()).collect(),
            rows: self
                .rows
                .iter()
                .map(|r| columns.iter().map(|&i| r[i]).collect())
                .collect(),
            ..self.clone()
        }
    }
}

/// The default stop time when neither `experiment` nor the command line gives one.
pub const DEFAULT_STOP: f64 = 1.0;
/// Output points when no interval is given, as in Modelica tools.
pub const DEFAULT_POINTS: f64 = 500.0;
pub const DEFAULT_TOLERANCE: f64 = 1e-6;
const MAX_STEPS: i64 = 100_000;
/// The smallest relative tolerance: ten units in the last place of a double.
pub const MIN_RTOL: f64 = 10.0 * f64::EPSILON;

/// The most output rows a run may ask for: each is kept in memory.
pub const MAX_ROWS: usize = 10_000_000;

/// The diagnostic for a run that asks for more rows than [`MAX_ROWS`].
pub fn too_many_rows(rows: f64) -> Diagnostic {
    Diagnostic::error(
        code::USAGE,
        if rows.is_finite() {
            format!(
                "the run asks for {} output rows, more than the {MAX_ROWS} bgl keeps",
                format_number(rows.floor())
            )
        } else {
            format!("the run asks for more output rows than the {MAX_ROWS} bgl keeps")
        },
    )
    .help("give a longer --interval or an earlier --stop")
}

/// A number for a message: three significant digits.
fn three_digits(v: f64) -> String {
    format_number(format!("{v:.2e}").parse().unwrap_or(v))
}

/// The default absolute tolerance, relative to the relative one, for a variable still at 0.
pub const ATOL_FLOOR: f64 = 1e-3;

/// A model compiled for the solver, whatever its parameters' values: compiled once, it
/// runs with any (`Send + Sync`: one compilation serves runs on many threads).
#[derive(Clone, Debug)]
pub struct Compiled {
    pub program: Program,
    /// `order[k]` is the model's index of the solver's k-th state (reordered to keep the
    /// Jacobian banded).
    pub order: Vec<usize>,
    /// The states' names, in the model's order.
    pub state_names: Vec<String>,
}

/// A model ready for the solver: its program with the states in solver order.
pub struct Prepared {
    pub program: Program,
    /// Start values, in solver order.
    pub y0: Vec<f64>,
    pub settings: Settings,
    /// `order[k]` is the model's index of the solver's k-th state.
    pub order: Vec<usize>,
    /// The states' names, in the model's order.
    pub state_names: Vec<String>,
    /// Start values that could not be honoured.
    pub warnings: Vec<Diagnostic>,
}

/// The numeric program of the model's equations, with the parameters as inputs and the
/// states reordered to keep the Jacobian banded.
pub fn compile(analysis: &Analysis) -> Result<Compiled> {
    compile_ordered(analysis, true)
}

/// The same, with the states in the model's order unless `banded`: an export names them
/// as the model does.
pub fn compile_ordered(analysis: &Analysis, banded: bool) -> Result<Compiled> {
    compile_with(analysis, banded, false)
}

/// The numeric program with the derivatives forward sensitivities need
/// ([`crate::study::sensitivities`]).
pub fn compile_for_sensitivity(analysis: &Analysis) -> Result<Compiled> {
    compile_with(analysis, true, true)
}

fn compile_with(analysis: &Analysis, banded: bool, sensitivity: bool) -> Result<Compiled> {
    let model = &analysis.model;
    let eqs = &analysis.equations;
    let values = model.constant_values(&[]).map_err(|d| vec![d])?;
    let states: Vec<_> = eqs.states.iter().map(|s| s.sym).collect();
    let state_names: Vec<String> = states
        .iter()
        .map(|s| eqs.symbols.name(*s).to_string())
        .collect();
    let algebraic: Vec<_> = eqs.algebraic.iter().map(|a| a.sym).collect();
    // As the user wrote them (`diode.e`), not as bond variables (`e2`), for messages.
    let algebraic_names: Vec<String> = algebraic
        .iter()
        .map(|s| equations::naming_of(model, &eqs.symbols, equations::Style::Element, *s))
        .collect();
    let residuals: Vec<_> = eqs.algebraic.iter().map(|a| a.residual.clone()).collect();
    let order = if banded {
        band_order(&states, &eqs.rhs_full)
    } else {
        (0..states.len()).collect()
    };
    let solver_states: Vec<Sym> = order.iter().map(|&k| states[k]).collect();
    let solver_rhs: Vec<Expr> = order.iter().map(|&k| eqs.rhs_full[k].clone()).collect();
    let solver_names: Vec<String> = order.iter().map(|&k| state_names[k].clone()).collect();
    let parameters: Vec<Sym> = model.parameters.iter().map(|p| p.sym).collect();
    let parameter_names: Vec<String> = model.parameters.iter().map(|p| p.name.clone()).collect();
    let program = Program::new(&Source {
        rhs: &solver_rhs,
        algebraic: &algebraic,
        algebraic_names: &algebraic_names,
        residuals: &residuals,
        outputs: &eqs.outputs,
        stops: &eqs.stops,
        limits: &eqs.limits,
        margins: &eqs.margins,
        asserts: analysis.model.limits.len(),
        values: &values,
        parameters: &parameters,
        parameter_names: &parameter_names,
        states: &solver_states,
        state_names: &solver_names,
        time: model.time,
        sensitivity,
    });
    Ok(Compiled {
        program,
        order,
        state_names,
    })
}

/// Everything up to the solver: parameter values, settings, start values and the numeric
/// program, with the states reordered to keep the Jacobian banded.
pub fn prepare(analysis: &Analysis, options: &SimulationOptions) -> Result<Prepared> {
    instantiate(analysis, &compile(analysis)?, options)
}

/// A compiled model given its parameters' values, settings and start values.
pub fn instantiate(
    analysis: &Analysis,
    compiled: &Compiled,
    options: &SimulationOptions,
) -> Result<Prepared> {
    let model = &analysis.model;
    let values = model
        .constant_values(&options.overrides)
        .map_err(|d| vec![d])?;
    let settings = settings(model, &values, options)?;
    if settings.solver == Solver::Cvode && !analysis.equations.algebraic.is_empty() {
        return Err(vec![Diagnostic::error(
            code::USAGE,
            "this model is a DAE: CVODE cannot integrate it",
        )
        .help(
            "its nonlinear algebraic loops need IDA: leave out --solver, or give --solver ida",
        )]);
    }
    let mut program = compiled.program.clone();
    program.set_parameters(&values);
    let (y0, mut warnings) = start_state(analysis, &values, settings.start)?;
    warnings.extend(crate::lint::moduli_as_set(
        model,
        &analysis.causality,
        analysis.file,
        &options.overrides,
    ));
    let order = compiled.order.clone();
    if settings.method == Method::Adams {
        let y: Vec<f64> = order.iter().map(|&k| y0[k]).collect();
        warnings.extend(stiff_for_adams(analysis, &mut program, &y, &settings));
    }
    Ok(Prepared {
        program,
        y0: order.iter().map(|&k| y0[k]).collect(),
        settings,
        order,
        state_names: compiled.state_names.clone(),
        warnings,
    })
}

/// Above this many states the stiffness check's eigenvalues cost more than they tell.
const STIFFNESS_STATES: usize = 400;

/// A warning when Adams is asked for on a model that is stiff at the start: its fastest
/// mode (the Jacobian's eigenvalue of largest negative real part, at the start) decays
/// a thousand times faster than its slowest and than the run is long, and Adams, an
/// explicit-like method for stability, must keep its steps near that mode's time
/// constant while BDF need not.
fn stiff_for_adams(
    analysis: &Analysis,
    program: &mut Program,
    y0: &[f64],
    settings: &Settings,
) -> Option<Diagnostic> {
    let n = program.n;
    if n == 0 || n > STIFFNESS_STATES || program.m > 0 {
        return None;
    }
    let mut y = y0.to_vec();
    y.resize(program.width(), 0.0);
    program.init_modes(settings.start, &y, 0.0);
    let mut jacobian = nalgebra::DMatrix::<f64>::zeros(n, n);
    program.jacobian(settings.start, &y, |i, j, v| {
        if j < n {
            jacobian[(i, j)] = v;
        }
    });
    if jacobian.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let decays: Vec<f64> = solve::eigenvalues(&jacobian)?
        .iter()
        .map(|l| -l.re)
        .filter(|r| *r > 0.0 && r.is_finite())
        .collect();
    let fastest = decays.iter().copied().fold(0.0, f64::max);
    let slowest = decays.iter().copied().fold(f64::INFINITY, f64::min);
    let span = settings.stop - settings.start;
    let ratio = fastest / slowest;
    if !(ratio > 1e3 && fastest * span > 1e3) {
        return None;
    }
    Some(
        Diagnostic::warning(
            code::STIFF,
            format!(
                "the model is stiff at the start: its fastest mode decays in {} s, its slowest in {} (a ratio of {}), and Adams must keep its steps near the fastest for stability over a run of {} s",
                three_digits(1.0 / fastest),
                if slowest.is_finite() { format!("{} s", three_digits(1.0 / slowest)) } else { "none".to_string() },
                three_digits(ratio),
                format_number(span)
            ),
        )
        .primary(analysis.model.name_span, "stiff")
        .help("leave out --method adams: BDF (the default) takes steps the slow modes allow"),
    )
}

/// The states at the start (in the model's order) for the constant values given (as
/// [`Model::constant_values`] makes them), with the warnings of start values that could
/// not be honoured.
pub fn start_state(
    analysis: &Analysis,
    values: &[f64],
    start: f64,
) -> Result<(Vec<f64>, Vec<Diagnostic>)> {
    let mut y0 = start_values(analysis, values)?;
    let warnings = dependent_starts(analysis, values, start, &mut y0);
    Ok((y0, warnings))
}

pub fn simulate(analysis: &Analysis, options: &SimulationOptions) -> Result<Trajectory> {
    simulate_compiled(analysis, &compile(analysis)?, options)
}

/// The columns of a run after `time`: every state in the model's order, then every output.
pub fn column_names(analysis: &Analysis) -> Vec<String> {
    let eqs = &analysis.equations;
    eqs.states
        .iter()
        .map(|s| eqs.symbols.name(s.sym).to_string())
        .chain(analysis.model.outputs.iter().map(|o| o.name.clone()))
        .collect()
}

/// Simulates a compiled model with the parameter values and settings of `options`.
pub fn simulate_compiled(
    analysis: &Analysis,
    compiled: &Compiled,
    options: &SimulationOptions,
) -> Result<Trajectory> {
    let mut times = Vec::new();
    let mut rows = Vec::new();
    let mut t = simulate_with(analysis, compiled, options, &mut |t, row| {
        times.push(t);
        rows.push(row.to_vec());
        true
    })?;
    t.times = times;
    t.rows = rows;
    Ok(t)
}

/// Simulates, handing each row (`time`, then the columns of [`Trajectory::names`]) to
/// `sink` as it is computed, so that a long run is not held in memory; `sink` answering
/// `false` stops the run (so does `options.cancel`). The trajectory returned has no rows.
pub fn simulate_with(
    analysis: &Analysis,
    compiled: &Compiled,
    options: &SimulationOptions,
    sink: &mut dyn FnMut(f64, &[f64]) -> bool,
) -> Result<Trajectory> {
    let prepared = instantiate(analysis, compiled, options)?;
    conclude(analysis, options, run_prepared(prepared, options, sink))
}

/// A run done, before it is explained in the model's terms by [`conclude`].
pub struct Ran {
    pub result: std::result::Result<solve::Run, solve::Failure>,
    pub program: Program,
    pub settings: Settings,
    pub order: Vec<usize>,
    pub state_names: Vec<String>,
    pub start_warnings: Vec<Diagnostic>,
}

/// Integrates a prepared program, handing each row to `sink` in the model's order of
/// states. It needs nothing of the analysis, so that many run at once on other threads
/// (a sweep), each explained afterwards by [`conclude`].
pub fn run_prepared(
    prepared: Prepared,
    options: &SimulationOptions,
    sink: &mut dyn FnMut(f64, &[f64]) -> bool,
) -> Ran {
    let Prepared {
        mut program,
        y0,
        settings,
        order,
        state_names,
        warnings: start_warnings,
    } = prepared;
    let mut original = Vec::new();
    let cancelled = || {
        options
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    };
    let result = solve::run(&mut program, &y0, &settings, |t, row| {
        // The model's order of states, not the solver's.
        original.clear();
        original.extend_from_slice(row);
        for (k, &old) in order.iter().enumerate() {
            original[old] = row[k];
        }
        if let Some(progress) = &options.progress.0 {
            progress((t - settings.start) / (settings.stop - settings.start));
        }
        !cancelled() && sink(t, &original)
    });
    let result = result.map_err(|mut f| {
        f.state = f.state.map(|k| order[k]);
        f
    });
    Ran {
        result,
        program,
        settings,
        order,
        state_names,
        start_warnings,
    }
}

/// A run in the model's terms: its events and limits by name, its warnings, or its
/// failure explained.
pub fn conclude(analysis: &Analysis, options: &SimulationOptions, ran: Ran) -> Result<Trajectory> {
    let model = &analysis.model;
    let eqs = &analysis.equations;
    let Ran {
        result,
        program,
        settings,
        order,
        state_names,
        start_warnings,
    } = ran;
    let mut names = state_names.clone();
    names.extend(model.outputs.iter().map(|o| o.name.clone()));
    match result {
        Ok(run) => {
            let events = run
                .events
                .iter()
                .map(|e| EventRecord {
                    time: e.time,
                    relation: program.relation(e.relation).to_string(),
                    value: e.value,
                })
                .collect();
            let mut warnings = start_warnings;
            for (stop, _) in model
                .stops
                .iter()
                .zip(&eqs.stops)
                .filter(|_| run.stopped.is_none())
            {
                warnings.push(
                    Diagnostic::warning(code::STOP_NEVER, format!("the stop condition was never met before t = {}", format_number(settings.stop)))
                        .primary(stop.span, "never true during the run")
                        .help("the run went on to the stop time; check the condition or give a later --stop"),
                );
            }
            // A condition that switches faster than the steps go misses crossings.
            let end = run.stopped.unwrap_or(settings.stop);
            if let Some((k, every)) = program.fastest_switching() {
                let mean_step = (end - settings.start) / run.stats.steps.max(1) as f64;
                if run.stats.steps > 0 && mean_step > every {
                    warnings.push(
                        Diagnostic::warning(
                            code::ALIASED_EVENTS,
                            format!(
                                "`{}` can switch every {} s, but the solver's steps averaged {} s: it steps over crossings, and the run follows only some of them",
                                program.relation(k),
                                three_digits(every),
                                three_digits(mean_step)
                            ),
                        )
                        .help(format!(
                            "give --max-step {} (a fifth of that interval) to see every switch, or smooth the condition if its average is what matters",
                            three_digits(every / 5.0)
                        )),
                    );
                }
            }
            let limits: Vec<LimitVerdict> = model
                .limits
                .iter()
                .zip(&run.limits)
                .map(|(l, r)| LimitVerdict {
                    condition: l.text.clone(),
                    message: l.message.clone(),
                    failed: r.failed,
                    worst: r.worst,
                    worst_time: r.worst_time,
                })
                .collect();
            for (check, r) in model
                .table_checks
                .iter()
                .zip(run.limits.get(model.limits.len()..).unwrap_or(&[]))
            {
                // Read at its last point (a run that stops where the table ends) is
                // inside; only beyond it is the end value held.
                if let (Some(t), true) = (r.failed, r.worst < 0.0) {
                    warnings.push(crate::lint::table_warning(check, t, r.worst));
                }
            }
            let watched = model.limits.len() + model.table_checks.len();
            let sides = run.limits.get(watched..).unwrap_or(&[]).chunks(2);
            for ((rate, divisor), sides) in analysis.equations.divisors.iter().zip(sides) {
                // The side it started on fails when it crosses; the other failed at once.
                if let Some(t) = sides
                    .iter()
                    .filter_map(|r| r.failed)
                    .find(|t| *t > settings.start)
                {
                    warnings.push(divisor_warning(analysis, *rate, divisor, t));
                }
            }
            for (l, v) in model.limits.iter().zip(&limits) {
                if let Some(t) = v.failed {
                    warnings.push(limit_warning(
                        l,
                        v,
                        t,
                        run.stopped == Some(t) && settings.stop_on_limit,
                    ));
                }
            }
            if let Some(t) = run.interrupted {
                return Err(vec![Diagnostic::error(
                    code::INTERRUPTED,
                    format!("the run was stopped at t = {}", format_number(t)),
                )
                .help("nothing was written; run it again to the end")]);
            }
            Ok(Trajectory {
                names,
                times: Vec::new(),
                rows: Vec::new(),
                stats: run.stats,
                solver: run.solver,
                events,
                stopped: run.stopped,
                warnings,
                settings,
                limits,
            })
        }
        Err(f) => {
            let mut d = Diagnostic::error(
                code::SOLVER_FAILURE,
                format!(
                    "the solver failed at t = {} ({})",
                    crate::report::format_value(f.time),
                    f.flag
                ),
            )
            .help(f.cause.clone());
            if f.step != 0.0 {
                d = d.note(format!(
                    "the last step size was {}",
                    crate::report::format_value(f.step)
                ));
            }
            if let Some(note) = non_finite_note(analysis, options, &order, &f) {
                d = d.note(note);
            }
            if let Some((k, value)) = f.residual {
                d = d.note(loop_residual(analysis, k, value));
            }
            d = match (f.state, f.residual) {
                (Some(i), _) => blame_state(
                    d,
                    analysis,
                    i,
                    format!("the solver struggles with `{}` here", state_names[i]),
                ),
                (None, Some((k, _))) => match loop_span(analysis, k) {
                    Some(span) => d.primary(span, "on the algebraic loop that does not converge"),
                    None => d.primary(model.name_span, "in this model"),
                },
                (None, None) => d.primary(model.name_span, "in this model"),
            };
            // What was suspicious at the start may be why (a mass set to zero).
            Err(std::iter::once(d).chain(start_warnings).collect())
        }
    }
}

/// Where a value stopped being a number: the smallest part of the failing state's
/// equation (or of the algebraic equation that would not settle) that is not finite while
/// all its parts are, with the values it read.
fn non_finite_note(
    analysis: &Analysis,
    options: &SimulationOptions,
    order: &[usize],
    f: &solve::Failure,
) -> Option<String> {
    let eqs = &analysis.equations;
    let y = f.point.as_ref()?;
    let equation = match (f.state, f.residual) {
        (Some(i), _) => eqs.rhs_full.get(i)?,
        (None, Some((k, _))) => &eqs.algebraic.get(k)?.residual,
        (None, None) => return None,
    };
    let mut values = analysis.model.constant_values(&options.overrides).ok()?;
    values.resize(eqs.symbols.len(), f64::NAN);
    for (k, &model_index) in order.iter().enumerate() {
        values[eqs.states[model_index].sym.0 as usize] = *y.get(k)?;
    }
    for (k, alg) in eqs.algebraic.iter().enumerate() {
        values[alg.sym.0 as usize] = *y.get(order.len() + k)?;
    }
    values[analysis.model.time.0 as usize] = f.time;
    let culprit = first_non_finite(equation, &values)?;
    let name =
        |s: Sym| equations::naming_of(&analysis.model, &eqs.symbols, equations::Style::Element, s);
    let read: Vec<String> = culprit
        .symbols()
        .iter()
        .filter(|s| {
            eqs.states.iter().any(|x| x.sym == **s) || eqs.algebraic.iter().any(|a| a.sym == **s)
        })
        .map(|s| {
            let value = crate::report::format_value(values[s.0 as usize]);
            format!("`{}` = {value}", name(*s))
        })
        .collect();
    let at = if read.is_empty() {
        String::new()
    } else {
        format!(", where {}", read.join(", "))
    };
    Some(format!(
        "`{}` is {} at t = {}{at}",
        crate::symbolic::Printer::new(&name).print(&culprit),
        culprit.eval(&values),
        crate::report::format_value(f.time)
    ))
}

/// A divisor of a rate that changed sign during the run: where it was zero the rate was
/// infinite, and the solver stepped across.
fn divisor_warning(analysis: &Analysis, rate: usize, divisor: &Expr, t: f64) -> Diagnostic {
    let eqs = &analysis.equations;
    let name =
        |s: Sym| equations::naming_of(&analysis.model, &eqs.symbols, equations::Style::Element, s);
    let state = eqs
        .states
        .get(rate)
        .map_or_else(String::new, |x| name(x.sym));
    let mut d = Diagnostic::warning(
        code::DIVISOR_CROSSED,
        format!(
            "`{}`, which der({state}) divides by, changed sign by t = {}: the rate is infinite where it is zero, and the run past that is not the model's solution",
            crate::symbolic::Printer::new(&name).print(divisor),
            crate::report::format_value(t)
        ),
    )
    .help("`bgl equations` shows the division; end the run before it (--stop, or `stop when` the divisor nears zero), or change the law so that it cannot vanish");
    if let Some(n) = eqs.states.get(rate).and_then(|x| x.node) {
        d = d.primary(
            analysis.model.graph.node(n).span,
            "this state's rate divides by it",
        );
    }
    d
}

/// The smallest part of `e` that is not finite while all its parts are.
fn first_non_finite(e: &Expr, values: &[f64]) -> Option<Expr> {
    if e.eval(values).is_finite() {
        return None;
    }
    let mut inner = None;
    e.for_each_child(&mut |c| {
        if inner.is_none() {
            inner = first_non_finite(c, values);
        }
    });
    Some(inner.unwrap_or_else(|| e.clone()))
}

/// Which loop an algebraic variable belongs to, and how far its equation is from holding.
fn loop_residual(analysis: &Analysis, k: usize, value: f64) -> String {
    let eqs = &analysis.equations;
    let sym = eqs.algebraic[k].sym;
    let g = &analysis.model.graph;
    let elements: Vec<&str> = eqs
        .loops
        .iter()
        .find(|l| l.symbols.contains(&sym))
        .map(|l| {
            l.nodes
                .iter()
                .filter(|n| g.node(**n).element().is_some())
                .map(|n| g.node(*n).name.as_str())
                .collect()
        })
        .unwrap_or_default();
    format!(
        "the algebraic loop through {} is furthest off at `{}`: residual {}",
        elements.join(", "),
        equations::naming_of(
            &analysis.model,
            &eqs.symbols,
            equations::Style::Element,
            sym
        ),
        format_number(value)
    )
}

/// Reverse Cuthill–McKee on which derivative depends on which state.
fn band_order(states: &[Sym], rhs: &[Expr]) -> Vec<usize> {
    let index: HashMap<Sym, usize> = states.iter().enumerate().map(|(i, s)| (*s, i)).collect();
    let depends: Vec<Vec<usize>> = rhs
        .iter()
        .map(|r| {
            r.symbols()
                .iter()
                .filter_map(|s| index.get(s).copied())
                .collect()
        })
        .collect();
    reverse_cuthill_mckee(&depends)
}

/// The first element of the loop an algebraic variable belongs to.
fn loop_span(analysis: &Analysis, k: usize) -> Option<Span> {
    let sym = analysis.equations.algebraic.get(k)?.sym;
    let g = &analysis.model.graph;
    let l = analysis
        .equations
        .loops
        .iter()
        .find(|l| l.symbols.contains(&sym))?;
    l.nodes
        .iter()
        .find(|n| g.node(**n).element().is_some())
        .map(|n| g.node(*n).name_span)
}

/// Points at a state: at its element, or, for one inside a component, at the instance
/// the user declared (the element inside it a secondary label).
fn blame_state(d: Diagnostic, analysis: &Analysis, i: usize, message: String) -> Diagnostic {
    let instance = analysis.equations.states[i]
        .node
        .and_then(|n| analysis.model.graph.node(n).instance);
    match instance {
        Some(at) => d
            .primary(at, format!("{message}, inside this instance"))
            .secondary(state_span(analysis, i), "the element, in the component"),
        None => d.primary(state_span(analysis, i), message),
    }
}

/// Where a state is declared.
fn state_span(analysis: &Analysis, i: usize) -> Span {
    let st = &analysis.equations.states[i];
    match st.node {
        Some(n) => analysis.model.graph.node(n).name_span,
        None => analysis
            .model
            .aux_states
            .iter()
            .find(|x| x.sym == st.sym)
            .map_or(analysis.model.name_span, |x| x.span),
    }
}

fn start_values(analysis: &Analysis, values: &[f64]) -> Result<Vec<f64>> {
    let mut errors = Vec::new();
    let y0: Vec<f64> = analysis
        .equations
        .starts
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let v = s.eval(values);
            if !v.is_finite() {
                errors.push(
                    Diagnostic::error(
                        code::NON_FINITE,
                        format!(
                            "the start value of `{}` is {v}",
                            analysis
                                .equations
                                .symbols
                                .name(analysis.equations.states[i].sym)
                        ),
                    )
                    .primary(state_span(analysis, i), "not a finite number")
                    .help("check for a division by zero or a function outside its domain"),
                );
            }
            v
        })
        .collect();
    if errors.is_empty() {
        Ok(y0)
    } else {
        Err(errors)
    }
}

/// Start values given on storage in derivative causality (`q0` on the second of two
/// capacitors in parallel): its state follows from the independent ones, so the value is
/// honoured by solving for the one independent state it depends on linearly whose own
/// start was not given; where that cannot be done and the value disagrees, a warning.
fn dependent_starts(
    analysis: &Analysis,
    values: &[f64],
    start: f64,
    y0: &mut [f64],
) -> Vec<Diagnostic> {
    let eqs = &analysis.equations;
    let g = &analysis.model.graph;
    let given_start = |node: Option<petgraph::stable_graph::NodeIndex>| {
        node.and_then(|n| g.node(n).law())
            .is_none_or(|l| l.start.is_some())
    };
    let mut fixed: Vec<bool> = eqs.states.iter().map(|s| given_start(s.node)).collect();
    let index: HashMap<Sym, usize> = eqs
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| (s.sym, i))
        .collect();
    let mut warnings = Vec::new();
    for (n, sym, value) in &eqs.dependent {
        let Some(wanted) = g.node(*n).law().and_then(|l| l.start.as_ref()) else {
            continue;
        };
        let wanted = wanted.eval(values);
        let at = |y0: &[f64]| {
            let mut v = values.to_vec();
            for (i, s) in eqs.states.iter().enumerate() {
                v[s.sym.0 as usize] = y0[i];
            }
            v[analysis.model.time.0 as usize] = start;
            v
        };
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300);
        if close(value.eval(&at(y0)), wanted) {
            continue;
        }
        let free: Vec<usize> = value
            .symbols()
            .iter()
            .filter_map(|s| index.get(s).copied())
            .filter(|&i| !fixed[i])
            .collect();
        if let [i] = free[..] {
            if let Some((a, b)) = crate::symbolic::solve_linear(value, eqs.states[i].sym) {
                let v = at(y0);
                let x = (wanted - b.eval(&v)) / a.eval(&v);
                if x.is_finite() {
                    y0[i] = x;
                    fixed[i] = true;
                    continue;
                }
            }
        }
        let node = g.node(*n);
        let name = eqs.symbols.name(*sym);
        let depends: Vec<&str> = value
            .symbols()
            .iter()
            .filter(|s| index.contains_key(s))
            .map(|s| eqs.symbols.name(*s))
            .collect();
        let computed = value.eval(&at(y0));
        let from = if depends.is_empty() {
            "what is imposed on it".to_string()
        } else {
            format!("`{}`", depends.join("`, `"))
        };
        warnings.push(
            Diagnostic::warning(
                code::START_IGNORED,
                format!(
                    "the start value {} of `{name}` is not used: it starts at {}",
                    format_number(wanted),
                    format_number(computed)
                ),
            )
            .primary(
                node.span,
                "in derivative causality: its state follows from the others",
            )
            .note(format!(
                "`{name}` is fixed by {from} at every instant, the start included"
            ))
            .help(match depends.first() {
                Some(d) => format!(
                    "give the start value on `{d}` instead, so that `{name}` starts where you want"
                ),
                None => "remove the start value: it cannot be chosen".to_string(),
            }),
        );
    }
    warnings
}

/// A limit failed: when, by how much at worst, and whether the run ended there.
fn limit_warning(limit: &crate::model::Limit, v: &LimitVerdict, t: f64, ended: bool) -> Diagnostic {
    let what = match &limit.message {
        Some(m) => format!("`{}` ({m})", limit.text),
        None => format!("`{}`", limit.text),
    };
    let message = format!(
        "the limit {what} fails at t = {}; its worst margin is {} at t = {}",
        crate::report::format_value(t),
        crate::report::format_value(v.worst),
        crate::report::format_value(v.worst_time)
    );
    let help = if ended {
        "the run ended there (--stop-on-limit); leave it out to see the whole run"
    } else {
        "the run went on; --stop-on-limit ends a run where a limit fails"
    };
    Diagnostic::warning(code::LIMIT_FAILED, message)
        .primary(limit.span, "this limit")
        .help(help)
}

/// The run's settings: the command line's (`options`) over the model's `experiment(…)`,
/// over bgl's defaults; `values` are the parameters'.
pub fn settings(model: &Model, values: &[f64], options: &SimulationOptions) -> Result<Settings> {
    let x = &model.experiment;
    let eval = |s: &Option<Setting>| s.as_ref().map(|s| (s.value.eval(values), s.span));
    let pick =
        |cli: Option<f64>, from_model: Option<(f64, Span)>, default: f64| match (cli, from_model) {
            (Some(v), _) => (v, None),
            (None, Some((v, span))) => (v, Some(span)),
            (None, None) => (default, None),
        };
    let (start, _) = pick(None, eval(&x.start), 0.0);
    let last = options.times.as_ref().and_then(|t| t.last().copied());
    let (stop, stop_span) = pick(options.stop.or(last), eval(&x.stop), DEFAULT_STOP);
    let (interval, interval_span) = pick(
        options.interval,
        eval(&x.interval),
        (stop - start) / DEFAULT_POINTS,
    );
    let (rtol, rtol_span) = pick(options.rtol, eval(&x.tolerance), DEFAULT_TOLERANCE);
    // Without --atol, each variable is held to rtol of its own largest magnitude, with
    // this floor for one that has not moved yet.
    let atol = options.atol.unwrap_or(rtol * ATOL_FLOOR);
    let (max_step, max_step_span) = match (options.max_step, eval(&x.max_step)) {
        (Some(h), _) => (Some(h), None),
        (None, Some((h, span))) => (Some(h), Some(span)),
        (None, None) => (None, None),
    };
    let mut errors = Vec::new();
    let mut require = |ok: bool, span: Option<Span>, message: String, help: &str| {
        if ok {
            return;
        }
        let d = Diagnostic::error(
            if span.is_some() {
                code::BAD_EXPERIMENT
            } else {
                code::USAGE
            },
            message,
        )
        .help(help);
        errors.push(match span {
            Some(span) => d.primary(span, "set here"),
            None => d,
        });
    };
    require(
        stop.is_finite() && stop > start,
        stop_span,
        if stop.is_finite() {
            format!(
                "the stop time {} is not after the start time {}",
                format_number(stop),
                format_number(start)
            )
        } else {
            format!(
                "the stop time {} is not a finite number",
                format_number(stop)
            )
        },
        "give a stop time after the start",
    );
    // The default interval is a share of the span: a bad stop time is reported alone.
    let derived = options.interval.is_none() && x.interval.is_none();
    require(
        (derived && !(stop.is_finite() && stop > start))
            || (interval.is_finite() && interval > 0.0),
        interval_span,
        format!(
            "the output interval {} is not a positive number",
            format_number(interval)
        ),
        "give an interval greater than zero",
    );
    require(
        rtol.is_finite() && rtol > 0.0,
        rtol_span,
        format!(
            "the tolerance {} is not a positive number",
            format_number(rtol)
        ),
        "a relative tolerance such as 1e-6",
    );
    require(
        !(rtol >= 1.0 && rtol.is_finite()),
        rtol_span,
        format!(
            "the tolerance {} asks for no correct digit (it is relative: 1e-6 is a millionth)",
            format_number(rtol)
        ),
        "a relative tolerance below 1, such as 1e-6",
    );
    require(
        !(rtol > 0.0 && rtol < MIN_RTOL),
        rtol_span,
        format!(
            "the tolerance {} is below what floating point resolves",
            format_number(rtol)
        ),
        "a relative tolerance of at least 1e-14",
    );
    // Without --atol it follows rtol, whose own check has spoken.
    require(
        options.atol.is_none() || (atol.is_finite() && atol > 0.0),
        None,
        format!(
            "the absolute tolerance {} is not a positive number",
            format_number(atol)
        ),
        "an absolute tolerance such as 1e-8",
    );
    if let Some(h) = max_step {
        require(
            h.is_finite() && h > 0.0,
            max_step_span,
            format!(
                "the largest step {} is not a positive number",
                format_number(h)
            ),
            "give a largest step greater than zero, such as a tenth of the shortest input pulse",
        );
    }
    let rows = (stop - start) / interval;
    if errors.is_empty() && rows > MAX_ROWS as f64 {
        let d = too_many_rows(rows);
        errors.push(match interval_span.or(stop_span) {
            Some(span) => d.secondary(span, "with the model's setting here"),
            None => d,
        });
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Settings {
        method: options.method,
        solver: options.solver,
        linear: options.linear,
        start,
        stop,
        interval,
        rtol,
        atol,
        scaled_atol: options.atol.is_none(),
        max_steps: MAX_STEPS,
        max_step,
        stop_on_limit: options.stop_on_limit,
        times: options.times.clone(),
    })
}
