//! What the command line says about a model and a run in one glance: the one-line summary
//! of `bgl check`, the solver report of `-v`, the step response's CSV.

use crate::pipeline::{Analysis, Trajectory};
use crate::report::format_value;
use crate::symbolic::format_number;

/// `LandingGear: 8 elements, 5 junctions, 12 bonds, 4 states (C2.q, I5.p, …)`, and how
/// many junctions simplification took out when it took any. A long list of states is
/// cut short.
pub fn model_summary(a: &Analysis) -> String {
    const SHOWN: usize = 12;
    let g = &a.model.graph;
    let all = &a.equations.states;
    let mut states: Vec<&str> = all
        .iter()
        .take(SHOWN)
        .map(|s| a.equations.symbols.name(s.sym))
        .collect();
    if all.len() > SHOWN {
        states.push("…");
    }
    let count = |n: usize, what: &str| format!("{n} {what}{}", if n == 1 { "" } else { "s" });
    let simplified = match a.model.simplified {
        0 => String::new(),
        n => format!("; {} simplified away", count(n, "junction")),
    };
    let listed = if states.is_empty() {
        String::new()
    } else {
        format!(" ({})", states.join(", "))
    };
    format!(
        "{}: {}, {}, {}, {}{listed}{simplified}",
        a.model.name,
        count(g.element_count(), "element"),
        count(g.graph.node_count() - g.element_count(), "junction"),
        count(g.bond_count(), "bond"),
        count(all.len(), "state"),
    )
}

/// What `-v` prints: settings, solver counters, every event and the stop.
pub fn run_report(a: &Analysis, t: &Trajectory) -> String {
    let s = t.stats;
    let atol = if t.settings.scaled_atol {
        format!(
            "atol rtol·max|x| (at least {})",
            format_number(t.settings.atol)
        )
    } else {
        format!("atol {}", format_number(t.settings.atol))
    };
    let head = format!(
        "{}: {} states, t = {} … {}",
        a.model.name,
        a.equations.states.len(),
        format_number(t.settings.start),
        format_number(t.settings.stop),
    );
    let mut out = if t.solver == crate::solve::NOTHING_TO_INTEGRATE {
        // The clock's steps are no integration: only where the outputs were evaluated.
        format!(
            "{head}: nothing to integrate, the outputs are evaluated at each output time and event; {} events\n",
            t.events.len()
        )
    } else {
        format!(
            "{head}, rtol {}, {atol}, {:?}, {}; {} steps, {} rhs evaluations, {} Jacobians, {} events\n",
            format_number(t.settings.rtol),
            t.settings.method,
            t.solver,
            s.steps,
            s.rhs_evals,
            s.jacobian_evals,
            t.events.len()
        )
    };
    for e in &t.events {
        out.push_str(&format!(
            "  event at t = {}: `{}` becomes {}\n",
            format_value(e.time),
            e.relation,
            e.value
        ));
    }
    if let Some(stop) = t.stopped {
        out.push_str(&format!(
            "  stopped at t = {} by `stop when`\n",
            format_value(stop)
        ));
    }
    out
}

/// `time,<output>` then a row per point of a step response.
pub fn step_csv(output: &str, rows: &[(f64, f64)]) -> String {
    let mut csv = format!("time,{output}\n");
    for (t, y) in rows {
        csv.push_str(&format!("{},{}\n", format_value(*t), format_value(*y)));
    }
    csv
}
