//! Syntax tree to model: names resolved, parameters ordered, elements and junctions made
//! nodes of the bond graph, bonds numbered and checked, laws and signals lowered.

mod expose;
mod flatten;
mod scope;
mod structure;

use crate::diagnostics::{code, Diagnostic, Result};
use crate::graph::simplify::{self, Change};
use crate::graph::{BondGraph, ElementKind, Law, LawForm, Node, NodeKind};
use crate::model::{
    AuxState, Experiment, Limit, Model, Output, Parameter, Setting, StopWhen, SymKind, Symbols,
};
use crate::source::{FileId, Span};
use crate::symbolic::{Expr, Sym, Table};
use crate::syntax::ast::{self, Statement};
use petgraph::algo::toposort;
use petgraph::graph::DiGraph;
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use scope::{builtins, Context, Lowering, Named, Scope};
use std::rc::Rc;

use crate::diagnostics::closest;
pub use expose::{expose, expose_again, write_argument};
pub use flatten::Library;
pub(crate) use scope::derived_value;
pub use scope::{article, binary};

/// Elaborates the one model of a parsed file, with its components from `library`.
pub fn elaborate(file: &ast::File, file_id: FileId, library: &Library) -> Result<Model> {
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
    let (flat, errors) = flatten::flatten(model, library);
    let e = Elaborator {
        components: library.names().map(str::to_string).collect(),
        errors,
        ..Elaborator::default()
    };
    e.model_of(&flat)
}

#[derive(Default)]
struct Elaborator {
    errors: Vec<Diagnostic>,
    symbols: Symbols,
    scope: Scope,
    /// The components known, for suggestions.
    components: Vec<String>,
}

/// The declarations of one model, gathered before anything is lowered.
#[derive(Default)]
struct Declarations<'a> {
    parameters: Vec<(&'a ast::ParameterDecl, Sym)>,
    elements: Vec<(&'a ast::ElementDecl, NodeIndex, ElementKind)>,
    /// Elements of unknown type: their arguments are still checked.
    untyped: Vec<&'a ast::ElementDecl>,
    tables: Vec<Rc<Table>>,
    outputs: Vec<(&'a ast::OutputDecl, Sym)>,
    inputs: Vec<(&'a ast::OutputDecl, Sym)>,
    states: Vec<(&'a ast::StateDecl, Sym)>,
    bonds: Vec<&'a ast::BondDecl>,
    ders: Vec<&'a ast::DerDecl>,
    stops: Vec<&'a ast::StopDecl>,
    limits: Vec<&'a ast::AssertDecl>,
    /// Nodes whose name was declared already: no bond can reach them, and that is not
    /// worth a second error.
    unnamed: Vec<NodeIndex>,
}

impl Elaborator {
    fn model_of(mut self, m: &ast::Model) -> Result<Model> {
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
        let (time, own) = builtins(&mut self.symbols, &mut self.scope);
        let mut graph = BondGraph::default();
        let d = self.declare(m, &mut graph);

        let mut incomplete: HashSet<NodeIndex> = d.unnamed.iter().copied().collect();
        let bond_numbers = structure::add_bonds(
            &mut graph,
            &d.bonds,
            &self.scope,
            &mut self.errors,
            &mut incomplete,
        );
        structure::check(&graph, &incomplete, &mut self.errors);
        let mut storage = HashMap::default();
        for &(e, n, kind) in &d.elements {
            if matches!(kind, ElementKind::I | ElementKind::C) {
                let var = if kind == ElementKind::I { ".p" } else { ".q" };
                let name = [e.name.name.as_str(), var].concat();
                storage.insert(n, self.symbols.add(name, SymKind::State(n)));
            }
        }
        let mut bond_vars = HashMap::default();
        for b in graph.bonds() {
            let number = graph.bond(b).number;
            // Names of thousands of bonds: put together, not formatted.
            let mut digits = itoa::Buffer::new();
            let digits = digits.format(number);
            let effort = self.symbols.add(["e", digits].concat(), SymKind::Effort(b));
            let flow = self.symbols.add(["f", digits].concat(), SymKind::Flow(b));
            bond_vars.insert(b, (effort, flow));
        }

        let inputs: HashMap<Sym, &ast::Expr> =
            d.inputs.iter().map(|(o, sym)| (*sym, &o.value)).collect();
        // Each declared state's first `der(x) = …` (a second is an error of its own).
        let mut rates: HashMap<Sym, &ast::Expr> = HashMap::default();
        for x in &d.ders {
            if let Some((_, sym)) = d.states.iter().find(|(s, _)| s.name.name == x.name.name) {
                rates.entry(*sym).or_insert(&x.value);
            }
        }
        let lowering = Lowering {
            scope: &self.scope,
            graph: &graph,
            storage: &storage,
            bond_vars: &bond_vars,
            bond_numbers: &bond_numbers,
            tables: &d.tables,
            own: &own,
            inputs: &inputs,
            rates: &rates,
            inlining: Default::default(),
        };
        let errors = &mut self.errors;
        let parameters: Vec<Parameter> = d
            .parameters
            .iter()
                        .map(|(p, sym)| Parameter {
                name: p.name.name.clone(),
                sym: *sym,
                binding: match &p.value {
                    Some(v) => lowering.lower(v, Context::Constant, errors),
                    None => {
                        errors.push(
                            Diagnostic::error(code::MISSING_ARGUMENT, format!("parameter `{}` has no value", p.name.name))
                                .primary(p.name.span, "declared without `= …`")
                                .help("only a component's parameters may be left for its instances to give"),
                        );
                        Expr::zero()
                    }
                },
                doc: p.doc.as_ref().map(|d| d.text.clone()),
                span: p.name.span,
            })
            .collect();
        let laws: Vec<(NodeIndex, Law)> = d
            .elements
            .iter()
            .map(|&(e, n, kind)| (n, element_law(&lowering, e, kind, errors)))
            .collect();
        for e in &d.untyped {
            for arg in &e.args {
                lowering.lower(&arg.value, Context::Signal, errors);
            }
        }
        let signal = |(o, sym): &(&ast::OutputDecl, Sym), errors: &mut Vec<Diagnostic>| Output {
            name: o.name.name.clone(),
            sym: *sym,
            value: lowering.lower(&o.value, Context::Signal, errors),
            doc: o.doc.as_ref().map(|d| d.text.clone()),
            span: o.name.span,
        };
        let outputs: Vec<Output> = d.outputs.iter().map(|o| signal(o, errors)).collect();
        let inputs: Vec<Output> = d.inputs.iter().map(|o| signal(o, errors)).collect();
        let aux_states = aux_states(&lowering, &d, errors);
        let stops = d
            .stops
            .iter()
            .map(|s| StopWhen {
                condition: lowering.lower(&s.condition, Context::Signal, errors),
                span: s.span,
            })
            .collect();
        let limits = d
            .limits
            .iter()
            .map(|a| Limit {
                condition: lowering.lower(&a.condition, Context::Signal, errors),
                text: crate::syntax::print::readable(&a.condition),
                message: a.message.as_ref().map(|m| m.text.clone()),
                span: a.span,
            })
            .collect();
        let experiment = experiment(&lowering, m, errors);
        for (n, law) in laws {
            if let NodeKind::Element(_, slot) = &mut graph.graph[n].kind {
                *slot = law;
            }
        }
        let parameter_order = self.order_parameters(&parameters);
        if !self.errors.is_empty() {
            return Err(self.errors);
        }
        let mut model = Model {
            name: m.name.name.clone(),
            name_span: m.name.span,
            doc: m.doc.as_ref().map(|d| d.text.clone()),
            symbols: self.symbols,
            time,
            parameters,
            parameter_order,
            graph,
            storage,
            bond_vars,
            outputs,
            inputs,
            aux_states,
            stops,
            limits,
            table_checks: Vec::new(),
            experiment,
            simplified: 0,
        };
        simplify_junctions(&mut model);
        Ok(model)
    }

    /// Declares every name first, so that declarations may come in any order.
    fn declare<'a>(&mut self, m: &'a ast::Model, graph: &mut BondGraph) -> Declarations<'a> {
        let mut d = Declarations::default();
        for st in &m.statements {
            match st {
                Statement::Parameters(ps) => {
                    for p in ps {
                        let sym = self
                            .symbols
                            .add(&p.name.name, SymKind::Parameter(d.parameters.len()));
                        self.declare_name(&p.name, Named::Parameter(sym));
                        d.parameters.push((p, sym));
                    }
                }
                Statement::Element(e) => {
                    let type_name = ast::dotted(&e.type_name);
                    let Some(kind) = ElementKind::from_name(&type_name) else {
                        self.unknown_type(e, &type_name);
                        d.untyped.push(e);
                        continue;
                    };
                    let placeholder = Law {
                        form: LawForm::Value,
                        value: Expr::zero(),
                        span: e.span,
                        start: None,
                    };
                    let node = graph.add_node(Node {
                        name: e.name.name.clone(),
                        kind: NodeKind::Element(kind, placeholder),
                        span: e.span,
                        name_span: e.name.span,
                        port: false,
                        instance: e.instance,
                    });
                    if !self.declare_name(&e.name, Named::Node(node)) {
                        d.unnamed.push(node);
                    }
                    d.elements.push((e, node, kind));
                }
                Statement::Junctions(j) => {
                    for name in &j.names {
                        let node = graph.add_node(Node {
                            name: name.name.clone(),
                            kind: NodeKind::Junction(j.kind.into()),
                            span: j.span,
                            name_span: name.span,
                            port: j.port,
                            instance: None,
                        });
                        if !self.declare_name(name, Named::Node(node)) {
                            d.unnamed.push(node);
                        }
                    }
                }
                Statement::Table(t) => match table(t) {
                    Ok(table) => {
                        self.declare_name(&t.name, Named::Table(d.tables.len()));
                        d.tables.push(Rc::new(table));
                    }
                    Err(e) => {
                        self.errors.push(e);
                        self.declare_name(&t.name, Named::Broken);
                    }
                },
                Statement::Output(o) => {
                    let sym = self
                        .symbols
                        .add(&o.name.name, SymKind::Output(d.outputs.len()));
                    self.declare_name(&o.name, Named::Signal(sym));
                    d.outputs.push((o, sym));
                }
                Statement::Input(o) => {
                    let sym = self
                        .symbols
                        .add(&o.name.name, SymKind::Input(d.inputs.len()));
                    self.declare_name(&o.name, Named::Signal(sym));
                    d.inputs.push((o, sym));
                }
                Statement::State(s) => {
                    let sym = self
                        .symbols
                        .add(&s.name.name, SymKind::AuxState(d.states.len()));
                    self.declare_name(&s.name, Named::Signal(sym));
                    d.states.push((s, sym));
                }
                Statement::Bond(b) => d.bonds.push(b),
                Statement::Der(x) => d.ders.push(x),
                Statement::StopWhen(s) => d.stops.push(s),
                Statement::Assert(a) => d.limits.push(a),
                Statement::Ports(p) => self.errors.push(
                    Diagnostic::error(code::PORT, "a model has no ports")
                        .primary(p.span, "ports belong to components")
                        .help(
                            "write `component Name … end Name;` to make a reusable part with ports",
                        ),
                ),
                Statement::Placeholder(names) => {
                    for n in names {
                        self.declare_name(n, Named::Broken);
                    }
                }
                Statement::Experiment(_) | Statement::Invalid(_) | Statement::Import(_) => {}
            }
        }
        d
    }

    /// Declares a name; false (and a diagnostic) when it cannot be.
    fn declare_name(&mut self, name: &ast::Ident, what: Named) -> bool {
        match self.scope.declare(&name.name, name.span, what) {
            Ok(()) => true,
            Err(d) => {
                self.errors.push(d);
                false
            }
        }
    }

    fn unknown_type(&mut self, e: &ast::ElementDecl, type_name: &str) {
        let names = ElementKind::ALL.iter().map(|k| k.name());
        let mut d = Diagnostic::error(
            code::UNKNOWN_TYPE,
            format!("unknown element or component `{type_name}`"),
        )
        .primary(
            ast::path_span(&e.type_name),
            "not a bond-graph element or a known component",
        );
        let components = self.components.iter().map(String::as_str);
        let short: Vec<&str> = self
            .components
            .iter()
            .filter_map(|c| c.rsplit('.').next())
            .collect();
        d = match closest(type_name, names.chain(components)) {
            Some(s) => d.help(format!("did you mean `{s}`?")),
            None => match closest(type_name, short.iter().copied()).and_then(|s| self.components.iter().find(|c| c.ends_with(&format!(".{s}")))) {
                Some(q) => d.help(format!("did you mean `{q}`? (or `import` its package)")),
                None => d.help("the elements are Se, Sf, I, C, R, TF, GY, MTF and MGY; junctions are declared `0 name;` and `1 name;`; components come from packages such as `Mechanical`"),
            },
        };
        self.errors.push(d);
        // Declare the name anyway, so that its bonds and uses add no errors of their own.
        self.declare_name(&e.name, Named::Broken);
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
}

/// Checks an element's arguments and lowers its law and start value.
fn element_law(
    lowering: &Lowering,
    e: &ast::ElementDecl,
    kind: ElementKind,
    errors: &mut Vec<Diagnostic>,
) -> Law {
    let mut law: Option<(Law, Span)> = None;
    let mut start: Option<(Expr, Span)> = None;
    // A law given under another element's name, reported once.
    let mut misplaced_law = false;
    for arg in &e.args {
        let name = arg.name.name.as_str();
        if Some(name) == kind.start_argument() {
            if start.is_some() {
                errors.push(duplicate(arg));
            }
            start = Some((
                lowering.lower(&arg.value, Context::Constant, errors),
                arg.name.span,
            ));
            continue;
        }
        let Some(&(_, form, own)) = kind.laws().iter().find(|(n, _, _)| *n == name) else {
            // The law of another kind of element (`Se s(f = 1)`): one error, that says so.
            // Of an element of the same family: its law of that name takes a form this
            // kind knows (a source's value, a storage element's modulus).
            let forms: Vec<LawForm> = kind.laws().iter().map(|(_, f, _)| *f).collect();
            let other: Vec<&str> = ElementKind::ALL
                .iter()
                .filter(|k| {
                    **k != kind
                        && k.laws()
                            .iter()
                            .any(|(n, f, _)| *n == name && forms.contains(f))
                })
                .map(|k| k.name())
                .collect();
            let help = match other.first() {
                Some(o) => {
                    misplaced_law = true;
                    format!(
                        "`{name} = …` is the law of {}: write `{o} {}({name} = …)`, or give {} {}",
                        other.join(" or "),
                        e.name.name,
                        kind.name(),
                        kind.describe()
                    )
                }
                None => format!("{} takes {}", kind.name(), kind.describe()),
            };
            errors.push(
                Diagnostic::error(
                    code::UNKNOWN_ARGUMENT,
                    format!("{} has no argument `{name}`", kind.name()),
                )
                .primary(arg.name.span, "unknown argument")
                .help(help),
            );
            continue;
        };
        let value = lowering.lower(&arg.value, Context::Law { kind, own }, errors);
        if let Some((_, first)) = &law {
            errors.push(
                Diagnostic::error(
                    code::DUPLICATE_ARGUMENT,
                    format!("{} `{}` is given two laws", kind.name(), e.name.name),
                )
                .primary(arg.name.span, "a second law")
                .secondary(*first, "the first")
                .help(format!("give one of {}", kind.describe())),
            );
            continue;
        }
        law = Some((
            Law {
                form,
                value,
                span: arg.value.span,
                start: None,
            },
            arg.name.span,
        ));
    }
    let mut law = match law {
        Some((law, _)) => law,
        None => {
            if !misplaced_law {
                errors.push(
                    Diagnostic::error(
                        code::MISSING_ARGUMENT,
                        format!("{} `{}` needs a law", kind.name(), e.name.name),
                    )
                    .primary(e.span, "no law given")
                    .help(format!("{} takes {}", kind.name(), kind.describe())),
                );
            }
            Law {
                form: LawForm::Value,
                value: Expr::zero(),
                span: e.span,
                start: None,
            }
        }
    };
    law.start = start.map(|(s, _)| s);
    law
}

fn duplicate(arg: &ast::Argument) -> Diagnostic {
    Diagnostic::error(
        code::DUPLICATE_ARGUMENT,
        format!("`{}` is given twice", arg.name.name),
    )
    .primary(arg.name.span, "given again here")
    .help("give each argument once")
}

/// Declared states, each with its start value and its one `der(…)` equation.
fn aux_states(
    lowering: &Lowering,
    d: &Declarations,
    errors: &mut Vec<Diagnostic>,
) -> Vec<AuxState> {
    let mut derivatives: Vec<Option<(Expr, Span)>> = vec![None; d.states.len()];
    for x in &d.ders {
        let index = d
            .states
            .iter()
            .position(|(s, _)| s.name.name == x.name.name);
        let Some(i) = index else {
            let d = Diagnostic::error(
                code::UNKNOWN_NAME,
                format!(
                    "`der({})` of something that is not a declared state",
                    x.name.name
                ),
            )
            .primary(x.name.span, "not a `state Real`");
            errors.push(match lowering.scope.get(&x.name.name) {
                Some(Named::Node(_)) => {
                    d.help("the states of I and C elements get their equations from the bond graph")
                }
                _ => d.help(format!(
                    "declare it: `state Real {}(start = 0);`",
                    x.name.name
                )),
            });
            continue;
        };
        let value = lowering.lower(&x.value, Context::Signal, errors);
        if let Some((_, first)) = &derivatives[i] {
            errors.push(
                Diagnostic::error(
                    code::DUPLICATE_ARGUMENT,
                    format!("`der({})` is given twice", x.name.name),
                )
                .primary(x.span, "a second equation")
                .secondary(*first, "the first")
                .help("a declared state has exactly one `der(…)` equation"),
            );
            continue;
        }
        derivatives[i] = Some((value, x.span));
    }
    d.states
        .iter()
        .zip(derivatives)
        .map(|((s, sym), der)| {
            let mut start = Expr::zero();
            for arg in &s.args {
                if arg.name.name == "start" {
                    start = lowering.lower(&arg.value, Context::Constant, errors);
                } else {
                    errors.push(
                        Diagnostic::error(
                            code::UNKNOWN_ARGUMENT,
                            format!("a state has no argument `{}`", arg.name.name),
                        )
                        .primary(arg.name.span, "unknown argument")
                        .help("write `state Real x(start = 0);`"),
                    );
                }
            }
            let derivative = match der {
                Some((value, _)) => value,
                None => {
                    errors.push(
                        Diagnostic::error(
                            code::MISSING_ARGUMENT,
                            format!(
                                "state `{}` has no `der({})` equation",
                                s.name.name, s.name.name
                            ),
                        )
                        .primary(s.name.span, "declared here")
                        .help(format!("give its rate: `der({}) = …;`", s.name.name)),
                    );
                    Expr::zero()
                }
            };
            AuxState {
                name: s.name.name.clone(),
                sym: *sym,
                start,
                derivative,
                doc: s.doc.as_ref().map(|d| d.text.clone()),
                span: s.name.span,
            }
        })
        .collect()
}

/// A table's rows: numbers, two to a row, the first column increasing; an input given
/// twice is a step.
fn table(t: &ast::TableDecl) -> std::result::Result<Table, Diagnostic> {
    let bad = |span: Span, message: String, help: &str| {
        Diagnostic::error(
            code::BAD_TABLE,
            format!("table `{}`: {message}", t.name.name),
        )
        .primary(
            span,
            if span == t.span {
                "this table"
            } else {
                "this row"
            },
        )
        .help(help)
    };
    let number = |e: &ast::Expr| match &e.kind {
        ast::ExprKind::Number(v) => Some(*v),
        ast::ExprKind::Neg(x) => match x.kind {
            ast::ExprKind::Number(v) => Some(-v),
            _ => None,
        },
        _ => None,
    };
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for row in &t.rows {
        let span = row[0].span.to(row[row.len() - 1].span);
        if row.len() != 2 {
            return Err(bad(
                span,
                format!("a row has {} entries", row.len()),
                "each row is one input and one output: `[x1, y1; x2, y2; …]`",
            ));
        }
        match (number(&row[0]), number(&row[1])) {
            (Some(x), Some(y)) => {
                // An input given twice is a step: the value jumps there.
                let n = xs.len();
                let repeated_twice = n >= 2 && xs[n - 1] == x && xs[n - 2] == x;
                if xs.last().is_some_and(|&last| x < last) || repeated_twice {
                    return Err(bad(
                        span,
                        "the inputs are not increasing".to_string(),
                        "sort the rows by their first column; an input may be given twice (a step) but not more",
                    ));
                }
                xs.push(x);
                ys.push(y);
            }
            _ => {
                return Err(bad(
                    span,
                    "an entry is not a number".to_string(),
                    "table entries are numbers such as `2.5` or `-1e3`",
                ))
            }
        }
    }
    if xs.len() < 2 {
        return Err(bad(
            t.span,
            "one row is not a table".to_string(),
            "give at least two rows to interpolate between",
        ));
    }
    Ok(Table::linear(t.name.name.clone(), xs, ys))
}

fn experiment(lowering: &Lowering, m: &ast::Model, errors: &mut Vec<Diagnostic>) -> Experiment {
    let mut experiment = Experiment::default();
    let mut seen: Option<Span> = None;
    for st in &m.statements {
        let Statement::Experiment(x) = st else {
            continue;
        };
        if let Some(first) = seen {
            errors.push(
                Diagnostic::error(code::BAD_EXPERIMENT, "a second `experiment`")
                    .primary(x.span, "given again here")
                    .secondary(first, "first given here")
                    .help("give one `experiment(…)` with all settings"),
            );
            continue;
        }
        seen = Some(x.span);
        for arg in &x.args {
            let value = lowering.lower(&arg.value, Context::Constant, errors);
            let slot = match arg.name.name.as_str() {
                // Modelica's names too: `experiment(StopTime = 1, Interval = 0.01)`.
                "start" | "StartTime" => &mut experiment.start,
                "stop" | "StopTime" => &mut experiment.stop,
                "interval" | "Interval" => &mut experiment.interval,
                "tolerance" | "Tolerance" => &mut experiment.tolerance,
                "maxStep" => &mut experiment.max_step,
                other => {
                    errors.push(
                        Diagnostic::error(
                            code::BAD_EXPERIMENT,
                            format!("unknown experiment setting `{other}`"),
                        )
                        .primary(arg.name.span, "not a setting")
                        .help("the settings are start, stop, interval, tolerance and maxStep (or Modelica's StartTime, StopTime, Interval and Tolerance)"),
                    );
                    continue;
                }
            };
            if slot.is_some() {
                errors.push(duplicate(arg));
            }
            *slot = Some(Setting {
                value,
                span: arg.value.span,
            });
        }
    }
    experiment
}

/// Takes out the junctions that change no equation (graph::simplify), keeping every bond
/// the model's expressions read and moving its variables with it.
fn simplify_junctions(model: &mut Model) {
    let mut read_syms = HashSet::default();
    let mut visit = |e: &Expr| {
        e.for_each_sym(&mut |s| {
            read_syms.insert(s);
        })
    };
    for n in model.graph.nodes() {
        if let Some(law) = model.graph.node(n).law() {
            visit(&law.value);
            law.start.iter().for_each(&mut visit);
        }
    }
    model.outputs.iter().for_each(|o| visit(&o.value));
    for s in &model.aux_states {
        visit(&s.start);
        visit(&s.derivative);
    }
    model.stops.iter().for_each(|s| visit(&s.condition));
    model.limits.iter().for_each(|l| visit(&l.condition));
    let read: HashSet<EdgeIndex> = model
        .bond_vars
        .iter()
        .filter(|(_, (e, f))| read_syms.contains(e) || read_syms.contains(f))
        .map(|(b, _)| *b)
        .collect();
    let done = simplify::simplify(&mut model.graph, &read);
    for change in done.changes {
        match change {
            Change::Removed(b) => {
                model.bond_vars.remove(&b);
            }
            Change::Moved(old, new) => {
                let (e, f) = model
                    .bond_vars
                    .remove(&old)
                    .expect("every bond has variables");
                model.symbols.set_kind(e, SymKind::Effort(new));
                model.symbols.set_kind(f, SymKind::Flow(new));
                model.bond_vars.insert(new, (e, f));
            }
        }
    }
    model.simplified = done.junctions;
}

/// What follows `instance.` in a flattened name (`cart.mass.p` in `cart` is `mass.p`),
/// when the name lies inside that instance.
fn inside_instance<'a>(name: &'a str, instance: &str) -> Option<&'a str> {
    name.strip_prefix(instance)?.strip_prefix('.')
}
