//! How symbols are named in printed equations.

use crate::graph::ElementKind;
use crate::model::{Model, SymKind, Symbols};
use crate::symbolic::Sym;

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
        return symbols.name(s).to_string();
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
