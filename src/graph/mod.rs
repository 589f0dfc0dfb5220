//! The flat bond graph: elements and junctions as nodes, bonds as directed edges in the
//! direction of positive power (the half-arrow of `a -> b`).

use crate::source::Span;
use crate::symbolic::Expr;
use petgraph::stable_graph::{EdgeIndex, NodeIndex, StableDiGraph};
use petgraph::visit::EdgeRef;
use petgraph::Direction;
use smallvec::SmallVec;

/// A junction's kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JunctionKind {
    /// Common effort.
    Zero,
    /// Common flow.
    One,
}

impl From<crate::syntax::ast::JunctionKind> for JunctionKind {
    fn from(k: crate::syntax::ast::JunctionKind) -> JunctionKind {
        match k {
            crate::syntax::ast::JunctionKind::Zero => JunctionKind::Zero,
            crate::syntax::ast::JunctionKind::One => JunctionKind::One,
        }
    }
}

impl JunctionKind {
    /// `0` or `1`, as drawn and as written.
    pub fn symbol(self) -> &'static str {
        match self {
            JunctionKind::Zero => "0",
            JunctionKind::One => "1",
        }
    }
}

/// The variables an element's law may be written in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum OwnVar {
    E,
    F,
    P,
    Q,
}

impl OwnVar {
    pub const ALL: [OwnVar; 4] = [OwnVar::E, OwnVar::F, OwnVar::P, OwnVar::Q];

    pub fn name(self) -> &'static str {
        match self {
            OwnVar::E => "e",
            OwnVar::F => "f",
            OwnVar::P => "p",
            OwnVar::Q => "q",
        }
    }
}

pub mod simplify;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ElementKind {
    Se,
    Sf,
    I,
    C,
    R,
    TF,
    GY,
    MTF,
    MGY,
}

impl ElementKind {
    pub const ALL: [ElementKind; 9] = [
        ElementKind::Se,
        ElementKind::Sf,
        ElementKind::I,
        ElementKind::C,
        ElementKind::R,
        ElementKind::TF,
        ElementKind::GY,
        ElementKind::MTF,
        ElementKind::MGY,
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
            ElementKind::MTF => "MTF",
            ElementKind::MGY => "MGY",
        }
    }

    pub fn from_name(name: &str) -> Option<ElementKind> {
        ElementKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// The ways its law may be given: argument name, form, and the own variable it may use.
    pub fn laws(self) -> &'static [(&'static str, LawForm, Option<OwnVar>)] {
        use LawForm::*;
        match self {
            ElementKind::Se => &[("e", Value, None)],
            ElementKind::Sf => &[("f", Value, None)],
            ElementKind::I => &[("I", Modulus, None), ("f", Flow, Some(OwnVar::P))],
            ElementKind::C => &[("C", Modulus, None), ("e", Effort, Some(OwnVar::Q))],
            ElementKind::R => &[
                ("R", Modulus, None),
                ("e", Effort, Some(OwnVar::F)),
                ("f", Flow, Some(OwnVar::E)),
            ],
            ElementKind::TF => &[("n", Modulus, None)],
            ElementKind::GY | ElementKind::MGY => &[("r", Modulus, None)],
            ElementKind::MTF => &[("m", Modulus, None)],
        }
    }

    /// The start-value argument of a storage element.
    pub fn start_argument(self) -> Option<&'static str> {
        match self {
            ElementKind::I => Some("p0"),
            ElementKind::C => Some("q0"),
            _ => None,
        }
    }

    /// How its laws read, for help texts.
    pub fn describe(self) -> &'static str {
        match self {
            ElementKind::Se => "`e = …`, the effort it imposes",
            ElementKind::Sf => "`f = …`, the flow it imposes",
            ElementKind::I => "`I = …` (f = p/I) or `f = …` in its momentum p; `p0 = …` starts it",
            ElementKind::C => {
                "`C = …` (e = q/C) or `e = …` in its displacement q; `q0 = …` starts it"
            }
            ElementKind::R => {
                "`R = …` (e = R·f), `e = …` in its flow f, or `f = …` in its effort e"
            }
            ElementKind::TF => "`n = …`: e_in = n·e_out, f_out = n·f_in",
            ElementKind::MTF => "`m = …`: e_in = m·e_out, f_out = m·f_in",
            ElementKind::GY | ElementKind::MGY => "`r = …`: e_in = r·f_out, e_out = r·f_in",
        }
    }

    pub fn ports(self) -> usize {
        match self {
            ElementKind::TF | ElementKind::GY | ElementKind::MTF | ElementKind::MGY => 2,
            _ => 1,
        }
    }

    pub fn is_transformer(self) -> bool {
        matches!(self, ElementKind::TF | ElementKind::MTF)
    }

    pub fn is_gyrator(self) -> bool {
        matches!(self, ElementKind::GY | ElementKind::MGY)
    }

    pub fn is_source(self) -> bool {
        matches!(self, ElementKind::Se | ElementKind::Sf)
    }

    pub fn is_storage(self) -> bool {
        matches!(self, ElementKind::I | ElementKind::C)
    }
}

/// What a law's expression gives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LawForm {
    /// A source's effort or flow.
    Value,
    /// A linear modulus: I, C, R, n, m or r.
    Modulus,
    /// The effort, in the element's own flow or displacement.
    Effort,
    /// The flow, in the element's own effort or momentum.
    Flow,
}

/// An element's constitutive law.
#[derive(Clone, Debug)]
pub struct Law {
    pub form: LawForm,
    pub value: Expr,
    pub span: Span,
    /// The start value of a storage element's state (zero when not given).
    pub start: Option<Expr>,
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
    /// A component's port: a junction of one bond inside and one outside.
    pub port: bool,
    /// Flattened from a component: the outermost instance's declaration in the model.
    pub instance: Option<Span>,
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

    pub fn node_count(&self) -> usize {
        self.graph.node_count()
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

    /// The bonds of a node, in ascending bond number (a few, as most nodes have, held
    /// without allocating).
    pub fn ports(&self, n: NodeIndex) -> SmallVec<[Port; 4]> {
        let mut ports: SmallVec<[Port; 4]> = self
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
