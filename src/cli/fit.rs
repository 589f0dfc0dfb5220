//! `bgl fit`: least-squares values of chosen parameters for measured columns.

use super::output::{
    distinct_outputs, fail, print_diagnostics, usage, write_json, write_output, write_plot,
};
use super::progress::Bar;
use super::run_args::RunArgs;
use super::{apply_set, load, Format, Outcome};
use crate::diagnostics::{code, Diagnostic};
use crate::pipeline::Trajectory;
use crate::report::{self, format_value};
use crate::study::{Fit, Measurements, Unknown};
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// The measurements: CSV with a `time` column and columns named as the run's
    /// (`spring.q`); an empty cell is a value not measured
    #[arg(long, value_name = "MEASURED.csv")]
    data: PathBuf,
    /// The parameters to fit, starting from their values (repeatable or separated by
    /// commas)
    #[arg(long, value_name = "NAME", required = true, value_delimiter = ',')]
    params: Vec<String>,
    /// Bounds of a fitted parameter: NAME=LOW:HIGH, either side may be left empty
    /// (repeatable)
    #[arg(long, value_name = "NAME=LOW:HIGH")]
    bounds: Vec<String>,
    /// Override a parameter, or an argument of an instance or element (`cart.m`): NAME=VALUE
    /// (repeatable); a fitted one starts there
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Write the fitted run and the measurements at the measurements' times here (CSV)
    #[arg(short, long = "output-file", value_name = "OUT.csv")]
    output: Option<PathBuf>,
    /// Draw each measured column against the fitted run (SVG)
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// The form of the report
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// No progress bar
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    let outputs = [
        args.output.as_deref(),
        args.plot.as_deref(),
        Some(&args.data),
    ];
    if let Err(o) = distinct_outputs(&args.file, &outputs) {
        return o;
    }
    if let Err(o) = load(session, &args.file).map(|_| ()) {
        return o;
    }
    if let Err(o) = apply_set(session, &args.set) {
        return o;
    }
    let text = match crate::source::read_text(&args.data) {
        Ok(t) => t,
        Err(e) => {
            return usage(
                Diagnostic::error(
                    code::IO,
                    format!("cannot read `{}`: {e}", args.data.display()),
                )
                .help("give the measurements' CSV file"),
            )
        }
    };
    let columns = match session.columns() {
        Ok(c) => c,
        Err(d) => return fail(&d, session.sources()),
    };
    let data = match Measurements::parse(&args.data.display().to_string(), &text, &columns) {
        Ok(d) => d,
        Err(d) => return usage(d),
    };
    let unknowns = match unknowns(args, session) {
        Ok(u) => u,
        Err(d) => return usage(d),
    };
    let bar = Bar::new(true);
    let options = args.run.options(&bar);
    let found = super::while_running(|| session.fit(&options, &data, &unknowns));
    let fit = match found {
        Ok(f) => f,
        Err(d) => return super::stopped_or_failed(&d, session.sources()),
    };
    print_diagnostics(&fit.run.warnings, session.sources());
    print_diagnostics(&fit.warnings, session.sources());
    let compared = compared(&fit, &data);
    if let Some(p) = &args.plot {
        let panels: Vec<Vec<usize>> = (0..data.columns.len())
            .map(|k| vec![2 * k, 2 * k + 1])
            .collect();
        let units = match session.analysis() {
            Ok(a) => report::column_units(&a.model),
            Err(_) => Default::default(),
        };
        let units = compared
            .names
            .iter()
            .filter_map(|n| {
                let column = n.trim_end_matches(" (measured)");
                Some((n.clone(), units.get(column)?.clone()))
            })
            .collect();
        if let Outcome::UsageError =
            write_plot(p, &compared, "measured and fitted", &panels, &units)
        {
            return Outcome::UsageError;
        }
    }
    if let Some(o) = &args.output {
        if let Outcome::UsageError = write_output(Some(o), &report::trajectory_csv(&compared)) {
            return Outcome::UsageError;
        }
    }
    match args.format {
        Format::Text => write_output(None, &text_report(&fit)),
        Format::Json => write_json(&json_report(&fit)),
    }
}

/// The fitted parameters, each from its value in the session and within its bounds.
fn unknowns(args: &Args, session: &mut Session) -> Result<Vec<Unknown>, Diagnostic> {
    let names: Vec<&str> = args.params.iter().map(|p| p.trim()).collect();
    for name in &names {
        session.parameter(name)?;
    }
    let values = session.parameters().map_err(|mut d| d.remove(0))?;
    let mut unknowns = Vec::new();
    for name in names {
        let Some(&(_, start)) = values.iter().find(|(n, _)| n == name) else {
            continue;
        };
        if unknowns.iter().any(|u: &Unknown| u.name == name) {
            return Err(
                Diagnostic::error(code::USAGE, format!("`{name}` is fitted twice"))
                    .help("name each parameter once in --params"),
            );
        }
        unknowns.push(Unknown {
            name: name.to_string(),
            start,
            low: f64::NEG_INFINITY,
            high: f64::INFINITY,
        });
    }
    for b in &args.bounds {
        let parsed = b.split_once('=').and_then(|(name, range)| {
            let (low, high) = range.split_once(':')?;
            let side = |s: &str, none: f64| match s.trim() {
                "" => Some(none),
                s => s.parse::<f64>().ok().filter(|v| !v.is_nan()),
            };
            Some((
                name.trim(),
                side(low, f64::NEG_INFINITY)?,
                side(high, f64::INFINITY)?,
            ))
        });
        let Some((name, low, high)) = parsed.filter(|(_, lo, hi)| lo < hi) else {
            return Err(Diagnostic::error(
                code::USAGE,
                format!("`--bounds {b}` is not NAME=LOW:HIGH with LOW < HIGH"),
            )
            .help("for example --bounds k=0:1000, or --bounds b=0: for a lower bound alone"));
        };
        let Some(u) = unknowns.iter_mut().find(|u| u.name == name) else {
            return Err(Diagnostic::error(
                code::USAGE,
                format!("`--bounds {b}`: `{name}` is not among --params"),
            )
            .help("bound the parameters that are fitted"));
        };
        if !(low..=high).contains(&u.start) {
            return Err(Diagnostic::error(
                code::USAGE,
                format!(
                    "`{name}` starts at {}, outside its bounds {low}:{high}",
                    u.start
                ),
            )
            .help(format!("start it inside with --set {name}=VALUE")));
        }
        (u.low, u.high) = (low, high);
    }
    Ok(unknowns)
}

/// The fitted run's and the measurements' columns, side by side, at the measurements'
/// times.
fn compared(fit: &Fit, data: &Measurements) -> Trajectory {
    let offset = fit.run.rows.len() - data.times.len();
    let names = data
        .columns
        .iter()
        .flat_map(|(_, name, _)| [name.clone(), format!("{name} (measured)")])
        .collect();
    let rows = (0..data.times.len())
        .map(|i| {
            data.columns
                .iter()
                .flat_map(|(c, _, values)| [fit.run.rows[i + offset][*c], values[i]])
                .collect()
        })
        .collect();
    Trajectory {
        names,
        times: data.times.clone(),
        rows,
        ..fit.run.clone()
    }
}

fn text_report(fit: &Fit) -> String {
    let f = &fit.fitted;
    let width = fit
        .unknowns
        .iter()
        .map(|u| u.name.len())
        .max()
        .unwrap_or(9)
        .max(9);
    let mut out = format!(
        "fitted to {} measured values in {} iterations{}\n{:width$}  {:>16}  {:>16}  {:>16}\n",
        fit.points,
        f.iterations,
        if f.converged { "" } else { " (not converged)" },
        "parameter",
        "start",
        "fitted",
        "std. error"
    );
    for (i, u) in fit.unknowns.iter().enumerate() {
        out += &format!(
            "{:width$}  {:>16}  {:>16}  {:>16}\n",
            u.name,
            format_value(u.start),
            format_value(f.values[i]),
            format_value(f.standard_errors[i])
        );
    }
    for (name, rms) in &fit.rms {
        out += &format!(
            "residual of {name}: {} (root mean square)\n",
            format_value(*rms)
        );
    }
    out
}

fn json_report(fit: &Fit) -> serde_json::Value {
    let f = &fit.fitted;
    let number = report::json_number;
    serde_json::json!({
        "parameters": fit.unknowns.iter().enumerate().map(|(i, u)| serde_json::json!({
            "name": u.name,
            "start": number(u.start),
            "value": number(f.values[i]),
            "standard_error": number(f.standard_errors[i]),
        })).collect::<Vec<_>>(),
        "iterations": f.iterations,
        "converged": f.converged,
        "points": fit.points,
        "rms": fit.rms.iter().map(|(n, v)| (n.clone(), number(*v))).collect::<serde_json::Map<_, _>>(),
    })
}
