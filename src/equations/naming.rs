//! How symbols are named in printed equations.

use crate::graph::{ElementKind, JunctionKind};
use crate::model::{Model, SymKind, Symbols};
use crate::symbolic::Sym;
use petgraph::stable_graph::EdgeIndex;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Style {
    /// `der(I5.p) = …` with laws substituted, in the model's own parameters.
    #[default]
    Element,
    /// CAMP-G: states `P5`, `Q2`; moduli and sources by type and bond number (`I5`, `SE4`).
    Campg,
}

/// The name of a symbol in a style.
pub fn name(model: &Model, symbols: &Symbols, style: Style, s: Sym) -> String {
    let kind = symbols.kind(s);
    if style == Style::Element {
        return match kind {
            SymKind::Effort(b) => bond_variable(model, b, true),
            SymKind::Flow(b) => bond_variable(model, b, false),
            _ => None,
        }
        .unwrap_or_else(|| symbols.name(s).to_string());
    }
    match kind {
        SymKind::State(n) => {
            let letter = if model.graph.node(n).element() == Some(ElementKind::I) {
                "P"
            } else {
                "Q"
            };
            format!("{letter}{}", first_bond(model, n))
        }
        SymKind::Modulus(n) | SymKind::Source(n) => {
            let kind = model.graph.node(n).element().map_or("X", |k| k.name());
            format!("{}{}", kind.to_uppercase(), first_bond(model, n))
        }
        _ => symbols.name(s).to_string(),
    }
}

/// A bond's effort or flow (an algebraic unknown, say) as the language writes it: the
/// variable of the one-port element at one of its ends (its flow only where the bond
/// points into it, so that the sign is the same), else the junction's common variable,
/// else `bond[n].e`. None for a bond that simplification took out of the graph.
fn bond_variable(model: &Model, b: EdgeIndex, effort: bool) -> Option<String> {
    let g = &model.graph;
    let (from, to) = g.graph.edge_endpoints(b)?;
    let element = [to, from]
        .into_iter()
        .find(|&n| g.node(n).element().is_some_and(|k| k.ports() == 1) && (effort || n == to));
    if let Some(n) = element {
        return Some(format!(
            "{}.{}",
            g.node(n).name,
            if effort { "e" } else { "f" }
        ));
    }
    let common = if effort {
        JunctionKind::Zero
    } else {
        JunctionKind::One
    };
    if let Some(n) = [from, to]
        .into_iter()
        .find(|&n| g.node(n).junction() == Some(common))
    {
        return Some(format!(
            "{}.{}",
            g.node(n).name,
            if effort { "e" } else { "f" }
        ));
    }
    let number = g.bond(b).number;
    Some(format!("bond[{number}].{}", if effort { "e" } else { "f" }))
}

fn first_bond(model: &Model, n: petgraph::stable_graph::NodeIndex) -> u32 {
    model
        .graph
        .ports(n)
        .first()
        .map_or(0, |p| model.graph.bond(p.bond).number)
}

/// The left-hand side of a state's equation.
pub fn derivative(state_name: &str, style: Style) -> String {
    match style {
        Style::Element => format!("der({state_name})"),
        Style::Campg => format!("d{state_name}"),
    }
}
