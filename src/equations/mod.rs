//! State equations from a causal bond graph: each bond's effort and flow is defined by
//! the one node that outputs it, the definitions are ordered by their dependencies and
//! substituted, and storage elements give the state derivatives.

mod naming;

use crate::causality::{Causality, StorageCausality};
use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::{ElementKind, JunctionKind, NodeKind, Port};
use crate::model::{Model, SymKind, Symbols};
use crate::symbolic::{simplify, Expr, Sym};
use petgraph::algo::{tarjan_scc, toposort};
use petgraph::graph::DiGraph;
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use std::collections::HashMap;

pub use naming::{derivative as derivative_name, name as naming_of, Style};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StateKind {
    /// `p` of an I.
    Momentum,
    /// `q` of a C.
    Displacement,
}

#[derive(Clone, Debug)]
pub struct State {
    pub node: NodeIndex,
    pub sym: Sym,
    pub kind: StateKind,
}

/// The model's explicit ODE, `der(x) = rhs(x, t)`, with element moduli and source values
/// kept as symbols (substitute them with [`Equations::with_laws`]).
#[derive(Clone, Debug)]
pub struct Equations {
    pub symbols: Symbols,
    pub states: Vec<State>,
    pub rhs: Vec<Expr>,
}

pub fn derive(model: &Model, causality: &Causality) -> Result<Equations> {
    let graph = &model.graph;
    let mut symbols = model.symbols.clone();
    let mut law_sym: HashMap<NodeIndex, Sym> = HashMap::new();
    let mut states = Vec::new();
    for n in graph.nodes() {
        let node = graph.node(n);
        let Some(kind) = node.element() else { continue };
        let sym_kind = if kind.is_source() {
            SymKind::Source(n)
        } else {
            SymKind::Modulus(n)
        };
        law_sym.insert(
            n,
            symbols.add(format!("{}.{}", node.name, kind.argument()), sym_kind),
        );
    }
    for &(n, c) in &causality.storage {
        debug_assert_eq!(
            c,
            StorageCausality::Integral,
            "derivative causality is rejected earlier"
        );
        let node = graph.node(n);
        let (kind, var) = match node.element() {
            Some(ElementKind::I) => (StateKind::Momentum, "p"),
            _ => (StateKind::Displacement, "q"),
        };
        let sym = symbols.add(format!("{}.{var}", node.name), SymKind::State(n));
        states.push(State { node: n, sym, kind });
    }
    let state_of: HashMap<NodeIndex, Sym> = states.iter().map(|s| (s.node, s.sym)).collect();
    let mut effort = HashMap::new();
    let mut flow = HashMap::new();
    for b in graph.bonds() {
        let number = graph.bond(b).number;
        effort.insert(b, symbols.add(format!("e{number}"), SymKind::Effort(b)));
        flow.insert(b, symbols.add(format!("f{number}"), SymKind::Flow(b)));
    }
    let e = |b: EdgeIndex| Expr::Sym(effort[&b]);
    let f = |b: EdgeIndex| Expr::Sym(flow[&b]);

    // Each node defines the bond variables it outputs.
    let mut definitions: HashMap<Sym, (Expr, NodeIndex)> = HashMap::new();
    for n in graph.nodes() {
        let node = graph.node(n);
        let ports = graph.ports(n);
        let mut define = |s: Sym, x: Expr| {
            definitions.insert(s, (x, n));
        };
        match &node.kind {
            NodeKind::Element(kind, _) => {
                let m = || Expr::Sym(law_sym[&n]);
                match (kind, ports.as_slice()) {
                    (ElementKind::Se, [p]) => define(effort[&p.bond], m()),
                    (ElementKind::Sf, [p]) => define(flow[&p.bond], m()),
                    (ElementKind::C, [p]) => define(effort[&p.bond], Expr::Sym(state_of[&n]) / m()),
                    (ElementKind::I, [p]) => define(
                        flow[&p.bond],
                        Expr::Mul(vec![
                            Expr::Num(p.inward()),
                            Expr::Sym(state_of[&n]),
                            Expr::recip(m()),
                        ]),
                    ),
                    (ElementKind::R, [p]) if causality.receives_effort(p) => define(
                        flow[&p.bond],
                        Expr::Mul(vec![Expr::Num(p.inward()), e(p.bond), Expr::recip(m())]),
                    ),
                    (ElementKind::R, [p]) => define(
                        effort[&p.bond],
                        Expr::Mul(vec![Expr::Num(p.inward()), m(), f(p.bond)]),
                    ),
                    (ElementKind::TF | ElementKind::GY, [x, y]) => {
                        // `a` is the bond in, `c` the bond out.
                        let (pa, pc) = if x.inward() > 0.0 { (x, y) } else { (y, x) };
                        let (a, c) = (pa.bond, pc.bond);
                        match (kind, causality.receives_effort(pa)) {
                            // e_a = n e_c, f_c = n f_a
                            (ElementKind::TF, true) => {
                                define(effort[&c], e(a) / m());
                                define(flow[&a], f(c) / m());
                            }
                            (ElementKind::TF, false) => {
                                define(effort[&a], m() * e(c));
                                define(flow[&c], m() * f(a));
                            }
                            // e_a = r f_c, e_c = r f_a
                            (_, false) => {
                                define(effort[&a], m() * f(c));
                                define(effort[&c], m() * f(a));
                            }
                            (_, true) => {
                                define(flow[&c], e(a) / m());
                                define(flow[&a], e(c) / m());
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
                let (common, balance) = match kind {
                    JunctionKind::Zero => (&effort, &flow),
                    JunctionKind::One => (&flow, &effort),
                };
                let mut sum = Vec::new();
                for p in ports.iter().filter(|p| p.bond != s.bond) {
                    define(common[&p.bond], Expr::Sym(common[&s.bond]));
                    sum.push(Expr::Num(-s.inward() * p.inward()) * Expr::Sym(balance[&p.bond]));
                }
                define(balance[&s.bond], Expr::Add(sum));
            }
        }
    }

    let resolved = resolve(model, &symbols, &definitions)?;
    let lookup = |s: Sym| resolved.get(&s).cloned();
    let rhs = states
        .iter()
        .map(|st| {
            let port = graph.ports(st.node)[0];
            let x = match st.kind {
                StateKind::Momentum => e(port.bond),
                StateKind::Displacement => (Expr::Num(port.inward())) * f(port.bond),
            };
            simplify(&x.substitute(&lookup))
        })
        .collect();
    Ok(Equations {
        symbols,
        states,
        rhs,
    })
}

/// Substitutes the definitions in dependency order; a cycle is an algebraic loop.
fn resolve(
    model: &Model,
    symbols: &Symbols,
    definitions: &HashMap<Sym, (Expr, NodeIndex)>,
) -> Result<HashMap<Sym, Expr>> {
    let mut deps = DiGraph::<Sym, ()>::new();
    let mut index = HashMap::new();
    let mut keys: Vec<Sym> = definitions.keys().copied().collect();
    keys.sort();
    for &s in &keys {
        index.insert(s, deps.add_node(s));
    }
    for &s in &keys {
        definitions[&s].0.for_each_sym(&mut |used| {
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
    let mut resolved: HashMap<Sym, Expr> = HashMap::new();
    for n in order {
        let s = deps[n];
        let value = simplify(&definitions[&s].0.substitute(&|u| resolved.get(&u).cloned()));
        resolved.insert(s, value);
    }
    Ok(resolved)
}

fn algebraic_loop(
    model: &Model,
    symbols: &Symbols,
    definitions: &HashMap<Sym, (Expr, NodeIndex)>,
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
        .map(|s| definitions[s].1)
        .filter(|n| graph.node(*n).element().is_some())
        .collect();
    elements.sort();
    elements.dedup();
    let names: Vec<String> = elements
        .iter()
        .map(|n| format!("`{}`", graph.node(*n).name))
        .collect();
    let bond_list: Vec<String> = bonds.iter().map(|b| b.to_string()).collect();
    let mut d = Diagnostic::error(
        code::ALGEBRAIC_LOOP,
        format!(
            "algebraic loop through {} (bonds {})",
            names.join(", "),
            bond_list.join(", ")
        ),
    );
    for (i, n) in elements.iter().enumerate() {
        let node = graph.node(*n);
        let message = format!("`{}` ({}) is on the loop", node.name, node.kind_name());
        d = if i == 0 {
            d.primary(node.name_span, message)
        } else {
            d.secondary(node.name_span, message)
        };
    }
    if elements.is_empty() {
        d = d.primary(model.name_span, "in this model");
    }
    d.note("algebraic loops (resistors that need each other's output) are not supported yet")
        .help("a storage element (a small C or I) on the loop breaks it into ordinary state equations")
}

impl Equations {
    /// The right-hand sides with every modulus and source value replaced by its law.
    pub fn with_laws(&self, model: &Model) -> Vec<Expr> {
        let laws = |s: Sym| match self.symbols.kind(s) {
            SymKind::Modulus(n) | SymKind::Source(n) => {
                model.graph.node(n).law().map(|l| l.value.clone())
            }
            _ => None,
        };
        self.rhs
            .iter()
            .map(|r| simplify(&r.substitute(&laws)))
            .collect()
    }
}
