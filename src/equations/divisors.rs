//! Storage in derivative causality whose state is found by dividing by something that can
//! vanish: a crank-slider whose crank is the dependent inertia divides by the crank's
//! moment arm, zero at every dead centre. The pipeline tries such a model the other way
//! round, and warns where that does not help.

use super::{naming_of, Equations, Style};
use crate::causality::{derivative_cause, Causality};
use crate::diagnostics::{code, Diagnostic};
use crate::model::{Model, SymKind};
use crate::symbolic::{vanishing_divisor, Expr, Printer, Sign, Sym};
use petgraph::stable_graph::NodeIndex;

/// The dependent storage elements whose state is divided by something that varies and
/// whose form does not rule out zero, with that divisor. Parameters count with the sign
/// of their values as declared.
pub fn vanishing(model: &Model, equations: &Equations) -> Vec<(NodeIndex, Expr)> {
    if equations.dependent.is_empty() {
        return Vec::new();
    }
    let values = model.constant_values(&[]).unwrap_or_default();
    let symbols = &equations.symbols;
    let varies = |s: Sym| {
        !matches!(
            symbols.kind(s),
            SymKind::Parameter(_) | SymKind::Constant(_)
        )
    };
    let of_sym = |s: Sym| match symbols.kind(s) {
        SymKind::Constant(v) => Sign::of_number(v),
        SymKind::Parameter(_) => values
            .get(s.0 as usize)
            .map_or(Sign::Unknown, |v| Sign::of_number(*v)),
        _ => Sign::Unknown,
    };
    equations
        .dependent
        .iter()
        .filter_map(|(n, _, value)| Some((*n, vanishing_divisor(value, &varies, &of_sym)?)))
        .collect()
}

/// The warning for a dependent storage element whose state divides by `divisor`.
pub fn warning(
    model: &Model,
    equations: &Equations,
    causality: &Causality,
    n: NodeIndex,
    divisor: &Expr,
) -> Diagnostic {
    let node = model.graph.node(n);
    let name = |s: Sym| naming_of(model, &equations.symbols, Style::Element, s);
    let divisor = Printer::new(&name).tidied().print(divisor);
    Diagnostic::warning(
        code::VANISHING_DIVISOR,
        format!(
            "the state of {} `{}` is found by dividing by `{divisor}`, which can be zero",
            node.kind_name(),
            node.name
        ),
    )
    .primary(node.name_span, derivative_cause(&model.graph, causality, n))
    .note("where the divisor is zero the state equations are singular: the run fails there, or steps over it with a wrong answer; no other choice of causality avoids it in this model")
    .help("put a compliance (a stiff C) or a resistance between the storage elements that fix each other, so that each keeps its own state")
}
