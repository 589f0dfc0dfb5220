use crate::model::Model;
use crate::pipeline::Trajectory;
use plotters::prelude::*;
use std::collections::HashMap;

/// The most panels drawn; a larger model draws its first ones.
const MAX_PANELS: usize = 12;

/// Colours that stand apart on white (Tableau's ten, less its grey and olive).
pub(crate) const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// The unit of each output and state whose documentation string gives one in brackets,
/// as Modelica's and the seed's models write them: `"pendant tension [lb]"`.
pub fn column_units(model: &Model) -> HashMap<String, String> {
    let outputs = model.outputs.iter().map(|o| (&o.name, &o.doc));
    let states = model.aux_states.iter().map(|s| (&s.name, &s.doc));
    outputs
        .chain(states)
        .filter_map(|(name, doc)| Some((name.clone(), unit(doc.as_deref()?)?)))
        .collect()
}

/// The last bracketed word of a documentation string.
pub(crate) fn unit(doc: &str) -> Option<String> {
    let open = doc.rfind('[')?;
    let close = open + doc[open..].find(']')?;
    let unit = doc[open + 1..close].trim();
    (!unit.is_empty()).then(|| unit.to_string())
}

/// The panels of columns against time, stacked, as SVG: each panel a list of column
/// indices, its lines in distinct colours with a legend when there are several, and the
/// axis labelled with the unit when its columns share one.
pub fn trajectory_svg(
    t: &Trajectory,
    title: &str,
    panels: &[Vec<usize>],
    units: &HashMap<String, String>,
) -> Result<String, String> {
    let panels = &panels[..panels.len().min(MAX_PANELS)];
    let mut svg = String::new();
    {
        let height = 40 + 240 * panels.len().max(1) as u32;
        let root = SVGBackend::with_string(&mut svg, (WIDTH, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let (t0, t1) = (
            t.times.first().copied().unwrap_or(0.0),
            t.times.last().copied().unwrap_or(1.0),
        );
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (area, columns) in areas.iter().zip(panels) {
            let unit_of = |i: usize| units.get(&t.names[i]).map(String::as_str);
            let shared =
                unit_of(columns[0]).filter(|u| columns.iter().all(|&i| unit_of(i) == Some(u)));
            let (lo, hi) = columns
                .iter()
                .flat_map(|&i| t.rows.iter().map(move |r| r[i]))
                .filter(|y| y.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                    (a.min(y), b.max(y))
                });
            let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 0.0) };
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                lo.abs().max(1.0) * 0.05
            };
            let caption: Vec<&str> = columns.iter().map(|&i| t.names[i].as_str()).collect();
            let caption = match shared {
                Some(u) => format!("{} [{u}]", caption.join(", ")),
                None => caption.join(", "),
            };
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(24)
                .x_label_area_size(36)
                .y_label_area_size(84)
                .caption(caption, ("sans-serif", 16))
                .build_cartesian_2d(t0..t1.max(t0 + f64::EPSILON), (lo - pad)..(hi + pad))
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("time")
                .y_desc(shared.unwrap_or(""))
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| e.to_string())?;
            for (k, &i) in columns.iter().enumerate() {
                let colour = COLOURS[k % COLOURS.len()];
                let label = match (shared, unit_of(i)) {
                    (None, Some(u)) => format!("{} [{u}]", t.names[i]),
                    _ => t.names[i].clone(),
                };
                // A value not measured (a fit's measurements) is left out.
                let points = t
                    .times
                    .iter()
                    .zip(&t.rows)
                    .map(|(&x, r)| (x, r[i]))
                    .filter(|(_, y)| y.is_finite());
                let points = decimated(points, |x| chart.backend_coord(&(x, 0.0)).0);
                chart
                    .draw_series(LineSeries::new(points, colour.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(label)
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                    });
            }
            if columns.len() > 1 {
                legend(&mut chart)?;
            }
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The width of a trajectory's picture, in pixels.
const WIDTH: u32 = 900;

/// The points of a line as drawn, `column` giving each point's column of pixels: in
/// each column the first, the lowest, the highest and the last (in their order), which
/// draw the same pixels as every point does, so that a million-row run is a picture of a
/// few thousand points rather than one as large as its CSV.
pub(crate) fn decimated(
    points: impl Iterator<Item = (f64, f64)>,
    column: impl Fn(f64) -> i32,
) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    // The current column and its points: first, lowest, highest, last, by their index.
    type Kept = [(usize, (f64, f64)); 4];
    let mut current: Option<(i32, Kept)> = None;
    let flush = |mut kept: Kept, out: &mut Vec<(f64, f64)>| {
        kept.sort_by_key(|(k, _)| *k);
        for (j, (k, p)) in kept.iter().enumerate() {
            if j == 0 || *k != kept[j - 1].0 {
                out.push(*p);
            }
        }
    };
    for (k, p) in points.enumerate() {
        let c = column(p.0);
        match &mut current {
            Some((cc, kept)) if *cc == c => {
                if p.1 < kept[1].1 .1 {
                    kept[1] = (k, p);
                }
                if p.1 > kept[2].1 .1 {
                    kept[2] = (k, p);
                }
                kept[3] = (k, p);
            }
            _ => {
                if let Some((_, kept)) = current.take() {
                    flush(kept, &mut out);
                }
                current = Some((c, [(k, p); 4]));
            }
        }
    }
    if let Some((_, kept)) = current {
        flush(kept, &mut out);
    }
    out
}

/// The series' labels in a box at the upper right, over a white that lets the grid show.
pub(crate) fn legend<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<
        'a,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
) -> Result<(), String> {
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(200, 200, 200))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| e.to_string())
}

/// A tick's label as a person writes it: `0.018`, `2500`, `-1.5`, and `1.2e-7` only
/// for the very small and the very large; four significant digits at most.
pub(crate) fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 || !v.is_finite() {
        return if v.is_finite() {
            "0".into()
        } else {
            v.to_string()
        };
    }
    let trim = |s: String| {
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    };
    if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        trim(format!("{v:.decimals$}"))
    } else {
        let text = format!("{v:.3e}");
        match text.split_once('e') {
            Some((m, e)) => format!("{}e{e}", trim(m.to_string())),
            None => text,
        }
    }
}

/// Which value of a Bode point a panel shows.
type Series = fn(&crate::analysis::BodePoint) -> f64;

/// Magnitude and phase against log frequency, as SVG.
pub fn bode_svg(points: &[crate::analysis::BodePoint], title: &str) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let (w0, w1) = (
            points.first().map_or(0.1, |p| p.omega),
            points.last().map_or(10.0, |p| p.omega),
        );
        let panels: [(&str, Series); 2] = [
            ("magnitude [dB]", |p| p.magnitude_db),
            ("phase [deg]", |p| p.phase_deg),
        ];
        for (i, (area, (label, get))) in root.split_evenly((2, 1)).iter().zip(panels).enumerate() {
            let ys: Vec<f64> = points.iter().map(get).filter(|v| v.is_finite()).collect();
            let (lo, hi) = ys
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                    (a.min(*y), b.max(*y))
                });
            let (lo, hi) = if lo.is_finite() && hi > lo {
                (lo, hi)
            } else {
                (lo.min(0.0) - 1.0, hi.max(0.0) + 1.0)
            };
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(24)
                .x_label_area_size(30)
                .y_label_area_size(70)
                .caption(label, ("sans-serif", 16))
                .build_cartesian_2d((w0..w1).log_scale(), lo..hi)
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("omega [rad/s]")
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(LineSeries::new(
                    points
                        .iter()
                        .map(|p| (p.omega, get(p)))
                        .filter(|(_, y)| y.is_finite()),
                    COLOURS[i].stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::{decimated, tick};

    /// A signal far faster than the pixels (100,000 points, 700 columns) is drawn by at
    /// most four points a column that are points of it, in their order, with each
    /// column's first, last, lowest and highest value: the pixels every point draws.
    #[test]
    fn a_decimated_line_keeps_each_columns_first_last_and_extremes() {
        let n = 100_000;
        let points: Vec<(f64, f64)> = (0..n)
            .map(|k| {
                let t = k as f64 / n as f64;
                (t, (3e3 * t).sin() + (1.7e4 * t).cos() * 0.3)
            })
            .collect();
        let column = |x: f64| (x * 700.0).round() as i32;
        let kept = decimated(points.iter().copied(), column);
        assert!(kept.len() <= 4 * 701, "{}", kept.len());
        let mut at = 0;
        for p in &kept {
            at += points[at..]
                .iter()
                .position(|q| q == p)
                .expect("a point, in order");
        }
        // Each column's first, last, lowest and highest value.
        let extremes = |ps: &[(f64, f64)]| {
            let mut e = vec![None::<(f64, f64, f64, f64)>; 701];
            for &(x, y) in ps {
                let c = &mut e[column(x) as usize];
                *c = Some(match *c {
                    None => (y, y, y, y),
                    Some((first, _, lo, hi)) => (first, y, lo.min(y), hi.max(y)),
                });
            }
            e
        };
        assert_eq!(extremes(&points), extremes(&kept));
    }

    #[test]
    fn ticks_read_as_people_write_them() {
        for (v, label) in [
            (0.018, "0.018"),
            (0.0, "0"),
            (2500.0, "2500"),
            (-1.5, "-1.5"),
            (1.2e-7, "1.2e-7"),
            (3.0e6, "3e6"),
            (0.1 + 0.2, "0.3"),
            (99999.0, "99999"),
        ] {
            assert_eq!(tick(v), label, "{v}");
        }
    }
}
