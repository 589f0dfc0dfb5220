//! The `bgl` command line: a thin front door over [`crate::pipeline`].

use crate::analysis::OperatingPoint;
use crate::diagnostics::{self, code, Diagnostic};
use crate::equations::Style;
use crate::pipeline::{self, Analysis, SimulationOptions, Trajectory};
use crate::report;
use crate::solve::{LinearSolver, Method, Solver};
use crate::source::Sources;
use crate::symbolic::format_number;
use clap::{Parser, Subcommand, ValueEnum};
use std::io::{IsTerminal, Write};
use std::mem::ManuallyDrop;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const EXAMPLES: &str = "\
Examples:
  bgl check examples/landing_gear.bgl
  bgl equations examples/landing_gear.bgl --style campg
  bgl equations examples/landing_gear.bgl --format json
  bgl causality examples/resistive_bridge.bgl
  bgl linear examples/landing_gear.bgl --symbolic --style campg
  bgl tf examples/mass_spring_damper.bgl --input force.e --output spring.q --symbolic
  bgl bode examples/parallel_rlc.bgl --input source.f --output capacitor.q --plot bode.svg
  bgl simulate examples/arresting_gear.bgl --set v0=250 --summary
  bgl check my_model.bgl --lib my_components/
  bgl simulate examples/landing_gear.bgl -o out/landing_gear.csv --plot out/landing_gear.svg
  bgl simulate examples/landing_gear.bgl --stop 2 --set m1=300 --rtol 1e-8

Exit codes: 0 success, 1 the model has errors (or the solver failed), 2 usage errors.";

#[derive(Parser, Debug)]
#[command(name = "bgl", version, about = "Bond-graph modelling and simulation", after_help = EXAMPLES)]
pub struct Cli {
    /// A folder of .bgl component libraries (repeatable; BGL_PATH adds more)
    #[arg(long, global = true, value_name = "DIR")]
    lib: Vec<PathBuf>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a model and print a one-line summary (elements, bonds, states)
    Check {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Print every bond's causal stroke, each storage element's causality and the loops
    Causality {
        file: PathBuf,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Print the state equations, one line per state
    Equations {
        file: PathBuf,
        /// `element`: der(I5.p) = … in the model's parameters; `campg`: dP5 = … in CAMP-G names
        #[arg(long, value_enum, default_value_t = StyleArg::Element)]
        style: StyleArg,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
        /// Override a parameter: NAME=VALUE (repeatable)
        #[arg(long = "set", value_name = "NAME=VALUE")]
        set: Vec<String>,
    },
    /// Simulate (CVODE, or IDA for a DAE) and write CSV: time, every state, every output
    Simulate(SimulateArgs),
    /// State-space matrices A, B, C, D (symbolic, or at an operating point)
    Linear {
        #[command(flatten)]
        point: PointArgs,
        /// Keep parameter names instead of numbers
        #[arg(long)]
        symbolic: bool,
        #[arg(long, value_enum, default_value_t = StyleArg::Element)]
        style: StyleArg,
        #[arg(long, value_enum, default_value_t = MatrixFormat::Text)]
        format: MatrixFormat,
    },
    /// Transfer function from one input to one output, with poles, zeros and gain
    Tf {
        #[command(flatten)]
        point: PointArgs,
        #[command(flatten)]
        channel: ChannelArgs,
        /// Also give the coefficients in the parameters' names
        #[arg(long)]
        symbolic: bool,
        #[arg(long, value_enum, default_value_t = StyleArg::Element)]
        style: StyleArg,
        #[arg(long, value_enum, default_value_t = Format::Text)]
        format: Format,
    },
    /// Eigenvalues, natural frequencies, damping ratios and the states in each mode
    Modes {
        #[command(flatten)]
        point: PointArgs,
    },
    /// Frequency response: magnitude [dB] and unwrapped phase [deg] on a log grid
    Bode {
        #[command(flatten)]
        point: PointArgs,
        #[command(flatten)]
        channel: ChannelArgs,
        /// Lowest frequency [rad/s] [default: a decade below the slowest pole]
        #[arg(long, allow_hyphen_values = true)]
        from: Option<f64>,
        /// Highest frequency [rad/s] [default: a decade above the fastest pole]
        #[arg(long, allow_hyphen_values = true)]
        to: Option<f64>,
        #[arg(long, default_value_t = 200)]
        points: usize,
        /// Write the CSV here instead of standard output
        #[arg(short, long, value_name = "OUT.csv")]
        output_file: Option<PathBuf>,
        #[arg(long, value_name = "OUT.svg")]
        plot: Option<PathBuf>,
    },
    /// Step response of the linear model (a unit step in the input, from rest)
    Step {
        #[command(flatten)]
        point: PointArgs,
        #[command(flatten)]
        channel: ChannelArgs,
        #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
        stop: f64,
        #[arg(long, allow_hyphen_values = true)]
        interval: Option<f64>,
        /// Relative tolerance
        #[arg(
            long,
            visible_alias = "tolerance",
            default_value_t = 1e-8,
            allow_hyphen_values = true
        )]
        rtol: f64,
        /// Absolute tolerance
        #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
        atol: f64,
        #[arg(short, long, value_name = "OUT.csv")]
        output_file: Option<PathBuf>,
    },
}

#[derive(clap::Args, Debug)]
struct PointArgs {
    file: PathBuf,
    /// Operating point: start (the start values), steady (Newton's method), or t=T
    #[arg(long, default_value = "start")]
    at: String,
    /// Override a parameter: NAME=VALUE (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

#[derive(clap::Args, Debug)]
struct ChannelArgs {
    /// The input: a source, as `bgl linear` names it
    #[arg(long)]
    input: String,
    /// The output: an `output`, or a state when the model has none
    #[arg(long)]
    output: String,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum MatrixFormat {
    Text,
    Json,
    Matlab,
}

#[derive(clap::Args, Debug)]
struct SimulateArgs {
    file: PathBuf,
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
    /// Override a parameter: NAME=VALUE (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Write the CSV here instead of standard output
    #[arg(short, long = "output-file", value_name = "OUT.csv")]
    output: Option<PathBuf>,
    /// Also draw every column against time as SVG
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// Print solver statistics and every event to standard error
    #[arg(short, long)]
    verbose: bool,
    /// Print the final value, minimum and maximum of every column instead of the CSV
    #[arg(long)]
    summary: bool,
    /// The form of --summary
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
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

#[derive(Clone, Copy, Debug, ValueEnum)]
enum Format {
    Text,
    Json,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum StyleArg {
    Element,
    Campg,
}

const STACK_BYTES: usize = 512 << 20;
/// The most frequencies `bode` computes.
const MAX_BODE_POINTS: usize = 1_000_000;

thread_local! {
    /// The `--lib` folders of this run, for every command's loading.
    static LIBRARIES: std::cell::RefCell<Vec<PathBuf>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// How a command ended.
enum Outcome {
    Ok,
    /// Model errors, already printed.
    ModelError,
    /// Usage errors, already printed.
    UsageError,
}

pub fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) if !e.use_stderr() => {
            // --help and --version
            let _ = e.print();
            return ExitCode::SUCCESS;
        }
        Err(e) => {
            let text = e.to_string();
            let mut lines = text.lines().filter(|l| !l.trim().is_empty());
            let first = lines.next().unwrap_or("bad arguments");
            let rest: Vec<&str> = lines.map(str::trim).collect();
            let message = first.strip_prefix("error: ").unwrap_or(first);
            print_diagnostics(
                &[Diagnostic::error(code::USAGE, message).help(rest.join("; "))],
                &Sources::new(),
            );
            return ExitCode::from(2);
        }
    };
    // An interrupted run leaves no half-written file behind.
    let _ = ctrlc::set_handler(|| {
        report::remove_pending();
        std::process::exit(130);
    });
    // Expressions are trees walked recursively: a deep stack keeps absurdly nested input
    // from overflowing it.
    let worker = std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn(move || run(cli));
    match worker.map(|w| w.join()) {
        Ok(Ok(Outcome::Ok)) => ExitCode::SUCCESS,
        Ok(Ok(Outcome::ModelError)) => ExitCode::from(1),
        Ok(Ok(Outcome::UsageError)) => ExitCode::from(2),
        // A panic has printed its message; it is a bug, not a model error.
        _ => ExitCode::from(101),
    }
}

fn color() -> bool {
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none()
}

fn print_diagnostics(diags: &[Diagnostic], sources: &Sources) {
    // Nothing is left to report a failure to write to standard error with.
    let _ = std::io::stderr().write_all(diagnostics::render(diags, sources, color()).as_bytes());
}

/// How diagnostics end a command: usage errors (code E0601, E0602) exit 2, others 1.
fn outcome_of(diags: &[Diagnostic]) -> Outcome {
    if diags
        .iter()
        .all(|d| d.code == code::USAGE || d.code == code::IO)
    {
        Outcome::UsageError
    } else {
        Outcome::ModelError
    }
}

fn usage(diag: Diagnostic) -> Outcome {
    print_diagnostics(&[diag], &Sources::new());
    Outcome::UsageError
}

fn unreadable(path: &Path, e: &std::io::Error) -> Diagnostic {
    Diagnostic::error(
        code::USAGE,
        format!("cannot read `{}`: {e}", path.display()),
    )
    .help("give the path of a .bgl model file")
}

/// Reads and analyses a file; prints diagnostics on failure.
/// The model, analysed. It is left to the process's exit to free: a large model is
/// millions of small expression nodes, and dropping them one by one takes longer than
/// the command's own work on them.
fn load(path: &Path, sources: &mut Sources) -> Result<ManuallyDrop<Analysis>, Outcome> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        usage(
            Diagnostic::error(
                code::USAGE,
                format!("cannot read `{}`: {e}", path.display()),
            )
            .help("give the path of a .bgl model file"),
        )
    })?;
    let lib = LIBRARIES.with(|l| l.borrow().clone());
    pipeline::analyse_with(sources, &path.display().to_string(), &text, &lib)
        .map(ManuallyDrop::new)
        .map_err(|diags| {
            print_diagnostics(&diags, sources);
            outcome_of(&diags)
        })
}

/// `NAME=VALUE` pairs to parameter overrides; unknown names are usage errors.
fn overrides(a: &Analysis, set: &[String]) -> Result<Vec<(usize, f64)>, Outcome> {
    let pairs = set_pairs(a, set)?;
    for (k, (i, _)) in pairs.iter().enumerate() {
        if pairs[..k].iter().any(|(j, _)| j == i) {
            let name = &a.model.parameters[*i].name;
            return Err(usage(
                Diagnostic::error(code::USAGE, format!("`--set {name}=…` is given twice"))
                    .help("give each parameter once: which value was meant is not clear"),
            ));
        }
    }
    Ok(pairs)
}

fn set_pairs(a: &Analysis, set: &[String]) -> Result<Vec<(usize, f64)>, Outcome> {
    set.iter()
        .map(|s| {
            let Some((name, value)) = s.split_once('=') else {
                return Err(usage(
                    Diagnostic::error(code::USAGE, format!("`--set {s}` is not NAME=VALUE"))
                        .help("write for example `--set m1=300`"),
                ));
            };
            let Some(index) = a.model.parameter(name.trim()) else {
                let names: Vec<&str> = a.model.parameters.iter().map(|p| p.name.as_str()).collect();
                let hint = match crate::elaborate::closest(name.trim(), names.iter().copied()) {
                    Some(c) => format!("did you mean `{c}`?"),
                    None if names.is_empty() => "this model has no parameters".to_string(),
                    None => format!("the parameters are {}", names.join(", ")),
                };
                return Err(usage(
                    Diagnostic::error(
                        code::USAGE,
                        format!(
                            "`{}` is not a parameter of model `{}`",
                            name.trim(),
                            a.model.name
                        ),
                    )
                    .help(hint),
                ));
            };
            match value.trim().parse::<f64>() {
                Ok(v) if v.is_finite() => Ok((index, v)),
                _ => Err(usage(
                    Diagnostic::error(code::USAGE, format!("`{}` is not a number", value.trim()))
                        .help("write for example `--set m1=300` or `--set k=2e4`"),
                )),
            }
        })
        .collect()
}

/// Whether two paths name the same file (or would, once written).
fn same_file(a: &Path, b: &Path) -> bool {
    let resolve = |p: &Path| {
        std::fs::canonicalize(p).ok().or_else(|| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty());
            let dir = std::fs::canonicalize(parent.unwrap_or(Path::new("."))).ok()?;
            Some(dir.join(p.file_name()?))
        })
    };
    match (resolve(a), resolve(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}

/// Refuses an output path that is the model itself or another output of the command.
fn distinct_outputs(input: &Path, outputs: &[Option<&Path>]) -> Result<(), Outcome> {
    let outputs: Vec<&Path> = outputs.iter().flatten().copied().collect();
    for (k, out) in outputs.iter().enumerate() {
        if same_file(out, input) {
            return Err(usage(
                Diagnostic::error(
                    code::USAGE,
                    format!(
                        "`{}` is the model file: it would be overwritten",
                        out.display()
                    ),
                )
                .help("write the results to another file"),
            ));
        }
        if outputs[..k].iter().any(|o| same_file(o, out)) {
            return Err(usage(
                Diagnostic::error(
                    code::USAGE,
                    format!("`{}` is given for two outputs", out.display()),
                )
                .help("give the CSV and the plot different files"),
            ));
        }
    }
    Ok(())
}

fn write_output(path: Option<&Path>, contents: &str) -> Outcome {
    match path {
        None => {
            let mut out = std::io::stdout().lock();
            match out.write_all(contents.as_bytes()).and_then(|()| out.flush()) {
                Ok(()) => Outcome::Ok,
                // A closed pipe (`| head`) is not an error worth reporting.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Outcome::Ok,
                Err(e) => usage(
                    Diagnostic::error(code::IO, format!("cannot write to standard output: {e}"))
                        .help("the output was not written: free space on the device, or write to a file with -o"),
                ),
            }
        }
        Some(p) => match report::write_atomic(p, contents.as_bytes()) {
            Ok(()) => Outcome::Ok,
            Err(e) => usage(
                Diagnostic::error(code::IO, format!("cannot write `{}`: {e}", p.display()))
                    .help("check that the folder exists and is writable"),
            ),
        },
    }
}

fn run(cli: Cli) -> Outcome {
    LIBRARIES.with(|l| *l.borrow_mut() = cli.lib.clone());
    match cli.command {
        Command::Check { file, format } => check(&file, format),
        Command::Equations {
            file,
            style,
            format,
            set,
        } => equations(&file, style, format, &set),
        Command::Causality { file, format } => causality(&file, format),
        Command::Simulate(args) => simulate(args),
        Command::Linear {
            point,
            symbolic,
            style,
            format,
        } => linear(&point, symbolic, style.into(), format),
        Command::Tf {
            point,
            channel,
            symbolic,
            style,
            format,
        } => tf(&point, &channel, symbolic, style.into(), format),
        Command::Modes { point } => modes(&point),
        Command::Bode {
            point,
            channel,
            from,
            to,
            points,
            output_file,
            plot,
        } => bode(
            &point,
            &channel,
            (from, to, points),
            output_file.as_deref(),
            plot.as_deref(),
        ),
        Command::Step {
            point,
            channel,
            stop,
            interval,
            rtol,
            atol,
            output_file,
        } => step(
            &point,
            &channel,
            (stop, interval),
            (rtol, atol),
            output_file.as_deref(),
        ),
    }
}

fn check(file: &Path, format: Format) -> Outcome {
    let mut sources = Sources::new();
    let text = match std::fs::read_to_string(file) {
        Ok(t) => t,
        Err(e) => return usage(unreadable(file, &e)),
    };
    let lib = LIBRARIES.with(|l| l.borrow().clone());
    match (
        format,
        pipeline::analyse_with(&mut sources, &file.display().to_string(), &text, &lib),
    ) {
        (Format::Text, Ok(a)) => write_output(None, &format!("{}\n", summary(&a))),
        (Format::Text, Err(diags)) => {
            print_diagnostics(&diags, &sources);
            outcome_of(&diags)
        }
        (Format::Json, Ok(a)) => {
            let g = &a.model.graph;
            let v = serde_json::json!({
                "ok": true, "model": a.model.name, "elements": g.element_count(),
                "junctions": g.graph.node_count() - g.element_count(), "bonds": g.bond_count(),
                "states": a.equations.states.len(), "diagnostics": [],
            });
            write_output(None, &format!("{v}\n"))
        }
        (Format::Json, Err(diags)) => {
            let v = serde_json::json!({"ok": false, "diagnostics": diagnostics::to_json(&diags, &sources)});
            match write_output(None, &format!("{v}\n")) {
                Outcome::Ok => outcome_of(&diags),
                failed => failed,
            }
        }
    }
}

fn equations(file: &Path, style: StyleArg, format: Format, set: &[String]) -> Outcome {
    let mut sources = Sources::new();
    let a = match load(file, &mut sources) {
        Ok(a) => a,
        Err(o) => return o,
    };
    let style = match style {
        StyleArg::Element => Style::Element,
        StyleArg::Campg => Style::Campg,
    };
    let overrides = match overrides(&a, set) {
        Ok(o) => o,
        Err(o) => return o,
    };
    match format {
        Format::Text => write_output(None, &report::equations_text(&a, style)),
        Format::Json => match a.model.constant_values(&overrides) {
            Ok(values) => {
                let v = report::equations_json(&a, style, &values);
                write_output(
                    None,
                    &format!("{}\n", serde_json::to_string_pretty(&v).unwrap_or_default()),
                )
            }
            Err(d) => {
                print_diagnostics(&[d], &sources);
                Outcome::ModelError
            }
        },
    }
}

fn causality(file: &Path, format: Format) -> Outcome {
    let mut sources = Sources::new();
    match load(file, &mut sources) {
        Ok(a) => match format {
            Format::Text => write_output(None, &report::causality_text(&a)),
            Format::Json => write_output(
                None,
                &format!(
                    "{}\n",
                    serde_json::to_string_pretty(&report::causality_json(&a)).unwrap_or_default()
                ),
            ),
        },
        Err(o) => o,
    }
}

fn simulate(args: SimulateArgs) -> Outcome {
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref(), args.plot.as_deref()]) {
        return o;
    }
    let mut sources = Sources::new();
    let a = match load(&args.file, &mut sources) {
        Ok(a) => a,
        Err(o) => return o,
    };
    let overrides = match overrides(&a, &args.set) {
        Ok(o) => o,
        Err(o) => return o,
    };
    let options = SimulationOptions {
        stop: args.stop,
        interval: args.interval,
        rtol: args.rtol,
        atol: args.atol,
        max_step: args.max_step,
        overrides,
        method: match args.method {
            MethodArg::Bdf => Method::Bdf,
            MethodArg::Adams => Method::Adams,
        },
        solver: match args.solver {
            SolverArg::Auto => Solver::Auto,
            SolverArg::Cvode => Solver::Cvode,
            SolverArg::Ida => Solver::Ida,
        },
        linear: match args.linear_solver {
            LinearArg::Auto => LinearSolver::Auto,
            LinearArg::Dense => LinearSolver::Dense,
            LinearArg::Band => LinearSolver::Band,
            LinearArg::Sparse => LinearSolver::Sparse,
        },
    };
    let trajectory = match pipeline::simulate(&a, &options) {
        Ok(t) => t,
        Err(diags) => {
            print_diagnostics(&diags, &sources);
            return outcome_of(&diags);
        }
    };
    print_diagnostics(&trajectory.warnings, &sources);
    if args.verbose {
        eprint!("{}", run_report(&a, &trajectory));
    }
    if let Some(p) = &args.plot {
        let svg = match report::trajectory_svg(&trajectory, &a.model.name) {
            Ok(svg) => svg,
            Err(e) => {
                return usage(
                    Diagnostic::error(code::IO, format!("cannot draw the plot: {e}"))
                        .help("report this as a bug"),
                )
            }
        };
        if let Outcome::UsageError = write_output(Some(p), &svg) {
            return Outcome::UsageError;
        }
    }
    if args.summary {
        if args.output.is_some() {
            if let Outcome::UsageError =
                write_output(args.output.as_deref(), &report::trajectory_csv(&trajectory))
            {
                return Outcome::UsageError;
            }
        }
        return match args.format {
            Format::Text => write_output(None, &report::summary_text(&trajectory)),
            Format::Json => write_output(None, &format!("{}\n", report::summary_json(&trajectory))),
        };
    }
    write_output(args.output.as_deref(), &report::trajectory_csv(&trajectory))
}

/// What `-v` prints: settings, solver counters, every event and the stop.
fn run_report(a: &Analysis, t: &Trajectory) -> String {
    let s = t.stats;
    let mut out = format!(
        "{}: {} states, t = {} … {}, rtol {}, atol {}, {:?}, {}; {} steps, {} rhs evaluations, {} Jacobians, {} events\n",
        a.model.name,
        a.equations.states.len(),
        format_number(t.settings.start),
        format_number(t.settings.stop),
        format_number(t.settings.rtol),
        format_number(t.settings.atol),
        t.settings.method,
        t.solver,
        s.steps,
        s.rhs_evals,
        s.jacobian_evals,
        t.events.len()
    );
    for e in &t.events {
        out.push_str(&format!(
            "  event at t = {}: `{}` becomes {}\n",
            report::format_value(e.time),
            e.relation,
            e.value
        ));
    }
    if let Some(stop) = t.stopped {
        out.push_str(&format!(
            "  stopped at t = {} by `stop when`\n",
            report::format_value(stop)
        ));
    }
    out
}

impl From<StyleArg> for Style {
    fn from(s: StyleArg) -> Style {
        match s {
            StyleArg::Element => Style::Element,
            StyleArg::Campg => Style::Campg,
        }
    }
}

/// A model linearised, with its matrices at the operating point.
struct Linearised {
    a: ManuallyDrop<Analysis>,
    lin: crate::analysis::Linear,
    num: crate::analysis::Numeric,
    sources: Sources,
}

fn linearised(point: &PointArgs, style: Style) -> Result<Linearised, Outcome> {
    let mut sources = Sources::new();
    let a = load(&point.file, &mut sources)?;
    let overrides = overrides(&a, &point.set)?;
    let at = match point.at.as_str() {
        "start" => OperatingPoint::Start,
        "steady" => OperatingPoint::Steady,
        t => match t.strip_prefix("t=").and_then(|v| v.parse::<f64>().ok()) {
            Some(t) if t.is_finite() => OperatingPoint::Time(t),
            _ => {
                return Err(usage(
                    Diagnostic::error(code::USAGE, format!("`--at {t}` is not an operating point"))
                        .help("write `--at start`, `--at steady` or `--at t=2.5`"),
                ))
            }
        },
    };
    let fail = |diags: Vec<Diagnostic>, sources: &Sources| {
        print_diagnostics(&diags, sources);
        outcome_of(&diags)
    };
    let lin = crate::analysis::linearize(&a, style).map_err(|d| fail(d, &sources))?;
    let values =
        crate::analysis::operating_point(&a, &overrides, &at).map_err(|d| fail(d, &sources))?;
    let num = lin.numeric(&values);
    for (name, m) in [("A", &num.a), ("B", &num.b), ("C", &num.c), ("D", &num.d)] {
        if let Some((i, j)) = (0..m.nrows())
            .flat_map(|i| (0..m.ncols()).map(move |j| (i, j)))
            .find(|&(i, j)| !m[(i, j)].is_finite())
        {
            let d = Diagnostic::error(
                code::NOT_DIFFERENTIABLE,
                format!(
                    "the model is not differentiable at the operating point: {name}[{}, {}] is {}",
                    i + 1,
                    j + 1,
                    m[(i, j)]
                ),
            )
            .primary(a.model.name_span, "linearised here")
            .help("a law has a kink or a singularity at this point: choose another with `--at`");
            return Err(fail(vec![d], &sources));
        }
    }
    Ok(Linearised {
        a,
        lin,
        num,
        sources,
    })
}

/// The input and output indices of a channel; unknown names are usage errors.
fn channel(l: &Linearised, c: &ChannelArgs) -> Result<(usize, usize), Outcome> {
    let unknown = |what: &str, name: &str, known: &[String]| {
        let hint = match crate::elaborate::closest(name, known.iter().map(String::as_str)) {
            Some(n) => format!("did you mean `{n}`?"),
            None => format!("the {what}s are {}", known.join(", ")),
        };
        print_diagnostics(
            &[Diagnostic::error(
                code::UNKNOWN_SIGNAL,
                format!("`{name}` is not an {what} of model `{}`", l.a.model.name),
            )
            .help(hint)],
            &l.sources,
        );
        Outcome::UsageError
    };
    let i = l
        .lin
        .input(&c.input)
        .ok_or_else(|| unknown("input", &c.input, &l.lin.inputs))?;
    let o = l
        .lin
        .output(&c.output)
        .ok_or_else(|| unknown("output", &c.output, &l.lin.outputs))?;
    Ok((i, o))
}

/// A linearised model and the channel asked for.
fn linearised_channel(
    point: &PointArgs,
    c: &ChannelArgs,
    style: Style,
) -> Result<(Linearised, usize, usize), Outcome> {
    let l = linearised(point, style)?;
    let (i, o) = channel(&l, c)?;
    Ok((l, i, o))
}

fn linear(point: &PointArgs, symbolic: bool, style: Style, format: MatrixFormat) -> Outcome {
    let l = match linearised(point, style) {
        Ok(l) => l,
        Err(o) => return o,
    };
    let num = (!symbolic).then_some(&l.num);
    match format {
        MatrixFormat::Text => write_output(None, &report::linear_text(&l.a, &l.lin, num, style)),
        MatrixFormat::Json => write_output(
            None,
            &format!("{}\n", report::linear_json(&l.a, &l.lin, num, style)),
        ),
        MatrixFormat::Matlab => {
            write_output(None, &report::linear_matlab(&l.a, &l.lin, num, style))
        }
    }
}

fn tf(point: &PointArgs, c: &ChannelArgs, symbolic: bool, style: Style, format: Format) -> Outcome {
    let (l, i, o) = match linearised_channel(point, c, style) {
        Ok(x) => x,
        Err(o) => return o,
    };
    let tf = crate::analysis::transfer_function(&l.lin, &l.num, i, o, symbolic);
    match format {
        Format::Text => write_output(None, &report::transfer_text(&l.a, &tf, style)),
        Format::Json => write_output(
            None,
            &format!("{}\n", report::transfer_json(&l.a, &tf, style)),
        ),
    }
}

fn modes(point: &PointArgs) -> Outcome {
    match linearised(point, Style::Element) {
        Ok(l) => write_output(
            None,
            &report::modes_text(&l.lin, &crate::analysis::modes(&l.num.a)),
        ),
        Err(o) => o,
    }
}

fn bode(
    point: &PointArgs,
    c: &ChannelArgs,
    (from, to, points): (Option<f64>, Option<f64>, usize),
    out: Option<&Path>,
    plot: Option<&Path>,
) -> Outcome {
    if let Err(o) = distinct_outputs(&point.file, &[out, plot]) {
        return o;
    }
    if !(2..=MAX_BODE_POINTS).contains(&points) {
        return usage(
            Diagnostic::error(code::USAGE, format!("--points {points} is out of range"))
                .help(format!("give between 2 and {MAX_BODE_POINTS} frequencies")),
        );
    }
    let (l, i, o) = match linearised_channel(point, c, Style::Element) {
        Ok(x) => x,
        Err(o) => return o,
    };
    // By default a decade beyond the slowest and fastest poles.
    let speeds: Vec<f64> = crate::analysis::modes(&l.num.a)
        .iter()
        .map(|m| m.natural_frequency)
        .filter(|w| *w > 0.0)
        .collect();
    let slow = speeds.iter().copied().fold(f64::INFINITY, f64::min);
    let fast = speeds.iter().copied().fold(0.0, f64::max);
    let from = from.unwrap_or(if slow.is_finite() { slow / 10.0 } else { 0.1 });
    let to = to.unwrap_or(if fast > 0.0 { fast * 10.0 } else { 100.0 });
    if !(from > 0.0 && to > from) {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!("the range {from} … {to} rad/s is not a frequency range"),
            )
            .help("give 0 < --from < --to"),
        );
    }
    let points = crate::analysis::bode(&l.num, i, o, from, to, points);
    if let Some(p) = points
        .iter()
        .find(|p| !(p.omega.is_finite() && p.magnitude_db.is_finite() && p.phase_deg.is_finite()))
    {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!(
                    "the response is not finite at {} rad/s",
                    format_number(p.omega)
                ),
            )
            .help("give a narrower range with --from and --to"),
        );
    }
    if let Some(p) = plot {
        let title = format!("{}: {} → {}", l.a.model.name, c.input, c.output);
        match report::bode_svg(&points, &title) {
            Ok(svg) => {
                if let Outcome::UsageError = write_output(Some(p), &svg) {
                    return Outcome::UsageError;
                }
            }
            Err(e) => {
                return usage(
                    Diagnostic::error(code::IO, format!("cannot draw the plot: {e}"))
                        .help("report this as a bug"),
                )
            }
        }
    }
    write_output(out, &report::bode_csv(&points))
}

fn step(
    point: &PointArgs,
    c: &ChannelArgs,
    (stop, interval): (f64, Option<f64>),
    (rtol, atol): (f64, f64),
    out: Option<&Path>,
) -> Outcome {
    if let Err(o) = distinct_outputs(&point.file, &[out]) {
        return o;
    }
    let interval = interval.unwrap_or(stop / 500.0);
    if !(stop.is_finite() && stop > 0.0 && interval > 0.0) {
        return usage(
            Diagnostic::error(
                code::USAGE,
                "the step response needs --stop and --interval above zero",
            )
            .help("for example `--stop 5 --interval 0.01`"),
        );
    }
    if !(rtol.is_finite() && rtol > 0.0 && atol.is_finite() && atol > 0.0) {
        return usage(
            Diagnostic::error(code::USAGE, "the tolerances must be above zero")
                .help("for example `--rtol 1e-8 --atol 1e-10`"),
        );
    }
    let rows = stop / interval;
    if rows > pipeline::MAX_ROWS as f64 {
        return usage(pipeline::too_many_rows(rows));
    }
    let (l, i, o) = match linearised_channel(point, c, Style::Element) {
        Ok(x) => x,
        Err(o) => return o,
    };
    match crate::analysis::step_response(&l.num, i, o, (stop, interval), (rtol, atol)) {
        Ok(rows) => {
            let mut csv = format!("time,{}\n", c.output);
            for (t, y) in rows {
                csv.push_str(&format!(
                    "{},{}\n",
                    report::format_value(t),
                    report::format_value(y)
                ));
            }
            write_output(out, &csv)
        }
        Err(f) => {
            print_diagnostics(
                &[Diagnostic::error(
                    code::SOLVER_FAILURE,
                    format!("the step response failed at t = {} ({})", f.time, f.flag),
                )
                .help(f.cause)],
                &l.sources,
            );
            Outcome::ModelError
        }
    }
}

/// `LandingGear: 8 elements, 5 junctions, 12 bonds, 4 states (C2.q, I5.p, …)`, and how
/// many junctions simplification took out when it took any. A long list of states is
/// cut short.
pub fn summary(a: &Analysis) -> String {
    const SHOWN: usize = 12;
    let g = &a.model.graph;
    let all = &a.equations.states;
    let mut states: Vec<&str> = all
        .iter()
        .take(SHOWN)
        .map(|s| a.equations.symbols.name(s.sym))
        .collect();
    if all.len() > SHOWN {
        states.push("…");
    }
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    let simplified = match a.model.simplified {
        0 => String::new(),
        n => format!("; {} simplified away", count(n, "junction")),
    };
    format!(
        "{}: {}, {}, {}, {} ({}){simplified}",
        a.model.name,
        count(g.element_count(), "element"),
        count(g.graph.node_count() - g.element_count(), "junction"),
        count(g.bond_count(), "bond"),
        count(all.len(), "state"),
        states.join(", ")
    )
}
