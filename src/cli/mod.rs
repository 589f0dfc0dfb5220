//! The `bgl` command line: one thin client of [`crate::Session`]. Each command is a file
//! that takes its arguments and the session; what they print comes from
//! [`crate::report`], what they compute from the session and [`crate::analysis`].

mod causality;
mod check;
mod equations;
mod export;
mod fit;
mod graph;
mod linear;
mod output;
mod progress;
mod repl;
mod run_args;
mod sensitivity;
mod simulate;
mod sweep;

use crate::diagnostics::{code, Diagnostic};
use crate::equations::Style;
use crate::pipeline::Analysis;
use crate::report;
use crate::source::Sources;
use crate::Session;
use clap::{Parser, Subcommand, ValueEnum};
use output::{fail, print_diagnostics, usage};
use std::mem::ManuallyDrop;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

const EXAMPLES: &str = "\
Examples:
  bgl check examples/landing_gear.bgl
  bgl equations examples/landing_gear.bgl --style campg
  bgl equations examples/landing_gear.bgl --format json
  bgl causality examples/resistive_bridge.bgl
  bgl graph examples/arresting_gear.bgl -o arresting_gear.svg
  bgl linear examples/landing_gear.bgl --symbolic --style campg
  bgl tf examples/mass_spring_damper.bgl --input force.e --output spring.q --symbolic
  bgl bode examples/parallel_rlc.bgl --input source.f --output capacitor.q --plot bode.svg
  bgl simulate examples/arresting_gear.bgl --set v0=250 --summary
  bgl sweep examples/arresting_gear.bgl --set M=120:240:7 --set v0=150:300:7 --plot envelope.svg
  bgl sensitivity examples/arresting_gear.bgl --params K1,M --of max:E4,max:Q11
  bgl export examples/arresting_gear.bgl --to fmu -o ArrestingGear.fmu
  bgl check my_model.bgl --lib my_components/
  bgl simulate examples/landing_gear.bgl -o out/landing_gear.csv --plot out/landing_gear.svg
  bgl simulate examples/landing_gear.bgl --stop 2 --set m1=300 --rtol 1e-8
  bgl repl examples/arresting_gear.bgl
  bgl completions bash > ~/.local/share/bash-completion/completions/bgl

Exit codes: 0 success, 1 the model has errors (or the solver failed), 2 usage errors.";

#[derive(Parser, Debug)]
#[command(name = "bgl", version, about = "Bond-graph modelling and simulation", after_help = EXAMPLES)]
pub struct Cli {
    /// A folder of .bgl component libraries (repeatable; BGL_PATH adds more)
    #[arg(long, global = true, value_name = "DIR")]
    lib: Vec<PathBuf>,
    /// Treat the model's warnings as errors: the command stops before it runs (exit 1)
    #[arg(long, global = true)]
    deny_warnings: bool,
    /// Treat units that disagree (W0218, W0219) as errors: the command stops before it runs (exit 1)
    #[arg(long, global = true)]
    strict_units: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Check a model and print a one-line summary (elements, bonds, states)
    #[command(after_help = "Example:
  $ bgl check examples/landing_gear.bgl
  LandingGear: 8 elements, 5 junctions, 12 bonds, 4 states (C2.q, I5.p, C9.q, I12.p)")]
    Check(check::Args),
    /// Print every bond's causal stroke, each storage element's causality and the loops
    #[command(after_help = "Example:
  bgl causality examples/resistive_bridge.bgl --format json")]
    Causality(causality::Args),
    /// Print the state equations, one line per state
    #[command(after_help = "Examples:
  bgl equations examples/landing_gear.bgl --style campg   (CAMP-G's form, as the seed's (12)-(15))
  bgl equations examples/landing_gear.bgl --format json")]
    Equations(equations::Args),
    /// Draw the bond graph with its causal strokes: SVG (bgl's own layout) or Graphviz's DOT
    #[command(after_help = "Examples:
  bgl graph examples/arresting_gear.bgl -o arresting_gear.svg
  bgl graph examples/landing_gear_components.bgl --expand -o lg.svg
  bgl graph examples/landing_gear.bgl -o lg.dot && dot -Tsvg lg.dot -o lg.svg")]
    Graph(graph::Args),
    /// Simulate (CVODE, or IDA for a DAE) and write CSV: time, every state, every output
    #[command(after_help = "Examples:
  bgl simulate examples/arresting_gear.bgl --set v0=250 --vars E4,E9,E13 --summary
  bgl simulate examples/landing_gear.bgl --stop 2 -o out.csv --plot out.svg
  bgl simulate examples/arresting_gear.bgl --vars THETA,Q4+Q9 --plot fig9.svg --summary")]
    Simulate(simulate::Args),
    /// Run every combination of swept parameter values, or random ones (Monte Carlo), in
    /// parallel, one row per run: the summaries asked for and each limit's verdict
    #[command(after_help = "Examples:
  bgl sweep examples/arresting_gear.bgl --set v0=200,250,300 --summary max:E4,max:E9,max:Q11
  bgl sweep examples/arresting_gear.bgl --set M=120:240:7 --set v0=150:300:7 -o runs.csv --plot envelope.svg
  bgl sweep examples/arresting_gear.bgl --sample 'K1=normal(4550,200)' --sample 'M=uniform(150,220)' --runs 200 --seed 7 -o mc.csv --plot histograms.svg")]
    Sweep(sweep::Args),
    /// Forward sensitivities of every state and output to chosen parameters (integrated
    /// with the model), over time or of summaries
    #[command(after_help = "Examples:
  bgl sensitivity examples/mass_spring_damper.bgl --params k,b --of max:spring.q,final:mass.p
  bgl sensitivity examples/arresting_gear.bgl --params K1,M --vars E4,Q11 -o sens.csv --plot sens.svg")]
    Sensitivity(sensitivity::Args),
    /// Fit parameters to measured columns (least squares, Levenberg–Marquardt on the
    /// sensitivities): the values, their standard errors and the residuals
    #[command(after_help = "Example:
  bgl fit examples/mass_spring_damper.bgl --data measured.csv --params k,b --bounds k=0: --plot fit.svg")]
    Fit(fit::Args),
    /// Write the model for another tool: C with a driver, an FMI 2.0 FMU
    #[command(after_help = "Examples:
  bgl export examples/arresting_gear.bgl --to fmu -o ArrestingGear.fmu
  bgl export examples/landing_gear.bgl --to c -o lg && cc -O2 -o lg/model lg/main.c -lm && lg/model")]
    Export(export::Args),
    /// State-space matrices A, B, C, D (symbolic, or at an operating point)
    #[command(after_help = "Example:
  bgl linear examples/landing_gear.bgl --symbolic --style campg   (the seed's matrix (17))")]
    Linear(linear::LinearArgs),
    /// Transfer function from one input to one output, with poles, zeros and gain
    #[command(after_help = "Example:
  bgl tf examples/mass_spring_damper.bgl --input force.e --output spring.q --symbolic")]
    Tf(linear::TfArgs),
    /// Eigenvalues, natural frequencies, damping ratios and the states in each mode
    #[command(after_help = "Example:
  bgl modes examples/landing_gear.bgl")]
    Modes(linear::ModesArgs),
    /// Frequency response: magnitude [dB] and unwrapped phase [deg] on a log grid
    #[command(after_help = "Example:
  bgl bode examples/parallel_rlc.bgl --input source.f --output capacitor.q --plot bode.svg")]
    Bode(linear::BodeArgs),
    /// Step response of the linear model (a unit step in the input, from rest)
    #[command(after_help = "Example:
  bgl step examples/mass_spring_damper.bgl --input force.e --output spring.q --stop 5")]
    Step(linear::StepArgs),
    /// An interactive session: load, change, simulate and ask (commands on standard
    /// input run as a script)
    #[command(after_help = "Example:
  $ bgl repl examples/mass_spring_damper.bgl
  bgl> :set k = 400
  bgl> :sim 2
  bgl> :show spring.q
  bgl> :help")]
    Repl(repl::Args),
    /// A language server over standard input and output, for editors: diagnostics as
    /// you type, hover, go to definition, completion, document symbols
    #[command(after_help = "Example (Neovim):
  vim.lsp.start({ name = 'bgl', cmd = { 'bgl', 'lsp' }, filetypes = { 'bgl' } })")]
    Lsp,
    /// What a diagnostic's code means, a model that gives it, and what to do (docs/errors.md)
    #[command(after_help = "Example:
  bgl explain E0401")]
    Explain {
        /// A code as diagnostics show it: E0401, W0506
        code: String,
    },
    /// Print a completion script for a shell: `bgl completions bash > ~/.bash_completion.d/bgl`
    Completions {
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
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

impl From<StyleArg> for Style {
    fn from(s: StyleArg) -> Style {
        match s {
            StyleArg::Element => Style::Element,
            StyleArg::Campg => Style::Campg,
        }
    }
}

/// The stack the command runs on (front ends that analyse arbitrary models should do the
/// same): expressions and components are walked recursively.
pub const STACK_BYTES: usize = 512 << 20;

/// How a command ended.
enum Outcome {
    Ok,
    /// Model errors, already printed.
    ModelError,
    /// Usage errors, already printed.
    UsageError,
    /// Stopped by Ctrl-C, and said so.
    Interrupted,
}

/// How long a run stopped by Ctrl-C may take to reach its next output time.
const STOP_GRACE: std::time::Duration = std::time::Duration::from_secs(3);

/// Whether a run that Ctrl-C can stop is under way.
static RUNNING: AtomicBool = AtomicBool::new(false);

/// How many such runs have started (the REPL makes many).
static RUNS: AtomicUsize = AtomicUsize::new(0);

/// What Ctrl-C sets to stop the run under way.
fn cancel_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| Arc::new(AtomicBool::new(false)))
        .clone()
}

/// Runs `f` as a run that Ctrl-C stops (rather than ending the process).
fn while_running<T>(f: impl FnOnce() -> T) -> T {
    RUNS.fetch_add(1, Ordering::SeqCst);
    RUNNING.store(true, Ordering::SeqCst);
    let result = f();
    RUNNING.store(false, Ordering::SeqCst);
    result
}

/// A failed run's diagnostics; a run stopped by Ctrl-C ends with 130.
fn stopped_or_failed(diags: &[Diagnostic], sources: &Sources) -> Outcome {
    match fail(diags, sources) {
        _ if diags.iter().any(|d| d.code == code::INTERRUPTED) => Outcome::Interrupted,
        outcome => outcome,
    }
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
    // Ctrl-C (or SIGTERM) stops a run at its next output time, which then writes
    // nothing; anywhere else, pressed again, or if the run has not come to an output time
    // within a grace period, it ends the process, removing any half-written file.
    let _ = ctrlc::set_handler(|| {
        let cancel = cancel_flag();
        if RUNNING.load(Ordering::SeqCst) && !cancel.swap(true, Ordering::SeqCst) {
            let run = RUNS.load(Ordering::SeqCst);
            std::thread::sleep(STOP_GRACE);
            if !RUNNING.load(Ordering::SeqCst) || RUNS.load(Ordering::SeqCst) != run {
                return;
            }
        }
        report::remove_pending();
        std::process::exit(130);
    });
    // Expressions are trees walked recursively: a deep stack keeps absurdly nested input
    // from overflowing it.
    let worker = std::thread::Builder::new()
        .stack_size(STACK_BYTES)
        .spawn(move || {
            let code = match run(cli) {
                Outcome::Ok => 0,
                Outcome::ModelError => 1,
                Outcome::UsageError => 2,
                Outcome::Interrupted => 130,
            };
            // The process ends here: tearing down this thread's heap of a large model
            // one page at a time would only delay it.
            use std::io::Write;
            let _ = std::io::stdout().flush();
            std::process::exit(code)
        });
    // Only a panic comes back: it has printed its message, and is a bug, not a model
    // error.
    let _ = worker.map(|w| w.join());
    ExitCode::from(101)
}

/// The library folders: those of `BGL_PATH` (separated by `:`, empty entries skipped),
/// then `--lib`.
fn library_folders(lib: &[PathBuf]) -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::env::var_os("BGL_PATH")
        .map(|p| std::env::split_paths(&p).collect())
        .unwrap_or_default();
    dirs.retain(|d| !d.as_os_str().is_empty());
    dirs.extend(lib.iter().cloned());
    dirs
}

/// `--deny-warnings`, for every command that loads a model.
static DENY_WARNINGS: AtomicBool = AtomicBool::new(false);

/// `--strict-units`, for every command that loads a model.
static STRICT_UNITS: AtomicBool = AtomicBool::new(false);

fn run(cli: Cli) -> Outcome {
    DENY_WARNINGS.store(cli.deny_warnings, Ordering::Relaxed);
    STRICT_UNITS.store(cli.strict_units, Ordering::Relaxed);
    // A one-shot command parses the standard library only for a model that uses it; the
    // REPL offers its components from the start.
    let folders = library_folders(&cli.lib);
    let session = if matches!(cli.command, Command::Repl(_)) {
        Session::with_libraries(&folders)
    } else {
        Session::with_libraries_on_demand(&folders)
    };
    let session = match session {
        Ok(s) => s,
        Err(d) => return fail(&d, &Sources::new()),
    };
    // A large model is millions of small expression nodes: the process's exit frees them
    // faster than dropping them one by one.
    let mut session = ManuallyDrop::new(session);
    let session = &mut *session;
    match &cli.command {
        Command::Check(args) => check::run(args, session),
        Command::Causality(args) => causality::run(args, session),
        Command::Equations(args) => equations::run(args, session),
        Command::Graph(args) => graph::run(args, session),
        Command::Simulate(args) => simulate::run(args, session),
        Command::Sweep(args) => sweep::run(args, session),
        Command::Sensitivity(args) => sensitivity::run(args, session),
        Command::Fit(args) => fit::run(args, session),
        Command::Export(args) => export::run(args, session),
        Command::Linear(args) => linear::linear(args, session),
        Command::Tf(args) => linear::tf(args, session),
        Command::Modes(args) => linear::modes(args, session),
        Command::Bode(args) => linear::bode(args, session),
        Command::Step(args) => linear::step(args, session),
        Command::Repl(args) => repl::run(args, session),
        Command::Explain { code } => explain(code),
        Command::Lsp => match crate::lsp::serve(&library_folders(&cli.lib)) {
            Ok(()) => Outcome::Ok,
            Err(e) => output::usage(
                Diagnostic::error(code::IO, format!("the language server stopped: {e}"))
                    .help("bgl lsp talks the Language Server Protocol on standard input and output: start it from an editor"),
            ),
        },
        Command::Completions { shell } => {
            use clap::CommandFactory;
            let mut out = Vec::new();
            clap_complete::generate(*shell, &mut Cli::command(), "bgl", &mut out);
            output::write_output(None, &String::from_utf8_lossy(&out))
        }
    }
}

/// Loads a model file into the session; diagnostics are printed.
fn load<'s>(session: &'s mut Session, path: &Path) -> Result<&'s Analysis, Outcome> {
    if let Err(d) = session.load_file(path) {
        return Err(fail(&d, session.sources()));
    }
    let a = session.analysis().map_err(|d| fail(&d, &Sources::new()))?;
    let is_unit = |d: &Diagnostic| d.code == code::UNITS || d.code == code::BAD_UNIT;
    if STRICT_UNITS.load(Ordering::Relaxed) && a.warnings.iter().any(is_unit) {
        let mut shown = a.warnings.clone();
        for d in shown.iter_mut().filter(|d| is_unit(d)) {
            d.severity = crate::diagnostics::Severity::Error;
        }
        print_diagnostics(&shown, session.sources());
        output::tell(&format!(
            "error: {} unit problem(s) and --strict-units: nothing was run\n",
            shown.iter().filter(|d| d.is_error()).count()
        ));
        return Err(Outcome::ModelError);
    }
    print_diagnostics(&a.warnings, session.sources());
    if DENY_WARNINGS.load(Ordering::Relaxed) && !a.warnings.is_empty() {
        output::tell(&format!(
            "error: {} warning(s) and --deny-warnings: nothing was run\n",
            a.warnings.len()
        ));
        return Err(Outcome::ModelError);
    }
    Ok(a)
}

/// `--set NAME=VALUE` on the session; malformed pairs, unknown names and a parameter
/// given twice are usage errors.
fn apply_set(session: &mut Session, set: &[String]) -> Result<(), Outcome> {
    let mut seen: Vec<&str> = Vec::new();
    for s in set {
        let pair = s
            .split_once('=')
            .filter(|(name, _)| !name.trim().is_empty());
        let Some((name, value)) = pair else {
            return Err(usage(
                Diagnostic::error(code::USAGE, format!("`--set {s}` is not NAME=VALUE"))
                    .help("write for example `--set m1=300`"),
            ));
        };
        let (name, value) = (name.trim(), value.trim());
        if seen.contains(&name) {
            return Err(usage(
                Diagnostic::error(code::USAGE, format!("`--set {name}=…` is given twice"))
                    .help("give each parameter once: which value was meant is not clear"),
            ));
        }
        seen.push(name);
        let Ok(v) = value.parse::<f64>() else {
            return Err(usage(
                Diagnostic::error(code::USAGE, format!("`{value}` is not a number"))
                    .help("write for example `--set m1=300` or `--set k=2e4`"),
            ));
        };
        if !v.is_finite() {
            return Err(usage(
                Diagnostic::error(
                    code::USAGE,
                    format!("`--set {name}={value}` is not a finite number"),
                )
                .help("give a value between -1.8e308 and 1.8e308, the range of a double"),
            ));
        }
        // Its label may point into the model (an instance's arguments).
        session
            .set(name, v)
            .map_err(|d| fail(&[d], session.sources()))?;
    }
    Ok(())
}

/// `bgl explain CODE`: the code's entry of docs/errors.md.
fn explain(id: &str) -> Outcome {
    if let Some(entry) = crate::diagnostics::explain(id) {
        return output::write_output(None, &format!("{entry}\n"));
    }
    let ids: Vec<String> = crate::diagnostics::code::ALL
        .iter()
        .map(|c| c.id())
        .collect();
    let hint = match crate::diagnostics::closest(&id.to_uppercase(), ids.iter().map(String::as_str))
    {
        Some(c) => format!("did you mean {c}? docs/errors.md lists every code"),
        None => "codes look like E0401 or W0506; docs/errors.md lists every code".to_string(),
    };
    usage(Diagnostic::error(code::USAGE, format!("`{id}` is not one of bgl's codes")).help(hint))
}
