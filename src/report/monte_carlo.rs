//! Random runs together: each summary's mean, spread and percentiles, how often each
//! limit held, and the summaries' histograms.

use super::format_value;
use crate::study::{spread, Plan, SweepRow};
use plotters::prelude::*;

/// Each summary's values over the runs that succeeded.
fn columns(plan: &Plan, rows: &[SweepRow]) -> Vec<Vec<f64>> {
    (0..plan.wanted.len())
        .map(|k| {
            rows.iter()
                .filter_map(|r| r.outcome.as_ref().ok().map(|s| s.values[k]))
                .collect()
        })
        .collect()
}

/// The table: a line per summary (runs, mean, sd, 5th, 50th and 95th percentiles), then
/// the fraction of runs in which each limit held.
pub fn monte_carlo_text(plan: &Plan, rows: &[SweepRow], limits: &[String]) -> String {
    let done: Vec<&SweepRow> = rows.iter().filter(|r| r.outcome.is_ok()).collect();
    let width = plan
        .wanted
        .iter()
        .map(|w| w.label.len())
        .max()
        .unwrap_or(7)
        .max(7);
    let mut out = format!(
        "{} random runs (seed {}), {} failed\n\n{:width$}  {:>7}  {:>16}  {:>16}  {:>16}  {:>16}  {:>16}\n",
        rows.len(),
        plan.seed,
        rows.len() - done.len(),
        "summary",
        "runs",
        "mean",
        "sd",
        "p5",
        "p50",
        "p95"
    );
    for (w, values) in plan.wanted.iter().zip(columns(plan, rows)) {
        if let Some(s) = spread(&values) {
            out.push_str(&format!(
                "{:width$}  {:>7}  {:>16}  {:>16}  {:>16}  {:>16}  {:>16}\n",
                w.label,
                s.count,
                format_value(s.mean),
                format_value(s.sd),
                format_value(s.p5),
                format_value(s.p50),
                format_value(s.p95)
            ));
        }
    }
    if !limits.is_empty() && !done.is_empty() {
        let width = limits
            .iter()
            .map(|l| l.chars().count())
            .max()
            .unwrap_or(5)
            .max(5);
        out.push_str(&format!("\n{:width$}  {:>9}\n", "limit", "held in"));
        for (k, l) in limits.iter().enumerate() {
            let held = done
                .iter()
                .filter(|r| {
                    r.outcome
                        .as_ref()
                        .is_ok_and(|s| s.limits[k].failed.is_none())
                })
                .count();
            let share = 100.0 * held as f64 / done.len() as f64;
            out.push_str(&format!("{l:width$}  {share:>8.1}%\n"));
        }
    }
    out
}

/// A histogram for each summary, stacked, as SVG.
pub fn histograms_svg(plan: &Plan, rows: &[SweepRow], title: &str) -> Result<String, String> {
    const BINS: usize = 30;
    let columns = columns(plan, rows);
    let panels = plan.wanted.len().max(1);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (900, 40 + 240 * panels as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(
                &format!("{title}: {} random runs", rows.len()),
                ("sans-serif", 22),
            )
            .map_err(|e| e.to_string())?;
        for ((area, w), values) in root
            .split_evenly((panels, 1))
            .iter()
            .zip(&plan.wanted)
            .zip(&columns)
        {
            let Some(s) = spread(values) else { continue };
            let finite: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
            let (lo, hi) = finite
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            let width = if hi > lo {
                (hi - lo) / BINS as f64
            } else {
                lo.abs().max(1.0) / BINS as f64
            };
            let mut counts = [0u32; BINS];
            for v in &finite {
                let bin = (((v - lo) / width) as usize).min(BINS - 1);
                counts[bin] += 1;
            }
            let top = counts.iter().copied().max().unwrap_or(1);
            let caption = format!(
                "{}: mean {}, p5 {}, p95 {}",
                w.label,
                super::plot::tick(s.mean),
                super::plot::tick(s.p5),
                super::plot::tick(s.p95)
            );
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(24)
                .x_label_area_size(36)
                .y_label_area_size(60)
                .caption(caption, ("sans-serif", 16))
                .build_cartesian_2d(lo..(lo + width * BINS as f64), 0u32..(top + top / 10 + 1))
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc(w.label.as_str())
                .y_desc("runs")
                .x_label_formatter(&|v| super::plot::tick(*v))
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(counts.iter().enumerate().map(|(b, &c)| {
                    let x0 = lo + b as f64 * width;
                    Rectangle::new([(x0, 0), (x0 + width, c)], RGBColor(31, 119, 180).filled())
                }))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
