//! Bonds: ends resolved, numbers given, and the shape of the graph checked.

use super::scope::{Named, Scope};
use crate::diagnostics::closest;
use crate::diagnostics::{code, Diagnostic};
use crate::graph::{Bond, BondGraph, End};
use crate::source::Span;
use crate::syntax::ast;
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

/// Adds the declared bonds, by number; an implicit number is one more than the bond before.
/// `incomplete` gets the nodes that lost a bond to an end that is in error, so that
/// their bond counts add no errors of their own.
pub fn add_bonds(
    graph: &mut BondGraph,
    bonds: &[&ast::BondDecl],
    scope: &Scope,
    errors: &mut Vec<Diagnostic>,
    incomplete: &mut HashSet<NodeIndex>,
) -> HashMap<u32, EdgeIndex> {
    let mut by_number = HashMap::default();
    let mut numbers: HashMap<u32, Span> = HashMap::default();
    let mut previous = 0;
    for b in bonds {
        let number = match b.number {
            Some((0, _)) => continue, // already reported as a bad number
            Some((n, _)) => n,
            None => previous + 1,
        };
        previous = number;
        let number_span = b.number.map_or(b.span, |(_, s)| s);
        if let Some(first) = numbers.get(&number) {
            let mut d = Diagnostic::error(
                code::DUPLICATE_BOND_NUMBER,
                format!("bond number {number} is used twice"),
            )
            .primary(number_span, format!("bond {number} again"))
            .secondary(*first, "first used here");
            d = if b.number.is_none() {
                d.help("an unnumbered bond takes the number after the bond before it; number it explicitly")
            } else {
                d.help("give every bond its own number")
            };
            errors.push(d);
            continue;
        }
        numbers.insert(number, number_span);
        let from = resolve_end(&b.from, graph, scope, errors, incomplete);
        let to = resolve_end(&b.to, graph, scope, errors, incomplete);
        let (Some(from), Some(to)) = (from, to) else {
            incomplete.extend(from.into_iter().chain(to));
            continue;
        };
        if from == to {
            errors.push(
                Diagnostic::error(
                    code::SELF_BOND,
                    format!("bond {number} joins `{}` to itself", graph.node(from).name),
                )
                .primary(b.span, "both ends are the same")
                .help("a bond joins two different elements or junctions"),
            );
            continue;
        }
        let bond = Bond {
            number,
            span: b.span,
        };
        by_number.insert(number, graph.add_bond(from, to, bond));
    }
    by_number
}

/// The node a bond's end names. A name that is not declared is an error whose help names
/// the closest node; that node is then counted incomplete, so that the missing bond is
/// not reported against it a second time.
fn resolve_end(
    path: &[ast::Ident],
    graph: &BondGraph,
    scope: &Scope,
    errors: &mut Vec<Diagnostic>,
    incomplete: &mut HashSet<NodeIndex>,
) -> Option<NodeIndex> {
    let name = ast::dotted(path);
    let span = ast::path_span(path);
    match scope.get(&name) {
        Some(Named::Node(n)) => Some(n),
        Some(Named::Broken) => None,
        Some(
            Named::Parameter(_)
            | Named::Constant(_)
            | Named::Time(_)
            | Named::Signal(_)
            | Named::Table(_),
        ) => {
            errors.push(
                Diagnostic::error(
                    code::BOND_TO_PARAMETER,
                    format!("a bond ends at `{name}`, which is a value"),
                )
                .primary(span, "not an element or junction")
                .help("bonds join elements (Se, Sf, I, C, R, TF, GY) and junctions (0, 1)"),
            );
            None
        }
        None if errors.len() >= crate::diagnostics::SHOWN => {
            // Past what is printed, a hint is not worth a search of every name.
            errors.push(
                Diagnostic::error(
                    code::UNKNOWN_BOND_END,
                    format!("a bond ends at `{name}`, which is not declared"),
                )
                .primary(span, "no element or junction of this name"),
            );
            None
        }
        None => {
            let nodes: Vec<(&str, NodeIndex)> = scope.nodes().collect();
            // `inst.x` where `inst` is an instance without a port `x`: say which it has.
            let (instance, last) = name.rsplit_once('.').unwrap_or(("", &name));
            let mut ports: Vec<&str> = nodes
                .iter()
                .filter(|(n, node)| {
                    graph.node(*node).port
                        && super::inside_instance(n, instance).is_some_and(|p| !p.contains('.'))
                })
                .filter_map(|(n, _)| super::inside_instance(n, instance))
                .collect();
            // In the scope's order: the nearest of equals is the one declared first.
            let declared = ports.clone();
            ports.sort_unstable();
            let mut d = if !instance.is_empty() && !ports.is_empty() {
                let list = crate::diagnostics::listing(ports.iter().map(|p| format!("`{p}`")));
                Diagnostic::error(
                    code::UNKNOWN_BOND_END,
                    format!("`{instance}` has no port `{last}`"),
                )
                .primary(span, format!("its ports are {list}"))
            } else {
                Diagnostic::error(
                    code::UNKNOWN_BOND_END,
                    format!("a bond ends at `{name}`, which is not declared"),
                )
                .primary(span, "no element or junction of this name")
            };
            // Within a known instance, only its own ports are near; one of a single port
            // (a mass's `b`) wants a junction rather than another name.
            let own_port = !instance.is_empty() && !ports.is_empty();
            let near = if own_port {
                // The instance is in error: its ports add no errors of their own.
                for (n, node) in &nodes {
                    if super::inside_instance(n, instance).is_some() {
                        incomplete.insert(*node);
                    }
                }
                closest(last, declared.iter().copied())
                    .filter(|_| ports.len() > 1)
                    .map(|p| format!("{instance}.{p}"))
            } else {
                closest(&name, nodes.iter().map(|(n, _)| *n)).map(str::to_string)
            };
            let near = near.as_deref();
            d = match near {
                Some(n) => {
                    if let Some((_, node)) = nodes.iter().find(|(m, _)| *m == n) {
                        incomplete.insert(*node);
                    }
                    d.help(format!("did you mean `{n}`?"))
                }
                None if own_port => d.help(format!(
                    "a port takes one bond: to join several at `{instance}.{}`, bond them to a \
                     junction (a 1-junction where they share a flow such as a speed, a 0-junction \
                     where they share an effort) and bond that to the port",
                    ports[0]
                )),
                None if path.len() > 1 => d.help(
                    "a bond ends at an element, a junction, or an instance's port such as `wheel.a`",
                ),
                None => d.help(format!(
                    "declare it, for example `1 {name};` or `C {name}(C = …);`"
                )),
            };
            errors.push(d);
            None
        }
    }
}

/// Every element has its number of bonds, every junction at least two, and every two-port
/// one bond in and one out.
pub fn check(graph: &BondGraph, incomplete: &HashSet<NodeIndex>, errors: &mut Vec<Diagnostic>) {
    for n in graph.nodes().filter(|n| !incomplete.contains(n)) {
        let node = graph.node(n);
        let ports = graph.ports(n);
        let bond_list = || {
            crate::diagnostics::listing(ports.iter().map(|p| graph.bond(p.bond).number.to_string()))
        };
        match node.element() {
            Some(kind) if ports.len() != kind.ports() => {
                let mut d = Diagnostic::error(
                    code::BOND_COUNT,
                    format!(
                        "{} `{}` has {} bond{}, but {} elements take exactly {}",
                        kind.name(),
                        node.name,
                        ports.len(),
                        if ports.len() == 1 { "" } else { "s" },
                        kind.name(),
                        kind.ports()
                    ),
                )
                .primary(node.name_span, "declared here");
                for p in &ports {
                    d = d.secondary(
                        graph.bond(p.bond).span,
                        format!("bond {}", graph.bond(p.bond).number),
                    );
                }
                d = if ports.is_empty() {
                    d.help(format!("bond it to a junction: `bond j -> {};`", node.name))
                } else {
                    d.help("join several bonds at a 0- or 1-junction and bond the element to that junction")
                };
                errors.push(d);
            }
            Some(kind) if kind.ports() == 2 => {
                let inward = ports.iter().filter(|p| p.end == End::Head).count();
                if inward != 1 {
                    let mut d = Diagnostic::error(
                        code::TWO_PORT_DIRECTION,
                        format!(
                            "{} `{}` needs one bond in and one bond out",
                            kind.name(),
                            node.name
                        ),
                    )
                    .primary(
                        node.name_span,
                        format!("{inward} bonds point into it (bonds {})", bond_list()),
                    );
                    for p in &ports {
                        d = d.secondary(
                            graph.bond(p.bond).span,
                            format!("bond {}", graph.bond(p.bond).number),
                        );
                    }
                    errors.push(d.help(format!(
                        "power passes through a {}: write `bond a -> {n};` and `bond {n} -> b;`",
                        kind.name(),
                        n = node.name
                    )));
                }
            }
            Some(_) => {}
            None if node.port && ports.len() != 2 => {
                let outside = ports.len().saturating_sub(1);
                let mut d = if outside == 0 {
                    Diagnostic::error(code::PORT, format!("port `{}` is not connected", node.name))
                        .primary(node.name_span, "this instance's port has no bond outside")
                        .help(format!(
                            "bond it: `bond x -> {};` or `bond {} -> x;`",
                            node.name, node.name
                        ))
                } else {
                    Diagnostic::error(
                        code::PORT,
                        format!("port `{}` is bonded {outside} times", node.name),
                    )
                    .primary(node.name_span, "a port takes one bond outside")
                    .help("join the bonds at a junction and bond the junction to the port")
                };
                for p in &ports {
                    d = d.secondary(
                        graph.bond(p.bond).span,
                        format!("bond {}", graph.bond(p.bond).number),
                    );
                }
                errors.push(d);
            }
            None if ports.len() < 2 => {
                let mut d = Diagnostic::error(
                    code::LONELY_JUNCTION,
                    format!(
                        "{} `{}` has {} bond{}",
                        node.kind_name(),
                        node.name,
                        ports.len(),
                        if ports.len() == 1 { "" } else { "s" }
                    ),
                )
                .primary(node.name_span, "a junction joins at least two bonds");
                for p in &ports {
                    d = d.secondary(
                        graph.bond(p.bond).span,
                        format!("bond {}", graph.bond(p.bond).number),
                    );
                }
                errors
                    .push(d.help("bond it further, or bond its neighbour directly and remove it"));
            }
            None => {}
        }
    }
}
