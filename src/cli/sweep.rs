//! `bgl sweep`: every combination of swept parameter values, compiled once and run in
//! parallel, a row per run with the summaries asked for and each limit's verdict.

use super::output::{cannot_write, distinct_outputs, fail, tell, usage, write_output};
use super::progress::Bar;
use super::run_args::RunArgs;
use super::{load, Outcome};
use crate::diagnostics::{code, Diagnostic};
use crate::report::{self, format_value, StreamedFile};
use crate::study::{Plan, Spec, SweepRow};
use crate::Session;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    file: PathBuf,
    /// A swept parameter (or an instance's argument, `cart.m`): NAME=LIST (200,250,300) or
    /// NAME=START:STOP:COUNT[:log]
    /// (repeatable: every combination runs; one value holds a parameter fixed)
    #[arg(long = "set", value_name = "NAME=VALUES")]
    set: Vec<String>,
    /// A parameter drawn at random for each run: NAME=normal(MEAN,SD),
    /// NAME=uniform(LOW,HIGH) or NAME=lognormal(MU,SIGMA) (repeatable; with --runs)
    #[arg(long, value_name = "NAME=LAW")]
    sample: Vec<String>,
    /// How many random runs
    #[arg(long, value_name = "N")]
    runs: Option<usize>,
    /// The random runs' seed: the same seed draws the same values, whatever --jobs
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// What each run reports: STAT:COLUMN with STAT final, min, max, t_min or t_max
    /// (repeatable or separated by commas) [default: max of every output; without
    /// outputs, of every state]
    #[arg(long, value_name = "STAT:COLUMN")]
    summary: Vec<String>,
    /// Threads to run on [default: every core]
    #[arg(long, short)]
    jobs: Option<usize>,
    /// Write the runs here (.csv, or .json) instead of standard output (CSV)
    #[arg(short, long = "output-file", value_name = "OUT.csv|OUT.json")]
    output: Option<PathBuf>,
    /// For two swept parameters: the grid as SVG, coloured by which limits held; for
    /// random runs: each summary's histogram
    #[arg(long, value_name = "OUT.svg")]
    plot: Option<PathBuf>,
    /// Only the I-th of N slices of the runs (a batch scheduler's array job); the slices'
    /// CSV files concatenate to the whole
    #[arg(long, value_name = "I/N")]
    shard: Option<String>,
    /// No progress bar (drawn on a terminal for sweeps longer than a second)
    #[arg(short, long)]
    quiet: bool,
    #[command(flatten)]
    run: RunArgs,
}

/// The most runs whose numbers one process keeps (random runs, plots): 1,000,000 rows of
/// a few numbers each.
const KEPT_RUNS: usize = 1_000_000;
/// The most threads a sweep starts.
const MAX_JOBS: usize = 256;

pub fn run(args: &Args, session: &mut Session) -> Outcome {
    let json = match args.output.as_ref().and_then(|o| o.extension()) {
        None => false,
        Some(e) if e == "csv" => false,
        Some(e) if e == "json" => true,
        Some(e) => {
            return usage(
                Diagnostic::error(
                    code::USAGE,
                    format!(
                        "`.{}`: bgl writes a sweep as CSV or JSON",
                        e.to_string_lossy()
                    ),
                )
                .help("name the file .csv or .json"),
            )
        }
    };
    if args
        .plot
        .as_ref()
        .is_some_and(|p| p.extension().is_none_or(|e| e != "svg"))
    {
        return usage(
            Diagnostic::error(code::USAGE, "the envelope is drawn as SVG")
                .help("name the plot file .svg"),
        );
    }
    if let Err(o) = distinct_outputs(&args.file, &[args.output.as_deref(), args.plot.as_deref()]) {
        return o;
    }
    if let Err(o) = load(session, &args.file).map(|_| ()) {
        return o;
    }
    let spec = Spec {
        sets: &args.set,
        samples: &args.sample,
        runs: args.runs,
        seed: args.seed,
        summaries: &args.summary,
        shard: args.shard.as_deref(),
    };
    let plan = match session.sweep_plan(&spec) {
        Ok(p) => p,
        Err(d) => return fail(&d, session.sources()),
    };
    let varied: Vec<usize> = (0..plan.axes.len())
        .filter(|&i| plan.axes[i].values.len() > 1)
        .collect();
    let random = !plan.sampled.is_empty();
    // Random runs' statistics and the pictures need every run's numbers at once.
    if (random || args.plot.is_some()) && plan.runs.len() > KEPT_RUNS {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!(
                    "{} runs are more than one process keeps for statistics or a plot ({KEPT_RUNS})",
                    plan.runs.len()
                ),
            )
            .help("split the runs with --shard I/N, or leave out --plot"),
        );
    }
    if args.jobs.is_some_and(|j| j > MAX_JOBS) {
        return usage(
            Diagnostic::error(code::USAGE, format!("--jobs is at most {MAX_JOBS}"))
                .help("the default takes every core"),
        );
    }
    if args.plot.is_some() && !random && varied.len() != 2 {
        return usage(
            Diagnostic::error(
                code::USAGE,
                format!(
                    "the envelope needs two swept parameters, not {}",
                    varied.len()
                ),
            )
            .help("sweep two parameters over several values each, or leave out --plot"),
        );
    }
    let Ok(a) = session.analysis() else {
        return Outcome::ModelError;
    };
    let limits: Vec<String> = a.model.limits.iter().map(|l| l.text.clone()).collect();
    let mut file = match StreamedFile::create(args.output.as_deref()) {
        Ok(f) => f,
        Err(e) => return cannot_write(args.output.as_deref(), &e),
    };
    let first_shard = plan.runs.start == 0;
    let header = if json {
        "[".to_string()
    } else if first_shard || args.shard.is_none() {
        csv_header(&plan, &limits)
    } else {
        String::new()
    };
    if let Err(e) = file.write(&header) {
        return cannot_write(args.output.as_deref(), &e);
    }
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let bar = Bar::new(args.quiet);
    let progress = bar.progress();
    let (count, mut done) = (plan.runs.len().max(1), 0usize);
    let mut kept: Vec<SweepRow> = Vec::new();
    let mut failed_write = None;
    let options = args.run.options(&Bar::new(true));
    let swept = super::while_running(|| {
        session.sweep(&plan, &options, jobs, &mut |row| {
            let text = if json {
                format!(
                    "{}\n  {}",
                    if done == 0 { "" } else { "," },
                    json_row(&plan, &row)
                )
            } else {
                csv_row(&row, plan.wanted.len() + limits.len())
            };
            done += 1;
            if let Some(p) = &progress.0 {
                p(done as f64 / count as f64);
            }
            if args.plot.is_some() || random {
                // Kept for the statistics and the pictures: numbers and verdicts only,
                // the limits' texts are the model's.
                let mut row = row;
                if let Ok(s) = &mut row.outcome {
                    for l in &mut s.limits {
                        (l.condition, l.message) = (String::new(), None);
                    }
                }
                kept.push(row);
            }
            match file.write(&text) {
                Ok(()) => true,
                Err(e) => {
                    failed_write = Some(e);
                    false
                }
            }
        })
    });
    drop(bar);
    if let Some(e) = failed_write {
        return cannot_write(args.output.as_deref(), &e);
    }
    if let Err(d) = swept {
        return super::stopped_or_failed(&d, session.sources());
    }
    if json {
        if let Err(e) = file.write("\n]\n") {
            return cannot_write(args.output.as_deref(), &e);
        }
    }
    if random {
        // With the runs in a file, their statistics are the answer; else they follow it.
        let table = report::monte_carlo_text(&plan, &kept, &limits);
        if args.output.is_none() {
            tell(&table);
        } else if let Outcome::UsageError = write_output(None, &table) {
            return Outcome::UsageError;
        }
    }
    if let Some(p) = &args.plot {
        let svg = if random {
            report::histograms_svg(&plan, &kept, &a.model.name)
        } else {
            report::envelope_svg(&plan, &kept, &limits, [varied[0], varied[1]], &a.model)
        };
        let svg = svg.map_err(std::io::Error::other);
        if let Err(e) = svg.and_then(|svg| report::write_atomic(p, svg.as_bytes())) {
            return usage(
                Diagnostic::error(code::IO, format!("cannot write `{}`: {e}", p.display()))
                    .help("give a path in a folder that exists and can be written"),
            );
        }
    }
    if let Err(e) = file.commit() {
        return cannot_write(args.output.as_deref(), &e);
    }
    Outcome::Ok
}

/// A CSV cell: quoted where it holds a comma, a quote or a line break.
fn cell(text: &str) -> String {
    if text.contains([',', '"', '\n']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The swept parameters, the summaries, `limit:CONDITION` for each limit, then `status`.
fn csv_header(plan: &Plan, limits: &[String]) -> String {
    let names = plan
        .names()
        .into_iter()
        .map(String::from)
        .chain(plan.wanted.iter().map(|w| w.label.clone()))
        .chain(limits.iter().map(|l| format!("limit:{l}")))
        .chain(["status".to_string()]);
    let cells: Vec<String> = names.map(|n| cell(&n)).collect();
    format!("{}\n", cells.join(","))
}

/// A run's line: its values, its summaries, `held` or `failed` for each limit, and `ok`
/// or why the run failed (its summaries and limits then empty); `blanks` is how many
/// summaries and limits there are.
fn csv_row(row: &SweepRow, blanks: usize) -> String {
    let mut cells: Vec<String> = row.point.iter().map(|v| format_value(*v)).collect();
    match &row.outcome {
        Ok(s) => {
            cells.extend(s.values.iter().map(|v| format_value(*v)));
            cells.extend(
                s.limits
                    .iter()
                    .map(|l| if l.failed.is_some() { "failed" } else { "held" }.to_string()),
            );
            cells.push("ok".to_string());
        }
        Err(why) => {
            cells.extend(std::iter::repeat_n(String::new(), blanks));
            cells.push(cell(why));
        }
    }
    format!("{}\n", cells.join(","))
}

fn json_row(plan: &Plan, row: &SweepRow) -> serde_json::Value {
    let parameters: serde_json::Map<String, serde_json::Value> = plan
        .names()
        .into_iter()
        .zip(&row.point)
        .map(|(name, v)| (name.to_string(), serde_json::json!(v)))
        .collect();
    match &row.outcome {
        Ok(s) => {
            let summaries: serde_json::Map<String, serde_json::Value> = plan
                .wanted
                .iter()
                .zip(&s.values)
                .map(|(w, v)| (w.label.clone(), report::json_number(*v)))
                .collect();
            serde_json::json!({
                "run": row.run,
                "parameters": parameters,
                "summaries": summaries,
                "limits": report::limits_json(&s.limits),
                "error": null,
            })
        }
        Err(why) => serde_json::json!({
            "run": row.run,
            "parameters": parameters,
            "error": why,
        }),
    }
}
