//! Fitting parameters to measurements: the measured columns (matched to the run's by
//! name) at their own times, and Levenberg–Marquardt least squares whose Jacobian is the
//! run's forward sensitivities.

use super::Sensitivities;
use crate::diagnostics::{closest, code, Diagnostic, Result as Results};
use crate::pipeline::Trajectory;
use nalgebra::{DMatrix, DVector};

/// Measured columns of a CSV file, each matched to a column of the run.
#[derive(Clone, Debug, PartialEq)]
pub struct Measurements {
    /// Strictly increasing.
    pub times: Vec<f64>,
    /// The run's column index, its name, and its values at `times` (NaN where the cell
    /// was empty: not measured then).
    pub columns: Vec<(usize, String, Vec<f64>)>,
    /// Columns of the file that are not the run's, left out.
    pub ignored: Vec<String>,
}

/// The most measured values a fit takes.
pub const MAX_POINTS: usize = 1_000_000;

fn bad(message: impl Into<String>, help: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code::BAD_DATA, message).help(help)
}

impl Measurements {
    /// Reads CSV text (`name` for messages): a header with `time` and columns named as
    /// the run's (`run_columns`), then one row of numbers a time; an empty cell is a
    /// value not measured.
    pub fn parse(
        name: &str,
        text: &str,
        run_columns: &[String],
    ) -> Result<Measurements, Diagnostic> {
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.trim().is_empty());
        let Some((_, header)) = lines.next() else {
            return Err(bad(
                format!("`{name}` is empty"),
                "a header line `time,NAME,…` and rows of numbers",
            ));
        };
        let header: Vec<String> = header
            .split(',')
            .map(|h| h.trim().trim_matches('"').to_string())
            .collect();
        let Some(time) = header.iter().position(|h| h == "time") else {
            return Err(bad(
                format!("`{name}` has no `time` column"),
                format!(
                    "its header is `{}`; name the column of times `time`",
                    header.join(",")
                ),
            ));
        };
        let mut columns = Vec::new();
        let mut ignored = Vec::new();
        for (i, h) in header.iter().enumerate().filter(|&(i, _)| i != time) {
            match run_columns.iter().position(|c| c == h) {
                Some(c) => columns.push((i, c, h.clone())),
                None => ignored.push(h.clone()),
            }
        }
        if columns.is_empty() {
            let hint = ignored
                .iter()
                .find_map(|h| closest(h, run_columns.iter().map(String::as_str)))
                .map_or_else(
                    || {
                        format!(
                            "the run's columns are {}",
                            crate::diagnostics::listing(run_columns)
                        )
                    },
                    |c| format!("did you mean `{c}`? the columns are matched by name"),
                );
            return Err(bad(
                format!("no column of `{name}` is a column of the run"),
                hint,
            ));
        }
        let mut times = Vec::new();
        let mut values = vec![Vec::new(); columns.len()];
        for (line, text) in lines {
            let cells: Vec<&str> = text.split(',').map(str::trim).collect();
            if cells.len() != header.len() {
                return Err(bad(
                    format!("line {} of `{name}` has {} cells, the header {}", line + 1, cells.len(), header.len()),
                    "give every row as many cells as the header (an empty cell is a value not measured)",
                ));
            }
            let number = |i: usize| -> Result<f64, Diagnostic> {
                if cells[i].is_empty() {
                    return Ok(f64::NAN);
                }
                cells[i].parse::<f64>().ok().filter(|v| v.is_finite()).ok_or_else(|| {
                    bad(
                        format!("line {} of `{name}`: `{}` is not a finite number", line + 1, cells[i]),
                        "write numbers as 1.5 or 2e-3; leave a cell empty where nothing was measured",
                    )
                })
            };
            let t = number(time)?;
            if t.is_nan() {
                return Err(bad(
                    format!("line {} of `{name}` has no time", line + 1),
                    "give every row its time",
                ));
            }
            if times.last().is_some_and(|&last| t <= last) {
                return Err(bad(
                    format!(
                        "line {} of `{name}`: the time {t} is not after the one before",
                        line + 1
                    ),
                    "sort the rows by time, one row per time",
                ));
            }
            times.push(t);
            for (k, &(i, _, _)) in columns.iter().enumerate() {
                values[k].push(number(i)?);
            }
            if times.len() * columns.len() > MAX_POINTS {
                return Err(bad(
                    format!("`{name}` holds more than {MAX_POINTS} values"),
                    "thin the measurements out: a fit needs far fewer points than that",
                ));
            }
        }
        if times.is_empty() {
            return Err(bad(
                format!("`{name}` has no rows"),
                "give rows of numbers under the header",
            ));
        }
        Ok(Measurements {
            times,
            columns: columns
                .into_iter()
                .zip(values)
                .map(|((_, c, h), v)| (c, h, v))
                .collect(),
            ignored,
        })
    }

    /// How many values were measured.
    pub fn count(&self) -> usize {
        self.columns
            .iter()
            .map(|(_, _, v)| v.iter().filter(|x| !x.is_nan()).count())
            .sum()
    }

    /// Each column's scale: the root mean square of its values (1 for a column of zeros),
    /// so that columns in different units weigh alike.
    pub fn scales(&self) -> Vec<f64> {
        self.columns
            .iter()
            .map(|(_, _, v)| {
                let measured: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
                let rms = (measured.iter().map(|x| x * x).sum::<f64>()
                    / measured.len().max(1) as f64)
                    .sqrt();
                if rms > 0.0 && rms.is_finite() {
                    rms
                } else {
                    1.0
                }
            })
            .collect()
    }
}

/// A parameter to fit: where it starts and the bounds it must stay within.
#[derive(Clone, Debug, PartialEq)]
pub struct Unknown {
    pub name: String,
    pub start: f64,
    pub low: f64,
    pub high: f64,
}

/// The fitted parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Fitted {
    pub values: Vec<f64>,
    /// From the covariance `s²·(JᵀJ)⁻¹` at the optimum, `s²` the weighted residual sum of
    /// squares over (points − parameters); not a number with no more points than
    /// parameters.
    pub standard_errors: Vec<f64>,
    /// The weighted residual sum of squares.
    pub cost: f64,
    pub iterations: usize,
    pub converged: bool,
    /// Parameters that ended on one of their bounds.
    pub at_bound: Vec<usize>,
}

/// At most this many iterations, and this many rejected steps in one.
const MAX_ITERATIONS: usize = 200;
const MAX_TRIES: usize = 30;

/// Levenberg–Marquardt with Marquardt's scaling and bounds held by projection. `evaluate`
/// gives the residuals and their Jacobian (a row a residual, a column a parameter) at a
/// point, or an error where the model cannot run there (a rejected step; at the start,
/// the fit's error).
pub fn levenberg_marquardt<E>(
    unknowns: &[Unknown],
    mut evaluate: impl FnMut(&[f64]) -> Result<(Vec<f64>, Vec<Vec<f64>>), E>,
) -> Result<Fitted, E> {
    let k = unknowns.len();
    let clamp = |p: &mut [f64]| {
        for (v, u) in p.iter_mut().zip(unknowns) {
            *v = v.clamp(u.low, u.high);
        }
    };
    let mut p: Vec<f64> = unknowns.iter().map(|u| u.start).collect();
    clamp(&mut p);
    let (mut r, mut jac) = evaluate(&p)?;
    let mut cost = dot(&r, &r);
    let mut lambda = 1e-3;
    let mut converged = false;
    let mut iterations = 0;
    while iterations < MAX_ITERATIONS && !converged {
        iterations += 1;
        let (a, g) = normal_equations(&r, &jac, k);
        let mut accepted = false;
        for _ in 0..MAX_TRIES {
            let mut m = a.clone();
            let largest = (0..k)
                .map(|i| a[(i, i)])
                .fold(0.0, f64::max)
                .max(f64::MIN_POSITIVE);
            for i in 0..k {
                m[(i, i)] += lambda * a[(i, i)].max(1e-12 * largest);
            }
            let Some(step) = m.lu().solve(&(-&g)) else {
                lambda *= 10.0;
                continue;
            };
            let mut trial: Vec<f64> = p.iter().zip(step.iter()).map(|(p, s)| p + s).collect();
            clamp(&mut trial);
            let still = trial
                .iter()
                .zip(&p)
                .all(|(t, p)| (t - p).abs() <= 1e-10 * p.abs().max(1e-300));
            if still {
                converged = true;
                break;
            }
            match evaluate(&trial) {
                Ok((r2, j2)) if dot(&r2, &r2) < cost => {
                    let new_cost = dot(&r2, &r2);
                    converged = cost - new_cost <= 1e-12 * cost;
                    (p, r, jac, cost) = (trial, r2, j2, new_cost);
                    lambda = (lambda / 10.0).max(1e-12);
                    accepted = true;
                    break;
                }
                _ => lambda *= 10.0,
            }
        }
        if !accepted && !converged {
            // No step lowers the cost: a minimum to the precision the runs give.
            converged = lambda > 1e10;
            if !converged {
                break;
            }
        }
    }
    let (a, _) = normal_equations(&r, &jac, k);
    let points = r.len();
    let variance = if points > k {
        cost / (points - k) as f64
    } else {
        f64::NAN
    };
    let inverse = a.try_inverse();
    let standard_errors = (0..k)
        .map(|i| match &inverse {
            Some(inv) => (variance * inv[(i, i)]).sqrt(),
            None => f64::NAN,
        })
        .collect();
    let at_bound = (0..k)
        .filter(|&i| p[i] == unknowns[i].low || p[i] == unknowns[i].high)
        .collect();
    Ok(Fitted {
        values: p,
        standard_errors,
        cost,
        iterations,
        converged,
        at_bound,
    })
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// `JᵀJ` and `Jᵀr`.
fn normal_equations(r: &[f64], jac: &[Vec<f64>], k: usize) -> (DMatrix<f64>, DVector<f64>) {
    let mut a = DMatrix::zeros(k, k);
    let mut g = DVector::zeros(k);
    for (ri, row) in r.iter().zip(jac) {
        for i in 0..k {
            g[i] += row[i] * ri;
            for j in 0..k {
                a[(i, j)] += row[i] * row[j];
            }
        }
    }
    (a, g)
}

/// A fit: the parameters found, and the run with them.
#[derive(Clone, Debug)]
pub struct Fit {
    pub unknowns: Vec<Unknown>,
    pub fitted: Fitted,
    /// The run at the fitted values, a row at the start and at each measurement's time.
    pub run: Trajectory,
    /// Each measured column's root-mean-square residual, in its own unit.
    pub rms: Vec<(String, f64)>,
    /// How many values were measured.
    pub points: usize,
    /// Columns left out, a fit that did not converge, parameters on their bounds.
    pub warnings: Vec<Diagnostic>,
}

/// Fits the `unknowns` to the measurements: `simulate(values, tighter)` runs the model with
/// the unknowns at `values` and its sensitivities to them, a row at the start and at each
/// of the measurements' times, at the run's tolerance times `tighter` (1 but for one check
/// at the end). Each column's residuals are divided by its scale
/// ([`Measurements::scales`]).
pub fn fit(
    data: &Measurements,
    unknowns: &[Unknown],
    start: f64,
    mut simulate: impl FnMut(&[f64], f64) -> Results<Sensitivities>,
) -> Results<Fit> {
    if let Some(&first) = data.times.first().filter(|&&t| t < start) {
        return Err(vec![bad(
            format!("the measurements start at t = {first}, before the run does (t = {start})"),
            "measure from the run's start on, or give the model's experiment an earlier start",
        )]);
    }
    // The run's row of each measurement: the start is row 0, and a measurement at the
    // start is that row.
    let offset = usize::from(data.times[0] > start);
    let scales = data.scales();
    let residuals = |s: &Sensitivities| -> Results<(Vec<f64>, Vec<Vec<f64>>)> {
        let rows = &s.trajectory.rows;
        if rows.len() < data.times.len() + offset {
            let end = s.trajectory.times.last().copied().unwrap_or(start);
            return Err(vec![bad(
                format!("the run ended at t = {end}, before the last measurement"),
                "the model's `stop when` ends it early: measure within the run",
            )]);
        }
        let (mut r, mut j) = (Vec::new(), Vec::new());
        for ((c, _, values), scale) in data.columns.iter().zip(&scales) {
            for (i, v) in values.iter().enumerate().filter(|(_, v)| !v.is_nan()) {
                let row = i + offset;
                r.push((rows[row][*c] - v) / scale);
                j.push(s.by.iter().map(|by| by[row][*c] / scale).collect());
            }
        }
        Ok((r, j))
    };
    let mut last = None;
    let fitted = levenberg_marquardt(unknowns, |p| {
        let s = simulate(p, 1.0)?;
        let out = residuals(&s)?;
        last = Some((p.to_vec(), s));
        Ok::<_, Vec<Diagnostic>>(out)
    })?;
    // The run at the fitted values (the last accepted point may not be the last tried).
    let run = match last {
        Some((p, s)) if p == fitted.values => s,
        _ => simulate(&fitted.values, 1.0)?,
    };
    let rms: Vec<(String, f64)> = data
        .columns
        .iter()
        .map(|(c, name, values)| {
            let rows = &run.trajectory.rows;
            let rms = measured_rms(values, |i, v| rows[i + offset][*c] - v);
            (name.clone(), rms)
        })
        .collect();
    let mut warnings = Vec::new();
    if !data.ignored.is_empty() {
        warnings.push(
            Diagnostic::warning(
                code::FIT,
                format!(
                    "the measurements' columns {} are not the run's: left out",
                    crate::diagnostics::listing(&data.ignored)
                ),
            )
            .help("name a column as the run's (`bgl simulate` prints them) to fit it"),
        );
    }
    if !fitted.converged {
        warnings.push(
            Diagnostic::warning(
                code::FIT,
                format!(
                    "the fit stopped after {} iterations without converging",
                    fitted.iterations
                ),
            )
            .help("start nearer (--set), fit fewer parameters, or bound them (--bounds)"),
        );
    }
    for &i in &fitted.at_bound {
        warnings.push(
            Diagnostic::warning(
                code::FIT,
                format!(
                    "`{}` ended on its bound ({})",
                    unknowns[i].name, fitted.values[i]
                ),
            )
            .help("the best value may lie beyond it: widen the bound, or check the model"),
        );
    }
    // The same run at a hundredth of the tolerance measures the integration's own error at
    // the measurements: where it is a tenth of the residuals or more, they are not noise
    // alone, and standard errors computed as if they were understate how far off the
    // values may be. A check that cannot run says nothing.
    let integration = simulate(&fitted.values, 0.01).ok().map(|fine| {
        let (coarse, fine) = (&run.trajectory.rows, &fine.trajectory.rows);
        let mut worst: Option<(f64, f64, &str)> = None;
        for (((c, name, values), scale), (_, residual)) in
            data.columns.iter().zip(&scales).zip(&rms)
        {
            let error = measured_rms(values, |i, _| {
                match (coarse.get(i + offset), fine.get(i + offset)) {
                    (Some(a), Some(b)) => a[*c] - b[*c],
                    _ => f64::NAN,
                }
            });
            let share = error / residual;
            if share.is_nan() || error == 0.0 {
                continue;
            }
            if worst.is_none_or(|(s, _, _)| share > s) {
                worst = Some((share, error / scale, name));
            }
        }
        worst
    });
    if let Some(Some((share, error, name))) =
        integration.filter(|w| w.is_some_and(|(s, _, _)| s >= 0.1))
    {
        warnings.push(
            Diagnostic::warning(
                code::FIT,
                format!(
                    "the integration's own error in `{name}` ({} of the measurements' size, \
                     against a run at a hundredth of the tolerance) is {:.0} % of its residuals: \
                     they are not noise alone, so the fitted values are as exact as the \
                     integration and the standard errors understate how far off they may be",
                    crate::report::format_value(error),
                    100.0 * share.min(1e4)
                ),
            )
            .help(format!(
                "fit again with a smaller --rtol (this run's is {})",
                crate::report::format_value(run.trajectory.settings.rtol)
            )),
        );
    }
    let points = data.count();
    if points <= unknowns.len() {
        warnings.push(
            Diagnostic::warning(
                code::FIT,
                format!(
                    "{points} measured values for {} parameters: no standard errors",
                    unknowns.len()
                ),
            )
            .help("measure more points than there are parameters"),
        );
    }
    Ok(Fit {
        unknowns: unknowns.to_vec(),
        fitted,
        run: run.trajectory,
        rms,
        points,
        warnings,
    })
}

/// The root mean square of `e(i, value)` over the measured values (those not NaN) of a
/// column, `i` being each one's index among the measurements.
fn measured_rms(values: &[f64], e: impl Fn(usize, f64) -> f64) -> f64 {
    let (sum, count) = values.iter().enumerate().filter(|(_, v)| !v.is_nan()).fold(
        (0.0, 0usize),
        |(sum, count), (i, &v)| {
            let e = e(i, v);
            (sum + e * e, count + 1)
        },
    );
    (sum / count.max(1) as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y = a·exp(b·t) through exact points: the fit finds a and b from far away, with
    /// standard errors of zero size (no residual).
    #[test]
    fn finds_an_exponential_from_exact_points() {
        let ts: Vec<f64> = (0..20).map(|i| i as f64 * 0.1).collect();
        let data: Vec<f64> = ts.iter().map(|t| 2.0 * (-1.5 * t).exp()).collect();
        let unknowns = [
            Unknown {
                name: "a".into(),
                start: 1.0,
                low: 0.0,
                high: 10.0,
            },
            Unknown {
                name: "b".into(),
                start: 0.0,
                low: -10.0,
                high: 10.0,
            },
        ];
        let fit = levenberg_marquardt(&unknowns, |p| {
            let r = ts
                .iter()
                .zip(&data)
                .map(|(t, d)| p[0] * (p[1] * t).exp() - d)
                .collect();
            let j = ts
                .iter()
                .map(|t| vec![(p[1] * t).exp(), p[0] * t * (p[1] * t).exp()])
                .collect();
            Ok::<_, ()>((r, j))
        })
        .expect("a fit");
        assert!(fit.converged);
        assert!((fit.values[0] - 2.0).abs() < 1e-9, "{:?}", fit.values);
        assert!((fit.values[1] + 1.5).abs() < 1e-9, "{:?}", fit.values);
        assert!(fit.standard_errors.iter().all(|s| *s < 1e-6));
    }

    #[test]
    fn reads_measurements_and_refuses_bad_files() {
        let columns = vec!["x".to_string(), "velocity".to_string()];
        let m = Measurements::parse("m.csv", "time,x,other\n0,1,5\n0.5,,6\n1,2,7\n", &columns)
            .expect("measurements");
        assert_eq!(m.times, [0.0, 0.5, 1.0]);
        assert_eq!(m.columns[0].0, 0);
        assert!(m.columns[0].2[1].is_nan());
        assert_eq!(m.ignored, ["other"]);
        assert_eq!(m.count(), 2);
        for (text, says) in [
            ("", "empty"),
            ("t,x\n0,1\n", "no `time` column"),
            ("time,velocty\n0,1\n", "did you mean `velocity`?"),
            ("time,zzz\n0,1\n", "the run's columns are x, velocity"),
            ("time,x\n0,1\n0,2\n", "not after the one before"),
            ("time,x\n0,1\n1,abc\n", "not a finite number"),
            ("time,x\n0,1,2\n", "3 cells"),
            ("time,x\n", "no rows"),
        ] {
            let e = Measurements::parse("m.csv", text, &columns).expect_err(text);
            let said = format!("{} {}", e.message, e.help.unwrap_or_default());
            assert!(said.contains(says), "{text:?}: {said}");
            assert_eq!(e.code, code::BAD_DATA);
        }
    }
}
