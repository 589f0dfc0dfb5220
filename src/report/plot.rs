use crate::pipeline::Trajectory;
use plotters::prelude::*;

/// The most columns drawn; a larger model draws its first ones.
const MAX_PANELS: usize = 12;

/// One panel per column against time, stacked, as SVG.
pub fn trajectory_svg(t: &Trajectory, title: &str) -> Result<String, String> {
    let panels = t.names.len().clamp(1, MAX_PANELS);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (900, 40 + 220 * panels as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| e.to_string())?;
        let (t0, t1) = (
            t.times.first().copied().unwrap_or(0.0),
            t.times.last().copied().unwrap_or(1.0),
        );
        for (i, area) in root.split_evenly((panels, 1)).iter().enumerate() {
            let Some(name) = t.names.get(i) else { break };
            let ys: Vec<f64> = t.rows.iter().map(|r| r[i]).collect();
            let (lo, hi) = ys
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                    (a.min(*y), b.max(*y))
                });
            let pad = if hi > lo {
                0.05 * (hi - lo)
            } else {
                lo.abs().max(1.0) * 0.05
            };
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(24)
                .x_label_area_size(30)
                .y_label_area_size(80)
                .caption(name, ("sans-serif", 16))
                .build_cartesian_2d(t0..t1.max(t0 + f64::EPSILON), (lo - pad)..(hi + pad))
                .map_err(|e| e.to_string())?;
            chart
                .configure_mesh()
                .x_desc("time")
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .draw()
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(LineSeries::new(
                    t.times.iter().copied().zip(ys),
                    &Palette99::pick(i),
                ))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// A tick's label as a person writes it: `0.018`, `2500`, `-1.5`, and `1.2e-7` only
/// for the very small and the very large; four significant digits at most.
fn tick(v: f64) -> String {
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
                    &Palette99::pick(i),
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
