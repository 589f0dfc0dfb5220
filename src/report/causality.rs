use crate::causality::{derivative_cause, StorageCausality};
use crate::equations::{naming_of, Style};
use crate::graph::End;
use crate::model::SymKind;
use crate::pipeline::Analysis;
use crate::report::equations::{loop_elements, loop_solution};
use crate::symbolic::{Printer, Sym};
use serde_json::{json, Value};

/// Every bond's stroke, every storage element's causality, the loops and the eliminated
/// states, as data.
pub fn causality_json(a: &Analysis) -> Value {
    let g = &a.model.graph;
    let bonds: Vec<Value> = g
        .bonds()
        .into_iter()
        .map(|b| {
            let stroke = a.causality.stroke(b);
            let name = |end: End| g.node(g.node_at(b, end)).name.clone();
            json!({
                "number": g.bond(b).number,
                "from": name(End::Tail),
                "to": name(End::Head),
                "stroke": name(stroke.at),
                "effort_by": name(stroke.at.other()),
                "flow_by": name(stroke.at),
            })
        })
        .collect();
    let storage: Vec<Value> = a
        .causality
        .storage
        .iter()
        .map(|(n, c)| {
            let mut v = json!({
                "element": g.node(*n).name,
                "causality": match c { StorageCausality::Integral => "integral", StorageCausality::Derivative => "derivative" },
            });
            if *c == StorageCausality::Derivative {
                v["cause"] = json!(derivative_cause(g, &a.causality, *n));
            }
            v
        })
        .collect();
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, Style::Element, s);
    let printer = Printer::new(&name);
    let loops: Vec<Value> = a
        .equations
        .loops
        .iter()
        .map(|l| {
            let mut bonds: Vec<u32> = l
                .symbols
                .iter()
                .filter_map(|s| match a.equations.symbols.kind(*s) {
                    SymKind::Effort(b) | SymKind::Flow(b) => Some(g.bond(b).number),
                    _ => None,
                })
                .collect();
            bonds.sort();
            bonds.dedup();
                        json!({"elements": loop_elements(a, l), "bonds": bonds, "solved": loop_solution(l.solution)})
        })
        .collect();
    let dependent: Vec<Value> = a
        .equations
        .dependent
        .iter()
        .map(|(n, s, e)| json!({"element": g.node(*n).name, "state": name(*s), "expr": printer.print(e), "solved": "eliminated"}))
        .collect();
    json!({"bonds": bonds, "storage": storage, "loops": loops, "dependent": dependent})
}

/// The same as text: one line per bond, then storage, loops and eliminated states.
pub fn causality_text(a: &Analysis) -> String {
    let v = causality_json(a);
    let mut out = String::new();
    let width = |key: &str| {
        v["bonds"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|b| b[key].as_str().unwrap_or("").len())
            .max()
            .unwrap_or(1)
    };
    let (wf, wt) = (width("from"), width("to"));
    let bonds = v["bonds"].as_array().into_iter().flatten();
    let number = |b: &Value| b["number"].as_u64().unwrap_or(0).to_string();
    let wn = bonds.clone().map(|b| number(b).len()).max().unwrap_or(1);
    for b in bonds {
        let text = |k: &str| b[k].as_str().unwrap_or("").to_string();
        out.push_str(&format!(
            "bond {:>wn$}: {:wf$} -> {:wt$}  stroke at {}: {} sets the effort, {} the flow\n",
            number(b),
            text("from"),
            text("to"),
            text("stroke"),
            text("effort_by"),
            text("flow_by"),
        ));
    }
    for s in v["storage"].as_array().into_iter().flatten() {
        let cause = s["cause"]
            .as_str()
            .map(|c| format!(" ({c})"))
            .unwrap_or_default();
        out.push_str(&format!(
            "storage {}: {} causality{cause}\n",
            s["element"].as_str().unwrap_or(""),
            s["causality"].as_str().unwrap_or("")
        ));
    }
    for l in v["loops"].as_array().into_iter().flatten() {
        out.push_str(&format!(
            "algebraic loop through {} (bonds {}): {}\n",
            join(&l["elements"]),
            join(&l["bonds"]),
            l["solved"].as_str().unwrap_or("")
        ));
    }
    for d in v["dependent"].as_array().into_iter().flatten() {
        out.push_str(&format!(
            "dependent state {} = {}: eliminated\n",
            d["state"].as_str().unwrap_or(""),
            d["expr"].as_str().unwrap_or("")
        ));
    }
    out
}

fn join(v: &Value) -> String {
    v.as_array()
        .into_iter()
        .flatten()
        .map(|x| x.as_str().map_or_else(|| x.to_string(), str::to_string))
        .collect::<Vec<_>>()
        .join(", ")
}
