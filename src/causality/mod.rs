//! Causal assignment by SCAP: sources first, then storage in integral causality, then
//! resistors, then any bond still open, propagating through junctions, TF and GY after
//! each step. Every stroke remembers which element it came from, so conflicts and
//! derivative causality can name the causal path.

use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::{BondGraph, ElementKind, End, JunctionKind, LawForm, Port};
use petgraph::stable_graph::{EdgeIndex, NodeIndex};

/// How a storage element ended up.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StorageCausality {
    Integral,
    Derivative,
}

/// One bond's causal stroke and where it came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stroke {
    /// The end that receives effort: the end the causal stroke is drawn at.
    pub at: End,
    /// The element whose choice led here.
    pub origin: NodeIndex,
    /// The bond whose stroke forced this one, if it was propagated.
    pub via: Option<EdgeIndex>,
}

#[derive(Clone, Debug)]
pub struct Causality {
    strokes: Vec<Option<Stroke>>,
    /// Storage elements in declaration order.
    pub storage: Vec<(NodeIndex, StorageCausality)>,
    /// Resistors whose causality had to be chosen freely: each closes an algebraic loop.
    pub arbitrary: Vec<NodeIndex>,
}

impl Causality {
    pub fn stroke(&self, b: EdgeIndex) -> Stroke {
        self.strokes[b.index()].expect("every bond is assigned")
    }

    /// Does the node at `port` receive effort on that bond?
    pub fn receives_effort(&self, port: &Port) -> bool {
        self.stroke(port.bond).at == port.end
    }

    /// The bonds from a stroke back to the element that caused it.
    pub fn path(&self, b: EdgeIndex) -> Vec<EdgeIndex> {
        let mut path = vec![b];
        let mut at = b;
        while let Some(via) = self.strokes[at.index()].and_then(|s| s.via) {
            if path.contains(&via) {
                break;
            }
            path.push(via);
            at = via;
        }
        path.reverse();
        path
    }
}

/// Assigns causality to every bond; conflicts and derivative causality are errors here.
pub fn assign(graph: &BondGraph) -> Result<Causality> {
    assign_preferring(graph, &[])
}

/// The same, offering integral causality to the storage elements in `first` before any
/// other.
pub fn assign_preferring(graph: &BondGraph, first: &[NodeIndex]) -> Result<Causality> {
    let mut scap = Scap {
        graph,
        strokes: vec![
            None;
            graph
                .graph
                .edge_indices()
                .map(|e| e.index() + 1)
                .max()
                .unwrap_or(0)
        ],
        work: Vec::new(),
        queued: vec![
            false;
            graph
                .graph
                .node_indices()
                .map(|n| n.index() + 1)
                .max()
                .unwrap_or(0)
        ],
        errors: Vec::new(),
    };
    let elements: Vec<(NodeIndex, ElementKind)> = graph
        .nodes()
        .filter_map(|n| graph.node(n).element().map(|k| (n, k)))
        .collect();
    let first_port = |n: NodeIndex| graph.ports(n).into_iter().next();

    // 1. Sources, all at once so that two on one junction meet there: Se imposes
    // effort, Sf flow.
    for &(n, kind) in &elements {
        let Some(p) = first_port(n) else { continue };
        let at = match kind {
            ElementKind::Se => p.end.other(),
            ElementKind::Sf => p.end,
            _ => continue,
        };
        scap.impose(n, p.bond, at, n, None);
    }
    scap.propagate();
    // 2. Storage, preferring integral causality: a C imposes effort, an I flow. Those
    // with a law of their own come first, whatever the order of declaration: of two
    // storage elements that fix each other, the one left in derivative causality must
    // have its state solved from its law, which a linear modulus always allows.
    let mut storage: Vec<(NodeIndex, ElementKind)> = elements.clone();
    storage.sort_by_key(|&(n, _)| {
        let own_law = !graph
            .node(n)
            .law()
            .is_some_and(|l| l.form == LawForm::Modulus);
        (!first.contains(&n), !own_law)
    });
    for &(n, kind) in &storage {
        let Some(p) = first_port(n) else { continue };
        if scap.strokes[p.bond.index()].is_some() {
            continue;
        }
        let at = match kind {
            ElementKind::C => p.end.other(),
            ElementKind::I => p.end,
            _ => continue,
        };
        scap.impose(n, p.bond, at, n, None);
        scap.propagate();
    }
    // 3. Resistors still open: resistance causality, chosen freely.
    let mut arbitrary = Vec::new();
    for &(n, kind) in &elements {
        let Some(p) = first_port(n) else { continue };
        if kind != ElementKind::R || scap.strokes[p.bond.index()].is_some() {
            continue;
        }
        arbitrary.push(n);
        scap.impose(n, p.bond, p.end.other(), n, None);
        scap.propagate();
    }
    // 4. Bonds between junctions still open.
    for b in graph.bonds() {
        if scap.strokes[b.index()].is_none() {
            let (tail, _) = graph.ends(b);
            scap.impose(tail, b, End::Head, tail, None);
            scap.propagate();
        }
    }

    // A junction whose every bond had its common variable imposed from outside has none
    // left to balance them.
    for n in graph.nodes() {
        let Some(kind) = graph.node(n).junction() else {
            continue;
        };
        let ports = graph.ports(n);
        let special = ports.iter().filter(|p| {
            scap.strokes[p.bond.index()].is_some_and(|s| match kind {
                JunctionKind::Zero => s.at == p.end,
                JunctionKind::One => s.at != p.end,
            })
        });
        if special.count() == 0 && !ports.is_empty() {
            let origins: Vec<(EdgeIndex, NodeIndex)> = ports
                .iter()
                .filter_map(|p| scap.strokes[p.bond.index()].map(|s| (p.bond, s.origin)))
                .collect();
            scap.errors.push(unbalanced(graph, n, kind, &origins));
        }
    }

    let mut causality = Causality {
        strokes: scap.strokes,
        storage: Vec::new(),
        arbitrary,
    };
    let errors = scap.errors;
    for &(n, kind) in &elements {
        let Some(p) = first_port(n) else { continue };
        let Some(stroke) = causality.strokes[p.bond.index()] else {
            continue;
        };
        let integral = match kind {
            ElementKind::C => stroke.at != p.end,
            ElementKind::I => stroke.at == p.end,
            _ => continue,
        };
        if integral {
            causality.storage.push((n, StorageCausality::Integral));
        } else {
            causality.storage.push((n, StorageCausality::Derivative));
        }
    }
    if errors.is_empty() {
        Ok(causality)
    } else {
        Err(errors)
    }
}

struct Scap<'g> {
    graph: &'g BondGraph,
    strokes: Vec<Option<Stroke>>,
    work: Vec<NodeIndex>,
    /// Whether a node is in `work` already: a junction of N bonds that sets them all is
    /// looked at again once, not N times (which made a star of resistors quadratic).
    queued: Vec<bool>,
    errors: Vec<Diagnostic>,
}

impl Scap<'_> {
    /// Sets one stroke, or reports a conflict if the bond already has the other one.
    fn impose(
        &mut self,
        at_node: NodeIndex,
        b: EdgeIndex,
        at: End,
        origin: NodeIndex,
        via: Option<EdgeIndex>,
    ) {
        match self.strokes[b.index()] {
            Some(s) if s.at == at => {}
            Some(s) => {
                let d = conflict(self.graph, at_node, &[(b, s.origin), (b, origin)]);
                if !self.errors.contains(&d) {
                    self.errors.push(d);
                }
            }
            None => {
                self.strokes[b.index()] = Some(Stroke { at, origin, via });
                let (tail, head) = self.graph.ends(b);
                for n in [tail, head] {
                    if !std::mem::replace(&mut self.queued[n.index()], true) {
                        self.work.push(n);
                    }
                }
            }
        }
    }

    fn propagate(&mut self) {
        while let Some(n) = self.work.pop() {
            self.queued[n.index()] = false;
            self.constrain(n);
        }
    }

    /// Applies the causal rule of one junction or two-port.
    fn constrain(&mut self, n: NodeIndex) {
        let node = self.graph.node(n);
        let ports = self.graph.ports(n);
        let stroke = |p: &Port, strokes: &[Option<Stroke>]| strokes[p.bond.index()];
        // For a 0-junction the one special bond brings effort in (stroke at the junction);
        // for a 1-junction it brings flow in (stroke at the far end).
        let special_at = |p: &Port, kind: JunctionKind| match kind {
            JunctionKind::Zero => p.end,
            JunctionKind::One => p.end.other(),
        };
        if let Some(kind) = node.junction() {
            let special: Vec<&Port> = ports
                .iter()
                .filter(|p| stroke(p, &self.strokes).is_some_and(|s| s.at == special_at(p, kind)))
                .collect();
            match special.as_slice() {
                [] => {
                    let open: Vec<&Port> = ports
                        .iter()
                        .filter(|p| stroke(p, &self.strokes).is_none())
                        .collect();
                    if let [last] = open.as_slice() {
                        let from = ports.iter().find(|p| p.bond != last.bond).map(|p| p.bond);
                        let origin = from
                            .and_then(|b| self.strokes[b.index()])
                            .map_or(n, |s| s.origin);
                        self.impose(n, last.bond, special_at(last, kind), origin, from);
                    }
                }
                [one] => {
                    let s = stroke(one, &self.strokes).expect("special bonds are assigned");
                    let one_bond = one.bond;
                    for p in ports.iter().filter(|p| p.bond != one_bond) {
                        self.impose(
                            n,
                            p.bond,
                            special_at(p, kind).other(),
                            s.origin,
                            Some(one_bond),
                        );
                    }
                }
                [a, b, ..] => {
                    let origins: Vec<(EdgeIndex, NodeIndex)> = [a, b]
                        .iter()
                        .map(|p| (p.bond, stroke(p, &self.strokes).expect("assigned").origin))
                        .collect();
                    let d = conflict(self.graph, n, &origins);
                    if !self.errors.contains(&d) {
                        self.errors.push(d);
                    }
                }
            }
            return;
        }
        let Some(kind) = node.element().filter(|k| k.ports() == 2) else {
            return;
        };
        let [a, c] = ports.as_slice() else { return };
        for (from, to) in [(a, c), (c, a)] {
            let Some(s) = stroke(from, &self.strokes) else {
                continue;
            };
            let receives = s.at == from.end;
            // A TF passes effort through; a GY turns effort on one side into flow on the other.
            let to_receives = if kind.is_transformer() {
                !receives
            } else {
                receives
            };
            let at = if to_receives { to.end } else { to.end.other() };
            self.impose(n, to.bond, at, s.origin, Some(from.bond));
        }
    }
}

fn conflict(graph: &BondGraph, at: NodeIndex, origins: &[(EdgeIndex, NodeIndex)]) -> Diagnostic {
    let node = graph.node(at);
    let names: Vec<String> = origins
        .iter()
        .map(|(_, o)| format!("`{}`", graph.node(*o).name))
        .collect();
    let what = match node.junction() {
        Some(JunctionKind::Zero) => "effort",
        Some(JunctionKind::One) => "flow",
        None => "causality",
    };
    // The same choice coming back around a loop of junctions and two-ports.
    let looped = origins.iter().all(|(_, o)| *o == origins[0].1);
    let message = if looped {
        format!(
            "causal conflict at {} `{}`: the causality around a loop through it contradicts itself",
            node.kind_name(),
            node.name
        )
    } else {
        format!(
            "causal conflict at {} `{}`: {what} imposed by both {}",
            node.kind_name(),
            node.name,
            names.join(" and ")
        )
    };
    let mut d = Diagnostic::error(code::CAUSAL_CONFLICT, message)
        .primary(node.name_span, format!("{what} is fixed twice here"));
    let mut seen = Vec::new();
    for (_, o) in origins {
        if !seen.contains(o) {
            seen.push(*o);
            let origin = graph.node(*o);
            let label = if looped {
                format!(
                    "the causality chosen at `{}` comes back contradicted",
                    origin.name
                )
            } else {
                format!("`{}` ({}) imposes it", origin.name, origin.kind_name())
            };
            d = d.secondary(origin.name_span, label);
        }
    }
    d.help(match node.junction() {
        _ if looped => "a loop of junctions and two-ports allows no consistent causality; put a storage or resistance element on it, or remove a bond",
        Some(JunctionKind::One) => "a 1-junction has one flow: two flow sources on it contradict each other; remove one, or join them through a 0-junction with a resistor",
        Some(JunctionKind::Zero) => "a 0-junction has one effort: two effort sources on it contradict each other; remove one, or join them through a 1-junction with a resistor",
        None => "the sources on either side fix the same variable; remove one of them",
    })
}

fn unbalanced(
    graph: &BondGraph,
    at: NodeIndex,
    kind: JunctionKind,
    origins: &[(EdgeIndex, NodeIndex)],
) -> Diagnostic {
    let node = graph.node(at);
    let (common, balanced) = match kind {
        JunctionKind::Zero => ("effort", "flow"),
        JunctionKind::One => ("flow", "effort"),
    };
    let mut d = Diagnostic::error(
        code::CAUSAL_CONFLICT,
        format!("causal conflict at {} `{}`: the {balanced} of every bond is imposed, so none can balance the others", node.kind_name(), node.name),
    )
    .primary(node.name_span, format!("nothing here decides the common {common}"));
    let mut seen = Vec::new();
    for (_, o) in origins {
        if !seen.contains(o) {
            seen.push(*o);
            let origin = graph.node(*o);
            d = d.secondary(
                origin.name_span,
                format!("`{}` ({}) imposes one", origin.name, origin.kind_name()),
            );
        }
    }
    d.help(format!("the {balanced}s at a {} must add up; bond a storage element or a resistor to it so that one of them can adjust", node.kind_name()))
}

/// Which element forces a storage element into derivative causality, and along which bonds.
pub fn derivative_cause(graph: &BondGraph, causality: &Causality, n: NodeIndex) -> String {
    let Some(port) = graph.ports(n).into_iter().next() else {
        return String::new();
    };
    let stroke = causality.stroke(port.bond);
    let path: Vec<String> = causality
        .path(port.bond)
        .iter()
        .map(|b| graph.bond(*b).number.to_string())
        .collect();
    format!(
        "`{}` is fixed by `{}` through bond{} {}",
        graph.node(n).name,
        graph.node(stroke.origin).name,
        if path.len() == 1 { "" } else { "s" },
        path.join(" → ")
    )
}
