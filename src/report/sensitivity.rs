//! The sensitivities of a run's summaries, as text and JSON.

use super::format_value;
use super::summary::json_number;
use serde_json::{json, Value};

/// A summary (`max:E4`), its value, and for each parameter its name, value and the
/// summary's derivative by it.
pub struct SummarySensitivity {
    pub label: String,
    pub value: f64,
    pub by: Vec<(String, f64, f64)>,
}

/// `∂ln S/∂ln p`: the relative change of the summary for a relative change of the
/// parameter (not a number where the summary is zero).
fn relative(s: &SummarySensitivity, p: f64, d: f64) -> f64 {
    d * p / s.value
}

pub fn sensitivity_text(rows: &[SummarySensitivity]) -> String {
    let width = rows.iter().map(|s| s.label.len()).max().unwrap_or(7).max(7);
    let pwidth = rows
        .iter()
        .flat_map(|s| s.by.iter().map(|b| b.0.len()))
        .max()
        .unwrap_or(9)
        .max(9);
    let mut out = format!(
        "{:width$}  {:>16}  {:pwidth$}  {:>16}  {:>12}\n",
        "summary", "value", "parameter", "d/dp", "dln/dlnp"
    );
    for s in rows {
        for (i, (name, p, d)) in s.by.iter().enumerate() {
            let (label, value) = if i == 0 {
                (s.label.as_str(), format_value(s.value))
            } else {
                ("", String::new())
            };
            out += &format!(
                "{label:width$}  {value:>16}  {name:pwidth$}  {:>16}  {:>12}\n",
                format_value(*d),
                format!("{:.4}", relative(s, *p, *d))
            );
        }
    }
    out
}

pub fn sensitivity_json(rows: &[SummarySensitivity]) -> Value {
    Value::Array(
        rows.iter()
            .map(|s| {
                json!({
                    "summary": s.label,
                    "value": json_number(s.value),
                    "sensitivities": s.by.iter().map(|(name, p, d)| json!({
                        "parameter": name,
                        "value": json_number(*p),
                        "derivative": json_number(*d),
                        "relative": json_number(relative(s, *p, *d)),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect(),
    )
}
