use crate::equations::naming_of;
use crate::equations::{LoopSolution, SolvedLoop, StateKind, Style};
use crate::model::SymKind;
use crate::pipeline::Analysis;
use crate::symbolic::{sympy_id, Expr, Printer, Sym};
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
        Style::Campg => a.equations.rhs(),
    }
}

/// One line per state: `der(I5.p) = …` or, CAMP-G style, `dP5 = …`.
pub fn equations_text(a: &Analysis, style: Style) -> String {
    let name = |s: Sym| naming_of(&a.model, &a.equations.symbols, style, s);
    let printer = Printer::new(&name).tidied();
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

/// `{"states", "equations", "algebraic", "outputs", "parameters", "inputs",
/// "identifiers"}`; see docs/language.md. Every expression is given twice: as bgl prints
/// it, and (`"sympy"`) in identifiers that `sympy.sympify` reads as plain symbols.
pub fn equations_json(a: &Analysis, style: Style, values: &[f64]) -> Value {
    let symbols = &a.equations.symbols;
    let name = |s: Sym| naming_of(&a.model, symbols, style, s);
    let printer = Printer::new(&name).tidied();
    let ids = identifiers(symbols.len(), &name);
    let id = |s: Sym| ids[s.0 as usize].clone();
    let sympy = Printer::sympy(&id).tidied();
    let rhs = rhs(a, style);
    let states: Vec<Value> = a
        .equations
        .states
        .iter()
        .map(|s| {
            json!({
                "name": name(s.sym),
                "id": id(s.sym),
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
        .map(|(s, r)| json!({"state": name(s.sym), "rhs": printer.print(r), "sympy": sympy.print(r)}))
        .collect();
    let residuals: Vec<&Expr> = a
        .equations
        .algebraic
        .iter()
        .map(|alg| {
            if style == Style::Campg {
                &alg.residual_kept
            } else {
                &alg.residual
            }
        })
        .collect();
    let law_value = |s: Sym| a.equations.laws.get(&s).cloned();
    let input_syms: Vec<Sym> = (0..symbols.len() as u32)
        .map(Sym)
        .filter(|s| matches!(symbols.kind(*s), SymKind::Source(_) | SymKind::Input(_)))
        .collect();
    let input_laws: Vec<Expr> = input_syms
        .iter()
        .map(|s| law_value(*s).unwrap_or_else(Expr::zero))
        .collect();
    // The value of every free name that is constant; sources that vary go to `inputs`.
    let mut parameters = Map::new();
    let mut free: Vec<Sym> = rhs
        .iter()
        .chain(residuals.iter().copied())
        .chain(&a.equations.outputs)
        .chain(&input_laws)
        .flat_map(|r| r.symbols())
        .collect();
    free.sort();
    free.dedup();
    let mut identifiers = Map::new();
    for &s in &free {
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
    for s in free
        .iter()
        .copied()
        .chain(a.equations.states.iter().map(|x| x.sym))
    {
        identifiers.insert(id(s), json!(name(s)));
    }
    let inputs: Vec<Value> = input_syms
        .iter()
        .zip(&input_laws)
        .map(|(&s, law)| {
            // A source's element, or a named input (`input Real road = …;`) itself.
            let (element, kind) = match symbols.kind(s) {
                SymKind::Source(n) => {
                    let node = a.model.graph.node(n);
                    (node.name.clone(), node.kind_name())
                }
                _ => (symbols.name(s).to_string(), "input"),
            };
            // The law in the model's own names, whatever the style.
            let element_name = |s: Sym| symbols.name(s).to_string();
            json!({
                "name": name(s),
                "id": id(s),
                "element": element,
                "kind": kind,
                "expr": Printer::new(&element_name).print(law),
                "sympy": sympy.print(law),
                "constant": !law.depends_on(a.model.time),
            })
        })
        .collect();
    let outputs: Vec<Value> = a
        .model
        .outputs
        .iter()
        .zip(&a.equations.outputs)
        .map(|(o, e)| json!({"name": o.name, "expr": printer.print(e), "sympy": sympy.print(e)}))
        .collect();
    let algebraic: Vec<Value> = a
        .equations
        .algebraic
        .iter()
        .zip(&residuals)
        .map(|(alg, r)| {
            json!({"solves": name(alg.sym), "id": id(alg.sym), "residual": printer.print(r), "sympy": sympy.print(r)})
        })
        .collect();
    json!({
        "states": states,
        "equations": equations,
        "algebraic": algebraic,
        "outputs": outputs,
        "parameters": parameters,
        "inputs": inputs,
        "identifiers": identifiers,
    })
}

/// A distinct [`sympy_id`] for every symbol, numbered where two names would meet.
fn identifiers(count: usize, name: &dyn Fn(Sym) -> String) -> Vec<String> {
    let mut taken = rustc_hash::FxHashSet::default();
    (0..count as u32)
        .map(|i| {
            let base = sympy_id(&name(Sym(i)));
            let mut id = base.clone();
            let mut k = 2;
            while !taken.insert(id.clone()) {
                id = format!("{base}{k}");
                k += 1;
            }
            id
        })
        .collect()
}
