//! Orders the definitions by dependency and substitutes them. A strongly connected set of
//! definitions is an algebraic loop: linear loops are solved symbolically, so the model
//! stays an explicit ODE.

use crate::diagnostics::{code, Diagnostic, Result};
use crate::model::{Model, SymKind, Symbols};
use crate::source::Span;
use crate::symbolic::{
    diff, simplify, simplify_substituted, solve_linear_system, Expr, Sym, Unsolvable,
};
use petgraph::algo::TarjanScc;
use petgraph::graph::DiGraph;
use petgraph::stable_graph::NodeIndex;
use rustc_hash::FxHashMap as HashMap;

/// How a symbol is defined.
#[derive(Clone, Debug)]
pub enum Rule {
    Value(Expr),
    /// The time derivative of another symbol's value (a storage element in derivative
    /// causality): d/dt of its value, through the state rates.
    Rate(Sym),
    /// `0 = residual`, an implicit law in the symbol itself: solved with its loop.
    Implicit(Expr),
}

#[derive(Clone, Debug)]
pub struct Definition {
    pub rule: Rule,
    /// The node behind the definition, for diagnostics.
    pub node: Option<NodeIndex>,
    /// Kept as a symbol in CAMP-G form.
    pub kept: bool,
}

pub type Resolved = HashMap<Sym, Expr>;

/// How an algebraic loop is solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LoopSolution {
    /// Linear: solved symbolically, the model stays an explicit ODE.
    Symbolic,
    /// Nonlinear: its unknowns become algebraic variables of a DAE, for IDA.
    Algebraic,
}

/// An algebraic loop, by its symbols.
#[derive(Clone, Debug)]
pub struct SolvedLoop {
    pub symbols: Vec<Sym>,
    pub nodes: Vec<NodeIndex>,
    pub solution: LoopSolution,
}

/// An unknown of a nonlinear loop and its residual, zero when it is consistent.
#[derive(Clone, Debug)]
pub struct Algebraic {
    pub sym: Sym,
    /// In states, time, constants and the loop's unknowns.
    pub residual: Expr,
    /// The same with the law symbols kept, for printing.
    pub residual_kept: Expr,
}

pub struct Resolution {
    /// Law symbols kept, worked out when first asked for.
    pub kept: Kept,
    /// Everything substituted.
    pub full: Resolved,
    pub loops: Vec<SolvedLoop>,
    pub algebraic: Vec<Algebraic>,
}

/// CAMP-G's form, with the moduli and source values kept as symbols: what printing,
/// linear analysis and the Octave export show, and a simulation never reads. Only an
/// algebraic loop needs it at once (its kept form is solved with it); past the last loop
/// the definitions wait until [`Kept::resolved`] is first called, so a model without
/// loops is simulated without it.
#[derive(Clone, Debug)]
pub struct Kept {
    /// The values up to the last loop.
    partial: Resolved,
    /// The definitions after it, in order.
    pending: Vec<Sym>,
    definitions: HashMap<Sym, Definition>,
    states: Vec<Sym>,
    rates: Vec<Sym>,
    done: std::cell::OnceCell<Resolved>,
}

impl Kept {
    /// Every symbol's value with the law symbols kept.
    pub fn resolved(&self) -> &Resolved {
        self.done.get_or_init(|| {
            let mut kept = self.partial.clone();
            for &s in &self.pending {
                keep(s, &self.definitions, &mut kept, &self.states, &self.rates);
            }
            kept
        })
    }
}

impl Kept {
    /// The law of a kept symbol (a modulus, a source's value, a named input) in the kept
    /// form: in the others, where [`Equations::laws`](super::Equations::laws) has them
    /// substituted (a source of `e = F` is `F` here, and `F`'s value there).
    pub fn law(&self, s: Sym) -> Option<Expr> {
        let d = self.definitions.get(&s)?;
        let kept = self.resolved();
        Some(evaluate(&d.rule, kept, &[], &self.states, &self.rates))
    }
}

/// Adds the kept form of `s`, a definition outside any loop, to `kept`.
fn keep(
    s: Sym,
    definitions: &HashMap<Sym, Definition>,
    kept: &mut Resolved,
    states: &[Sym],
    rates: &[Sym],
) {
    let d = &definitions[&s];
    if !d.kept {
        let v = evaluate(&d.rule, kept, &[], states, rates);
        kept.insert(s, v);
    }
}

/// `states[j]` is the symbol of state j and `rates[j]` that of its derivative.
pub fn resolve(
    model: &Model,
    symbols: &Symbols,
    owned: HashMap<Sym, Definition>,
    states: &[Sym],
    rates: &[Sym],
) -> Result<Resolution> {
    let definitions = &owned;
    let state_index: HashMap<Sym, usize> =
        states.iter().enumerate().map(|(i, s)| (*s, i)).collect();
    // The definitions in the order of their symbols, node `k` of the dependency graph
    // being `keys[k]`; `node_of[s]` finds a symbol's node without hashing (the symbols
    // are numbered densely).
    let mut keys: Vec<(Sym, &Definition)> = definitions.iter().map(|(s, d)| (*s, d)).collect();
    keys.sort_unstable_by_key(|(s, _)| *s);
    let bound = keys.last().map_or(0, |(s, _)| s.0 as usize + 1);
    let mut node_of = vec![u32::MAX; bound];
    let mut deps = DiGraph::<Sym, ()>::with_capacity(keys.len(), 2 * keys.len());
    for (k, (s, _)) in keys.iter().enumerate() {
        deps.add_node(*s);
        node_of[s.0 as usize] = k as u32;
    }
    // Each dependency once: `update_edge` would scan the node's edges every time,
    // quadratic in a junction of many bonds. `last_user[u]` is the last definition that
    // took `u` in.
    let mut last_user = vec![usize::MAX; keys.len()];
    for (k, (_, definition)) in keys.iter().enumerate() {
        let mut edge = |used: Sym| {
            let u = node_of.get(used.0 as usize).map_or(u32::MAX, |u| *u);
            if u != u32::MAX && std::mem::replace(&mut last_user[u as usize], k) != k {
                deps.add_edge(NodeIndex::new(u as usize), NodeIndex::new(k), ());
            }
        };
        match &definition.rule {
            Rule::Value(e) | Rule::Implicit(e) => e.for_each_sym(&mut edge),
            Rule::Rate(of) => {
                // Its value depends on the rates of the states that `of` depends on.
                edge(*of);
                for x in state_dependencies(*of, definitions, &state_index) {
                    edge(rates[x]);
                }
            }
        }
    }
    let mut r = Found {
        full: HashMap::with_capacity_and_hasher(keys.len(), Default::default()),
        ..Found::default()
    };
    // Definitions outside loops whose kept form waits (see [`Kept`]).
    let mut pending = Vec::with_capacity(keys.len());
    let mut errors = Vec::new();
    // Tarjan's algorithm yields the components in reverse topological order: one list
    // of them all, and where each ends.
    let (mut members, mut ends) = (Vec::with_capacity(keys.len()), Vec::new());
    TarjanScc::new().run(&deps, |c| {
        members.extend_from_slice(c);
        ends.push(members.len());
    });
    for k in (0..ends.len()).rev() {
        let component = &members[if k == 0 { 0 } else { ends[k - 1] }..ends[k]];
        if let [only] = component {
            if !deps.contains_edge(*only, *only) {
                let (s, definition) = keys[only.index()];
                let value = evaluate(&definition.rule, &r.full, &[], states, rates);
                r.full.insert(s, value);
                pending.push(s);
                continue;
            }
        }
        let syms: Vec<Sym> = component.iter().map(|n| deps[*n]).collect();
        // The loop's kept form is solved with it, from the kept form of all before it.
        for s in pending.drain(..) {
            keep(s, definitions, &mut r.kept, states, rates);
        }
        let mut nodes: Vec<NodeIndex> = syms.iter().filter_map(|s| definitions[s].node).collect();
        nodes.sort();
        nodes.dedup();
        // Linear loops are solved whole.
        let full = solve_given(&[], &syms, definitions, &r.full, states, rates, false);
        let kept = solve_given(&[], &syms, definitions, &r.kept, states, rates, true);
        let solution = match (full, kept) {
            (Ok(full), Ok(kept)) => {
                r.full.extend(full);
                r.kept.extend(kept);
                LoopSolution::Symbolic
            }
            // Too large to keep CAMP-G's law symbols in: the kept form takes the values.
            (Ok(full), Err(Unsolvable::TooLarge)) => {
                for (u, value) in &full {
                    if !definitions[u].kept {
                        r.kept.insert(*u, value.clone());
                    }
                }
                r.full.extend(full);
                LoopSolution::Symbolic
            }
            // Nonlinear, or linear with coefficients that multiply out past any use: the
            // loop is torn and its torn unknowns solved numerically, by IDA.
            (Err(Unsolvable::Nonlinear | Unsolvable::TooLarge), _)
            | (_, Err(Unsolvable::Nonlinear))
                if !differentiates_unknown(&syms, definitions) =>
            {
                // The loop's linear part is solved in the few unknowns that must stay
                // (torn): those become the algebraic variables, the rest follow from them.
                let torn = tear(&syms, definitions, &r.full, states, rates);
                let solved = torn.as_ref().and_then(|(tears, full)| {
                    let kept = solve_given(tears, &syms, definitions, &r.kept, states, rates, true)
                        .ok()?;
                    Some((tears.clone(), full.clone(), kept))
                });
                let tears = match solved {
                    Some((tears, full, kept)) => {
                        r.full.extend(full);
                        r.kept.extend(kept);
                        tears
                    }
                    None => syms.clone(),
                };
                for &u in &tears {
                    let residual =
                        residual_of(u, &definitions[&u].rule, &r.full, &tears, states, rates);
                    let residual_kept =
                        residual_of(u, &definitions[&u].rule, &r.kept, &tears, states, rates);
                    r.algebraic.push(Algebraic {
                        sym: u,
                        residual,
                        residual_kept,
                    });
                }
                for &u in &tears {
                    r.full.insert(u, Expr::Sym(u));
                    if !definitions[&u].kept {
                        r.kept.insert(u, Expr::Sym(u));
                    }
                }
                LoopSolution::Algebraic
            }
            (Err(why), _) | (_, Err(why)) => {
                errors.push(algebraic_loop(model, symbols, definitions, &syms, why));
                continue;
            }
        };
        r.loops.push(SolvedLoop {
            symbols: syms,
            nodes,
            solution,
        });
    }
    if !errors.is_empty() {
        return Err(errors);
    }
    Ok(Resolution {
        kept: Kept {
            partial: r.kept,
            pending,
            definitions: owned,
            states: states.to_vec(),
            rates: rates.to_vec(),
            done: std::cell::OnceCell::new(),
        },
        full: r.full,
        loops: r.loops,
        algebraic: r.algebraic,
    })
}

/// What the resolution has found so far.
#[derive(Default)]
struct Found {
    full: Resolved,
    kept: Resolved,
    loops: Vec<SolvedLoop>,
    algebraic: Vec<Algebraic>,
}

/// Tearing: the smallest set of a nonlinear loop's unknowns found greedily (starting from
/// the implicit laws, then adding the unknown of each equation that is nonlinear in the
/// rest) such that the other unknowns solve linearly in terms of them. Returns the torn
/// unknowns and the others' values; `None` when no proper subset will do.
fn tear(
    syms: &[Sym],
    definitions: &HashMap<Sym, Definition>,
    resolved: &Resolved,
    states: &[Sym],
    rates: &[Sym],
) -> Option<(Vec<Sym>, Resolved)> {
    let mut tears: Vec<Sym> = syms
        .iter()
        .copied()
        .filter(|u| matches!(definitions[u].rule, Rule::Implicit(_)))
        .collect();
    while tears.len() < syms.len() {
        let others: Vec<Sym> = syms
            .iter()
            .copied()
            .filter(|u| !tears.contains(u))
            .collect();
        if differentiates_unknown(&others, definitions) {
            return None;
        }
        let equations: Vec<Expr> = others
            .iter()
            .map(|u| residual_of(*u, &definitions[u].rule, resolved, &others, states, rates))
            .collect();
        match solve_linear_system(&others, &equations) {
            Ok(values) => return Some((tears, others.into_iter().zip(values).collect())),
            Err(Unsolvable::Singular | Unsolvable::TooLarge) => return None,
            Err(Unsolvable::Nonlinear) => {
                // The first equation that is not linear in the others: its unknown is torn.
                let k = equations.iter().position(|e| {
                    others.iter().any(|&v| {
                        let d = diff(e, v);
                        others.iter().any(|&w| d.depends_on(w))
                    })
                })?;
                tears.push(others[k]);
            }
        }
    }
    None
}

/// The loop's unknowns but the torn ones solved linearly, in terms of those (CAMP-G form,
/// where a kept law symbol stays a name, when `keep_laws`).
fn solve_given(
    tears: &[Sym],
    syms: &[Sym],
    definitions: &HashMap<Sym, Definition>,
    resolved: &Resolved,
    states: &[Sym],
    rates: &[Sym],
    keep_laws: bool,
) -> std::result::Result<Resolved, Unsolvable> {
    let others: Vec<Sym> = syms
        .iter()
        .copied()
        .filter(|u| !(tears.contains(u) || keep_laws && definitions[u].kept))
        .collect();
    // A rate of something still unknown cannot be differentiated.
    if differentiates_unknown(&others, definitions) {
        return Err(Unsolvable::Nonlinear);
    }
    let equations: Vec<Expr> = others
        .iter()
        .map(|u| residual_of(*u, &definitions[u].rule, resolved, &others, states, rates))
        .collect();
    let values = solve_linear_system(&others, &equations)?;
    Ok(others.into_iter().zip(values).collect())
}

/// The states (by index) that a symbol's definition reaches through other definitions.
fn state_dependencies(
    of: Sym,
    definitions: &HashMap<Sym, Definition>,
    state_index: &HashMap<Sym, usize>,
) -> Vec<usize> {
    let mut seen = rustc_hash::FxHashSet::default();
    let mut stack = vec![of];
    let mut found = Vec::new();
    while let Some(s) = stack.pop() {
        if !seen.insert(s) {
            continue;
        }
        if let Some(&i) = state_index.get(&s) {
            found.push(i);
            continue;
        }
        match definitions.get(&s).map(|d| &d.rule) {
            Some(Rule::Value(e) | Rule::Implicit(e)) => e.for_each_sym(&mut |u| stack.push(u)),
            Some(Rule::Rate(o)) => stack.push(*o),
            None => {}
        }
    }
    found
}

/// Whether each unknown can be matched to an equation that uses it (Kuhn's augmenting
/// paths): the structure determines the unknowns, so a singular system is singular for
/// its values, not its shape.
fn structurally_regular(vars: &[Sym], definitions: &HashMap<Sym, Definition>) -> bool {
    let uses: Vec<Vec<usize>> = vars
        .iter()
        .map(|u| {
            let mut used = vec![vars.iter().position(|v| v == u).unwrap_or(0)];
            match &definitions[u].rule {
                Rule::Value(e) | Rule::Implicit(e) => e.for_each_sym(&mut |s| {
                    if let Some(j) = vars.iter().position(|v| *v == s) {
                        used.push(j);
                    }
                }),
                Rule::Rate(of) => used.extend(vars.iter().position(|v| v == of)),
            }
            used.sort_unstable();
            used.dedup();
            used
        })
        .collect();
    let mut owner: Vec<Option<usize>> = vec![None; vars.len()];
    fn augment(
        eq: usize,
        uses: &[Vec<usize>],
        owner: &mut [Option<usize>],
        seen: &mut [bool],
    ) -> bool {
        for &u in &uses[eq] {
            if seen[u] {
                continue;
            }
            seen[u] = true;
            if owner[u].is_none_or(|other| augment(other, uses, owner, seen)) {
                owner[u] = Some(eq);
                return true;
            }
        }
        false
    }
    (0..vars.len()).all(|eq| augment(eq, &uses, &mut owner, &mut vec![false; vars.len()]))
}

/// Whether the loop would need the time derivative of one of its own unknowns (a DAE of
/// index above one).
fn differentiates_unknown(syms: &[Sym], definitions: &HashMap<Sym, Definition>) -> bool {
    syms.iter()
        .any(|u| matches!(definitions[u].rule, Rule::Rate(of) if syms.contains(&of)))
}

/// The equation `0 = residual` that a rule gives for its symbol `u`.
fn residual_of(
    u: Sym,
    rule: &Rule,
    resolved: &Resolved,
    unknowns: &[Sym],
    states: &[Sym],
    rates: &[Sym],
) -> Expr {
    let value = evaluate(rule, resolved, unknowns, states, rates);
    match rule {
        Rule::Implicit(_) => value,
        _ => simplify(&(Expr::Sym(u) - value)),
    }
}

/// A rule's value with what is resolved substituted; `unknowns` stay symbols.
fn evaluate(
    rule: &Rule,
    resolved: &Resolved,
    unknowns: &[Sym],
    states: &[Sym],
    rates: &[Sym],
) -> Expr {
    let lookup = |s: Sym| {
        if unknowns.contains(&s) {
            None
        } else {
            resolved.get(&s).cloned()
        }
    };
    match rule {
        // A plain copy (a junction's common variable) is resolved already.
        Rule::Value(Expr::Sym(s)) => lookup(*s).unwrap_or(Expr::Sym(*s)),
        Rule::Value(e) | Rule::Implicit(e) => simplify_substituted(e, &lookup),
        Rule::Rate(of) => {
            let value = resolved.get(of).cloned().unwrap_or(Expr::Sym(*of));
            let mut terms = Vec::new();
            for (x, rate) in states.iter().zip(rates) {
                if value.depends_on(*x) {
                    let rate_value = lookup(*rate).unwrap_or(Expr::Sym(*rate));
                    terms.push(diff(&value, *x) * rate_value);
                }
            }
            simplify(&Expr::add(terms))
        }
    }
}

fn algebraic_loop(
    model: &Model,
    symbols: &Symbols,
    definitions: &HashMap<Sym, Definition>,
    vars: &[Sym],
    why: Unsolvable,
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
    // An unknown as the model writes it (`load.f`), not by bond number (`f2`).
    let written = |s: Sym| super::naming_of(model, symbols, super::Style::Element, s);
    let through = if bond_list.is_empty() {
        String::new()
    } else {
        format!(" (bonds {})", crate::diagnostics::listing(&bond_list))
    };
    // Where the loop is, in what the user wrote: elements, else bonds, else unknowns.
    let place = match (names.is_empty(), bond_list.is_empty()) {
        (false, _) => format!("{}{through}", crate::diagnostics::listing(&names)),
        (true, false) => format!("bonds {}", crate::diagnostics::listing(&bond_list)),
        (true, true) => {
            crate::diagnostics::listing(vars.iter().map(|s| format!("`{}`", written(*s))))
        }
    };
    let mut d = match why {
                Unsolvable::Nonlinear | Unsolvable::TooLarge => Diagnostic::error(code::ALGEBRAIC_LOOP, format!("a storage element in derivative causality on a nonlinear or very large loop through {place}"))
            .note("its state would have to be differentiated through the loop: a DAE of index above one, which bgl does not reduce yet")
            .help("a compliance or resistance between the storage element and what fixes it removes the derivative causality"),
        Unsolvable::Singular if structurally_regular(vars, definitions) => Diagnostic::error(code::SINGULAR, format!("the equations through {place} are singular for these parameter values: they do not determine their unknowns"))
            .note(format!("unknowns: {}", crate::diagnostics::listing(vars.iter().map(|s| written(*s)))))
            .help("their coefficients cancel (a resistance, inertia or compliance of the opposite sign to another, say): check the signs and values of the parameters here"),
        Unsolvable::Singular => Diagnostic::error(code::SINGULAR, format!("the model is structurally singular: the equations through {place} do not determine their unknowns"))
            .note(format!("unknowns: {}", crate::diagnostics::listing(vars.iter().map(|s| written(*s)))))
            .help("some variable is fixed twice and another not at all: check the sources and the storage elements on this part of the graph"),
    };
    let mut spans: Vec<(Span, String)> = elements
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
    d
}
