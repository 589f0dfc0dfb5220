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
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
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
                chart
                    .draw_series(LineSeries::new(
                        // A value not measured (a fit's measurements) is left out.
                        t.times
                            .iter()
                            .zip(&t.rows)
                            .map(|(&x, r)| (x, r[i]))
                            .filter(|(_, y)| y.is_finite()),
                        colour.stroke_width(2),
                    ))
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
    use super::tick;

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
