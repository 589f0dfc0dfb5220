//! Junctions that do nothing are taken out before causality: a junction of two bonds
//! that passes power through (one bond in, one out) becomes one bond, and two junctions
//! of the same kind bonded together become one. Neither changes an equation: the two
//! bonds of a pass-through junction carry the same effort and flow, and a bond between
//! two 0-junctions (1-junctions) only carries their common effort (flow) and a flow
//! (effort) that their balances cancel. Bonds whose variables the model reads are kept.

use super::{BondGraph, End, Port};
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use rustc_hash::FxHashSet as HashSet;

/// What happened to a bond, in order (the graph reuses the indices of removed bonds).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Change {
    Removed(EdgeIndex),
    /// The bond now joins other nodes, under a new index: (old, new).
    Moved(EdgeIndex, EdgeIndex),
}

/// What simplification did, and how many junctions it removed (one bond goes with each).
#[derive(Debug, Default)]
pub struct Simplified {
    pub changes: Vec<Change>,
    pub junctions: usize,
}

/// Simplifies `graph` in place; `read` holds the bonds whose effort or flow appears in
/// the model's expressions, which stay (possibly moved).
pub fn simplify(graph: &mut BondGraph, read: &HashSet<EdgeIndex>) -> Simplified {
    let mut read = read.clone();
    let mut done = Simplified::default();
    let junctions = |graph: &BondGraph| -> Vec<NodeIndex> {
        graph
            .nodes()
            .filter(|&n| graph.node(n).junction().is_some())
            .collect()
    };
    loop {
        let before = done.junctions;
        for j in junctions(graph) {
            if graph.graph.contains_node(j) {
                pass_through(graph, j, &mut read, &mut done);
            }
        }
        for j in junctions(graph) {
            if graph.graph.contains_node(j) {
                merge_neighbours(graph, j, &mut read, &mut done);
            }
        }
        if done.junctions == before {
            return done;
        }
    }
}

/// `x -> j -> y` becomes `x -> y`, keeping the bond at an element (its CAMP-G name
/// comes from its bond number), else the lower-numbered one.
fn pass_through(
    graph: &mut BondGraph,
    j: NodeIndex,
    read: &mut HashSet<EdgeIndex>,
    done: &mut Simplified,
) {
    let ports = graph.ports(j);
    let [a, b] = ports[..] else {
        return;
    };
    if a.end == b.end || a.other == b.other {
        return; // two bonds in (or out) turn a sign; two bonds to one neighbour loop
    }
    let (inward, outward) = if a.end == End::Head { (a, b) } else { (b, a) };
    let at_element = |p: &Port| graph.node(p.other).element().is_some();
    let mut order = [a, b];
    order.sort_by_key(|p| (!at_element(p), graph.bond(p.bond).number));
    let Some(keep) = order.iter().find(|p| {
        let other = if p.bond == a.bond { b } else { a };
        !read.contains(&other.bond)
    }) else {
        return;
    };
    let removed = if keep.bond == a.bond { b.bond } else { a.bond };
    let bond = graph.graph[keep.bond].clone();
    graph.graph.remove_edge(removed);
    done.changes.push(Change::Removed(removed));
    graph.graph.remove_edge(keep.bond);
    graph.graph.remove_node(j);
    let new = graph.add_bond(inward.other, outward.other, bond);
    moved(keep.bond, new, read, done);
    done.junctions += 1;
}

/// Bonds from `j` to junctions of the same kind: each such neighbour's bonds move to the
/// junction that stays, and it and the bond go, until no such neighbour is left (so a
/// whole chain merges at once).
fn merge_neighbours(
    graph: &mut BondGraph,
    mut j: NodeIndex,
    read: &mut HashSet<EdgeIndex>,
    done: &mut Simplified,
) {
    let kind = graph.node(j).junction();
    loop {
        let ports = graph.ports(j);
        let Some(link) = ports.iter().find(|p| {
            p.other != j
                && graph.node(p.other).junction() == kind
                && !read.contains(&p.bond)
                && ports.iter().filter(|q| q.other == p.other).count() == 1
        }) else {
            return;
        };
        let other = link.other;
        // The junction the model named keeps its name: a port gives way to the other.
        let (stay, go) = if graph.node(j).port && !graph.node(other).port {
            (other, j)
        } else {
            (j, other)
        };
        graph.graph.remove_edge(link.bond);
        done.changes.push(Change::Removed(link.bond));
        for p in graph.ports(go) {
            let bond = graph.graph[p.bond].clone();
            graph.graph.remove_edge(p.bond);
            let new = match p.end {
                End::Head => graph.add_bond(p.other, stay, bond),
                End::Tail => graph.add_bond(stay, p.other, bond),
            };
            moved(p.bond, new, read, done);
        }
        graph.graph.remove_node(go);
        done.junctions += 1;
        j = stay;
    }
}

fn moved(old: EdgeIndex, new: EdgeIndex, read: &mut HashSet<EdgeIndex>, done: &mut Simplified) {
    if read.remove(&old) {
        read.insert(new);
    }
    done.changes.push(Change::Moved(old, new));
}
