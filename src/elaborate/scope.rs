//! Names declared in a model and the lowering of syntax expressions to symbolic ones.

use crate::diagnostics::{closest, closest_for};
use crate::diagnostics::{code, Diagnostic};
use crate::graph::{BondGraph, ElementKind, JunctionKind, NodeKind, Port};
use crate::model::{OwnVar, SymKind, Symbols};
use crate::source::Span;
use crate::symbolic::{CmpOp, Expr, Func, Sym, Table};
use crate::syntax::ast::{self, BinOp, ExprKind};
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use rustc_hash::FxHashMap as HashMap;
use std::rc::Rc;

/// What a model-level name refers to.
#[derive(Clone, Copy, Debug)]
pub enum Named {
    Parameter(Sym),
    Constant(Sym),
    Time(Sym),
    Node(NodeIndex),
    Table(usize),
    /// An output or a declared state: a value that varies in time.
    Signal(Sym),
    /// Declared, but the declaration was rejected; uses add no further errors.
    Broken,
}

/// The model's namespace.
#[derive(Default)]
pub struct Scope {
    names: HashMap<String, (Named, Span)>,
}

/// Names the language gives meaning to.
pub const RESERVED: [&str; 2] = ["time", "pi"];

impl Scope {
    /// Declares a name; an error when it is taken or reserved.
    pub fn declare(&mut self, name: &str, span: Span, what: Named) -> Result<(), Diagnostic> {
        if RESERVED.contains(&name) {
            return Err(Diagnostic::error(
                code::RESERVED_NAME,
                format!("`{name}` is a built-in name"),
            )
            .primary(span, "cannot be declared")
            .help(format!(
                "`{name}` always means the built-in; choose another name"
            )));
        }
        if let Some((_, first)) = self.names.get(name) {
            return Err(Diagnostic::error(code::DUPLICATE_NAME, format!("`{name}` is declared twice"))
                .primary(span, "declared again here")
                .secondary(*first, "first declared here")
                .help("parameters, elements, junctions, tables, outputs and states share one namespace; rename one of them"));
        }
        self.names.insert(name.to_string(), (what, span));
        Ok(())
    }

    pub fn builtin(&mut self, name: &str, what: Named) {
        self.names.insert(name.to_string(), (what, Span::default()));
    }

    /// What a name means; a part of an instance that is in error (`bad.port`) is broken too.
    pub fn get(&self, name: &str) -> Option<Named> {
        self.names.get(name).map(|(n, _)| *n).or_else(|| {
            let broken = name
                .match_indices('.')
                .any(|(i, _)| matches!(self.names.get(&name[..i]), Some((Named::Broken, _))));
            broken.then_some(Named::Broken)
        })
    }

    /// The names of the elements and junctions, with their nodes.
    pub fn nodes(&self) -> impl Iterator<Item = (&str, NodeIndex)> {
        self.names.iter().filter_map(|(name, (n, _))| match n {
            Named::Node(node) => Some((name.as_str(), *node)),
            _ => None,
        })
    }

    fn value_names(&self) -> impl Iterator<Item = &str> {
        self.names
            .iter()
            .filter(|(_, (n, _))| {
                matches!(
                    n,
                    Named::Parameter(_) | Named::Constant(_) | Named::Signal(_)
                )
            })
            .map(|(k, _)| k.as_str())
    }
}

/// Where an expression stands decides which names it may use.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Context {
    /// Parameter bindings, start values and experiment settings: constants only.
    Constant,
    /// Outputs, derivatives, stop conditions and laws: anything that varies in time.
    Signal,
    /// An element's law, which may also use one of its own variables.
    Law {
        kind: ElementKind,
        own: Option<OwnVar>,
    },
}

/// Everything lowering needs to resolve names.
pub struct Lowering<'a> {
    pub scope: &'a Scope,
    pub graph: &'a BondGraph,
    pub storage: &'a HashMap<NodeIndex, Sym>,
    pub bond_vars: &'a HashMap<EdgeIndex, (Sym, Sym)>,
    pub bond_numbers: &'a HashMap<u32, EdgeIndex>,
    pub tables: &'a [Rc<Table>],
    pub own: &'a [Sym; 4],
    /// The named inputs' expressions, for `der(road)`.
    pub inputs: &'a HashMap<Sym, &'a ast::Expr>,
    /// Each declared state's `der(x) = …` right-hand side, for `der(x)` elsewhere.
    pub rates: &'a HashMap<Sym, &'a ast::Expr>,
    /// The rates of declared states put in so far, and those being put in (see
    /// [`Inlining`]).
    pub inlining: std::cell::RefCell<Inlining>,
}

/// Rates of declared states put in: each lowered once (`None`: its equation has
/// errors); the states whose rates are being put in, innermost last (one met again is
/// defined through itself); and what that found, reported once the outermost is in.
#[derive(Default)]
pub struct Inlining {
    done: HashMap<Sym, Option<Expr>>,
    open: Vec<Sym>,
    found: Vec<Diagnostic>,
}

/// How many declared states' rates may be put in one inside another: each may be an
/// expression as deep as [`crate::syntax::MAX_DEPTH`], which every later stage walks.
pub const MOST_NESTED_RATES: usize = 16;

impl Lowering<'_> {
    /// Lowers a syntax expression, collecting every problem in `errors`.
    pub fn lower(&self, e: &ast::Expr, context: Context, errors: &mut Vec<Diagnostic>) -> Expr {
        let go = |x: &ast::Expr, errors: &mut Vec<Diagnostic>| self.lower(x, context, errors);
        match &e.kind {
            ExprKind::Number(v) => Expr::Num(*v),
            ExprKind::Neg(x) => -go(x, errors),
            ExprKind::Not(x) => Expr::negation(go(x, errors)),
            ExprKind::If(c, a, b) => {
                Expr::if_then_else(go(c, errors), go(a, errors), go(b, errors))
            }
            ExprKind::Binary(op, a, b) => binary(*op, go(a, errors), go(b, errors)),
            ExprKind::Call(f, args) if f.name == "interp" => self.interp(e, args, context, errors),
            ExprKind::Call(f, args) if f.name == "der" => self.der(e, args, context, errors),
            ExprKind::Call(f, args) => {
                let lowered: Vec<Expr> = args.iter().map(|a| go(a, errors)).collect();
                if let Some(arity) = derived_arity(&f.name) {
                    if arity == args.len() {
                        return derived(&f.name, lowered);
                    }
                    errors.push(
                        Diagnostic::error(
                            code::BAD_CALL,
                            format!(
                                "`{}` takes {arity} argument{}, not {}",
                                f.name,
                                plural(arity),
                                args.len()
                            ),
                        )
                        .primary(e.span, "called here")
                        .help(format!("write `{}`", derived_signature(&f.name))),
                    );
                    return Expr::zero();
                }
                match Func::from_name(&f.name) {
                    Some(func) if func.arity() == args.len() => Expr::call(func, lowered),
                    Some(func) => {
                        errors.push(
                            Diagnostic::error(
                                code::BAD_CALL,
                                format!(
                                    "`{}` takes {} argument{}, not {}",
                                    f.name,
                                    func.arity(),
                                    plural(func.arity()),
                                    args.len()
                                ),
                            )
                            .primary(e.span, "called here")
                            .help(format!("write `{}`", signature(func))),
                        );
                        Expr::zero()
                    }
                    None => {
                        let mut d = Diagnostic::error(
                            code::BAD_CALL,
                            format!("unknown function `{}`", f.name),
                        )
                        .primary(f.span, "not a built-in function");
                        let list = format!("the functions are {}", function_names().join(", "));
                        d = match closest(&f.name, function_names()) {
                            Some(s) => d.help(format!("did you mean `{s}`? T{}", &list[1..])),
                            None => d.help(list),
                        };
                        errors.push(d);
                        Expr::zero()
                    }
                }
            }
            ExprKind::BondVar(number, var) => {
                if !self.varying(context, e.span, errors) {
                    return Expr::zero();
                }
                let Some(&b) = self.bond_numbers.get(number) else {
                    errors.push(
                        Diagnostic::error(code::UNKNOWN_NAME, format!("there is no bond {number}"))
                            .primary(e.span, "not a bond of this model")
                            .help(
                                "bond numbers are given by `bond N: a -> b;` or counted in order",
                            ),
                    );
                    return Expr::zero();
                };
                let (effort, flow) = self.bond_vars[&b];
                match var.name.as_str() {
                    "e" => Expr::Sym(effort),
                    "f" => Expr::Sym(flow),
                    other => {
                        errors.push(
                            Diagnostic::error(
                                code::UNKNOWN_NAME,
                                format!("a bond has no variable `{other}`"),
                            )
                            .primary(var.span, "not `e` or `f`")
                            .help(format!("write `bond[{number}].e` or `bond[{number}].f`")),
                        );
                        Expr::zero()
                    }
                }
            }
            // `wheel.mass.p`: a variable of the element or junction the path leads to.
            ExprKind::Name(path) if path.len() >= 2 => {
                let Some((var, owner)) = path.split_last() else {
                    return Expr::zero();
                };
                let owner = ast::Ident {
                    name: ast::dotted(owner),
                    span: ast::path_span(owner),
                };
                self.element_variable(e.span, path, &owner, var, context, errors)
            }
            ExprKind::Name(path) => self.name(e.span, path, context, errors),
        }
    }

    /// `der(x)` of a declared state: the right-hand side of its `der(x) = …`, put in (an
    /// algebraic loop where it reads `der(x)` again through others is found later, like
    /// any); `None` for anything else.
    fn declared_rate(
        &self,
        e: &ast::Expr,
        args: &[ast::Expr],
        errors: &mut Vec<Diagnostic>,
    ) -> Option<Expr> {
        let [ast::Expr {
            kind: ExprKind::Name(path),
            ..
        }] = args
        else {
            return None;
        };
        let name = ast::dotted(path);
        let Some(Named::Signal(s)) = self.scope.get(&name) else {
            return None;
        };
        let value = self.rates.get(&s)?;
        if let Some(done) = self.inlining.borrow().done.get(&s) {
            return Some(done.clone().unwrap_or_else(Expr::zero));
        }
        if self.inlining.borrow().open.len() >= MOST_NESTED_RATES {
            self.inlining.borrow_mut().found.push(
                Diagnostic::error(
                    code::BAD_CALL,
                    format!("rates of declared states nested more than {MOST_NESTED_RATES} deep"),
                )
                .primary(
                    e.span,
                    "one rate too many, read inside the others' equations",
                )
                .help(format!(
                    "write `der({name})`'s right-hand side here, or give the states in between \
                     equations that do not read each other's rates"
                )),
            );
            return Some(Expr::zero());
        }
        if self.inlining.borrow().open.contains(&s) {
            self.inlining.borrow_mut().found.push(
                Diagnostic::error(
                    code::BAD_CALL,
                    format!("`der({name})` is defined through itself"),
                )
                .primary(e.span, "its rate, read while its own equation is put in")
                .help(format!(
                    "solve its `der({name}) = …` equation for `der({name})`: the right-hand \
                     side may read states and inputs, and the rates of other declared states"
                )),
            );
            return Some(Expr::zero());
        }
        self.inlining.borrow_mut().open.push(s);
        // Its equation's own errors are reported where it is written.
        let mut inner = Vec::new();
        let rate = self.lower(value, Context::Signal, &mut inner);
        let rate = inner.is_empty().then_some(rate);
        let mut inlining = self.inlining.borrow_mut();
        inlining.open.pop();
        inlining.done.insert(s, rate.clone());
        if inlining.open.is_empty() {
            // Once, however many statements read the rate: it is not put in again.
            errors.append(&mut inlining.found);
        }
        Some(rate.unwrap_or_else(Expr::zero))
    }

    /// `der(m.p)` is the effort on the inertia `m`, `der(c.q)` the flow into the
    /// compliance `c`: the rates of their states, written as the element's variables.
    /// `der(…)` of an expression in time and constants (an input: `der(interp(road,
    /// time))`) is its derivative in time.
    fn der(
        &self,
        e: &ast::Expr,
        args: &[ast::Expr],
        context: Context,
        errors: &mut Vec<Diagnostic>,
    ) -> Expr {
        if let [x] = args {
            // An input's rate is the rate of its expression (followed through inputs
            // named by inputs, as many as there are: a cycle stops there).
            let mut x = x;
            for _ in 0..=self.inputs.len() {
                let ExprKind::Name(p) = &x.kind else { break };
                let Some(Named::Signal(s)) = self.scope.get(&ast::dotted(p)) else {
                    break;
                };
                let Some(value) = self.inputs.get(&s) else {
                    break;
                };
                x = value;
            }
            if !matches!(&x.kind, ExprKind::Name(p) if p.len() >= 2) && self.time_only(x) {
                let Some(Named::Time(time)) = self.scope.get("time") else {
                    return Expr::zero();
                };
                return crate::symbolic::diff(&self.lower(x, context, errors), time);
            }
        }
        if let Some(rate) = self.declared_rate(e, args, errors) {
            return rate;
        }
        let path = match args {
            [ast::Expr {
                kind: ExprKind::Name(path),
                ..
            }] => path,
            _ => {
                errors.push(
                    Diagnostic::error(code::BAD_CALL, "`der` takes the name of a state, or an expression in time")
                        .primary(e.span, "called here")
                        .help("write `der(m.p)` for an inertia's momentum, `der(c.q)` for a compliance's displacement, or `der(interp(road, time))` for the rate of an input"),
                );
                return Expr::zero();
            }
        };
        let before = errors.len();
        let state = self.lower(&args[0], context, errors);
        if errors.len() > before {
            return Expr::zero();
        }
        let rate = match path.last().map(|i| i.name.as_str()) {
            Some("p") if path.len() >= 2 => "e",
            Some("q") if path.len() >= 2 => "f",
            _ => {
                let name = ast::dotted(path);
                let _ = state;
                errors.push(
                    Diagnostic::error(
                        code::BAD_CALL,
                        format!("`der({name})` can only be taken of a state"),
                    )
                    .primary(
                        e.span,
                        "not the momentum or displacement of an element, nor a declared state",
                    )
                    .help(format!(
                        "take `der` of an I's `p`, a C's `q`, a `state Real` with its own \
                         `der(…) = …` equation, or an expression in time; `{name}` is none of these"
                    )),
                );
                return Expr::zero();
            }
        };
        // Two or more parts, checked above: the owner, then the state renamed its rate.
        let Some((state_var, owner)) = path.split_last() else {
            return Expr::zero();
        };
        let var = ast::Ident {
            name: rate.to_string(),
            span: state_var.span,
        };
        let mut variable = owner.to_vec();
        variable.push(var.clone());
        let owner = ast::Ident {
            name: ast::dotted(owner),
            span: ast::path_span(owner),
        };
        self.element_variable(e.span, &variable, &owner, &var, context, errors)
    }

    /// Whether an expression depends on nothing but time, parameters and constants.
    fn time_only(&self, e: &ast::Expr) -> bool {
        match &e.kind {
            ExprKind::Number(_) => true,
            ExprKind::Name(path) => matches!(
                self.scope.get(&ast::dotted(path)),
                Some(Named::Parameter(_) | Named::Constant(_) | Named::Time(_))
            ),
            ExprKind::Neg(x) | ExprKind::Not(x) => self.time_only(x),
            ExprKind::Binary(_, a, b) => self.time_only(a) && self.time_only(b),
            ExprKind::If(c, a, b) => self.time_only(c) && self.time_only(a) && self.time_only(b),
            ExprKind::Call(f, args) if f.name == "interp" => {
                args.get(1).is_some_and(|x| self.time_only(x))
            }
            ExprKind::Call(f, _) if f.name == "der" => false,
            ExprKind::Call(_, args) => args.iter().all(|x| self.time_only(x)),
            ExprKind::BondVar(..) => false,
        }
    }

    /// What to say of `instance.x` that names nothing: the elements `instance` holds,
    /// whose efforts and flows are its variables, or that it is no instance.
    fn inside(&self, instance: &str) -> String {
        let mut elements: Vec<&str> = self
            .scope
            .nodes()
            .filter(|(n, node)| {
                let node = self.graph.node(*node);
                !node.port
                    && matches!(node.kind, NodeKind::Element(..))
                    && super::inside_instance(n, instance).is_some()
            })
            .map(|(n, _)| n)
            .collect();
        elements.sort_unstable();
        let Some(first) = elements.first() else {
            return format!("nothing called `{instance}` is declared: a dotted name reads a variable of an element or of an instance's element (`mass.p`, `cart.mass.p`)");
        };
        let shown = elements
            .iter()
            .take(6)
            .map(|e| format!("`{e}`"))
            .collect::<Vec<_>>();
        let more = if elements.len() > 6 { ", …" } else { "" };
        format!(
            "`{instance}` holds {}{more}: read an element's effort or flow, such as `{first}.e` or `{first}.f` (`.p`, `.q` for a storage element's state)",
            shown.join(", ")
        )
    }

    /// Time-varying values are not allowed in constants.
    fn varying(&self, context: Context, span: Span, errors: &mut Vec<Diagnostic>) -> bool {
        if context == Context::Constant {
            errors.push(
                Diagnostic::error(code::NOT_CONSTANT, "a time-varying value in a constant expression")
                    .primary(span, "parameters, start values and experiment settings cannot depend on time or states")
                    .help("use it in an element's law, an output, or a `der(…)` equation"),
            );
            return false;
        }
        true
    }

    fn name(
        &self,
        span: Span,
        path: &[ast::Ident],
        context: Context,
        errors: &mut Vec<Diagnostic>,
    ) -> Expr {
        let name = ast::dotted(path);
        // Inside a law, the element's own variable comes first.
        if let Context::Law { kind, own } = context {
            if let Some(var) = OwnVar::ALL.into_iter().find(|v| v.name() == name) {
                if own == Some(var) {
                    return Expr::Sym(self.own[var as usize]);
                }
                if self.scope.get(&name).is_none() {
                    errors.push(wrong_own_variable(span, kind, var, own));
                    return Expr::zero();
                }
            }
        }
        match self.scope.get(&name) {
            Some(Named::Parameter(s)) | Some(Named::Constant(s)) => Expr::Sym(s),
            Some(Named::Time(s)) | Some(Named::Signal(s)) => {
                if self.varying(context, span, errors) {
                    Expr::Sym(s)
                } else {
                    Expr::zero()
                }
            }
            Some(Named::Broken) => Expr::zero(),
            Some(Named::Table(_)) => {
                errors.push(
                    Diagnostic::error(
                        code::UNKNOWN_NAME,
                        format!("`{name}` is a table, not a value"),
                    )
                    .primary(span, "used as a value here")
                    .help(format!("look a value up with `interp({name}, x)`")),
                );
                Expr::zero()
            }
            Some(Named::Node(n)) => {
                let node = self.graph.node(n);
                errors.push(
                    Diagnostic::error(
                        code::UNKNOWN_NAME,
                        format!("`{name}` is {}, not a value", article(node.kind_name())),
                    )
                    .primary(span, "used as a value here")
                    .help(format!(
                        "use one of its variables, such as `{name}.e` or `{name}.f`"
                    )),
                );
                Expr::zero()
            }
            None => {
                let mut d = Diagnostic::error(code::UNKNOWN_NAME, format!("unknown name `{name}`"))
                    .primary(span, "not declared in this model");
                d = match closest_for(errors, &name, self.scope.value_names()) {
                    Some(s) => d.help(format!("did you mean `{s}`?")),
                    None => match name.rsplit_once('.') {
                        Some((instance, _)) => d.help(self.inside(instance)),
                        None => d.help(format!("declare it: `parameter Real {name} = …;`")),
                    },
                };
                errors.push(d);
                Expr::zero()
            }
        }
    }

    /// `x.e`, `x.f`, `x.p`, `x.q` of an element or junction.
    #[allow(clippy::too_many_arguments)]
    fn element_variable(
        &self,
        span: Span,
        path: &[ast::Ident],
        owner: &ast::Ident,
        var: &ast::Ident,
        context: Context,
        errors: &mut Vec<Diagnostic>,
    ) -> Expr {
        let full = format!("{}.{}", owner.name, var.name);
        let node = match self.scope.get(&owner.name) {
            Some(Named::Node(n)) => n,
            Some(Named::Broken) => return Expr::zero(),
            _ => return self.name(span, path, context, errors),
        };
        if !self.varying(context, span, errors) {
            return Expr::zero();
        }
        let element = self.graph.node(node);
        let ports = self.graph.ports(node);
        let bad = |errors: &mut Vec<Diagnostic>, why: String, help: String| {
            errors.push(
                Diagnostic::error(code::UNKNOWN_NAME, format!("`{full}` does not exist"))
                    .primary(var.span, why)
                    .help(help),
            );
            Expr::zero()
        };
        let Some(first) = ports.first() else {
            return Expr::zero(); // a bond-count error is reported already
        };
        let (effort, flow) = self.bond_vars[&first.bond];
        // A port of an instance (`ram.b`): its bond outside, the one whose other end is
        // not inside the instance.
        let outside = owner.name.rsplit_once('.').and_then(|(instance, _)| {
            let inside = format!("{instance}.");
            let outside = |p: &&Port| !self.graph.node(p.other).name.starts_with(&inside);
            element.port.then(|| ports.iter().find(outside)).flatten()
        });
        // Its flow: into the instance, as Modelica counts a connector's flow.
        if let (Some(port), "f") = (outside, var.name.as_str()) {
            let (_, flow) = self.bond_vars[&port.bond];
            return Expr::Num(port.inward()) * Expr::Sym(flow);
        }
        match (element.element(), element.junction(), var.name.as_str()) {
            (Some(k), _, _) if k.ports() == 2 => {
                // Inside an instance bonds have no numbers of the model's: name a neighbour.
                let help = match owner.name.contains('.') {
                    true => ports
                        .iter()
                        .map(|p| self.graph.node(p.other))
                        .find(|n| n.port)
                        .map_or(
                            "read it at a port of the instance (`inst.a.e`, `inst.a.f`)"
                                .to_string(),
                            |n| {
                                format!(
                                    "read it at the port it is bonded to: `{0}.e` or `{0}.f`",
                                    n.name
                                )
                            },
                        ),
                    false => "name the bond: `bond[N].e` or `bond[N].f`".to_string(),
                };
                bad(
                    errors,
                    format!("{} `{}` has two bonds", k.name(), owner.name),
                    help,
                )
            }
            (Some(_), _, "e") => Expr::Sym(effort),
            // An element's own flow follows its power convention (into the element).
            (Some(_), _, "f") => Expr::Num(first.inward()) * Expr::Sym(flow),
            (Some(k @ (ElementKind::I | ElementKind::C)), _, v) if v == state_letter(k) => {
                Expr::Sym(self.storage[&node])
            }
            (Some(k), _, v) => bad(
                errors,
                format!("{} has no variable `{v}`", article(k.name())),
                match k {
                    ElementKind::I => "an I has e, f and its momentum p".to_string(),
                    ElementKind::C => "a C has e, f and its displacement q".to_string(),
                    _ => format!("{} has e and f", article(k.name())),
                },
            ),
            (_, Some(JunctionKind::Zero), "e") => Expr::Sym(effort),
            (_, Some(JunctionKind::One), "f") => Expr::Sym(flow),
            (_, Some(j), v) => {
                let common = if j == JunctionKind::Zero { "e" } else { "f" };
                bad(
                    errors,
                    format!("{} has no single `{v}`", article(element.kind_name())),
                    format!("a junction's common variable is `{}.{common}`; name a bond for the others: `bond[N].{v}`", owner.name),
                )
            }
            (None, None, _) => Expr::zero(),
        }
    }

    fn interp(
        &self,
        e: &ast::Expr,
        args: &[ast::Expr],
        context: Context,
        errors: &mut Vec<Diagnostic>,
    ) -> Expr {
        let table = match args {
            [t, _] => match &t.kind {
                ExprKind::Name(p) if p.len() == 1 => match self.scope.get(&p[0].name) {
                    Some(Named::Table(i)) => Some(i),
                    Some(Named::Broken) => return Expr::zero(),
                    _ => None,
                },
                _ => None,
            },
            _ => {
                errors.push(
                    Diagnostic::error(
                        code::BAD_CALL,
                        format!("`interp` takes 2 arguments, not {}", args.len()),
                    )
                    .primary(e.span, "called here")
                    .help("write `interp(table, x)`: one input, one output per table row"),
                );
                return Expr::zero();
            }
        };
        let Some(i) = table else {
            errors.push(
                Diagnostic::error(
                    code::BAD_CALL,
                    "the first argument of `interp` is not a table",
                )
                .primary(args[0].span, "expected the name of a table")
                .help("declare one: `table drag = [0, 1.0; 100, 1.4];`"),
            );
            return Expr::zero();
        };
        let x = self.lower(&args[1], context, errors);
        Expr::table(self.tables[i].clone(), x)
    }
}

/// The symbolic form of a binary operator applied to two operands.
pub fn binary(op: BinOp, a: Expr, b: Expr) -> Expr {
    let cmp = |op| Expr::cmp(op, a.clone(), b.clone());
    match op {
        BinOp::Add => a + b,
        BinOp::Sub => a - b,
        BinOp::Mul => a * b,
        BinOp::Div => a / b,
        BinOp::Pow => Expr::pow(a, b),
        BinOp::Lt => cmp(CmpOp::Lt),
        BinOp::Le => cmp(CmpOp::Le),
        BinOp::Gt => cmp(CmpOp::Gt),
        BinOp::Ge => cmp(CmpOp::Ge),
        BinOp::Eq => cmp(CmpOp::Eq),
        BinOp::Ne => cmp(CmpOp::Ne),
        BinOp::And => Expr::And(vec![a, b].into()),
        BinOp::Or => Expr::Or(vec![a, b].into()),
    }
}

fn state_letter(k: ElementKind) -> &'static str {
    if k == ElementKind::I {
        "p"
    } else {
        "q"
    }
}

fn wrong_own_variable(
    span: Span,
    kind: ElementKind,
    var: OwnVar,
    own: Option<OwnVar>,
) -> Diagnostic {
    let d = Diagnostic::error(
        code::UNKNOWN_NAME,
        format!("`{}` is not a variable of this law", var.name()),
    )
    .primary(
        span,
        format!("not available in {} law", article(kind.name())),
    );
    match own {
        Some(own) => d.help(format!(
            "this law of {} is written in `{}`: {}",
            article(kind.name()),
            own.name(),
            kind.describe()
        )),
        None => d.help(format!(
            "this law takes no own variable; {} takes {}",
            kind.name(),
            kind.describe()
        )),
    }
}

/// "an R", "a C".
pub fn article(name: &str) -> String {
    let vowel_sound = name.starts_with([
        'A', 'E', 'F', 'H', 'I', 'L', 'M', 'N', 'O', 'R', 'S', 'X', 'a', 'e', 'i', 'o', 'u',
    ]);
    format!("{} {name}", if vowel_sound { "an" } else { "a" })
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

/// Modelica's functions that are written in terms of the built-in ones.
const DERIVED: [(&str, &str); 7] = [
    ("pow", "pow(a, b)"),
    ("hypot", "hypot(a, b)"),
    ("ceil", "ceil(x)"),
    ("mod", "mod(a, b)"),
    ("rem", "rem(a, b)"),
    ("div", "div(a, b)"),
    ("integer", "integer(x)"),
];

fn derived_arity(name: &str) -> Option<usize> {
    DERIVED
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, sig)| sig.matches(',').count() + 1)
}

fn derived_signature(name: &str) -> &'static str {
    DERIVED
        .iter()
        .find(|(n, _)| *n == name)
        .map_or("", |(_, sig)| sig)
}

/// `pow(a, b) = a^b`, `hypot(a, b) = sqrt(a² + b²)`, `ceil(x) = −floor(−x)`,
/// `mod(a, b) = a − floor(a/b)·b`, `div(a, b)` = a/b truncated towards zero,
/// `rem(a, b) = a − div(a, b)·b`, `integer(x) = floor(x)`, as Modelica defines them.
fn derived(name: &str, mut args: Vec<Expr>) -> Expr {
    let floor = |x: Expr| Expr::call(Func::Floor, vec![x]);
    let truncated =
        |x: Expr| Expr::call(Func::Sign, vec![x.clone()]) * floor(Expr::call(Func::Abs, vec![x]));
    let b = if args.len() > 1 { args.pop() } else { None };
    let a = args.pop().unwrap_or_else(Expr::zero);
    let b = b.unwrap_or_else(Expr::one);
    match name {
        "pow" => Expr::pow(a, b),
        "hypot" => Expr::call(
            Func::Sqrt,
            vec![Expr::pow(a, Expr::Num(2.0)) + Expr::pow(b, Expr::Num(2.0))],
        ),
        "ceil" => -floor(-a),
        "mod" => a.clone() - floor(a / b.clone()) * b,
        "div" => truncated(a / b),
        "rem" => a.clone() - truncated(a / b.clone()) * b,
        _ => floor(a),
    }
}

/// A derived function's value at numbers (`mod(-7, 3)` at the REPL's prompt), by the same
/// definition a law gets; `None` for another name or number of arguments.
pub(crate) fn derived_value(name: &str, args: &[f64]) -> Option<f64> {
    (derived_arity(name)? == args.len())
        .then(|| derived(name, args.iter().map(|&v| Expr::Num(v)).collect()).eval(&[]))
}

/// Every function a law may call, for help texts.
fn function_names() -> Vec<&'static str> {
    let mut names: Vec<&str> = Func::ALL.iter().map(|f| f.name()).collect();
    names.extend(DERIVED.iter().map(|(n, _)| *n));
    names.push("interp");
    names
}

fn signature(f: Func) -> String {
    match f.arity() {
        1 => format!("{}(x)", f.name()),
        _ => format!("{}(a, b)", f.name()),
    }
}

/// Adds the built-in symbols to a fresh table and scope.
pub fn builtins(symbols: &mut Symbols, scope: &mut Scope) -> (Sym, [Sym; 4]) {
    // Constants first, so that products print as `3*pi*time`.
    let pi = symbols.add("pi", SymKind::Constant(std::f64::consts::PI));
    scope.builtin("pi", Named::Constant(pi));
    let time = symbols.add("time", SymKind::Time);
    scope.builtin("time", Named::Time(time));
    let own = OwnVar::ALL.map(|v| symbols.add(v.name(), SymKind::Own(v)));
    (time, own)
}
