//! The energy audit (`--energy`): each storage element's stored energy, each resistor's
//! dissipated power and each source's delivered power as outputs, the net energy put in
//! as a state integrated with the run, and their balance, which stays constant in a
//! model whose laws conserve energy. What the audit then says of a run: the balance's
//! drift against the run's energy, a storage element whose energy went negative, a
//! resistor that gave power.

use crate::diagnostics::{code, Diagnostic};
use crate::graph::{ElementKind, End, LawForm, OwnVar};
use crate::model::{AuxState, Model, Output, SymKind};
use crate::report::ColumnSummary;
use crate::symbolic::{format_number, Expr, Sym};

/// The balance's name: stored energy less the net energy put in.
pub const BALANCE: &str = "balance";
const STORED: &str = "E(total)";
const NET: &str = "W(net)";

/// 8-point Gauss–Legendre nodes and weights on [-1, 1]: exact for laws of degree 15.
const GAUSS: [(f64, f64); 8] = [
    (-0.9602898564975363, 0.1012285362903763),
    (-0.7966664774136267, 0.2223810344533745),
    (-0.525532409916329, 0.3137066458778873),
    (-0.1834346424956498, 0.362683783378362),
    (0.1834346424956498, 0.362683783378362),
    (0.525532409916329, 0.3137066458778873),
    (0.7966664774136267, 0.2223810344533745),
    (0.9602898564975363, 0.1012285362903763),
];

/// Adds the audit's outputs and its state to the model.
pub fn add_energy(model: &mut Model) {
    let own = |v: OwnVar| model.symbols.find(SymKind::Own(v));
    let g = &model.graph;
    let mut outputs: Vec<(String, Expr, crate::source::Span, &'static str)> = Vec::new();
    let (mut stored, mut net) = (Vec::new(), Vec::new());
    for n in g.nodes() {
        let node = g.node(n);
        let (Some(kind), Some(law)) = (node.element(), node.law()) else {
            continue;
        };
        let Some(&port) = g.ports(n).first() else {
            continue;
        };
        let Some(&(e, f)) = model.bond_vars.get(&port.bond) else {
            continue;
        };
        // Power into the element: positive along the half-arrow when it is the head.
        let into = |sign: f64| Expr::mul(vec![Expr::Num(sign), Expr::Sym(e), Expr::Sym(f)]);
        let inward = if port.end == End::Head { 1.0 } else { -1.0 };
        match kind {
            ElementKind::C | ElementKind::I => {
                let Some(&x) = model.storage.get(&n) else {
                    continue;
                };
                let var = if kind == ElementKind::C {
                    OwnVar::Q
                } else {
                    OwnVar::P
                };
                let energy = match law.form {
                    // e = q/C, f = p/I: x²/2 over the modulus.
                    LawForm::Modulus => Some(Expr::mul(vec![
                        Expr::Num(0.5),
                        Expr::pow(Expr::Sym(x), Expr::Num(2.0)),
                        Expr::recip(law.value.clone()),
                    ])),
                    LawForm::Effort | LawForm::Flow => {
                        own(var).map(|o| quadrature(&law.value, o, x))
                    }
                    LawForm::Value => None,
                };
                if let Some(energy) = energy {
                    stored.push(energy.clone());
                    outputs.push((
                        format!("E({})", node.name),
                        energy,
                        node.name_span,
                        "stored energy",
                    ));
                }
            }
            ElementKind::R => {
                let p = into(inward);
                net.push(-p.clone());
                outputs.push((
                    format!("P({})", node.name),
                    p,
                    node.name_span,
                    "dissipated power",
                ));
            }
            ElementKind::Se | ElementKind::Sf => {
                let p = into(-inward);
                net.push(p.clone());
                outputs.push((
                    format!("P({})", node.name),
                    p,
                    node.name_span,
                    "delivered power",
                ));
            }
            _ => {}
        }
    }
    let span = model.name_span;
    let total = Expr::add(stored);
    let w = model
        .symbols
        .add(NET, SymKind::AuxState(model.aux_states.len()));
    model.aux_states.push(AuxState {
        name: NET.to_string(),
        sym: w,
        start: Expr::zero(),
        derivative: Expr::add(net),
        doc: Some("net energy put in by the sources, less what the resistors took".into()),
        span,
    });
    outputs.push((STORED.to_string(), total.clone(), span, "stored energy"));
    outputs.push((
        BALANCE.to_string(),
        total - Expr::Sym(w),
        span,
        "stored less net energy put in: constant",
    ));
    for (name, value, span, doc) in outputs {
        let sym = model
            .symbols
            .add(name.clone(), SymKind::Output(model.outputs.len()));
        model.outputs.push(Output {
            name,
            sym,
            value,
            doc: Some(doc.to_string()),
            span,
        });
    }
}

/// Whether a run's column is one the audit added.
pub fn is_audit_column(name: &str) -> bool {
    let wrapped = |prefix: &str| name.starts_with(prefix) && name.ends_with(')');
    wrapped("E(") || wrapped("P(") || name == NET || name == BALANCE
}

/// `∫₀ˣ law(s) ds` by Gauss–Legendre: `law` in the own variable `own`, at `x`.
fn quadrature(law: &Expr, own: Sym, x: Sym) -> Expr {
    let half = Expr::mul(vec![Expr::Num(0.5), Expr::Sym(x)]);
    let terms = GAUSS
        .iter()
        .map(|&(node, weight)| {
            let at = Expr::mul(vec![Expr::Num(0.5 * (1.0 + node)), Expr::Sym(x)]);
            let value = law.substitute(&|s| (s == own).then(|| at.clone()));
            Expr::mul(vec![Expr::Num(weight), half.clone(), value])
        })
        .collect();
    Expr::add(terms)
}

/// What the audit says of a run, from the summaries of its columns: the balance's drift
/// relative to the run's energy (the largest magnitude of the stored and the net energy),
/// and warnings for a drift beyond what the tolerance `rtol` allows (1000 times it: the
/// solver's global error in the energy grows to a few hundred times rtol over a run), for
/// stored energy that went negative and for power a resistor gave.
pub fn verdict(
    model: &Model,
    summaries: &[(String, ColumnSummary)],
    rtol: f64,
) -> Option<(f64, Vec<Diagnostic>)> {
    let get = |name: &str| summaries.iter().find(|(n, _)| n == name).map(|(_, s)| *s);
    let (balance, stored, net) = (get(BALANCE)?, get(STORED)?, get(NET)?);
    let scale = [stored.min, stored.max, net.min, net.max]
        .iter()
        .map(|v| v.abs())
        .fold(f64::MIN_POSITIVE, f64::max);
    let drift = (balance.max - balance.min) / scale;
    let mut warnings = Vec::new();
    let allowed = (1000.0 * rtol).max(1e-12);
    if drift > allowed {
        warnings.push(
            Diagnostic::warning(
                code::ENERGY,
                format!(
                    "the energy balance drifts by {} of the run's energy (the tolerance allows {})",
                    format_number(round(drift)),
                    format_number(allowed)
                ),
            )
            .primary(model.name_span, "energy is not conserved in this model")
            .help("a storage law that depends on time or on other states (a modulated C or I) is not conservative; if there is none, tighten --rtol to see whether the drift is the solver's"),
        );
    }
    for (name, s) in summaries {
        let (Some(element), which) = (
            name.strip_prefix("E(")
                .or_else(|| name.strip_prefix("P("))
                .and_then(|n| n.strip_suffix(')')),
            name.starts_with("E("),
        ) else {
            continue;
        };
        let Some(node) = model
            .graph
            .nodes()
            .map(|n| model.graph.node(n))
            .find(|n| n.name == element)
        else {
            continue;
        };
        let negative = s.min < -allowed * scale;
        let message = match (which, node.element()) {
            (true, _) if negative => format!(
                "the energy stored in {} `{element}` goes negative ({} at t = {}): its law gives energy instead of storing it",
                node.kind_name(),
                format_number(round(s.min)),
                format_number(s.t_min)
            ),
            (false, Some(ElementKind::R)) if negative => format!(
                "R `{element}` gives power ({} at t = {}) instead of dissipating it",
                format_number(round(s.min)),
                format_number(s.t_min)
            ),
            _ => continue,
        };
        let span = node.law().map_or(node.name_span, |l| l.span);
        warnings.push(
            Diagnostic::warning(code::ENERGY, message)
                .primary(span, "this law")
                .help("check the law's sign: a passive element stores or dissipates, it does not give"),
        );
    }
    Some((drift, warnings))
}

/// Three significant digits, for a message.
fn round(v: f64) -> f64 {
    format!("{v:.2e}").parse().unwrap_or(v)
}
