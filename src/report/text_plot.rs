//! A small plot in characters, for a terminal: each column a letter, time across.

use super::format_value;

const WIDTH: usize = 64;
const HEIGHT: usize = 16;
const MARKS: &[u8] = b"*o+x#@%&";

/// `columns` (a name and a value per time) against `times`, on one set of axes.
pub fn text_plot(times: &[f64], columns: &[(&str, Vec<f64>)]) -> String {
    let finite = |v: &&f64| v.is_finite();
    let (lo, hi) = columns
        .iter()
        .flat_map(|(_, v)| v.iter().filter(finite))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (t0, t1) = match (times.first(), times.last()) {
        (Some(a), Some(b)) if b > a => (*a, *b),
        _ => return "nothing to plot: the run has fewer than two times\n".to_string(),
    };
    if lo > hi {
        return "nothing to plot: no finite values\n".to_string();
    }
    // A constant is drawn across the middle.
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 1.0, hi + 1.0)
    };
    let mut grid = vec![vec![b' '; WIDTH]; HEIGHT];
    for (k, (_, values)) in columns.iter().enumerate() {
        let mark = MARKS[k % MARKS.len()];
        for (t, v) in times.iter().zip(values).filter(|(_, v)| v.is_finite()) {
            let x = ((t - t0) / (t1 - t0) * (WIDTH - 1) as f64).round() as usize;
            let y = ((hi - v) / (hi - lo) * (HEIGHT - 1) as f64).round() as usize;
            grid[y.min(HEIGHT - 1)][x.min(WIDTH - 1)] = mark;
        }
    }
    let (top, bottom) = (format_value(hi), format_value(lo));
    let w = top.len().max(bottom.len());
    let mut out = String::new();
    for (i, row) in grid.iter().enumerate() {
        let axis = match i {
            0 => top.as_str(),
            i if i == HEIGHT - 1 => bottom.as_str(),
            _ => "",
        };
        out.push_str(&format!("{axis:>w$} |{}\n", String::from_utf8_lossy(row)));
    }
    let (a, b) = (format_value(t0), format_value(t1));
    out.push_str(&format!(
        "{} +{}\n{} {a}{}{b}\n",
        " ".repeat(w),
        "-".repeat(WIDTH),
        " ".repeat(w + 1),
        " ".repeat(WIDTH.saturating_sub(a.len() + b.len()))
    ));
    let legend: Vec<String> = columns
        .iter()
        .enumerate()
        .map(|(k, (n, _))| format!("{} {n}", MARKS[k % MARKS.len()] as char))
        .collect();
    out.push_str(&format!(
        "{} {}   (time)\n",
        " ".repeat(w),
        legend.join("   ")
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A ramp from 0 to 1 runs corner to corner, its ends labelled.
    #[test]
    fn a_ramp_runs_corner_to_corner() {
        let times: Vec<f64> = (0..=100).map(|i| i as f64 / 100.0).collect();
        let plot = text_plot(&times, &[("x", times.clone())]);
        let lines: Vec<&str> = plot.lines().collect();
        assert!(
            lines[0].starts_with("1 |") && lines[0].ends_with('*'),
            "{plot}"
        );
        assert!(lines[HEIGHT - 1].starts_with("0 |*"), "{plot}");
        assert!(
            lines[HEIGHT + 1].contains('0') && lines[HEIGHT + 1].ends_with('1'),
            "{plot}"
        );
        assert!(plot.contains("* x"));
    }
}
