//! State equations from a causal bond graph: each bond's effort and flow is defined by
//! the one node that outputs it, the definitions are ordered by their dependencies and
//! substituted, and storage elements give the state derivatives.

mod naming;

use crate::causality::Causality;
use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::{ElementKind, JunctionKind, LawForm, NodeKind, Port};
use crate::model::{Model, OwnVar, SymKind, Symbols};
use crate::symbolic::{simplify, solve_linear, Expr, Sym};
use petgraph::algo::{tarjan_scc, toposort};
use petgraph::graph::DiGraph;
use petgraph::stable_graph::NodeIndex;
use std::collections::HashMap;

pub use naming::{derivative as derivative_name, name as naming_of, Style};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// `p` of an I.
    Momentum,
    /// `q` of a C.
    Displacement,
    /// Declared with `state Real x`.
    Declared,
}

#[derive(Clone, Debug)]
pub struct State {
    pub sym: Sym,
    pub kind: StateKind,
    /// The storage element it belongs to; none for a declared state.
    pub node: Option<NodeIndex>,
}

/// The model's explicit ODE, `der(x) = rhs(x, t)`, its outputs and its stop conditions.
#[derive(Clone, Debug)]
pub struct Equations {
    pub symbols: Symbols,
    pub states: Vec<State>,
    /// CAMP-G form: the moduli and source values of linear laws kept as symbols.
    pub rhs: Vec<Expr>,
    /// Every law substituted: in states, time, parameters and constants.
    pub rhs_full: Vec<Expr>,
    /// Start values, in parameters and constants.
    pub starts: Vec<Expr>,
    /// Outputs in order, fully substituted.
    pub outputs: Vec<Expr>,
    /// `stop when` conditions, fully substituted.
    pub stops: Vec<Expr>,
    /// The value of every kept modulus and source symbol, fully substituted.
    pub laws: HashMap<Sym, Expr>,
}

/// What defines a symbol, and which node (if any) stands behind the definition.
struct Definition {
    value: Expr,
    node: Option<NodeIndex>,
    /// Kept as a symbol in CAMP-G form.
    kept: bool,
}

pub fn derive(model: &Model, causality: &Causality) -> Result<Equations> {
    let graph = &model.graph;
    let mut symbols = model.symbols.clone();
    let own = |v: OwnVar| symbols_own(&model.symbols, v);
    let mut definitions: HashMap<Sym, Definition> = HashMap::new();
    let mut errors = Vec::new();

    // Linear moduli and source values get a symbol of their own.
    let mut law_sym: HashMap<NodeIndex, Sym> = HashMap::new();
    for n in graph.nodes() {
        let node = graph.node(n);
        let (Some(kind), Some(law)) = (node.element(), node.law()) else {
            continue;
        };
        let sym_kind = match law.form {
            LawForm::Value => SymKind::Source(n),
            LawForm::Modulus => SymKind::Modulus(n),
            LawForm::Effort | LawForm::Flow => continue,
        };
        let argument = kind
            .laws()
            .iter()
            .find(|(_, f, _)| *f == law.form)
            .map_or("value", |(a, _, _)| *a);
        let s = symbols.add(format!("{}.{argument}", node.name), sym_kind);
        law_sym.insert(n, s);
        definitions.insert(
            s,
            Definition {
                value: law.value.clone(),
                node: Some(n),
                kept: true,
            },
        );
    }

    let e = |p: &Port| Expr::Sym(model.bond_vars[&p.bond].0);
    let f = |p: &Port| Expr::Sym(model.bond_vars[&p.bond].1);
    for n in graph.nodes() {
        let node = graph.node(n);
        let ports = graph.ports(n);
        let mut define = |s: Sym, x: Expr| {
            definitions.insert(
                s,
                Definition {
                    value: x,
                    node: Some(n),
                    kept: false,
                },
            );
        };
        let effort_of = |p: &Port| model.bond_vars[&p.bond].0;
        let flow_of = |p: &Port| model.bond_vars[&p.bond].1;
        match &node.kind {
            NodeKind::Element(kind, law) => {
                let m = || Expr::Sym(law_sym[&n]);
                // The law with its own variable replaced.
                let with_own = |var: OwnVar, by: Expr| {
                    law.value
                        .substitute(&|s| (s == own(var)).then(|| by.clone()))
                };
                let state = || Expr::Sym(model.storage[&n]);
                match (kind, ports.as_slice()) {
                    (ElementKind::Se, [p]) => define(effort_of(p), m()),
                    (ElementKind::Sf, [p]) => define(flow_of(p), m()),
                    (ElementKind::C, [p]) => define(
                        effort_of(p),
                        match law.form {
                            LawForm::Modulus => state() / m(),
                            _ => with_own(OwnVar::Q, state()),
                        },
                    ),
                    (ElementKind::I, [p]) => define(
                        flow_of(p),
                        Expr::Num(p.inward())
                            * match law.form {
                                LawForm::Modulus => state() / m(),
                                _ => with_own(OwnVar::P, state()),
                            },
                    ),
                    (ElementKind::R, [p]) => {
                        let sigma = Expr::Num(p.inward());
                        if causality.receives_effort(p) {
                            // Conductance causality: the flow from the effort.
                            let flow = match law.form {
                                LawForm::Modulus => Some(e(p) / m()),
                                LawForm::Flow => Some(with_own(OwnVar::E, e(p))),
                                _ => invert(&law.value, own(OwnVar::F), e(p)),
                            };
                            match flow {
                                Some(x) => define(flow_of(p), sigma * x),
                                None => errors.push(inverse_needed(model, n, "f", "e")),
                            }
                        } else {
                            // Resistance causality: the effort from the flow.
                            let effort = match law.form {
                                LawForm::Modulus => Some(m() * sigma * f(p)),
                                LawForm::Effort => Some(with_own(OwnVar::F, sigma * f(p))),
                                _ => invert(&law.value, own(OwnVar::E), sigma * f(p)),
                            };
                            match effort {
                                Some(x) => define(effort_of(p), x),
                                None => errors.push(inverse_needed(model, n, "e", "f")),
                            }
                        }
                    }
                    (k, [x, y]) if k.ports() == 2 => {
                        // `a` is the bond in, `c` the bond out.
                        let (a, c) = if x.inward() > 0.0 { (x, y) } else { (y, x) };
                        match (k.is_transformer(), causality.receives_effort(a)) {
                            // e_a = n e_c, f_c = n f_a
                            (true, true) => {
                                define(effort_of(c), e(a) / m());
                                define(flow_of(a), f(c) / m());
                            }
                            (true, false) => {
                                define(effort_of(a), m() * e(c));
                                define(flow_of(c), m() * f(a));
                            }
                            // e_a = r f_c, e_c = r f_a
                            (false, false) => {
                                define(effort_of(a), m() * f(c));
                                define(effort_of(c), m() * f(a));
                            }
                            (false, true) => {
                                define(flow_of(c), e(a) / m());
                                define(flow_of(a), e(c) / m());
                            }
                        }
                    }
                    _ => unreachable!("bond counts are checked during elaboration"),
                }
            }
            NodeKind::Junction(kind) => {
                // The strong bond brings the common variable in; the junction balances it.
                let strong = |p: &Port| match kind {
                    JunctionKind::Zero => causality.receives_effort(p),
                    JunctionKind::One => !causality.receives_effort(p),
                };
                let Some(s) = ports.iter().find(|p| strong(p)) else {
                    unreachable!("causality gives every junction one strong bond")
                };
                // A 0-junction shares the effort and balances the flows; a 1-junction the reverse.
                let shares_effort = *kind == JunctionKind::Zero;
                let common = |p: &Port| {
                    if shares_effort {
                        effort_of(p)
                    } else {
                        flow_of(p)
                    }
                };
                let balance = |p: &Port| {
                    if shares_effort {
                        flow_of(p)
                    } else {
                        effort_of(p)
                    }
                };
                let mut sum = Vec::new();
                for p in ports.iter().filter(|p| p.bond != s.bond) {
                    define(common(p), Expr::Sym(common(s)));
                    sum.push(Expr::Num(-s.inward() * p.inward()) * Expr::Sym(balance(p)));
                }
                define(balance(s), Expr::Add(sum));
            }
        }
    }
    for o in &model.outputs {
        definitions.insert(
            o.sym,
            Definition {
                value: o.value.clone(),
                node: None,
                kept: false,
            },
        );
    }
    if !errors.is_empty() {
        return Err(errors);
    }

    let (kept, full) = resolve(model, &symbols, &definitions)?;
    let in_kept = |x: &Expr| simplify(&x.substitute(&|s| kept.get(&s).cloned()));
    let in_full = |x: &Expr| simplify(&x.substitute(&|s| full.get(&s).cloned()));

    let mut states = Vec::new();
    let mut derivatives = Vec::new();
    let mut starts = Vec::new();
    for &(n, _) in &causality.storage {
        let port = graph.ports(n)[0];
        let (kind, derivative) = match graph.node(n).element() {
            Some(ElementKind::I) => (StateKind::Momentum, e(&port)),
            _ => (StateKind::Displacement, Expr::Num(port.inward()) * f(&port)),
        };
        states.push(State {
            sym: model.storage[&n],
            kind,
            node: Some(n),
        });
        derivatives.push(derivative);
        starts.push(
            graph
                .node(n)
                .law()
                .and_then(|l| l.start.clone())
                .unwrap_or_else(Expr::zero),
        );
    }
    for x in &model.aux_states {
        states.push(State {
            sym: x.sym,
            kind: StateKind::Declared,
            node: None,
        });
        derivatives.push(x.derivative.clone());
        starts.push(x.start.clone());
    }
    let laws = law_sym.values().map(|s| (*s, full[s].clone())).collect();
    Ok(Equations {
        rhs: derivatives.iter().map(in_kept).collect(),
        rhs_full: derivatives.iter().map(in_full).collect(),
        outputs: model.outputs.iter().map(|o| full[&o.sym].clone()).collect(),
        stops: model.stops.iter().map(|s| in_full(&s.condition)).collect(),
        starts,
        states,
        symbols,
        laws,
    })
}

fn symbols_own(symbols: &Symbols, v: OwnVar) -> Sym {
    symbols
        .find(SymKind::Own(v))
        .expect("elaboration adds the own variables")
}

/// Solves `law(own) = target` for `own` when the law is linear in it.
fn invert(law: &Expr, own: Sym, target: Expr) -> Option<Expr> {
    let (a, c) = solve_linear(law, own)?;
    Some((target - c) / a)
}

fn inverse_needed(model: &Model, n: NodeIndex, given: &str, wanted: &str) -> Diagnostic {
    let node = model.graph.node(n);
    let span = node.law().map_or(node.name_span, |l| l.span);
    Diagnostic::error(
        code::INVERSE_LAW,
        format!(
            "the law of R `{}` is needed in the inverse form, `{given} = …` in {wanted}",
            node.name
        ),
    )
    .primary(
        span,
        "not linear in the variable it would have to be solved for",
    )
    .secondary(
        node.name_span,
        format!(
            "causality gives `{}` its {wanted} and asks for its {given}",
            node.name
        ),
    )
    .note("implicit laws (solved by IDA) are not supported yet")
    .help(format!(
        "write the law as `{given} = …`, the form this causality needs"
    ))
}

type Resolved = HashMap<Sym, Expr>;

/// Substitutes the definitions in dependency order, once keeping the law symbols and once
/// replacing them; a cycle is an algebraic loop.
fn resolve(
    model: &Model,
    symbols: &Symbols,
    definitions: &HashMap<Sym, Definition>,
) -> Result<(Resolved, Resolved)> {
    let mut deps = DiGraph::<Sym, ()>::new();
    let mut index = HashMap::new();
    let mut keys: Vec<Sym> = definitions.keys().copied().collect();
    keys.sort();
    for &s in &keys {
        index.insert(s, deps.add_node(s));
    }
    for &s in &keys {
        definitions[&s].value.for_each_sym(&mut |used| {
            if let Some(&u) = index.get(&used) {
                deps.update_edge(u, index[&s], ());
            }
        });
    }
    let order = match toposort(&deps, None) {
        Ok(order) => order,
        Err(_) => {
            let loops = tarjan_scc(&deps)
                .into_iter()
                .filter(|c| c.len() > 1 || deps.contains_edge(c[0], c[0]))
                .map(|c| {
                    algebraic_loop(
                        model,
                        symbols,
                        definitions,
                        &c.iter().map(|n| deps[*n]).collect::<Vec<_>>(),
                    )
                })
                .collect();
            return Err(loops);
        }
    };
    let mut kept: Resolved = HashMap::new();
    let mut full: Resolved = HashMap::new();
    for n in order {
        let s = deps[n];
        let d = &definitions[&s];
        full.insert(s, simplify(&d.value.substitute(&|u| full.get(&u).cloned())));
        if !d.kept {
            kept.insert(s, simplify(&d.value.substitute(&|u| kept.get(&u).cloned())));
        }
    }
    Ok((kept, full))
}

fn algebraic_loop(
    model: &Model,
    symbols: &Symbols,
    definitions: &HashMap<Sym, Definition>,
    vars: &[Sym],
) -> Diagnostic {
    let graph = &model.graph;
    let mut bonds: Vec<u32> = vars
        .iter()
        .filter_map(|s| match symbols.kind(*s) {
            SymKind::Effort(b) | SymKind::Flow(b) => Some(graph.bond(b).number),
            _ => None,
        })
        .collect();
    bonds.sort();
    bonds.dedup();
    let mut elements: Vec<NodeIndex> = vars
        .iter()
        .filter_map(|s| definitions[s].node)
        .filter(|n| graph.node(*n).element().is_some())
        .collect();
    elements.sort();
    elements.dedup();
    let outputs: Vec<&crate::model::Output> = model
        .outputs
        .iter()
        .filter(|o| vars.contains(&o.sym))
        .collect();
    let mut names: Vec<String> = elements
        .iter()
        .map(|n| format!("`{}`", graph.node(*n).name))
        .collect();
    names.extend(outputs.iter().map(|o| format!("`{}`", o.name)));
    let bond_list: Vec<String> = bonds.iter().map(|b| b.to_string()).collect();
    let through = if bond_list.is_empty() {
        String::new()
    } else {
        format!(" (bonds {})", bond_list.join(", "))
    };
    let mut d = Diagnostic::error(
        code::ALGEBRAIC_LOOP,
        format!("algebraic loop through {}{through}", names.join(", ")),
    );
    let mut spans: Vec<(crate::source::Span, String)> = elements
        .iter()
        .map(|n| {
            let node = graph.node(*n);
            (
                node.name_span,
                format!("`{}` ({}) is on the loop", node.name, node.kind_name()),
            )
        })
        .collect();
    spans.extend(
        outputs
            .iter()
            .map(|o| (o.span, format!("output `{}` is on the loop", o.name))),
    );
    for (i, (span, message)) in spans.into_iter().enumerate() {
        d = if i == 0 {
            d.primary(span, message)
        } else {
            d.secondary(span, message)
        };
    }
    if d.labels.is_empty() {
        d = d.primary(model.name_span, "in this model");
    }
    d.note(
        "algebraic loops (resistors or signals that need each other's value) are not supported yet",
    )
    .help("a storage element (a small C or I) on the loop breaks it into ordinary state equations")
}
