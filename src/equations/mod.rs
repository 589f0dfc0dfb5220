//! State equations from a causal bond graph: each bond's effort and flow is defined by
//! the one node that outputs it, the definitions are ordered by their dependencies and
//! substituted, and storage elements give the state derivatives.

mod divisors;
mod naming;
mod resolve;

use crate::causality::{Causality, StorageCausality};
use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::{ElementKind, JunctionKind, LawForm, NodeKind, Port};
use crate::model::{Model, OwnVar, SymKind, Symbols};
use crate::symbolic::{simplify_substituted, CmpOp, Expr, Sym};
use petgraph::stable_graph::NodeIndex;
use resolve::{resolve, Definition, Rule};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

pub use resolve::{Algebraic, Kept, LoopSolution, SolvedLoop};

pub use divisors::{vanishing as vanishing_divisors, warning as divisor_warning};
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
    /// The symbol of each state's rate, `der(x)`.
    pub rates: Vec<Sym>,
    /// Every law substituted: in states, time, parameters and constants.
    pub rhs_full: Vec<Expr>,
    /// Start values, in parameters and constants.
    pub starts: Vec<Expr>,
    /// Outputs in order, fully substituted.
    pub outputs: Vec<Expr>,
    /// The outputs' symbols, in order.
    pub output_syms: Vec<Sym>,
    /// Everything in CAMP-G's form (see [`Equations::rhs`]).
    pub kept: Kept,
    /// `stop when` conditions, fully substituted.
    pub stops: Vec<Expr>,
    /// `assert` conditions, then the tables' range checks, then for each of
    /// [`Equations::divisors`] `d > 0` and `d < 0`, fully substituted, and how far each is
    /// from failing (see [`margin`]).
    pub limits: Vec<Expr>,
    pub margins: Vec<Expr>,
    /// The value of every kept modulus and source symbol, fully substituted.
    pub laws: HashMap<Sym, Expr>,
    /// Storage in derivative causality: its state, eliminated, and its value.
    pub dependent: Vec<(NodeIndex, Sym, Expr)>,
    /// Algebraic loops, and how each is solved.
    pub loops: Vec<SolvedLoop>,
    /// The algebraic variables of a DAE (from nonlinear loops), for IDA; empty for an ODE.
    pub algebraic: Vec<Algebraic>,
    /// Each divisor of a state's rate that varies with the states or time (outside a
    /// branch of `if`), and the first state whose rate divides by it: where it changes
    /// sign the rate is infinite, and a run that steps across is not the model's.
    pub divisors: Vec<(usize, Expr)>,
}

pub fn derive(model: &Model, causality: &Causality) -> Result<Equations> {
    let graph = &model.graph;
    let mut symbols = model.symbols.clone();
    let own_syms = OwnVar::ALL.map(|v| symbols_own(&model.symbols, v));
    let own = |v: OwnVar| own_syms[v as usize];
    // About an effort and a flow for each bond, and a law for each element.
    let mut definitions: HashMap<Sym, Definition> = HashMap::with_capacity_and_hasher(
        2 * graph.bond_count() + graph.node_count(),
        Default::default(),
    );
    let mut errors = Vec::new();
    let value = |x: Expr, node: Option<NodeIndex>, kept: bool| Definition {
        rule: Rule::Value(x),
        node,
        kept,
    };

    // Linear moduli and source values get a symbol of their own.
    let mut law_sym: HashMap<NodeIndex, Sym> = HashMap::default();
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
        let s = symbols.add([node.name.as_str(), ".", argument].concat(), sym_kind);
        law_sym.insert(n, s);
        definitions.insert(s, value(law.value.clone(), Some(n), true));
    }
    let integral_set: HashSet<NodeIndex> = causality
        .storage
        .iter()
        .filter(|(_, c)| *c == StorageCausality::Integral)
        .map(|(n, _)| *n)
        .collect();
    let integral = |n: NodeIndex| integral_set.contains(&n);

    // The states: storage in integral causality, then declared states; each has a rate.
    let mut states: Vec<State> = Vec::new();
    let mut derivatives: Vec<Expr> = Vec::new();
    let mut starts: Vec<Expr> = Vec::new();
    for &(n, c) in &causality.storage {
        if c != StorageCausality::Integral {
            continue;
        }
        let port = graph.ports(n)[0];
        let (e, f) = model.bond_vars[&port.bond];
        let (kind, derivative) = match graph.node(n).element() {
            Some(ElementKind::I) => (StateKind::Momentum, Expr::Sym(e)),
            _ => (
                StateKind::Displacement,
                Expr::Num(port.inward()) * Expr::Sym(f),
            ),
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
    let state_syms: Vec<Sym> = states.iter().map(|s| s.sym).collect();
    let rates: Vec<Sym> = states
        .iter()
        .enumerate()
        .map(|(j, st)| {
            symbols.add(
                ["der(", model.symbols.name(st.sym), ")"].concat(),
                SymKind::Rate(j),
            )
        })
        .collect();
    for (r, d) in rates.iter().zip(&derivatives) {
        definitions.insert(*r, value(d.clone(), None, false));
    }

    let e = |p: &Port| Expr::Sym(model.bond_vars[&p.bond].0);
    let f = |p: &Port| Expr::Sym(model.bond_vars[&p.bond].1);
    let mut dependent = Vec::new();
    for n in graph.nodes() {
        let node = graph.node(n);
        let ports = graph.ports(n);
        let mut define = |s: Sym, rule: Rule| {
            definitions.insert(
                s,
                Definition {
                    rule,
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
                    (ElementKind::Se, [p]) => define(effort_of(p), Rule::Value(m())),
                    (ElementKind::Sf, [p]) => define(flow_of(p), Rule::Value(m())),
                    (ElementKind::C, [p]) if integral(n) => define(
                        effort_of(p),
                        Rule::Value(match law.form {
                            LawForm::Modulus => state() / m(),
                            _ => with_own(OwnVar::Q, state()),
                        }),
                    ),
                    (ElementKind::I, [p]) if integral(n) => define(
                        flow_of(p),
                        Rule::Value(
                            Expr::Num(p.inward())
                                * match law.form {
                                    LawForm::Modulus => state() / m(),
                                    _ => with_own(OwnVar::P, state()),
                                },
                        ),
                    ),
                    // Derivative causality: the state follows from what is imposed, and
                    // the element answers with the state's rate.
                    (ElementKind::C | ElementKind::I, [p]) => {
                        let (imposed, law_var, out) = if *kind == ElementKind::C {
                            (e(p), OwnVar::Q, flow_of(p))
                        } else {
                            (Expr::Num(p.inward()) * f(p), OwnVar::P, effort_of(p))
                        };
                        let stored = match law.form {
                            LawForm::Modulus => Some(m() * imposed),
                            _ => invert(&law.value, own(law_var), imposed),
                        };
                        match stored {
                            Some(x) => {
                                define(model.storage[&n], Rule::Value(x));
                                dependent.push(n);
                                let rate = symbols.add(
                                    format!("der({})", model.symbols.name(model.storage[&n])),
                                    SymKind::DependentRate(n),
                                );
                                define(rate, Rule::Rate(model.storage[&n]));
                                let sigma = if *kind == ElementKind::C {
                                    p.inward()
                                } else {
                                    1.0
                                };
                                define(out, Rule::Value(Expr::Num(sigma) * Expr::Sym(rate)));
                            }
                            None => errors.push(dependent_law(model, causality, n)),
                        }
                    }
                    (ElementKind::R, [p]) => {
                        let sigma = || Expr::Num(p.inward());
                        if causality.receives_effort(p) {
                            // Conductance causality: the flow from the effort.
                            let flow = match law.form {
                                LawForm::Modulus => Some(e(p) / m()),
                                LawForm::Flow => Some(with_own(OwnVar::E, e(p))),
                                _ => invert(&law.value, own(OwnVar::F), e(p)),
                            };
                            match flow {
                                Some(x) => define(flow_of(p), Rule::Value(sigma() * x)),
                                // Not invertible: kept implicit, 0 = φ(f) − e, for IDA.
                                None => define(
                                    flow_of(p),
                                    Rule::Implicit(with_own(OwnVar::F, sigma() * f(p)) - e(p)),
                                ),
                            }
                        } else {
                            // Resistance causality: the effort from the flow.
                            let effort = match law.form {
                                LawForm::Modulus => Some(m() * sigma() * f(p)),
                                LawForm::Effort => Some(with_own(OwnVar::F, sigma() * f(p))),
                                _ => invert(&law.value, own(OwnVar::E), sigma() * f(p)),
                            };
                            match effort {
                                Some(x) => define(effort_of(p), Rule::Value(x)),
                                // Not invertible: kept implicit, 0 = ψ(e) − f, for IDA.
                                None => define(
                                    effort_of(p),
                                    Rule::Implicit(with_own(OwnVar::E, e(p)) - sigma() * f(p)),
                                ),
                            }
                        }
                    }
                    (k, [x, y]) if k.ports() == 2 => {
                        // `a` is the bond in, `c` the bond out.
                        let (a, c) = if x.inward() > 0.0 { (x, y) } else { (y, x) };
                        let mut set = |s: Sym, v: Expr| define(s, Rule::Value(v));
                        match (k.is_transformer(), causality.receives_effort(a)) {
                            // e_a = n e_c, f_c = n f_a
                            (true, true) => {
                                set(effort_of(c), e(a) / m());
                                set(flow_of(a), f(c) / m());
                            }
                            (true, false) => {
                                set(effort_of(a), m() * e(c));
                                set(flow_of(c), m() * f(a));
                            }
                            // e_a = r f_c, e_c = r f_a
                            (false, false) => {
                                set(effort_of(a), m() * f(c));
                                set(effort_of(c), m() * f(a));
                            }
                            (false, true) => {
                                set(flow_of(c), e(a) / m());
                                set(flow_of(a), e(c) / m());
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
                    define(common(p), Rule::Value(Expr::Sym(common(s))));
                    sum.push(Expr::Num(-s.inward() * p.inward()) * Expr::Sym(balance(p)));
                }
                define(balance(s), Rule::Value(Expr::add(sum)));
            }
        }
    }
    // Named inputs stay symbols in CAMP-G's form, as source values do: linear analysis
    // takes them as inputs.
    for i in &model.inputs {
        definitions.insert(i.sym, value(i.value.clone(), None, true));
    }
    for o in &model.outputs {
        definitions.insert(o.sym, value(o.value.clone(), None, false));
    }
    if !errors.is_empty() {
        return Err(errors);
    }

    let resolution = resolve(model, &symbols, definitions, &state_syms, &rates)?;
    let full = &resolution.full;
    let in_full = |x: &Expr| simplify_substituted(x, &|s| full.get(&s).cloned());
    let laws = law_sym
        .values()
        .chain(model.inputs.iter().map(|i| &i.sym))
        .map(|s| (*s, full[s].clone()))
        .collect();
    let rhs_full: Vec<Expr> = rates.iter().map(|r| full[r].clone()).collect();
    let in_time: HashSet<Sym> = state_syms.iter().copied().chain([model.time]).collect();
    let varying = |e: &Expr| {
        let mut found = false;
        e.for_each_sym(&mut |s| found |= in_time.contains(&s));
        found
    };
    let mut divisors: Vec<(usize, Expr)> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for (i, rate) in rhs_full.iter().enumerate() {
        for_each_divisor(rate, &mut |d| {
            if varying(d) && seen.insert(d.clone()) {
                divisors.push((i, d.clone()));
            }
        });
    }
    let watched = |l: &crate::model::Limit| l.condition.clone();
    let conditions: Vec<Expr> = model
        .limits
        .iter()
        .chain(&model.table_checks)
        .map(watched)
        .chain(divisors.iter().flat_map(|(_, d)| {
            [CmpOp::Gt, CmpOp::Lt].map(|op| Expr::cmp(op, d.clone(), Expr::zero()))
        }))
        .collect();
    Ok(Equations {
        rhs_full,
        rates,
        outputs: model.outputs.iter().map(|o| full[&o.sym].clone()).collect(),
        output_syms: model.outputs.iter().map(|o| o.sym).collect(),
        stops: model.stops.iter().map(|s| in_full(&s.condition)).collect(),
        limits: conditions.iter().map(in_full).collect(),
        margins: conditions.iter().map(|c| in_full(&margin(c))).collect(),
        starts,
        dependent: dependent
            .iter()
            .map(|n| (*n, model.storage[n], full[&model.storage[n]].clone()))
            .collect(),
        kept: resolution.kept,
        loops: resolution.loops,
        algebraic: resolution.algebraic,
        divisors,
        states,
        symbols,
        laws,
    })
}

impl Equations {
    /// The state equations in CAMP-G's form: the moduli and source values of linear laws
    /// kept as symbols.
    pub fn rhs(&self) -> Vec<Expr> {
        let kept = self.kept.resolved();
        self.rates.iter().map(|r| kept[r].clone()).collect()
    }

    /// The outputs with the law symbols kept (CAMP-G form).
    pub fn outputs_kept(&self) -> Vec<Expr> {
        let kept = self.kept.resolved();
        self.output_syms.iter().map(|o| kept[o].clone()).collect()
    }
}

fn symbols_own(symbols: &Symbols, v: OwnVar) -> Sym {
    symbols
        .find(SymKind::Own(v))
        .expect("elaboration adds the own variables")
}

/// Solves `law(own) = target` for `own` when the law is one-to-one in it.
fn invert(law: &Expr, own: Sym, target: Expr) -> Option<Expr> {
    crate::symbolic::invert(law, own, target)
}

fn dependent_law(model: &Model, causality: &Causality, n: NodeIndex) -> Diagnostic {
    let node = model.graph.node(n);
    let span = node.law().map_or(node.name_span, |l| l.span);
    Diagnostic::error(code::INVERSE_LAW, format!("{} `{}` is in derivative causality, and its law cannot be solved for its state", node.kind_name(), node.name))
        .primary(span, "bgl cannot solve this for the state")
        .secondary(node.name_span, crate::causality::derivative_cause(&model.graph, causality, n))
        .note("a storage element in derivative causality needs its state from the imposed variable; bgl solves laws that are linear in it, or one-to-one compositions of odd powers, x*abs(x), exp, log, sinh and tanh")
        .help("give a linear law (`I = …` or `C = …`), or put a compliance or resistance between it and what fixes it")
}

/// How far a condition is from failing, in the units of what it compares: `b - a` for
/// `a < b`, `a - b` for `a > b`, the least of `and`'s parts and the greatest of `or`'s;
/// negative where the condition fails. Any other truth value is 1 or -1.
/// Calls `f` with the base of every negative power in `e` (`1/x`, `x^-0.5`), outside the
/// branches of `if` (a branch taken only where its divisor is safe).
fn for_each_divisor(e: &Expr, f: &mut dyn FnMut(&Expr)) {
    match e {
        Expr::If(..) => {}
        Expr::Pow(base, exponent) => {
            if matches!(**exponent, Expr::Num(x) if x < 0.0) {
                f(base);
            }
            for_each_divisor(base, f);
            for_each_divisor(exponent, f);
        }
        _ => e.for_each_child(&mut |c| for_each_divisor(c, f)),
    }
}

pub fn margin(condition: &Expr) -> Expr {
    use crate::symbolic::{CmpOp, Func};
    match condition {
        Expr::Cmp(CmpOp::Lt | CmpOp::Le, a, b) => (**b).clone() - (**a).clone(),
        Expr::Cmp(CmpOp::Gt | CmpOp::Ge, a, b) => (**a).clone() - (**b).clone(),
        Expr::Cmp(CmpOp::Eq, a, b) => -Expr::call(Func::Abs, vec![(**a).clone() - (**b).clone()]),
        Expr::Cmp(CmpOp::Ne, a, b) => Expr::call(Func::Abs, vec![(**a).clone() - (**b).clone()]),
        Expr::Not(x) => -margin(x),
        Expr::And(xs) | Expr::Or(xs) => {
            let f = if matches!(condition, Expr::And(_)) {
                Func::Min
            } else {
                Func::Max
            };
            let mut parts = xs.iter().map(margin);
            let first = parts.next().unwrap_or_else(Expr::one);
            parts.fold(first, |m, x| Expr::call(f, vec![m, x]))
        }
        other => Expr::if_then_else(other.clone(), Expr::one(), -Expr::one()),
    }
}
