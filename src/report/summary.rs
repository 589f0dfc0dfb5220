use crate::pipeline::{LimitVerdict, Trajectory};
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

/// Each column's summary, gathered row by row as a run streams.
#[derive(Clone, Debug)]
pub struct Summary {
    columns: Vec<ColumnSummary>,
}

impl Summary {
    pub fn new(columns: usize) -> Summary {
        Summary {
            columns: vec![
                ColumnSummary {
                    last: f64::NAN,
                    min: f64::INFINITY,
                    t_min: f64::NAN,
                    max: f64::NEG_INFINITY,
                    t_max: f64::NAN,
                };
                columns
            ],
        }
    }

    pub fn add(&mut self, time: f64, row: &[f64]) {
        for (s, &v) in self.columns.iter_mut().zip(row) {
            s.last = v;
            if v < s.min {
                (s.min, s.t_min) = (v, time);
            }
            if v > s.max {
                (s.max, s.t_max) = (v, time);
            }
        }
    }

    pub fn columns(&self) -> &[ColumnSummary] {
        &self.columns
    }

    /// The summaries by column name.
    pub fn named(&self, names: &[String]) -> Vec<(String, ColumnSummary)> {
        names
            .iter()
            .cloned()
            .zip(self.columns.iter().copied())
            .collect()
    }
}

pub fn summarise(t: &Trajectory) -> Vec<(String, ColumnSummary)> {
    let mut s = Summary::new(t.names.len());
    for (time, row) in t.times.iter().zip(&t.rows) {
        s.add(*time, row);
    }
    s.named(&t.names)
}

/// A table: one row per column.
pub fn summary_text(rows: &[(String, ColumnSummary)]) -> String {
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

/// The limits (`assert`) of a run, a line each: held or failed, when first, and the
/// worst margin with its time. Empty for a model without limits.
pub fn limits_text(limits: &[LimitVerdict]) -> String {
    if limits.is_empty() {
        return String::new();
    }
    let described: Vec<String> = limits.iter().map(described).collect();
    let width = described
        .iter()
        .map(|d| d.chars().count())
        .max()
        .unwrap_or(5)
        .max(5);
    let mut out = format!(
        "\n{:width$}  {:>7}  {:>16}  {:>16}  {:>10}\n",
        "limit", "verdict", "first failed", "worst margin", "at"
    );
    for (l, d) in limits.iter().zip(&described) {
        let (verdict, first) = match l.failed {
            Some(t) => ("FAILED", format_value(t)),
            None => ("held", "-".to_string()),
        };
        out.push_str(&format!(
            "{d:width$}  {verdict:>7}  {first:>16}  {:>16}  {:>10}\n",
            format_value(l.worst),
            format_value(l.worst_time)
        ));
    }
    out
}

/// `E4 < 45000 (pendant working limit [lb])`
fn described(l: &LimitVerdict) -> String {
    match &l.message {
        Some(m) => format!("{} ({m})", l.condition),
        None => l.condition.clone(),
    }
}

/// The limits as JSON: `[{"condition", "message", "held", "failed_at", "worst_margin",
/// "worst_at"}, …]`.
pub fn limits_json(limits: &[LimitVerdict]) -> Value {
    Value::Array(
        limits
            .iter()
            .map(|l| {
                json!({
                    "condition": l.condition,
                    "message": l.message,
                    "held": l.failed.is_none(),
                    "failed_at": l.failed,
                    "worst_margin": json_number(l.worst),
                    "worst_at": json_number(l.worst_time),
                })
            })
            .collect(),
    )
}

/// JSON has no NaN or infinity: `null` for them.
pub fn json_number(v: f64) -> Value {
    if v.is_finite() {
        json!(v)
    } else {
        Value::Null
    }
}

/// `{"NAME": {"final", "min", "t_min", "max", "t_max"}, …}`
pub fn summary_json(rows: &[(String, ColumnSummary)]) -> Value {
    let mut map = Map::new();
    for (name, s) in rows {
        map.insert(name.clone(), json!({"final": s.last, "min": s.min, "t_min": s.t_min, "max": s.max, "t_max": s.t_max}));
    }
    Value::Object(map)
}
