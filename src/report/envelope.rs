//! A sweep over two parameters as a picture: each run a point of the grid, green where
//! every limit held and in the colour of the first limit that failed elsewhere, with the
//! boundary between the two drawn: the design question's answer at a glance.

use crate::study::{Plan, SweepRow};
use plotters::prelude::*;

use super::plot::COLOURS;

/// The plots' green for the runs that held, their other colours (red first) for the
/// limits that failed.
const HELD: RGBColor = COLOURS[2];
const FAILED: [RGBColor; 5] = [COLOURS[1], COLOURS[3], COLOURS[4], COLOURS[5], COLOURS[6]];
const ERROR: RGBColor = RGBColor(127, 127, 127);

/// What became of one run: every limit held, the first that failed, or the run failed.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Verdict {
    Held,
    Failed(usize),
    Error,
}

fn verdict(row: &SweepRow) -> Verdict {
    match &row.outcome {
        Err(_) => Verdict::Error,
        Ok(s) => match s.limits.iter().position(|l| l.failed.is_some()) {
            Some(k) => Verdict::Failed(k),
            None => Verdict::Held,
        },
    }
}

/// The envelope of the runs over the plan's axes `axes` (x, then y), as SVG.
pub fn envelope_svg(
    plan: &Plan,
    rows: &[SweepRow],
    limits: &[String],
    axes: [usize; 2],
    model: &crate::model::Model,
) -> Result<String, String> {
    let title = &model.name;
    // An axis is named after its parameter, with the unit its documentation gives.
    let label = |k: usize| {
        let name = &plan.axes[k].name;
        let doc = model
            .parameters
            .iter()
            .find(|p| &p.name == name)
            .and_then(|p| p.doc.as_deref());
        match doc.and_then(super::plot::unit) {
            Some(u) => format!("{name} [{u}]"),
            None => name.clone(),
        }
    };
    let (xs, ys) = (&plan.axes[axes[0]].values, &plan.axes[axes[1]].values);
    // Room above the grid for the legend.
    let span = |v: &[f64], above: f64| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            });
        let width = if hi > lo { hi - lo } else { lo.abs().max(1.0) };
        (lo - 0.06 * width)..(hi + above * width)
    };
    // Each run's cell in the grid, by the positions of its values.
    let at = |row: &SweepRow| {
        let i = xs.iter().position(|&x| x == row.point[axes[0]])?;
        let j = ys.iter().position(|&y| y == row.point[axes[1]])?;
        Some((i, j))
    };
    let mut grid = vec![vec![None; ys.len()]; xs.len()];
    for row in rows {
        if let Some((i, j)) = at(row) {
            grid[i][j] = Some(verdict(row));
        }
    }
    // Half-way to each neighbour, half a step beyond the ends.
    let edges = |v: &[f64], k: usize| {
        let below = if k > 0 {
            (v[k - 1] + v[k]) / 2.0
        } else if v.len() > 1 {
            v[0] - (v[1] - v[0]) / 2.0
        } else {
            v[0]
        };
        let n = v.len();
        let above = if k + 1 < n {
            (v[k] + v[k + 1]) / 2.0
        } else if n > 1 {
            v[n - 1] + (v[n - 1] - v[n - 2]) / 2.0
        } else {
            v[k]
        };
        (below, above)
    };
    let held = |c: Option<Verdict>| c == Some(Verdict::Held);
    let mut boundary: Vec<[(f64, f64); 2]> = Vec::new();
    for i in 0..xs.len() {
        for j in 0..ys.len() {
            if i + 1 < xs.len() && held(grid[i][j]) != held(grid[i + 1][j]) {
                let x = (xs[i] + xs[i + 1]) / 2.0;
                let (lo, hi) = edges(ys, j);
                boundary.push([(x, lo), (x, hi)]);
            }
            if j + 1 < ys.len() && held(grid[i][j]) != held(grid[i][j + 1]) {
                let y = (ys[j] + ys[j + 1]) / 2.0;
                let (lo, hi) = edges(xs, i);
                boundary.push([(lo, y), (hi, y)]);
            }
        }
    }
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let caption = format!("{title}: which limits held");
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 20))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(span(xs, 0.06), span(ys, 0.3))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(label(axes[0]))
            .y_desc(label(axes[1]))
            .x_label_formatter(&|v| super::plot::tick(*v))
            .y_label_formatter(&|v| super::plot::tick(*v))
            .light_line_style(RGBColor(240, 240, 240))
            .draw()
            .map_err(|e| e.to_string())?;
        let kinds: Vec<(Verdict, RGBColor, String)> =
            [(Verdict::Held, HELD, "every limit held".to_string())]
                .into_iter()
                .chain(limits.iter().enumerate().map(|(k, l)| {
                    (
                        Verdict::Failed(k),
                        FAILED[k % FAILED.len()],
                        format!("{l} failed"),
                    )
                }))
                .chain([(Verdict::Error, ERROR, "the run failed".to_string())])
                .collect();
        for (kind, colour, label) in kinds {
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| verdict(r) == kind)
                .map(|r| (r.point[axes[0]], r.point[axes[1]]))
                .collect();
            if points.is_empty() {
                continue;
            }
            chart
                .draw_series(
                    points
                        .into_iter()
                        .map(|p| Circle::new(p, 6, colour.filled())),
                )
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| Circle::new((x + 6, y), 5, colour.filled()));
        }
        if !boundary.is_empty() {
            chart
                .draw_series(
                    boundary
                        .into_iter()
                        .map(|s| PathElement::new(s.to_vec(), BLACK.stroke_width(2))),
                )
                .map_err(|e| e.to_string())?
                .label("boundary of the held region")
                .legend(|(x, y)| {
                    PathElement::new(vec![(x, y), (x + 14, y)], BLACK.stroke_width(2))
                });
        }
        super::plot::legend(&mut chart)?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
