//! `bgl sensitivity`: the run's forward sensitivities to chosen parameters, over time
//! (CSV, a plot) or of its summaries.

use super::output::{distinct_outputs, usage, write_json, write_output, write_plot};
use super::progress::Bar;
use super::run_args::RunArgs;
use super::{apply_set, load, Format, Outcome};
use crate::diagnostics::Diagnostic;
use crate::report::{self, SummarySensitivity};
use crate::study::Scale;
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// The parameters to differentiate by (repeatable or separated by commas)
    #[arg(long, value_name = "NAME", required = true, value_delimiter = ',')]
    params: Vec<String>,
    /// Summaries to differentiate: STAT:COLUMN with STAT final, min or max (repeatable or
    /// separated by commas); printed as a table instead of the CSV
    #[arg(long, value_name = "STAT:COLUMN", value_delimiter = ',')]
    of: Vec<String>,
    /// Override a parameter, or an argument of an instance or element (`cart.m`): NAME=VALUE
    /// (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Only the sensitivities of these columns: names or patterns (`*.q`)
    #[arg(long, value_name = "PATTERN")]
    vars: Vec<String>,
    /// Write the CSV (time, then d(COLUMN)/d(PARAMETER) for each) here instead of
    /// standard output
    #[arg(short, long = "output-file", value_name = "OUT.csv")]
    output: Option<PathBuf>,
    /// Also draw each column's sensitivities against time, scaled by the parameter
    /// (k*d(x)/d(k), in x's unit; with --relative dln(x)/dln(k)), a panel a column
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// Relative sensitivities, dln(x)/dln(k), in the CSV and the plot (NaN where x is
    /// zero)
    #[arg(long)]
    relative: bool,
    /// The form of the --of table
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    /// No progress bar
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    run: RunArgs,
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref(), args.plot.as_deref()]) {
        return o;
    }
    if let Err(o) = load(session, &args.file).map(|_| ()) {
        return o;
    }
    if let Err(o) = apply_set(session, &args.set) {
        return o;
    }
    let all = match session.columns() {
        Ok(c) => c,
        Err(d) => return super::output::fail(&d, session.sources()),
    };
    let chosen = match report::select_columns(&all, &args.vars) {
        Ok(c) => c,
        Err(d) => return usage(d),
    };
    let wanted = match args
        .of
        .iter()
        .map(|w| crate::study::wanted(w.trim(), &all))
        .collect::<Result<Vec<_>, Diagnostic>>()
    {
        Ok(w) => w,
        Err(d) => return usage(d),
    };
    let params: Vec<&str> = args.params.iter().map(|p| p.trim()).collect();
    if let Err(d) = session.expose(&params) {
        return usage(d);
    }
    let bar = Bar::new(args.quiet);
    let options = args.run.options(&bar);
    let run = super::while_running(|| session.sensitivities(&options, &params));
    drop(bar);
    let sens = match run {
        Ok(s) => s,
        Err(d) => return super::stopped_or_failed(&d, session.sources()),
    };
    // Summaries are checked before anything is written.
    let mut table = Vec::new();
    for w in &wanted {
        match sens.summary(w) {
            Ok((value, by)) => table.push(SummarySensitivity {
                label: w.label.clone(),
                value,
                by: sens
                    .parameters
                    .iter()
                    .zip(by)
                    .map(|((name, p), d)| (name.clone(), *p, d))
                    .collect(),
            }),
            Err(d) => return usage(d),
        }
    }
    super::output::print_diagnostics(&sens.trajectory.warnings, session.sources());
    if let Some(p) = &args.plot {
        let scale = if args.relative {
            Scale::Relative
        } else {
            Scale::ByParameter
        };
        let (scaled, groups) = sens.as_trajectory(&chosen, scale);
        let units = session.analysis().map(|a| report::column_units(&a.model));
        let units = units.unwrap_or_default();
        // Each sensitivity has its column's unit.
        let units = chosen
            .iter()
            .zip(&groups)
            .filter_map(|(&c, g)| Some((units.get(&all[c])?.clone(), g)))
            .flat_map(|(u, g)| {
                let names = &scaled.names;
                g.iter().map(move |&i| (names[i].clone(), u.clone()))
            })
            .collect();
        let title = format!("sensitivities to {}", params.join(", "));
        if let Outcome::UsageError = write_plot(p, &scaled, &title, &groups, &units) {
            return Outcome::UsageError;
        }
    }
    if wanted.is_empty() || args.output.is_some() {
        let scale = if args.relative {
            Scale::Relative
        } else {
            Scale::Absolute
        };
        let (t, _) = sens.as_trajectory(&chosen, scale);
        if let Outcome::UsageError =
            write_output(args.output.as_deref(), &report::trajectory_csv(&t))
        {
            return Outcome::UsageError;
        }
    }
    if wanted.is_empty() {
        return Outcome::Ok;
    }
    match args.format {
        Format::Text => write_output(None, &report::sensitivity_text(&table)),
        Format::Json => write_json(&report::sensitivity_json(&table)),
    }
}
