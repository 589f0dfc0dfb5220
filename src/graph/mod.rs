//! The flat bond graph: elements and junctions as nodes, bonds as directed edges in the
//! direction of positive power (the half-arrow of `a -> b`).

use crate::source::Span;
use crate::symbolic::Expr;
use petgraph::stable_graph::{EdgeIndex, NodeIndex, StableDiGraph};
use petgraph::visit::EdgeRef;
use petgraph::Direction;

pub use crate::syntax::ast::JunctionKind;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ElementKind {
    Se,
    Sf,
    I,
    C,
    R,
    TF,
    GY,
}

impl ElementKind {
    pub const ALL: [ElementKind; 7] = [
        ElementKind::Se,
        ElementKind::Sf,
        ElementKind::I,
        ElementKind::C,
        ElementKind::R,
        ElementKind::TF,
        ElementKind::GY,
    ];

    pub fn name(self) -> &'static str {
        match self {
            ElementKind::Se => "Se",
            ElementKind::Sf => "Sf",
            ElementKind::I => "I",
            ElementKind::C => "C",
            ElementKind::R => "R",
            ElementKind::TF => "TF",
            ElementKind::GY => "GY",
        }
    }

    pub fn from_name(name: &str) -> Option<ElementKind> {
        ElementKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The one argument its law takes: `C(C = …)`, `TF(n = …)`, `Se(e = …)`.
    pub fn argument(self) -> &'static str {
        match self {
            ElementKind::Se => "e",
            ElementKind::Sf => "f",
            ElementKind::I => "I",
            ElementKind::C => "C",
            ElementKind::R => "R",
            ElementKind::TF => "n",
            ElementKind::GY => "r",
        }
    }

    pub fn describe_argument(self) -> &'static str {
        match self {
            ElementKind::Se => "the effort it imposes",
            ElementKind::Sf => "the flow it imposes",
            ElementKind::I => "the inertance, f = p/I",
            ElementKind::C => "the compliance, e = q/C",
            ElementKind::R => "the resistance, e = R·f",
            ElementKind::TF => "the modulus, e_in = n·e_out and f_out = n·f_in",
            ElementKind::GY => "the modulus, e_in = r·f_out and e_out = r·f_in",
        }
    }

    pub fn ports(self) -> usize {
        match self {
            ElementKind::TF | ElementKind::GY => 2,
            _ => 1,
        }
    }

    pub fn is_source(self) -> bool {
        matches!(self, ElementKind::Se | ElementKind::Sf)
    }

    pub fn is_storage(self) -> bool {
        matches!(self, ElementKind::I | ElementKind::C)
    }
}

/// An element's constitutive law: its argument's expression.
#[derive(Clone, Debug)]
pub struct Law {
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub enum NodeKind {
    Element(ElementKind, Law),
    Junction(JunctionKind),
}

#[derive(Clone, Debug)]
pub struct Node {
    pub name: String,
    pub kind: NodeKind,
    /// The whole declaration.
    pub span: Span,
    pub name_span: Span,
}

impl Node {
    pub fn element(&self) -> Option<ElementKind> {
        match &self.kind {
            NodeKind::Element(k, _) => Some(*k),
            NodeKind::Junction(_) => None,
        }
    }

    pub fn law(&self) -> Option<&Law> {
        match &self.kind {
            NodeKind::Element(_, law) => Some(law),
            NodeKind::Junction(_) => None,
        }
    }

    pub fn junction(&self) -> Option<JunctionKind> {
        match &self.kind {
            NodeKind::Junction(j) => Some(*j),
            NodeKind::Element(..) => None,
        }
    }

    /// `C`, `TF`, `0-junction`: what it is, for messages.
    pub fn kind_name(&self) -> &'static str {
        match &self.kind {
            NodeKind::Element(k, _) => k.name(),
            NodeKind::Junction(JunctionKind::Zero) => "0-junction",
            NodeKind::Junction(JunctionKind::One) => "1-junction",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Bond {
    pub number: u32,
    pub span: Span,
}

/// Which end of a bond: the tail (`a` in `a -> b`) or the head.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum End {
    Tail,
    Head,
}

impl End {
    pub fn other(self) -> End {
        match self {
            End::Tail => End::Head,
            End::Head => End::Tail,
        }
    }
}

/// A bond as seen from one of its nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Port {
    pub bond: EdgeIndex,
    /// The node's end of the bond.
    pub end: End,
    /// The node at the other end.
    pub other: NodeIndex,
}

impl Port {
    /// +1 when power flows into the node along this bond, −1 when out.
    pub fn inward(&self) -> f64 {
        match self.end {
            End::Head => 1.0,
            End::Tail => -1.0,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct BondGraph {
    pub graph: StableDiGraph<Node, Bond>,
}

impl BondGraph {
    pub fn add_node(&mut self, node: Node) -> NodeIndex {
        self.graph.add_node(node)
    }

    pub fn add_bond(&mut self, from: NodeIndex, to: NodeIndex, bond: Bond) -> EdgeIndex {
        self.graph.add_edge(from, to, bond)
    }

    pub fn node(&self, n: NodeIndex) -> &Node {
        &self.graph[n]
    }

    pub fn bond(&self, b: EdgeIndex) -> &Bond {
        &self.graph[b]
    }

    pub fn nodes(&self) -> impl Iterator<Item = NodeIndex> + '_ {
        self.graph.node_indices()
    }

    /// Bonds in ascending number.
    pub fn bonds(&self) -> Vec<EdgeIndex> {
        let mut bonds: Vec<EdgeIndex> = self.graph.edge_indices().collect();
        bonds.sort_by_key(|b| self.graph[*b].number);
        bonds
    }

    pub fn bond_count(&self) -> usize {
        self.graph.edge_count()
    }

    /// The bond's (tail, head).
    pub fn ends(&self, b: EdgeIndex) -> (NodeIndex, NodeIndex) {
        self.graph
            .edge_endpoints(b)
            .expect("bond indices come from this graph")
    }

    pub fn node_at(&self, b: EdgeIndex, end: End) -> NodeIndex {
        let (tail, head) = self.ends(b);
        match end {
            End::Tail => tail,
            End::Head => head,
        }
    }

    /// The bonds of a node, in ascending bond number.
    pub fn ports(&self, n: NodeIndex) -> Vec<Port> {
        let mut ports: Vec<Port> = self
            .graph
            .edges_directed(n, Direction::Outgoing)
            .map(|e| Port {
                bond: e.id(),
                end: End::Tail,
                other: e.target(),
            })
            .chain(
                self.graph
                    .edges_directed(n, Direction::Incoming)
                    .map(|e| Port {
                        bond: e.id(),
                        end: End::Head,
                        other: e.source(),
                    }),
            )
            .collect();
        ports.sort_by_key(|p| self.graph[p.bond].number);
        ports
    }

    pub fn element_count(&self) -> usize {
        self.graph
            .node_weights()
            .filter(|n| n.element().is_some())
            .count()
    }
}
