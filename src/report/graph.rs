//! The bond graph as Graphviz's DOT: each element and junction a node, each bond an edge
//! with its half-arrow (power's direction), its causal stroke (a bar at the end that
//! receives effort) and its number; storage in derivative causality and the elements of
//! algebraic loops coloured, as 20-sim does.

use crate::causality::StorageCausality;
use crate::graph::End;
use crate::pipeline::Analysis;
use petgraph::stable_graph::NodeIndex;
use std::collections::HashSet;
use std::fmt::Write;

/// `dot -Tsvg` draws it.
pub fn graph_dot(a: &Analysis) -> String {
    let g = &a.model.graph;
    let (derivative, on_loops) = marked(a);
    let mut out = String::new();
    let _ = writeln!(out, "digraph {} {{", quoted(&a.model.name));
    let _ = writeln!(out, "  rankdir=LR;");
    let _ = writeln!(out, "  node [shape=plaintext, fontname=\"sans-serif\"];");
    let _ = writeln!(out, "  edge [fontname=\"sans-serif\", fontsize=10];");
    for n in g.nodes() {
        let node = g.node(n);
        let label = match node.junction() {
            Some(j) => format!("{}\\n{}", j.symbol(), node.name),
            None => format!("{}: {}", node.kind_name(), node.name),
        };
        let colour = if derivative.contains(&n) {
            ", fontcolor=red, tooltip=\"derivative causality\""
        } else if on_loops.contains(&n) {
            ", fontcolor=darkorange, tooltip=\"on an algebraic loop\""
        } else {
            ""
        };
        let _ = writeln!(out, "  n{} [label={}{colour}];", n.index(), quoted(&label));
    }
    for b in g.bonds() {
        let (tail, head) = (g.node_at(b, End::Tail), g.node_at(b, End::Head));
        // The bar is drawn at the end that receives effort.
        let stroke = a.causality.stroke(b).at;
        let arrows = match stroke {
            End::Head => "arrowhead=teelvee",
            End::Tail => "dir=both, arrowtail=tee, arrowhead=lvee",
        };
        let _ = writeln!(
            out,
            "  n{} -> n{} [label=\"{}\", {arrows}];",
            tail.index(),
            head.index(),
            g.bond(b).number
        );
    }
    out.push_str("}\n");
    out
}

/// The storage elements in derivative causality, and the elements on algebraic loops:
/// what a drawing colours.
pub(super) fn marked(a: &Analysis) -> (HashSet<NodeIndex>, HashSet<NodeIndex>) {
    let g = &a.model.graph;
    let derivative = a
        .causality
        .storage
        .iter()
        .filter(|(_, c)| *c == StorageCausality::Derivative)
        .map(|(n, _)| *n)
        .collect();
    let on_loops = a
        .equations
        .loops
        .iter()
        .flat_map(|l| l.nodes.iter().copied())
        .filter(|&n| g.node(n).element().is_some())
        .collect();
    (derivative, on_loops)
}

/// A DOT string: quotes escaped (names have no backslashes; the labels' `\n` are line
/// breaks).
fn quoted(text: &str) -> String {
    let escaped = text.replace('"', "\\\"");
    format!("\"{escaped}\"")
}
