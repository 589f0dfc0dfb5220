use crate::equations::naming_of;
use crate::equations::{LoopSolution, SolvedLoop, StateKind, Style};
use crate::model::SymKind;
use crate::pipeline::Analysis;
use crate::symbolic::{Expr, Printer, Sym};
use serde_json::{json, Map, Value};

/// The elements on a loop, by name.
pub fn loop_elements<'a>(a: &'a Analysis, l: &SolvedLoop) -> Vec<&'a str> {
    let g = &a.model.graph;
    l.nodes
        .iter()
        .filter(|n| g.node(**n).element().is_some())
        .map(|n| g.node(*n).name.as_str())
        .collect()
}

/// How a loop is solved, in words.
pub fn loop_solution(s: LoopSolution) -> &'static str {
    match s {
        LoopSolution::Symbolic => "solved symbolically",
        LoopSolution::Algebraic => "kept as algebraic equations for IDA",
    }
}

/// The right-hand sides in a style: laws substituted for `Element`, kept for `Campg`.
fn rhs(a: &Analysis, style: Style) -> Vec<Expr> {
    match style {
        Style::Element => a.equations.rhs_full.clone(),
        Style::Campg => a.equations.rhs.clone(),
    }
}

/// One line per state: `der(I5.p) = …` or, CAMP-G style, `dP5 = …`.
pub fn equations_text(a: &Analysis, style: Style) -> String {
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, style, s);
    let printer = Printer::new(&name);
    let mut out = String::new();
    for (st, r) in a.equations.states.iter().zip(rhs(a, style)) {
        out.push_str(&format!(
            "{} = {}\n",
            crate::equations::derivative_name(&name(st.sym), style),
            printer.print(&r)
        ));
    }
    for (o, e) in a.model.outputs.iter().zip(&a.equations.outputs) {
        out.push_str(&format!("output {} = {}\n", o.name, printer.print(e)));
    }
    for alg in &a.equations.algebraic {
        let residual = if style == Style::Campg {
            &alg.residual_kept
        } else {
            &alg.residual
        };
        out.push_str(&format!(
            "0 = {}    (algebraic, solves {})\n",
            printer.print(residual),
            name(alg.sym)
        ));
    }
    for (_, s, e) in &a.equations.dependent {
        out.push_str(&format!(
            "// {} = {}: derivative causality, eliminated\n",
            name(*s),
            printer.print(e)
        ));
    }
    for l in &a.equations.loops {
        out.push_str(&format!(
            "// algebraic loop through {}: {}\n",
            loop_elements(a, l).join(", "),
            loop_solution(l.solution)
        ));
    }
    out
}

/// `{"states", "equations", "parameters", "inputs"}`; see docs/language.md.
pub fn equations_json(a: &Analysis, style: Style, values: &[f64]) -> Value {
    let symbols = &a.equations.symbols;
    let name = |s: Sym| naming_of(&a.model, symbols, style, s);
    let printer = Printer::new(&name);
    let rhs = rhs(a, style);
    let states: Vec<Value> = a
        .equations
        .states
        .iter()
        .map(|s| {
            json!({
                "name": name(s.sym),
                "element": s.node.map_or_else(|| symbols.name(s.sym).to_string(), |n| a.model.graph.node(n).name.clone()),
                "kind": match s.kind {
                    StateKind::Momentum => "momentum",
                    StateKind::Displacement => "displacement",
                    StateKind::Declared => "declared",
                },
            })
        })
        .collect();
    let equations: Vec<Value> = a
        .equations
        .states
        .iter()
        .zip(&rhs)
        .map(|(s, r)| json!({"state": name(s.sym), "rhs": printer.print(r)}))
        .collect();
    // The value of every free name that is constant; sources that vary go to `inputs`.
    let law_value = |s: Sym| a.equations.laws.get(&s).cloned();
    let mut parameters = Map::new();
    // Every expression written out: right-hand sides, residuals, outputs and inputs.
    let residuals = a.equations.algebraic.iter().map(|alg| {
        if style == Style::Campg {
            &alg.residual_kept
        } else {
            &alg.residual
        }
    });
    let input_laws: Vec<Expr> = a.equations.laws.values().cloned().collect();
    let mut free: Vec<Sym> = rhs
        .iter()
        .chain(residuals)
        .chain(&a.equations.outputs)
        .chain(&input_laws)
        .flat_map(|r| r.symbols())
        .collect();
    free.sort();
    free.dedup();
    for s in free {
        let value = match symbols.kind(s) {
            SymKind::Parameter(_) | SymKind::Constant(_) => Some(values[s.0 as usize]),
            SymKind::Modulus(_) | SymKind::Source(_) => law_value(s)
                .filter(|e| !e.depends_on(a.model.time))
                .map(|e| e.eval(values)),
            _ => None,
        };
        if let Some(v) = value {
            parameters.insert(name(s), json!(v));
        }
    }
    let element_name = |s: Sym| symbols.name(s).to_string();
    let element_printer = Printer::new(&element_name);
    let inputs: Vec<Value> = (0..symbols.len() as u32)
        .map(Sym)
        .filter(|s| matches!(symbols.kind(*s), SymKind::Source(_)))
        .map(|s| {
            let SymKind::Source(n) = symbols.kind(s) else {
                unreachable!("filtered to sources")
            };
            let node = a.model.graph.node(n);
            let law = law_value(s).unwrap_or_else(Expr::zero);
            json!({
                "name": name(s),
                "element": node.name,
                "kind": node.kind_name(),
                "expr": element_printer.print(&law),
                "constant": !law.depends_on(a.model.time),
            })
        })
        .collect();
    let outputs: Vec<Value> = a
        .model
        .outputs
        .iter()
        .zip(&a.equations.outputs)
        .map(|(o, e)| json!({"name": o.name, "expr": printer.print(e)}))
        .collect();
    let algebraic: Vec<Value> = a
        .equations
        .algebraic
        .iter()
        .map(|alg| {
            let residual = if style == Style::Campg {
                &alg.residual_kept
            } else {
                &alg.residual
            };
            json!({"solves": name(alg.sym), "residual": printer.print(residual)})
        })
        .collect();
    json!({
        "states": states,
        "equations": equations,
        "algebraic": algebraic,
        "outputs": outputs,
        "parameters": parameters,
        "inputs": inputs,
    })
}
