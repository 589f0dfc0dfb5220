use crate::pipeline::Trajectory;
use crate::report::format_value;
use serde_json::{json, Map, Value};

/// Final value, minimum and maximum (with their times) of one column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColumnSummary {
    pub last: f64,
    pub min: f64,
    pub t_min: f64,
    pub max: f64,
    pub t_max: f64,
}

pub fn summarise(t: &Trajectory) -> Vec<(String, ColumnSummary)> {
    t.names
        .iter()
        .enumerate()
        .map(|(j, name)| {
            let mut s = ColumnSummary {
                last: f64::NAN,
                min: f64::INFINITY,
                t_min: f64::NAN,
                max: f64::NEG_INFINITY,
                t_max: f64::NAN,
            };
            for (time, row) in t.times.iter().zip(&t.rows) {
                let v = row[j];
                s.last = v;
                if v < s.min {
                    (s.min, s.t_min) = (v, *time);
                }
                if v > s.max {
                    (s.max, s.t_max) = (v, *time);
                }
            }
            (name.clone(), s)
        })
        .collect()
}

/// A table: one row per column of the trajectory.
pub fn summary_text(t: &Trajectory) -> String {
    let rows = summarise(t);
    let width = rows.iter().map(|(n, _)| n.len()).max().unwrap_or(4).max(4);
    let mut out = format!(
        "{:width$}  {:>16}  {:>16}  {:>10}  {:>16}  {:>10}\n",
        "name", "final", "min", "t_min", "max", "t_max"
    );
    for (name, s) in rows {
        out.push_str(&format!(
            "{name:width$}  {:>16}  {:>16}  {:>10}  {:>16}  {:>10}\n",
            format_value(s.last),
            format_value(s.min),
            format_value(s.t_min),
            format_value(s.max),
            format_value(s.t_max)
        ));
    }
    out
}

/// `{"NAME": {"final", "min", "t_min", "max", "t_max"}, …}`
pub fn summary_json(t: &Trajectory) -> Value {
    let mut map = Map::new();
    for (name, s) in summarise(t) {
        map.insert(name, json!({"final": s.last, "min": s.min, "t_min": s.t_min, "max": s.max, "t_max": s.t_max}));
    }
    Value::Object(map)
}
