//! Syntax tree to model: names resolved, parameters ordered, elements and junctions made
//! nodes of the bond graph, bonds numbered and checked.

mod scope;
mod structure;
mod suggest;

use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::{BondGraph, ElementKind, Law, Node, NodeKind};
use crate::model::{Experiment, Model, Parameter, Setting, SymKind, Symbols};
use crate::source::{FileId, Span};
use crate::symbolic::Expr;
use crate::syntax::ast::{self, Statement};
use petgraph::algo::toposort;
use petgraph::graph::DiGraph;
use scope::{builtins, lower, Context, Named, Scope};
use std::collections::HashMap;

pub use suggest::closest;

/// Elaborates the one model of a parsed file.
pub fn elaborate(file: &ast::File, file_id: FileId) -> Result<Model> {
    let model = match file.models.as_slice() {
        [m] => m,
        [] => {
            return Err(vec![Diagnostic::error(
                code::MODEL_COUNT,
                "the file holds no model",
            )
            .primary(
                Span::new(file_id, 0, 0),
                "expected `model Name … end Name;`",
            )
            .help(
                "a model file starts with `model Name` and ends with `end Name;`",
            )])
        }
        [_, second, ..] => {
            return Err(vec![Diagnostic::error(
                code::MODEL_COUNT,
                "the file holds more than one model",
            )
            .primary(second.name.span, "a second model")
            .help("put each model in a file of its own")])
        }
    };
    Elaborator::default().model(model)
}

#[derive(Default)]
struct Elaborator {
    errors: Vec<Diagnostic>,
    symbols: Symbols,
    scope: Scope,
}

impl Elaborator {
    fn model(mut self, m: &ast::Model) -> Result<Model> {
        if m.end_name.name != m.name.name {
            self.errors.push(
                Diagnostic::error(
                    code::END_NAME_MISMATCH,
                    format!("`end {}` closes model `{}`", m.end_name.name, m.name.name),
                )
                .primary(m.end_name.span, "does not match")
                .secondary(m.name.span, "the model opened here")
                .help(format!("write `end {};`", m.name.name)),
            );
        }
        let time = builtins(&mut self.symbols, &mut self.scope);
        let mut graph = BondGraph::default();

        // Declare every name first, so that declarations may come in any order.
        let mut param_decls = Vec::new();
        let mut element_decls = Vec::new();
        for st in &m.statements {
            match st {
                Statement::Parameters(ps) => {
                    for p in ps {
                        let index = param_decls.len();
                        let sym = self.symbols.add(&p.name.name, SymKind::Parameter(index));
                        self.declare(&p.name, Named::Parameter(sym));
                        param_decls.push((p, sym));
                    }
                }
                Statement::Element(e) => element_decls.push(e),
                Statement::Junctions(j) => {
                    for name in &j.names {
                        let node = graph.add_node(Node {
                            name: name.name.clone(),
                            kind: NodeKind::Junction(j.kind),
                            span: j.span,
                            name_span: name.span,
                        });
                        self.declare(name, Named::Node(node));
                    }
                }
                Statement::Bond(_) | Statement::Experiment(_) | Statement::Invalid(_) => {}
            }
        }
        for e in element_decls {
            if let Some((kind, law)) = self.element(e) {
                let node = graph.add_node(Node {
                    name: e.name.name.clone(),
                    kind: NodeKind::Element(kind, law),
                    span: e.span,
                    name_span: e.name.span,
                });
                self.declare(&e.name, Named::Node(node));
            }
        }

        let parameters: Vec<Parameter> = param_decls
            .iter()
            .map(|(p, sym)| Parameter {
                name: p.name.name.clone(),
                sym: *sym,
                binding: lower(&p.value, &self.scope, Context::Constant, &mut self.errors),
                doc: p.doc.as_ref().map(|d| d.text.clone()),
                span: p.name.span,
            })
            .collect();
        let parameter_order = self.order_parameters(&parameters);

        let bonds: Vec<&ast::BondDecl> = m
            .statements
            .iter()
            .filter_map(|s| match s {
                Statement::Bond(b) => Some(b),
                _ => None,
            })
            .collect();
        structure::add_bonds(&mut graph, &bonds, &self.scope, &mut self.errors);
        structure::check(&graph, &mut self.errors);

        let experiment = self.experiment(m);
        if !self.errors.is_empty() {
            return Err(self.errors);
        }
        Ok(Model {
            name: m.name.name.clone(),
            name_span: m.name.span,
            doc: m.doc.as_ref().map(|d| d.text.clone()),
            symbols: self.symbols,
            time,
            parameters,
            parameter_order,
            graph,
            experiment,
        })
    }

    fn declare(&mut self, name: &ast::Ident, what: Named) {
        if let Err(d) = self.scope.declare(&name.name, name.span, what) {
            self.errors.push(d);
        }
    }

    /// Checks an element declaration and lowers its law.
    fn element(&mut self, e: &ast::ElementDecl) -> Option<(ElementKind, Law)> {
        let type_name = ast::dotted(&e.type_name);
        let type_span = ast::path_span(&e.type_name);
        let Some(kind) = ElementKind::from_name(&type_name) else {
            let names = ElementKind::ALL.iter().map(|k| k.name());
            let mut d = Diagnostic::error(
                code::UNKNOWN_TYPE,
                format!("unknown element type `{type_name}`"),
            )
            .primary(type_span, "not a bond-graph element");
            d = match closest(&type_name, names) {
                Some(s) => d.help(format!("did you mean `{s}`?")),
                None => d.help("the elements are Se, Sf, I, C, R, TF and GY; junctions are declared `0 name;` and `1 name;`"),
            };
            self.errors.push(d);
            for arg in &e.args {
                lower(&arg.value, &self.scope, Context::Law, &mut self.errors);
            }
            // Declare the name anyway, so that its bonds do not add errors of their own.
            self.declare(&e.name, Named::Broken);
            return None;
        };
        let wanted = kind.argument();
        let mut law = None;
        for arg in &e.args {
            if arg.name.name != wanted {
                self.errors.push(
                    Diagnostic::error(
                        code::UNKNOWN_ARGUMENT,
                        format!("{} has no argument `{}`", kind.name(), arg.name.name),
                    )
                    .primary(arg.name.span, "unknown argument")
                    .help(format!(
                        "{} takes `{wanted}`, {}",
                        kind.name(),
                        kind.describe_argument()
                    )),
                );
            } else if law.is_some() {
                self.errors.push(
                    Diagnostic::error(
                        code::DUPLICATE_ARGUMENT,
                        format!("`{wanted}` is given twice"),
                    )
                    .primary(arg.name.span, "given again here")
                    .help("give each argument once"),
                );
            } else {
                let value = lower(&arg.value, &self.scope, Context::Law, &mut self.errors);
                law = Some(Law {
                    value,
                    span: arg.value.span,
                });
            }
        }
        match law {
            Some(law) => Some((kind, law)),
            None => {
                self.errors.push(
                    Diagnostic::error(
                        code::MISSING_ARGUMENT,
                        format!("{} `{}` needs `{wanted}`", kind.name(), e.name.name),
                    )
                    .primary(e.span, format!("`{wanted}` is missing"))
                    .help(format!(
                        "write `{} {}({wanted} = …);` with {}",
                        kind.name(),
                        e.name.name,
                        kind.describe_argument()
                    )),
                );
                // Keep the node so that its bonds resolve; the model is rejected anyway.
                Some((
                    kind,
                    Law {
                        value: Expr::zero(),
                        span: e.span,
                    },
                ))
            }
        }
    }

    /// An evaluation order for parameters; a cycle is an error.
    fn order_parameters(&mut self, parameters: &[Parameter]) -> Vec<usize> {
        let by_sym: HashMap<_, usize> = parameters
            .iter()
            .enumerate()
            .map(|(i, p)| (p.sym, i))
            .collect();
        let mut deps = DiGraph::<usize, ()>::new();
        let nodes: Vec<_> = (0..parameters.len()).map(|i| deps.add_node(i)).collect();
        for (i, p) in parameters.iter().enumerate() {
            for s in p.binding.symbols() {
                if let Some(&j) = by_sym.get(&s) {
                    deps.add_edge(nodes[j], nodes[i], ());
                }
            }
        }
        match toposort(&deps, None) {
            Ok(order) => order.into_iter().map(|n| deps[n]).collect(),
            Err(cycle) => {
                let p = &parameters[deps[cycle.node_id()]];
                self.errors.push(
                    Diagnostic::error(
                        code::PARAMETER_CYCLE,
                        format!("parameter `{}` depends on itself", p.name),
                    )
                    .primary(p.span, "its binding refers back to it")
                    .help("break the cycle: give one of these parameters a number"),
                );
                Vec::new()
            }
        }
    }

    fn experiment(&mut self, m: &ast::Model) -> Experiment {
        let mut experiment = Experiment::default();
        let mut seen: Option<Span> = None;
        for st in &m.statements {
            let Statement::Experiment(x) = st else {
                continue;
            };
            if let Some(first) = seen {
                self.errors.push(
                    Diagnostic::error(code::BAD_EXPERIMENT, "a second `experiment`")
                        .primary(x.span, "given again here")
                        .secondary(first, "first given here")
                        .help("give one `experiment(…)` with all settings"),
                );
                continue;
            }
            seen = Some(x.span);
            for arg in &x.args {
                let value = lower(&arg.value, &self.scope, Context::Constant, &mut self.errors);
                let setting = Some(Setting {
                    value,
                    span: arg.value.span,
                });
                let slot = match arg.name.name.as_str() {
                    "start" => &mut experiment.start,
                    "stop" => &mut experiment.stop,
                    "interval" => &mut experiment.interval,
                    "tolerance" => &mut experiment.tolerance,
                    other => {
                        self.errors.push(
                            Diagnostic::error(
                                code::BAD_EXPERIMENT,
                                format!("unknown experiment setting `{other}`"),
                            )
                            .primary(arg.name.span, "not a setting")
                            .help("the settings are start, stop, interval and tolerance"),
                        );
                        continue;
                    }
                };
                if slot.is_some() {
                    self.errors.push(
                        Diagnostic::error(
                            code::DUPLICATE_ARGUMENT,
                            format!("`{}` is given twice", arg.name.name),
                        )
                        .primary(arg.name.span, "given again here")
                        .help("give each setting once"),
                    );
                }
                *slot = setting;
            }
        }
        experiment
    }
}
