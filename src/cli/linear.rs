//! The linear analysis commands: `linear`, `tf`, `modes`, `bode` and `step`, each on the
//! model linearised at an operating point.

use super::output::{distinct_outputs, fail, print_diagnostics, usage, write_output};
use super::{apply_set, load, Format, Outcome, StyleArg};
use crate::analysis::{self, Linear, Needs, Numeric, OperatingPoint};
use crate::diagnostics::{closest, code, Diagnostic};
use crate::equations::Style;
use crate::pipeline;
use crate::report;
use crate::symbolic::format_number;
use crate::Session;
use clap::ValueEnum;
use std::path::PathBuf;

/// The most frequencies `bode` computes.
const MAX_BODE_POINTS: usize = 1_000_000;

#[derive(clap::Args, Debug)]
pub struct PointArgs {
    file: PathBuf,
    /// Operating point: start (the start values), steady (Newton's method), or t=T
    #[arg(long, default_value = "start")]
    at: String,
    /// Override a parameter, or an argument of an instance or element (`cart.m`): NAME=VALUE
    /// (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
}

#[derive(clap::Args, Debug)]
pub struct ChannelArgs {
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
pub struct LinearArgs {
    #[command(flatten)]
    point: PointArgs,
    /// Keep parameter names instead of numbers
    #[arg(long)]
    symbolic: bool,
    #[arg(long, value_enum, default_value_t = StyleArg::Element)]
    style: StyleArg,
    #[arg(long, value_enum, default_value_t = MatrixFormat::Text)]
    format: MatrixFormat,
}

#[derive(clap::Args, Debug)]
pub struct TfArgs {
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
}

#[derive(clap::Args, Debug)]
pub struct ModesArgs {
    #[command(flatten)]
    point: PointArgs,
}

#[derive(clap::Args, Debug)]
pub struct BodeArgs {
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
    /// How many frequencies, spaced evenly on the log scale (2 to 1000000)
    #[arg(long, default_value_t = 200)]
    points: usize,
    /// Write the CSV here instead of standard output
    #[arg(short, long, value_name = "OUT.csv")]
    output_file: Option<PathBuf>,
    /// Also draw the magnitude and the phase against frequency as SVG
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
}

#[derive(clap::Args, Debug)]
pub struct StepArgs {
    #[command(flatten)]
    point: PointArgs,
    #[command(flatten)]
    channel: ChannelArgs,
    /// Stop time [s]
    #[arg(long, default_value_t = 10.0, allow_hyphen_values = true)]
    stop: f64,
    /// Output interval [default: stop/500]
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
    /// Write the CSV here instead of standard output
    #[arg(short, long, value_name = "OUT.csv")]
    output_file: Option<PathBuf>,
}

/// The part the command reads must be finite.
fn checked(session: &Session, lin: &Linear, num: &Numeric, needs: Needs) -> Result<(), Outcome> {
    let a = session
        .analysis()
        .map_err(|d| fail(&d, session.sources()))?;
    analysis::finite(a, lin, num, needs).map_err(|d| fail(&d, session.sources()))
}

/// A linearised model and the channel asked for, checked along that channel.
fn channel_of(
    session: &mut Session,
    point: &PointArgs,
    c: &ChannelArgs,
    style: Style,
) -> Result<(Linear, Numeric, usize, usize), Outcome> {
    let (lin, num) = unchecked(session, point, style)?;
    let (i, o) = channel(&model_name(session), &lin, c)?;
    checked(session, &lin, &num, Needs::Channel(i, o))?;
    Ok((lin, num, i, o))
}

/// The model loaded, its parameters set and linearised at the point asked for; the
/// matrices not checked yet.
fn unchecked(
    session: &mut Session,
    point: &PointArgs,
    style: Style,
) -> Result<(Linear, Numeric), Outcome> {
    load(session, &point.file)?;
    apply_set(session, &point.set)?;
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
    session
        .linearise(&at, style)
        .map_err(|d| fail(&d, session.sources()))
}

/// The input and output indices of a channel; unknown names are usage errors.
fn channel(model: &str, lin: &Linear, c: &ChannelArgs) -> Result<(usize, usize), Outcome> {
    let unknown = |what: &str, name: &str, known: &[String]| {
        let hint = match closest(name, known.iter().map(String::as_str)) {
            Some(n) => format!("did you mean `{n}`?"),
            None if known.is_empty() => format!("model `{model}` has no {what}s"),
            None => format!("the {what}s are {}", known.join(", ")),
        };
        usage(
            Diagnostic::error(
                code::UNKNOWN_SIGNAL,
                format!("`{name}` is not an {what} of model `{model}`"),
            )
            .help(hint),
        )
    };
    let i = lin
        .input(&c.input)
        .ok_or_else(|| unknown("input", &c.input, &lin.inputs))?;
    let o = lin
        .output(&c.output)
        .ok_or_else(|| unknown("output", &c.output, &lin.outputs))?;
    Ok((i, o))
}

fn model_name(session: &Session) -> String {
    session
        .analysis()
        .map(|a| a.model.name.clone())
        .unwrap_or_default()
}

pub fn linear(args: &LinearArgs, session: &mut Session) -> Outcome {
    let style = args.style.into();
    let (lin, num) = match unchecked(session, &args.point, style) {
        Ok(l) => l,
        Err(o) => return o,
    };
    if let Err(o) = checked(session, &lin, &num, Needs::States) {
        return o;
    }
    let Ok(a) = session.analysis() else {
        return Outcome::ModelError;
    };
    if args.symbolic {
        if let Err(d) = analysis::symbolic_form(a, &lin) {
            return fail(&d, session.sources());
        }
    } else {
        let rough: Vec<Diagnostic> = analysis::rough_outputs(&lin, &num)
            .into_iter()
            .map(|o| {
                Diagnostic::warning(
                    code::ROUGH_OUTPUT,
                    format!("output `{o}` is not differentiable at the operating point: its row of C and D is not finite"),
                )
                .primary(a.model.name_span, "linearised here")
                .help("the states' dynamics do not depend on it; choose another point with `--at` to linearise it too")
            })
            .collect();
        super::output::print_diagnostics(&rough, session.sources());
    }
    let num = (!args.symbolic).then_some(&num);
    match args.format {
        MatrixFormat::Text => write_output(None, &report::linear_text(a, &lin, num, style)),
        MatrixFormat::Json => write_output(
            None,
            &format!("{}\n", report::linear_json(a, &lin, num, style)),
        ),
        MatrixFormat::Matlab => write_output(None, &report::linear_matlab(a, &lin, num, style)),
    }
}

pub fn tf(args: &TfArgs, session: &mut Session) -> Outcome {
    let style = args.style.into();
    let (lin, num, i, o) = match channel_of(session, &args.point, &args.channel, style) {
        Ok(x) => x,
        Err(o) => return o,
    };
    let Ok(a) = session.analysis() else {
        return Outcome::ModelError;
    };
    if args.symbolic {
        if let Err(d) = analysis::symbolic_form(a, &lin) {
            return fail(&d, session.sources());
        }
    }
    let tf = match analysis::transfer_function(&lin, &num, i, o, args.symbolic) {
        Ok(tf) => tf,
        Err(d) => return usage(d),
    };
    if let Some(w) = analysis::inaccurate(&tf) {
        print_diagnostics(&[w], session.sources());
    }
    match args.format {
        Format::Text => write_output(None, &report::transfer_text(a, &tf, style)),
        Format::Json => write_output(None, &format!("{}\n", report::transfer_json(a, &tf, style))),
    }
}

pub fn modes(args: &ModesArgs, session: &mut Session) -> Outcome {
    let (lin, num) = match unchecked(session, &args.point, Style::Element) {
        Ok(l) => l,
        Err(o) => return o,
    };
    if let Err(o) = checked(session, &lin, &num, Needs::Dynamics) {
        return o;
    }
    if let Err(d) = analysis::modal_limit(lin.states.len(), "modes") {
        return usage(d);
    }
    match analysis::modes(&num.a) {
        Some(modes) => write_output(None, &report::modes_text(&lin, &modes)),
        None => usage(analysis::unconverged()),
    }
}

pub fn bode(args: &BodeArgs, session: &mut Session) -> Outcome {
    let (out, plot) = (args.output_file.as_deref(), args.plot.as_deref());
    if let Err(o) = distinct_outputs(&args.point.file, &[out, plot]) {
        return o;
    }
    if !(2..=MAX_BODE_POINTS).contains(&args.points) {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!("--points {} is out of range", args.points),
            )
            .help(format!("give between 2 and {MAX_BODE_POINTS} frequencies")),
        );
    }
    let (_, num, i, o) = match channel_of(session, &args.point, &args.channel, Style::Element) {
        Ok(x) => x,
        Err(o) => return o,
    };
    // The default range needs A's eigenvalues.
    let (from, to) = match (args.from, args.to) {
        (Some(from), Some(to)) => (from, to),
        (from, to) => {
            if let Err(d) =
                analysis::modal_limit(num.a.nrows(), "Bode's default range and the modes")
            {
                return usage(d.help("give the range yourself: --from and --to, in rad/s"));
            }
            let (low, high) = analysis::default_range(&num);
            (from.unwrap_or(low), to.unwrap_or(high))
        }
    };
    if !(from > 0.0 && to > from) {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!("the range {from} … {to} rad/s is not a frequency range"),
            )
            .help("give 0 < --from < --to"),
        );
    }
    if !analysis::responds(&num, i, o) {
        let c = &args.channel;
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!(
                    "`{}` does not respond to `{}`: the transfer function between them is 0",
                    c.output, c.input
                ),
            )
            .help("`bgl linear` shows which inputs reach which states (B) and outputs (C, D): choose an input that drives this output"),
        );
    }
    let points = match analysis::bode(&num, i, o, from, to, args.points) {
        Ok(points) => points,
        Err(d) => return usage(d),
    };
    if let Some(p) = analysis::first_non_finite(&points) {
        let w = format_number(p.omega);
        // −∞ dB: a response that is not zero (it responds) but smaller than a double.
        let d = if p.magnitude_db == f64::NEG_INFINITY {
            Diagnostic::error(
                code::USAGE,
                format!("the response at {w} rad/s is smaller than a double holds (below 1e-308)"),
            )
            .help("give a lower --to")
        } else {
            Diagnostic::error(code::USAGE, format!("the response is not finite at {w} rad/s"))
                .help("a pole lies on the range's grid: give a narrower range with --from and --to, or other --points")
        };
        return usage(d);
    }
    if let Some(p) = plot {
        let c = &args.channel;
        let title = format!("{}: {} → {}", model_name(session), c.input, c.output);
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

pub fn step(args: &StepArgs, session: &mut Session) -> Outcome {
    let out = args.output_file.as_deref();
    if let Err(o) = distinct_outputs(&args.point.file, &[out]) {
        return o;
    }
    let (stop, rtol, atol) = (args.stop, args.rtol, args.atol);
    let interval = args.interval.unwrap_or(stop / 500.0);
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
    let (_, num, i, o) = match channel_of(session, &args.point, &args.channel, Style::Element) {
        Ok(x) => x,
        Err(o) => return o,
    };
    match analysis::step_response(&num, i, o, (stop, interval), (rtol, atol)) {
        Ok(rows) => write_output(out, &report::step_csv(&args.channel.output, &rows)),
        Err(f) => fail(
            &[Diagnostic::error(
                code::SOLVER_FAILURE,
                format!("the step response failed at t = {} ({})", f.time, f.flag),
            )
            .help(f.cause)],
            session.sources(),
        ),
    }
}
