//! `bgl simulate`: integrate the model and write its trajectory, a plot or a summary.

use super::output::{
    cannot_write, distinct_outputs, fail, print_diagnostics, usage, write_output, write_plot,
};
use super::progress::Bar;
use super::run_args::RunArgs;
use super::{apply_set, load, Format, Outcome};
use crate::pipeline::{self, SimulationOptions};
use crate::report::{self, format_value};
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// Override a parameter, or an argument of an instance or element (`cart.m`): NAME=VALUE
    /// (repeatable)
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Write the CSV here instead of standard output
    #[arg(short, long = "output-file", value_name = "OUT.csv")]
    output: Option<PathBuf>,
    /// Also draw every column against time as SVG
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// Only these columns in the CSV, the summary and the plot: names or patterns
    /// (`cable.*`, `*.q`), repeatable or separated by commas; `+` joins columns into one
    /// panel of the plot (`Q4+Q9`)
    #[arg(long, value_name = "PATTERN")]
    vars: Vec<String>,
    /// Print solver statistics and every event to standard error
    #[arg(short, long)]
    verbose: bool,
    /// The energy audit: each storage element's energy, each resistor's and source's
    /// power, the net energy put in and their balance as columns; the balance's drift in
    /// the summary, and a warning where energy is not conserved
    #[arg(long)]
    energy: bool,
    /// No progress bar (drawn on a terminal for runs longer than a second)
    #[arg(short, long)]
    quiet: bool,
    /// Print the final value, minimum and maximum of every column instead of the CSV
    #[arg(long)]
    summary: bool,
    /// The form of --summary
    #[arg(long, value_enum, default_value_t = Format::Text)]
    format: Format,
    #[command(flatten)]
    run: RunArgs,
}

impl Args {
    fn options(&self, bar: &Bar) -> SimulationOptions {
        self.run.options(bar)
    }
}

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref(), args.plot.as_deref()]) {
        return o;
    }
    if let Err(d) = session.set_energy_audit(args.energy) {
        return fail(&d, session.sources());
    }
    if let Err(o) = load(session, &args.file).map(|_| ()) {
        return o;
    }
    if let Err(o) = apply_set(session, &args.set) {
        return o;
    }
    // A plot needs every row at once; otherwise rows go out as they are computed.
    if args.plot.is_some() {
        collected(args, session)
    } else {
        streamed(args, session)
    }
}

/// The columns `--vars` asks for: their names, and their indices in the run's.
fn chosen_columns(args: &Args, session: &Session) -> Result<(Vec<String>, Vec<usize>), Outcome> {
    let all = session.columns().map_err(|d| fail(&d, session.sources()))?;
    let mut chosen = report::select_columns(&all, &args.vars).map_err(usage)?;
    if args.energy {
        // The audit reads its own columns, whatever --vars chose.
        let audit = (0..all.len()).filter(|&i| crate::audit::is_audit_column(&all[i]));
        chosen.extend(audit.filter(|i| !chosen.contains(i)).collect::<Vec<_>>());
        chosen.sort_unstable();
    }
    Ok((chosen.iter().map(|&i| all[i].clone()).collect(), chosen))
}

/// Rows written as the run makes them: the CSV (to its file, renamed at the end, or to
/// standard output) and the summary.
fn streamed(args: &Args, session: &mut Session) -> Outcome {
    let (names, chosen) = match chosen_columns(args, session) {
        Ok(c) => c,
        Err(o) => return o,
    };
    let bar = Bar::new(args.quiet);
    let options = args.options(&bar);
    // Settings and start values are checked before the CSV's header is written, so that
    // a run that cannot start prints nothing on standard output.
    let prepared = match session.prepare(&options) {
        Ok(p) => p,
        Err(d) => return fail(&d, session.sources()),
    };
    let mut picked = Vec::with_capacity(names.len());
    let to_csv = !args.summary || args.output.is_some();
    let mut csv = None;
    if to_csv {
        match report::CsvWriter::create(args.output.as_deref(), &names) {
            Ok(w) => csv = Some(w),
            Err(e) => return cannot_write(args.output.as_deref(), &e),
        }
    }
    let mut summary = report::Summary::new(names.len());
    let ran = super::while_running(|| {
        pipeline::run_prepared(prepared, &options, &mut |t, row| {
            picked.clear();
            picked.extend(chosen.iter().map(|&i| row[i]));
            summary.add(t, &picked);
            csv.as_mut().is_none_or(|w| w.row(t, &picked))
        })
    });
    drop(bar);
    let run = session.conclude(&options, ran);
    let trajectory = match run {
        Ok(t) => t,
        Err(d) => {
            // A run the CSV stopped failed to write it (quietly when `| head` closed it).
            if let Some(e) = csv.as_ref().and_then(|w| w.error.as_ref()) {
                return cannot_write(args.output.as_deref(), e);
            }
            // The unfinished file goes with the writer.
            drop(csv);
            return super::stopped_or_failed(&d, session.sources());
        }
    };
    if let Some(w) = csv {
        if let Err(e) = w.finish() {
            return cannot_write(args.output.as_deref(), &e);
        }
    }
    finish(args, session, &trajectory, &summary.named(&names))
}

/// The whole run in memory, for the plot.
fn collected(args: &Args, session: &mut Session) -> Outcome {
    let chosen = match chosen_columns(args, session) {
        Ok((_, c)) => c,
        Err(o) => return o,
    };
    let bar = Bar::new(args.quiet);
    let run = super::while_running(|| session.simulate(&args.options(&bar)));
    drop(bar);
    let trajectory = match run {
        Ok(t) => t.only(&chosen),
        Err(d) => return super::stopped_or_failed(&d, session.sources()),
    };
    let Ok(a) = session.analysis() else {
        return Outcome::ModelError;
    };
    if let Some(p) = &args.plot {
        let panels = report::select_panels(&trajectory.names, &args.vars);
        let units = report::column_units(&a.model);
        if let Outcome::UsageError = write_plot(p, &trajectory, &a.model.name, &panels, &units) {
            return Outcome::UsageError;
        }
    }
    if !args.summary || args.output.is_some() {
        if let Outcome::UsageError =
            write_output(args.output.as_deref(), &report::trajectory_csv(&trajectory))
        {
            return Outcome::UsageError;
        }
    }
    finish(args, session, &trajectory, &report::summarise(&trajectory))
}

/// Warnings, `-v` and the summary, once the rows are out.
fn finish(
    args: &Args,
    session: &Session,
    trajectory: &crate::pipeline::Trajectory,
    summary: &[(String, report::ColumnSummary)],
) -> Outcome {
    print_diagnostics(&trajectory.warnings, session.sources());
    let audit = match session.analysis() {
        Ok(a) if args.energy => crate::audit::verdict(&a.model, summary, trajectory.settings.rtol),
        _ => None,
    };
    if let Some((_, warnings)) = &audit {
        print_diagnostics(warnings, session.sources());
    }
    if args.verbose {
        if let Ok(a) = session.analysis() {
            super::output::tell(&report::run_report(a, trajectory));
        }
    }
    if !args.summary {
        return Outcome::Ok;
    }
    let limits = &trajectory.limits;
    let drift = audit.map(|(d, _)| d);
    match args.format {
        Format::Text => {
            let energy = drift.map_or(String::new(), |d| {
                format!(
                    "\nenergy balance: drifts by {} of the run's energy\n",
                    format_value(d)
                )
            });
            let text = report::summary_text(summary) + &report::limits_text(limits) + &energy;
            write_output(None, &text)
        }
        Format::Json => {
            let mut all = serde_json::json!({
                "columns": report::summary_json(summary),
                "limits": report::limits_json(limits),
            });
            if let Some(d) = drift {
                all["energy_drift"] = report::json_number(d);
            }
            write_output(None, &format!("{all}\n"))
        }
    }
}
