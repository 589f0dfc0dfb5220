//! Parameter sweeps: every combination of the swept parameters' values, compiled once and
//! run in parallel (rayon), each run summarised as it goes (the final, least or greatest
//! value of the columns asked for, and when) with its limits' verdicts. Rows come out in
//! the plan's order whatever the number of threads, a few at a time, so that a long sweep
//! is not held in memory.

use super::sample::{draw, Law};
use super::values::{parse_values, MAX_RUNS};
use crate::diagnostics::{closest, code, Diagnostic};
use crate::pipeline::{self, Analysis, Compiled, LimitVerdict, SimulationOptions};
use crate::report::{ColumnSummary, Summary};
use rayon::prelude::*;

/// One swept parameter and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    pub name: String,
    /// The parameter's index in the model.
    pub parameter: usize,
    pub values: Vec<f64>,
}

/// What a run reports of a column.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Statistic {
    Final,
    Min,
    Max,
    /// When the least value was reached.
    TimeOfMin,
    TimeOfMax,
}

impl Statistic {
    const NAMES: [(&'static str, Statistic); 5] = [
        ("final", Statistic::Final),
        ("min", Statistic::Min),
        ("max", Statistic::Max),
        ("t_min", Statistic::TimeOfMin),
        ("t_max", Statistic::TimeOfMax),
    ];

    fn of(self, s: &ColumnSummary) -> f64 {
        match self {
            Statistic::Final => s.last,
            Statistic::Min => s.min,
            Statistic::Max => s.max,
            Statistic::TimeOfMin => s.t_min,
            Statistic::TimeOfMax => s.t_max,
        }
    }
}

/// `max:E4`: a statistic of a column, named as asked.
#[derive(Clone, Debug, PartialEq)]
pub struct Wanted {
    pub label: String,
    pub statistic: Statistic,
    /// The column's index among the run's columns (states, then outputs).
    pub column: usize,
}

/// A parameter drawn at random for each run (Monte Carlo).
#[derive(Clone, Debug, PartialEq)]
pub struct Sampled {
    pub name: String,
    pub parameter: usize,
    pub law: Law,
}

/// A sweep: its axes (or its random parameters), what each run reports, and which of the
/// runs to do (a shard).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub axes: Vec<Axis>,
    /// With random parameters, every axis has one value and there are `count` runs.
    pub sampled: Vec<Sampled>,
    pub count: usize,
    pub seed: u64,
    pub wanted: Vec<Wanted>,
    /// The runs of this shard, by index in the whole sweep.
    pub runs: std::ops::Range<usize>,
}

/// What a sweep is asked for, in the command line's words.
#[derive(Clone, Debug, Default)]
pub struct Spec<'a> {
    /// `NAME=VALUES` for each axis (see [`parse_values`]).
    pub sets: &'a [String],
    /// `NAME=LAW` for each random parameter (see [`Law::parse`]).
    pub samples: &'a [String],
    /// How many random runs (with `samples`).
    pub runs: Option<usize>,
    pub seed: u64,
    /// `STAT:COLUMN` for each summary (none: the greatest value of every output, or of every
    /// state of a model without outputs).
    pub summaries: &'a [String],
    /// `I/N`.
    pub shard: Option<&'a str>,
}

/// One run of a sweep: its index, the swept parameters' values, and what it gave.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRow {
    pub run: usize,
    pub point: Vec<f64>,
    pub outcome: Result<Summarised, String>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Summarised {
    /// One value for each of the plan's [`Wanted`].
    pub values: Vec<f64>,
    pub limits: Vec<LimitVerdict>,
}

impl Plan {
    /// A plan from the command line's words (see [`Spec`]).
    pub fn new(analysis: &Analysis, spec: &Spec) -> Result<Plan, Diagnostic> {
        let model = &analysis.model;
        let mut axes: Vec<Axis> = Vec::new();
        let mut taken: Vec<usize> = Vec::new();
        // A parameter named once, by a known name: its index.
        let mut parameter_of = |name: &str| {
            let Some(parameter) = model.parameter(name) else {
                return Err(model.not_a_parameter(name));
            };
            if taken.contains(&parameter) {
                return Err(usage(
                    format!("`{name}` is swept twice"),
                    "give all its values in one --set, or draw it with --sample alone",
                ));
            }
            taken.push(parameter);
            Ok(parameter)
        };
        for set in spec.sets {
            let named = set.split_once('=').filter(|(n, _)| !n.trim().is_empty());
            let Some((name, values)) = named else {
                return Err(usage(
                    format!("`{set}`: a swept parameter is NAME=VALUES"),
                    "for example --set M=120:240:7 or --set v0=200,250,300",
                ));
            };
            let name = name.trim();
            let parameter = parameter_of(name)?;
            let values = parse_values(values).map_err(|e| {
                usage(
                    format!("--set {set}: {e}"),
                    "values are a list (200,250,300) or a range START:STOP:COUNT[:log]",
                )
            })?;
            axes.push(Axis {
                name: name.to_string(),
                parameter,
                values,
            });
        }
        let mut sampled = Vec::new();
        for sample in spec.samples {
            let named = sample.split_once('=').filter(|(n, _)| !n.trim().is_empty());
            let Some((name, law)) = named else {
                return Err(usage(
                    format!("`{sample}`: a random parameter is NAME=LAW"),
                    "for example --sample K1=normal(4550,200) or --sample M=uniform(150,220)",
                ));
            };
            let name = name.trim();
            let parameter = parameter_of(name)?;
            let law = Law::parse(law).map_err(|e| {
                usage(
                    format!("--sample {sample}: {e}"),
                    "a law is normal(MEAN,SD), uniform(LOW,HIGH) or lognormal(MU,SIGMA)",
                )
            })?;
            sampled.push(Sampled {
                name: name.to_string(),
                parameter,
                law,
            });
        }
        if axes.is_empty() && sampled.is_empty() {
            return Err(usage(
                "a sweep needs a parameter to sweep",
                "give one or more --set NAME=VALUES, or --sample NAME=LAW with --runs",
            ));
        }
        if !sampled.is_empty() && axes.iter().any(|a| a.values.len() > 1) {
            return Err(usage(
                "random runs hold the --set parameters at one value each",
                "sweep a grid or draw random values, not both at once",
            ));
        }
        let grid = axes
            .iter()
            .try_fold(1usize, |n, a| n.checked_mul(a.values.len()))
            .filter(|&n| n <= MAX_RUNS)
            .ok_or_else(|| {
                usage(
                    format!("the sweep asks for more than {MAX_RUNS} runs"),
                    "sweep fewer values, or fewer parameters at once",
                )
            })?;
        let total = match (sampled.is_empty(), spec.runs) {
            (true, None) => grid,
            (false, Some(n)) if (1..=MAX_RUNS).contains(&n) => n,
            (false, Some(_)) => {
                return Err(usage(
                    format!("--runs is from 1 to {MAX_RUNS}"),
                    "give how many random runs to make",
                ))
            }
            (false, None) => {
                return Err(usage(
                    "random runs need their number",
                    "give --runs N with --sample",
                ))
            }
            (true, Some(_)) => {
                return Err(usage(
                    "--runs counts random runs",
                    "give --sample NAME=LAW, or leave out --runs for a grid",
                ))
            }
        };
        let columns = pipeline::column_names(analysis);
        let wanted = if spec.summaries.is_empty() {
            // Every output, or every state of a model without outputs.
            let first = match model.outputs.len() {
                0 => 0,
                k => columns.len() - k,
            };
            (first..columns.len())
                .map(|column| Wanted {
                    label: format!("max:{}", columns[column]),
                    statistic: Statistic::Max,
                    column,
                })
                .collect()
        } else {
            let mut all: Vec<Wanted> = Vec::new();
            let asked = spec.summaries.iter().flat_map(|s| s.split(','));
            for s in asked.map(str::trim).filter(|s| !s.is_empty()) {
                let w = wanted(s, &columns)?;
                // Asked for twice, given once (as `--vars` gives a column once).
                if !all
                    .iter()
                    .any(|a| a.statistic == w.statistic && a.column == w.column)
                {
                    all.push(w);
                }
            }
            all
        };
        let runs = match spec.shard {
            None => 0..total,
            Some(s) => shard_of(s, total)?,
        };
        Ok(Plan {
            axes,
            sampled,
            count: total,
            seed: spec.seed,
            wanted,
            runs,
        })
    }

    /// How many runs the whole sweep has.
    pub fn total(&self) -> usize {
        self.count
    }

    /// The parameters a row gives values for: the axes', then the random ones.
    pub fn names(&self) -> Vec<&str> {
        let axes = self.axes.iter().map(|a| a.name.as_str());
        axes.chain(self.sampled.iter().map(|s| s.name.as_str()))
            .collect()
    }

    /// The parameters' values in run `k` (in the order of [`Plan::names`]): on a grid the
    /// first axis varies slowest; random values are run k's own draws.
    pub fn point(&self, k: usize) -> Vec<f64> {
        let mut rest = k;
        let mut point = vec![0.0; self.axes.len()];
        for (i, axis) in self.axes.iter().enumerate().rev() {
            point[i] = axis.values[rest % axis.values.len()];
            rest /= axis.values.len();
        }
        point.extend(draw(self.sampled.iter().map(|s| &s.law), self.seed, k));
        point
    }

    /// Each parameter's index in the model, in the order of [`Plan::names`].
    fn parameters(&self) -> Vec<usize> {
        let axes = self.axes.iter().map(|a| a.parameter);
        axes.chain(self.sampled.iter().map(|s| s.parameter))
            .collect()
    }
}

fn usage(message: impl Into<String>, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code::USAGE, message).help(help)
}

/// `max:E4`, a summary of one of the `columns`.
pub fn wanted(spec: &str, columns: &[String]) -> Result<Wanted, Diagnostic> {
    let Some((statistic, column)) = spec.split_once(':') else {
        return Err(usage(
            format!("`{spec}`: a summary is STAT:COLUMN"),
            "for example max:E4, final:Q1 (STAT is final, min, max, t_min or t_max)",
        ));
    };
    let Some(&(_, statistic)) = Statistic::NAMES.iter().find(|(n, _)| *n == statistic) else {
        return Err(usage(
            format!("`{statistic}` is not a statistic"),
            "STAT is final, min, max, t_min or t_max",
        ));
    };
    let Some(index) = columns.iter().position(|c| c == column) else {
        let hint = match closest(column, columns.iter().map(String::as_str)) {
            Some(c) => format!("did you mean `{c}`?"),
            None => format!("the columns are {}", crate::diagnostics::listing(columns)),
        };
        return Err(usage(
            format!("`{column}` is not a column of the run"),
            hint,
        ));
    };
    Ok(Wanted {
        label: spec.to_string(),
        statistic,
        column: index,
    })
}

/// `I/N`: the I-th of N slices of the runs, in order, so that the slices' outputs
/// concatenate to the whole.
fn shard_of(spec: &str, total: usize) -> Result<std::ops::Range<usize>, Diagnostic> {
    let parsed = spec.split_once('/').and_then(|(i, n)| {
        Some((
            i.trim().parse::<usize>().ok()?,
            n.trim().parse::<usize>().ok()?,
        ))
    });
    match parsed {
        Some((i, n)) if i >= 1 && i <= n => Ok(total * (i - 1) / n..total * i / n),
        _ => Err(usage(
            format!("`--shard {spec}`: a shard is I/N with 1 ≤ I ≤ N"),
            "for example --shard 3/8 for the third of eight slices (a Slurm array job's task)",
        )),
    }
}

/// How many runs a thread is given at a time: enough that a batch's slowest run does not
/// leave the other threads idle for long (4 did), few enough that a large model's copies
/// of the program, one a run of the batch, stay within memory: at most
/// [`STATES_PER_BATCH`] states a thread, so a 20,000-state model goes one run at a time.
const BATCH_PER_JOB: usize = 32;
const STATES_PER_BATCH: usize = 6400;

/// Runs the plan's runs on `jobs` threads, handing each row to `out` in order; `out`
/// answering `false` ends the sweep. A run that fails says why in its row and the others
/// go on; `options.cancel` (Ctrl-C) ends the sweep with an error.
pub fn sweep(
    analysis: &Analysis,
    compiled: &Compiled,
    options: &SimulationOptions,
    plan: &Plan,
    jobs: usize,
    out: &mut dyn FnMut(SweepRow) -> bool,
) -> Result<(), Diagnostic> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| {
            usage(
                format!("cannot start {jobs} threads: {e}"),
                "give fewer --jobs",
            )
        })?;
    let columns: Vec<usize> = plan.wanted.iter().map(|w| w.column).collect();
    let parameters = plan.parameters();
    let runs: Vec<usize> = plan.runs.clone().collect();
    let states = compiled.program.n + compiled.program.m;
    let per_job = (STATES_PER_BATCH / states.max(1)).clamp(1, BATCH_PER_JOB);
    for batch in runs.chunks(jobs.max(1) * per_job) {
        // Preparing reads the analysis, which stays on this thread; running does not.
        let prepared: Vec<_> = batch
            .iter()
            .map(|&k| {
                let mut o = options.clone();
                o.progress = pipeline::Progress::default();
                // The swept values replace any the session set on the same parameters.
                o.overrides.retain(|(i, _)| !parameters.contains(i));
                o.overrides
                    .extend(parameters.iter().copied().zip(plan.point(k)));
                let p = pipeline::instantiate(analysis, compiled, &o);
                (k, o, p)
            })
            .collect();
        let ran: Vec<_> = pool.install(|| {
            prepared
                .into_par_iter()
                .map(|(k, o, p)| {
                    let ran = p.map(|p| {
                        let mut summary = Summary::new(columns.len());
                        let mut picked = vec![0.0; columns.len()];
                        let ran = pipeline::run_prepared(p, &o, &mut |t, row| {
                            for (slot, &c) in picked.iter_mut().zip(&columns) {
                                *slot = row[c];
                            }
                            summary.add(t, &picked);
                            true
                        });
                        (ran, summary)
                    });
                    (k, o, ran)
                })
                .collect()
        });
        for (k, o, ran) in ran {
            let outcome = match ran {
                Err(d) => Err(first_message(&d)),
                Ok((ran, summary)) => match pipeline::conclude(analysis, &o, ran) {
                    Ok(t) => Ok(Summarised {
                        values: plan
                            .wanted
                            .iter()
                            .zip(summary.columns())
                            .map(|(w, s)| w.statistic.of(s))
                            .collect(),
                        limits: t.limits,
                    }),
                    Err(d) if d.iter().any(|d| d.code == code::INTERRUPTED) => {
                        return Err(d.into_iter().next().unwrap_or_else(|| {
                            Diagnostic::error(code::INTERRUPTED, "the sweep was stopped")
                        }))
                    }
                    Err(d) => Err(first_message(&d)),
                },
            };
            let row = SweepRow {
                run: k,
                point: plan.point(k),
                outcome,
            };
            if !out(row) {
                return Ok(());
            }
        }
    }
    Ok(())
}

/// A failed run's reason, for its row.
fn first_message(d: &[Diagnostic]) -> String {
    d.first().map_or("failed".to_string(), |d| match &d.help {
        Some(h) => format!("{}: {h}", d.message),
        None => d.message.clone(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_concatenate_to_the_whole() {
        for total in [0, 1, 7, 10, 1001] {
            for n in 1..6 {
                let mut next = 0;
                for i in 1..=n {
                    let r = shard_of(&format!("{i}/{n}"), total).expect("a shard");
                    assert_eq!(r.start, next);
                    next = r.end;
                }
                assert_eq!(next, total);
            }
        }
        for bad in ["0/3", "4/3", "x/2", "2", "1/0"] {
            assert!(shard_of(bad, 10).is_err(), "{bad}");
        }
    }

    /// Programs and prepared runs cross threads: compile-time checks.
    #[test]
    fn runs_can_move_between_threads() {
        fn send<T: Send>() {}
        fn sync<T: Sync>() {}
        send::<pipeline::Prepared>();
        send::<pipeline::Ran>();
        sync::<SimulationOptions>();
        sync::<Compiled>();
    }
}
