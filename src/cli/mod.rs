//! The `bgl` command line: a thin front door over [`crate::pipeline`].

use crate::diagnostics::{self, code, Diagnostic};
use crate::equations::Style;
use crate::pipeline::{self, Analysis, SimulationOptions, Trajectory};
use crate::report;
use crate::solve::{Method, Solver};
use crate::source::Sources;
use crate::symbolic::format_number;
use clap::{Parser, Subcommand, ValueEnum};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

const EXAMPLES: &str = "\
Examples:
  bgl check examples/landing_gear.bgl
  bgl equations examples/landing_gear.bgl --style campg
  bgl equations examples/landing_gear.bgl --format json
  bgl causality examples/resistive_bridge.bgl
  bgl simulate examples/arresting_gear.bgl --set v0=250 --summary
  bgl simulate examples/landing_gear.bgl -o out/landing_gear.csv --plot out/landing_gear.svg
  bgl simulate examples/landing_gear.bgl --stop 2 --set m1=300 --rtol 1e-8

Exit codes: 0 success, 1 the model has errors (or the solver failed), 2 usage errors.";

#[derive(Parser, Debug)]
#[command(name = "bgl", version, about = "Bond-graph modelling and simulation", after_help = EXAMPLES)]
pub struct Cli {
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
    /// Simulate with CVODE and write CSV (time, every state, every output)
    Simulate(SimulateArgs),
}

#[derive(clap::Args, Debug)]
struct SimulateArgs {
    file: PathBuf,
    /// Stop time [default: experiment(stop), else 1]
    #[arg(long)]
    stop: Option<f64>,
    /// Output interval [default: experiment(interval), else (stop - start)/500]
    #[arg(long)]
    interval: Option<f64>,
    /// Relative tolerance [default: experiment(tolerance), else 1e-6]
    #[arg(long)]
    rtol: Option<f64>,
    /// Absolute tolerance [default: the relative tolerance]
    #[arg(long)]
    atol: Option<f64>,
    /// Override a parameter: NAME=VALUE (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Write the CSV here instead of standard output
    #[arg(short, long, value_name = "OUT.csv")]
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
        Err(e) => {
            let _ = e.print();
            return ExitCode::from(if e.use_stderr() { 2 } else { 0 });
        }
    };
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
    eprint!("{}", diagnostics::render(diags, sources, color()));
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
fn load(path: &Path, sources: &mut Sources) -> Result<Analysis, Outcome> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        usage(
            Diagnostic::error(
                code::USAGE,
                format!("cannot read `{}`: {e}", path.display()),
            )
            .help("give the path of a .bgl model file"),
        )
    })?;
    pipeline::analyse(sources, &path.display().to_string(), &text).map_err(|diags| {
        print_diagnostics(&diags, sources);
        Outcome::ModelError
    })
}

/// `NAME=VALUE` pairs to parameter overrides; unknown names are usage errors.
fn overrides(a: &Analysis, set: &[String]) -> Result<Vec<(usize, f64)>, Outcome> {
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

fn write_output(path: Option<&Path>, contents: &str) -> Outcome {
    match path {
        None => {
            let mut out = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error worth reporting.
            let _ = out.write_all(contents.as_bytes());
            Outcome::Ok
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
    }
}

fn check(file: &Path, format: Format) -> Outcome {
    let mut sources = Sources::new();
    let text = match std::fs::read_to_string(file) {
        Ok(t) => t,
        Err(e) => return usage(unreadable(file, &e)),
    };
    match (
        format,
        pipeline::analyse(&mut sources, &file.display().to_string(), &text),
    ) {
        (Format::Text, Ok(a)) => {
            println!("{}", summary(&a));
            Outcome::Ok
        }
        (Format::Text, Err(diags)) => {
            print_diagnostics(&diags, &sources);
            Outcome::ModelError
        }
        (Format::Json, Ok(a)) => {
            let g = &a.model.graph;
            let v = serde_json::json!({
                "ok": true, "model": a.model.name, "elements": g.element_count(),
                "junctions": g.graph.node_count() - g.element_count(), "bonds": g.bond_count(),
                "states": a.equations.states.len(), "diagnostics": [],
            });
            println!("{v}");
            Outcome::Ok
        }
        (Format::Json, Err(diags)) => {
            let v = serde_json::json!({"ok": false, "diagnostics": diagnostics::to_json(&diags, &sources)});
            println!("{v}");
            Outcome::ModelError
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
    };
    let trajectory = match pipeline::simulate(&a, &options) {
        Ok(t) => t,
        Err(diags) => {
            let usage_only = diags.iter().all(|d| d.code == code::USAGE);
            print_diagnostics(&diags, &sources);
            return if usage_only {
                Outcome::UsageError
            } else {
                Outcome::ModelError
            };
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
        "{}: {} states, t = {} … {}, rtol {}, atol {}, {:?}; {} steps, {} rhs evaluations, {} Jacobians, {} events\n",
        a.model.name,
        a.equations.states.len(),
        format_number(t.settings.start),
        format_number(t.settings.stop),
        format_number(t.settings.rtol),
        format_number(t.settings.atol),
        t.settings.method,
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

/// `LandingGear: 8 elements, 5 junctions, 12 bonds, 4 states (C2.q, I5.p, …)`.
pub fn summary(a: &Analysis) -> String {
    let g = &a.model.graph;
    let states: Vec<&str> = a
        .equations
        .states
        .iter()
        .map(|s| a.equations.symbols.name(s.sym))
        .collect();
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    format!(
        "{}: {}, {}, {}, {} ({})",
        a.model.name,
        count(g.element_count(), "element"),
        count(g.graph.node_count() - g.element_count(), "junction"),
        count(g.bond_count(), "bond"),
        count(states.len(), "state"),
        states.join(", ")
    )
}
