//! Forward sensitivities of a run to chosen parameters (`∂x/∂p` integrated with the
//! model, see [`crate::solve::run_sensitive`]), of its outputs, and of its summaries.

use super::sweep::{Statistic, Wanted};
use crate::diagnostics::{code, Diagnostic, Result};
use crate::pipeline::{self, Analysis, Compiled, Ran, SimulationOptions, Trajectory};
use crate::solve;

/// A run with its sensitivities.
#[derive(Clone, Debug)]
pub struct Sensitivities {
    /// The run itself: its columns (the states in the model's order, then the outputs),
    /// rows, warnings, events and limits.
    pub trajectory: Trajectory,
    /// The parameters, by name, and their values in the run.
    pub parameters: Vec<(String, f64)>,
    /// `by[k][row][column]`: the derivative of the column by parameter `k` at each of the
    /// run's rows.
    pub by: Vec<Vec<Vec<f64>>>,
}

/// The most numbers a sensitivity run keeps (rows × columns × (1 + parameters)).
pub const MAX_VALUES: usize = 50_000_000;

/// Runs the model with the sensitivities of every state and output to the `parameters`
/// (indices into the model's), compiled by [`pipeline::compile_for_sensitivity`].
pub fn sensitivities(
    analysis: &Analysis,
    compiled: &Compiled,
    options: &SimulationOptions,
    parameters: &[usize],
) -> Result<Sensitivities> {
    let model = &analysis.model;
    if parameters.is_empty() || !compiled.program.has_sensitivity() {
        return Err(vec![Diagnostic::error(
            code::USAGE,
            "no parameter to take sensitivities to",
        )
        .help("name them with --params, for example --params k,b")]);
    }
    let pipeline::Prepared {
        mut program,
        y0,
        settings,
        order,
        state_names,
        warnings,
    } = pipeline::instantiate(analysis, compiled, options)?;
    let (n, outputs, k) = (program.n, program.output_count(), parameters.len());
    let values_kept = settings.output_times().len() as f64 * (n + outputs) as f64 * (1 + k) as f64;
    if values_kept > MAX_VALUES as f64 {
        return Err(vec![Diagnostic::error(
            code::USAGE,
            format!(
                "the run's sensitivities are {} numbers, more than the {MAX_VALUES} bgl keeps",
                crate::symbolic::format_number(values_kept)
            ),
        )
        .help("give a longer --interval, an earlier --stop or fewer --params")]);
    }
    let values = model
        .constant_values(&options.overrides)
        .map_err(|d| vec![d])?;
    // How each parameter slot and each start value moves with each parameter: central
    // differences of the bindings and start values, which are closed forms (exact for
    // the linear and quadratic ones); everything that is integrated is differentiated
    // symbolically.
    let mut directions = Vec::with_capacity(k);
    let mut start = y0.clone();
    let mut named = Vec::with_capacity(k);
    for &p in parameters {
        let sym = model.parameters[p].sym;
        let value = values[sym.0 as usize];
        named.push((model.parameters[p].name.clone(), value));
        let h = f64::EPSILON.cbrt() * if value != 0.0 { value.abs() } else { 1.0 };
        let at = |v: f64| -> Result<(Vec<f64>, Vec<f64>)> {
            let mut overrides = options.overrides.clone();
            overrides.retain(|(q, _)| *q != p);
            overrides.push((p, v));
            let values = model.constant_values(&overrides).map_err(|d| vec![d])?;
            let (y, _) = pipeline::start_state(analysis, &values, settings.start)?;
            Ok((values, y))
        };
        let (values_up, start_up) = at(value + h)?;
        let (values_down, start_down) = at(value - h)?;
        let slope = |up: f64, down: f64| (up - down) / (2.0 * h);
        directions.push(
            program
                .parameters()
                .iter()
                .map(|s| {
                    let i = s.0 as usize;
                    if *s == sym {
                        1.0
                    } else {
                        slope(values_up[i], values_down[i])
                    }
                })
                .collect::<Vec<f64>>(),
        );
        start.extend(order.iter().map(|&m| slope(start_up[m], start_down[m])));
    }
    let cancelled = || {
        options
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    };
    let (mut times, mut rows) = (Vec::new(), Vec::new());
    let mut by = vec![Vec::new(); k];
    // The row of block `b` (0: the run, then each parameter) in the model's order.
    let unpack = |row: &[f64], b: usize| -> Vec<f64> {
        let mut r = vec![0.0; n + outputs];
        for (j, &m) in order.iter().enumerate() {
            r[m] = row[n * b + j];
        }
        let first = n * (k + 1) + outputs * b;
        r[n..].copy_from_slice(&row[first..first + outputs]);
        r
    };
    let result = solve::run_sensitive(&mut program, directions, &start, &settings, |t, row| {
        times.push(t);
        rows.push(unpack(row, 0));
        for (b, rows) in by.iter_mut().enumerate() {
            rows.push(unpack(row, b + 1));
        }
        if let Some(progress) = &options.progress.0 {
            progress((t - settings.start) / (settings.stop - settings.start));
        }
        !cancelled()
    });
    // A failure in a sensitivity is blamed on its variable.
    let m = program.m;
    let result = result.map_err(|mut f| {
        f.state = f.state.map(|i| order[i % n.max(1)]);
        f.residual = f.residual.map(|(k, v)| (k % m.max(1), v));
        f.point = f.point.map(|p| p[..n.min(p.len())].into());
        f
    });
    let ran = Ran {
        result,
        program,
        settings,
        order,
        state_names,
        start_warnings: warnings,
    };
    let mut trajectory = pipeline::conclude(analysis, options, ran)?;
    trajectory.times = times;
    trajectory.rows = rows;
    Ok(Sensitivities {
        trajectory,
        parameters: named,
        by,
    })
}

impl Sensitivities {
    /// A summary's value and its derivative by each parameter: a final value's is the
    /// final sensitivity; a greatest or least value's is the sensitivity where it is
    /// reached (it moves, but to first order the value there does not change).
    pub fn summary(&self, wanted: &Wanted) -> std::result::Result<(f64, Vec<f64>), Diagnostic> {
        let rows = &self.trajectory.rows;
        let c = wanted.column;
        let at = match wanted.statistic {
            Statistic::Final => rows.len().checked_sub(1),
            Statistic::Max | Statistic::Min => {
                let better = |a: f64, b: f64| match wanted.statistic {
                    Statistic::Max => a > b,
                    _ => a < b,
                };
                let mut best: Option<usize> = None;
                for (i, r) in rows.iter().enumerate() {
                    if best.is_none_or(|b| better(r[c], rows[b][c])) {
                        best = Some(i);
                    }
                }
                best
            }
            Statistic::TimeOfMin | Statistic::TimeOfMax => {
                return Err(Diagnostic::error(
                    code::USAGE,
                    format!(
                        "`{}`: the time of an extreme has no sensitivity here",
                        wanted.label
                    ),
                )
                .help("ask for the extreme itself (max:E4) or a final value (final:Q1)"));
            }
        };
        let Some(at) = at else {
            return Err(
                Diagnostic::error(code::USAGE, "the run has no rows").help("give a later --stop")
            );
        };
        Ok((
            rows[at][c],
            self.by.iter().map(|rows| rows[at][c]).collect(),
        ))
    }
}

/// How [`Sensitivities::as_trajectory`] gives a sensitivity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// `d(x)/d(k)`.
    Absolute,
    /// `k*d(x)/d(k)`: the change of `x` for a relative change of `k`, in `x`'s unit, so
    /// that parameters compare on one axis.
    ByParameter,
    /// `dln(x)/dln(k)`, 20-sim's relative sensitivity: not a number where `x` is zero.
    Relative,
}

impl Sensitivities {
    /// The sensitivities of the `columns` (indices into the run's) as a trajectory, a
    /// column for each column and parameter, scaled as asked; also, for each column, the
    /// indices of its sensitivities.
    pub fn as_trajectory(&self, columns: &[usize], scale: Scale) -> (Trajectory, Vec<Vec<usize>>) {
        let t = &self.trajectory;
        let mut names = Vec::new();
        let mut groups = Vec::new();
        for &c in columns {
            let mut group = Vec::new();
            for (p, _) in &self.parameters {
                group.push(names.len());
                let x = &t.names[c];
                names.push(match scale {
                    Scale::Absolute => format!("d({x})/d({p})"),
                    Scale::ByParameter => format!("{p}*d({x})/d({p})"),
                    Scale::Relative => format!("dln({x})/dln({p})"),
                });
            }
            groups.push(group);
        }
        let rows = (0..t.rows.len())
            .map(|r| {
                columns
                    .iter()
                    .flat_map(|&c| {
                        self.by.iter().zip(&self.parameters).map(
                            move |(by, (_, value))| match scale {
                                Scale::Absolute => by[r][c],
                                Scale::ByParameter => by[r][c] * value,
                                Scale::Relative if t.rows[r][c] == 0.0 => f64::NAN,
                                Scale::Relative => by[r][c] * value / t.rows[r][c],
                            },
                        )
                    })
                    .collect()
            })
            .collect();
        (
            Trajectory {
                names,
                rows,
                ..t.clone()
            },
            groups,
        )
    }
}
