//! Components to a flat model: every instance of a component is replaced by the
//! component's statements, its names prefixed with the instance's (`wheel.mass`), its
//! parameters replaced by the instance's arguments (or their defaults), its ports made
//! junctions. Arguments may vary in time (`VelocitySource road(v = sin(time))`), so
//! they are substituted rather than made parameters of their own.

use crate::diagnostics::closest;
use crate::diagnostics::{code, Diagnostic};
use crate::graph::ElementKind;
use crate::source::{FileId, Span};
use crate::syntax::ast::{
    self, Expr, ExprKind, Ident, Import, JunctionDecl, JunctionKind, Model, Statement,
};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::borrow::Cow;

/// Every component a model may use, by qualified name.
#[derive(Default)]
pub struct Library<'a> {
    components: HashMap<String, &'a Model>,
}

impl<'a> Library<'a> {
    /// The components of the libraries' files, then `own` (a model file's): where two
    /// have one name, the later is used.
    pub fn of(libraries: &'a [(FileId, ast::File)], own: &'a [(String, Model)]) -> Library<'a> {
        let mut library = Library::default();
        let all = libraries.iter().flat_map(|(_, f)| &f.components);
        for (name, c) in all.chain(own) {
            library.add(name, c);
        }
        library
    }

    pub fn add(&mut self, qualified: &str, component: &'a Model) {
        self.components.insert(qualified.to_string(), component);
    }

    /// The component a type name means: in the packages around the component being
    /// expanded (`package`, innermost first), then as written, then through the imports.
    pub(crate) fn resolve(
        &self,
        name: &str,
        package: &str,
        imports: &[&Import],
    ) -> Option<(String, &'a Model)> {
        let mut candidates = Vec::new();
        let mut enclosing = package;
        while !enclosing.is_empty() {
            candidates.push(format!("{enclosing}.{name}"));
            enclosing = enclosing.rsplit_once('.').map_or("", |(outer, _)| outer);
        }
        candidates.push(name.to_string());
        for i in imports {
            let path = ast::dotted(&i.path);
            if i.all {
                candidates.push(format!("{path}.{name}"));
            } else if path.rsplit('.').next() == Some(name) {
                candidates.push(path);
            }
        }
        candidates
            .into_iter()
            .find_map(|c| self.components.get(&c).map(|m| (c, *m)))
    }

    /// Every component's qualified name, for suggestions.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.components.keys().map(String::as_str)
    }
}

/// The model with every component instance expanded, and what was wrong on the way
/// (the rest of the model is still worth checking). A model without instances or imports
/// is its own flat form, and is not copied.
pub fn flatten<'m>(model: &'m Model, library: &Library) -> (Cow<'m, Model>, Vec<Diagnostic>) {
    let expands = |st: &Statement| match st {
        Statement::Element(e) => ElementKind::from_name(&ast::dotted(&e.type_name)).is_none(),
        Statement::Import(_) => true,
        _ => false,
    };
    if !model.statements.iter().any(expands) {
        return (Cow::Borrowed(model), Vec::new());
    }
    let mut expander = Expander {
        library,
        stack: Vec::new(),
        checked: HashSet::default(),
        errors: Vec::new(),
    };
    let mut statements = Vec::new();
    expander.expand(&model.statements, "", &mut statements);
    let flat = Model {
        name: model.name.clone(),
        doc: model.doc.clone(),
        statements,
        end_name: model.end_name.clone(),
        span: model.span,
    };
    (Cow::Owned(flat), expander.errors)
}

fn imports(statements: &[Statement]) -> Vec<&Import> {
    statements
        .iter()
        .filter_map(|s| match s {
            Statement::Import(i) => Some(i),
            _ => None,
        })
        .collect()
}

struct Expander<'l, 'a> {
    library: &'l Library<'a>,
    /// The components being expanded, outermost first, with their instances' spans.
    stack: Vec<(String, Span)>,
    /// Components whose own ports have been checked.
    checked: HashSet<String>,
    errors: Vec<Diagnostic>,
}

impl Expander<'_, '_> {
    /// `statements` (of a component in `package`, or of the model when that is empty)
    /// with each instance replaced by its component's expanded statements.
    /// Appends `statements` with each instance replaced by its component's statements,
    /// expanded in turn: one vector for the whole model, so that a deep instance's
    /// statements are not copied again at every level above it.
    fn expand(&mut self, statements: &[Statement], package: &str, out: &mut Vec<Statement>) {
        let imports = imports(statements);
        let ends = bond_ends(statements);
        for st in statements {
            let Statement::Element(e) = st else {
                if !matches!(st, Statement::Import(_)) {
                    out.push(st.clone());
                }
                continue;
            };
            let type_name = ast::dotted(&e.type_name);
            if ElementKind::from_name(&type_name).is_some() {
                out.push(st.clone());
                continue;
            }
            let Some((qualified, component)) = self.library.resolve(&type_name, package, &imports)
            else {
                // Not a component either: elaboration reports the unknown type.
                out.push(st.clone());
                continue;
            };
            if let Some(at) = self.stack.iter().position(|(q, _)| *q == qualified) {
                let chain: Vec<&str> = self.stack[at..]
                    .iter()
                    .map(|(q, _)| q.as_str())
                    .chain([qualified.as_str()])
                    .collect();
                self.errors.push(
                    Diagnostic::error(
                        code::RECURSIVE_COMPONENT,
                        format!("component `{qualified}` contains itself"),
                    )
                    .primary(e.span, "instantiated again inside itself")
                    .note(format!("chain: {}", chain.join(" → ")))
                    .help(
                        "a component cannot contain an instance of itself, directly or through others",
                    ),
                );
                out.push(placeholder(e, component));
                continue;
            }
            if self.checked.insert(qualified.clone()) {
                check_inside(&qualified, component, &mut self.errors);
            }
            check_outside(e, &qualified, component, &ends, &mut self.errors);
            self.stack.push((qualified.clone(), e.span));
            let inside = qualified.rsplit_once('.').map_or("", |(p, _)| p);
            // Renamed first, then expanded: each statement is renamed once, with its
            // whole prefix, however deep it sits (renaming each level's expansion again
            // at every level above it cost the cube of the depth).
            let renamed = instantiate(
                e,
                &qualified,
                component,
                component.statements.clone(),
                &mut self.errors,
            );
            self.expand(&renamed, inside, out);
            self.stack.pop();
        }
    }
}

/// The bonds at each end (`j`, `inst.port`), with whether the bond points into it.
fn bond_ends(statements: &[Statement]) -> HashMap<String, Vec<(&ast::BondDecl, bool)>> {
    let mut ends: HashMap<String, Vec<(&ast::BondDecl, bool)>> = HashMap::default();
    for st in statements {
        if let Statement::Bond(b) = st {
            for (path, into) in [(&b.from, false), (&b.to, true)] {
                ends.entry(ast::dotted(path)).or_default().push((b, into));
            }
        }
    }
    ends
}

/// A component's ports with a power direction: `true` for `in`, with the declaration.
fn directed_ports(component: &Model) -> impl Iterator<Item = (bool, &Ident, &Ident)> {
    component.statements.iter().flat_map(|st| {
        let (direction, names) = match st {
            Statement::Ports(ast::PortDecl {
                direction: Some(d),
                names,
                ..
            }) => (Some(d), &names[..]),
            _ => (None, &[][..]),
        };
        let into = direction.and_then(|d| match d.name.as_str() {
            "in" => Some(true),
            "out" => Some(false),
            _ => None,
        });
        names
            .iter()
            .filter_map(move |n| Some((into?, direction?, n)))
    })
}

/// Inside a component, a port declared `in` (`out`) passes power on: its bond points
/// away from it (at it). Checked once per component.
fn check_inside(qualified: &str, component: &Model, errors: &mut Vec<Diagnostic>) {
    for st in &component.statements {
        if let Statement::Ports(ast::PortDecl {
            direction: Some(d), ..
        }) = st
        {
            if d.name != "in" && d.name != "out" {
                errors.push(
                    Diagnostic::error(code::PORT, format!("`{}` is not a power direction", d.name))
                        .primary(d.span, "expected `in` or `out`")
                        .help("write `port in a;` (power into the component) or `port out b;` (power out), or `port a;` for either"),
                );
            }
        }
    }
    let inside = bond_ends(&component.statements);
    for (into, direction, port) in directed_ports(component) {
        for (b, points_in) in inside.get(&port.name).into_iter().flatten() {
            if *points_in == into {
                errors.push(
                    Diagnostic::error(
                        code::PORT,
                        format!("inside `{qualified}`, the bond at port `{}` points against its direction `{}`", port.name, direction.name),
                    )
                    .primary(b.span, "this bond's half-arrow")
                    .secondary(port.span, "the port is declared here")
                    .help("power that enters at a port leaves it inside: `port in a;` goes with `bond a -> x;`"),
                );
            }
        }
    }
}

/// A port declared `in` (`out`) takes power into (out of) the component: the instance's
/// bond outside must point at it (away from it).
fn check_outside(
    e: &ast::ElementDecl,
    qualified: &str,
    component: &Model,
    outside: &HashMap<String, Vec<(&ast::BondDecl, bool)>>,
    errors: &mut Vec<Diagnostic>,
) {
    for (into, direction, port) in directed_ports(component) {
        let name = format!("{}.{}", e.name.name, port.name);
        for (b, points_in) in outside.get(&name).into_iter().flatten() {
            if *points_in != into {
                // The bond's other end, as written.
                let other = if *points_in { &b.from } else { &b.to };
                let other = other
                    .iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(".");
                let (way, write) = if into {
                    ("into", format!("bond {other} -> {name};"))
                } else {
                    ("out of", format!("bond {name} -> {other};"))
                };
                // Two parts that both take power in (or both give it out) meet at a
                // junction instead.
                let junction = if into {
                    format!("bond p -> {name}; bond p -> {other};")
                } else {
                    format!("bond {name} -> p; bond {other} -> p;")
                };
                errors.push(
                    Diagnostic::error(
                        code::PORT,
                        format!("port `{name}` takes power {way} `{qualified}`, but its bond points the other way"),
                    )
                    .primary(b.span, "this bond's half-arrow")
                    .secondary(port.span, format!("declared `port {} {}` here", direction.name, port.name))
                    .help(if other.contains('.') {
                        format!(
                            "turn the bond around: `{write}`; or, where `{other}` takes power {way} \
                             its part too, join both at a junction `p`: `{junction}` (`0 p;` where \
                             they share an effort such as a pressure, `1 p;` a flow such as a \
                             velocity)"
                        )
                    } else {
                        format!("turn the bond around: `{write}`")
                    }),
                );
            }
        }
    }
}

/// The instance's ports, standing in for an instance that could not be built.
fn placeholder(e: &ast::ElementDecl, component: &Model) -> Statement {
    let ports = component.statements.iter().filter_map(|s| match s {
        Statement::Ports(p) => Some(p.names.iter()),
        _ => None,
    });
    Statement::Placeholder(
        ports
            .flatten()
            .map(|p| Ident {
                name: format!("{}.{}", e.name.name, p.name),
                span: e.name.span,
            })
            .collect(),
    )
}

/// The names a flattened body declares.
fn declared(statements: &[Statement]) -> HashSet<String> {
    let mut names = HashSet::default();
    for st in statements {
        match st {
            Statement::Parameters(ps) => names.extend(ps.iter().map(|p| p.name.name.clone())),
            Statement::Element(e) => {
                names.insert(e.name.name.clone());
            }
            Statement::Junctions(j) => names.extend(j.names.iter().map(|n| n.name.clone())),
            Statement::Ports(p) => names.extend(p.names.iter().map(|n| n.name.clone())),
            Statement::Table(t) => {
                names.insert(t.name.name.clone());
            }
            Statement::Output(o) | Statement::Input(o) => {
                names.insert(o.name.name.clone());
            }
            Statement::State(s) => {
                names.insert(s.name.name.clone());
            }
            _ => {}
        }
    }
    names
}

/// One instance: the component's body, renamed and bound.
fn instantiate(
    e: &ast::ElementDecl,
    qualified: &str,
    component: &Model,
    inner: Vec<Statement>,
    errors: &mut Vec<Diagnostic>,
) -> Vec<Statement> {
    let prefix = format!("{}.", e.name.name);
    let mut renamer = Renamer {
        locals: declared(&inner),
        prefix: &prefix,
        substitutions: HashMap::default(),
    };
    // The component's own parameters and what the instance gives them.
    let own: Vec<&ast::ParameterDecl> = component
        .statements
        .iter()
        .filter_map(|s| match s {
            Statement::Parameters(ps) => Some(ps.iter()),
            _ => None,
        })
        .flatten()
        .collect();
    let mut given: HashMap<&str, &Expr> = HashMap::default();
    for arg in &e.args {
        if own.iter().any(|p| p.name.name == arg.name.name) {
            given.insert(arg.name.name.as_str(), &arg.value);
        } else {
            let names: Vec<&str> = own.iter().map(|p| p.name.name.as_str()).collect();
            let hint = match closest(&arg.name.name, names.iter().copied()) {
                Some(n) => format!("did you mean `{n}`?"),
                None if names.is_empty() => format!("`{qualified}` has no parameters"),
                None => format!(
                    "the parameters of `{qualified}` are {}",
                    crate::diagnostics::listing(&names)
                ),
            };
            errors.push(
                Diagnostic::error(
                    code::UNKNOWN_ARGUMENT,
                    format!("`{qualified}` has no parameter `{}`", arg.name.name),
                )
                .primary(arg.name.span, "unknown parameter")
                .help(hint),
            );
        }
    }
    for p in &own {
        if p.value.is_none() && !given.contains_key(p.name.name.as_str()) {
            errors.push(
                Diagnostic::error(
                    code::MISSING_ARGUMENT,
                    format!("`{}` needs its parameter `{}`", e.name.name, p.name.name),
                )
                .primary(e.span, format!("`{}` is not given", p.name.name))
                .secondary(p.name.span, "declared here without a default")
                .help(format!(
                    "write `{} {}({} = …);`",
                    ast::dotted(&e.type_name),
                    e.name.name,
                    p.name.name
                )),
            );
        }
    }
    // Each own parameter stands for its argument (in the outer scope) or its default (in
    // the component's, so renamed), in declaration order.
    for p in &own {
        let value = match (given.get(p.name.name.as_str()), &p.value) {
            (Some(arg), _) => (*arg).clone(),
            (None, Some(default)) => renamer.expr(default),
            // Reported above; a stand-in keeps its uses from adding errors.
            (None, None) => Expr {
                kind: ExprKind::Number(0.0),
                span: p.name.span,
            },
        };
        renamer.locals.remove(&p.name.name);
        renamer.substitutions.insert(p.name.name.clone(), value);
    }
    inner
        .into_iter()
        .filter(|st| !matches!(st, Statement::Parameters(ps) if ps.iter().all(|p| own.iter().any(|o| o.name == p.name))))
        .map(|st| match st {
            Statement::Parameters(ps) => Statement::Parameters(
                ps.into_iter()
                    .filter(|p| !own.iter().any(|o| o.name == p.name))
                    .map(|p| ast::ParameterDecl {
                        name: renamer.ident(&p.name),
                        value: p.value.map(|v| renamer.expr(&v)),
                        ..p
                    })
                    .collect(),
            ),
            // A port becomes a junction named after the instance, so that its errors
            // point at the instance.
            Statement::Ports(ast::PortDecl { names, span, .. }) => Statement::Junctions(JunctionDecl {
                kind: JunctionKind::Zero,
                names: names
                    .iter()
                    .map(|n| Ident {
                        name: format!("{prefix}{}", n.name),
                        span: e.name.span,
                    })
                    .collect(),
                span,
                port: true,
            }),
            other => renamer.statement(other),
        })
        .map(|st| match st {
            // Where messages about what is inside point: the instance the user wrote.
            Statement::Element(inner) => Statement::Element(ast::ElementDecl {
                instance: Some(e.instance.unwrap_or(e.span)),
                ..inner
            }),
            other => other,
        })
        .collect()
}

/// Prefixes every use of a component's local names and replaces its parameters.
struct Renamer<'a> {
    locals: HashSet<String>,
    prefix: &'a str,
    substitutions: HashMap<String, Expr>,
}

impl Renamer<'_> {
    fn ident(&self, i: &Ident) -> Ident {
        if self.locals.contains(&i.name) {
            Ident {
                name: format!("{}{}", self.prefix, i.name),
                span: i.span,
            }
        } else {
            i.clone()
        }
    }

    /// The longest leading part of a path that is a local name becomes one prefixed name.
    fn path(&self, path: &[Ident]) -> Vec<Ident> {
        for k in (1..=path.len()).rev() {
            let head = ast::dotted(&path[..k]);
            if self.locals.contains(&head) {
                let span = path[0].span.to(path[k - 1].span);
                let mut out = vec![Ident {
                    name: format!("{}{head}", self.prefix),
                    span,
                }];
                out.extend(path[k..].iter().cloned());
                return out;
            }
        }
        path.to_vec()
    }

    fn expr(&self, e: &Expr) -> Expr {
        let go = |x: &Expr| Box::new(self.expr(x));
        if let ExprKind::Name(p) = &e.kind {
            if let (1, Some(value)) = (p.len(), self.substitutions.get(&p[0].name)) {
                return value.clone();
            }
        }
        let kind = match &e.kind {
            ExprKind::Number(_) | ExprKind::BondVar(..) => e.kind.clone(),
            ExprKind::Name(p) => ExprKind::Name(self.path(p)),
            ExprKind::Neg(x) => ExprKind::Neg(go(x)),
            ExprKind::Not(x) => ExprKind::Not(go(x)),
            ExprKind::Binary(op, a, b) => ExprKind::Binary(*op, go(a), go(b)),
            ExprKind::If(c, a, b) => ExprKind::If(go(c), go(a), go(b)),
            ExprKind::Call(f, args) => {
                ExprKind::Call(f.clone(), args.iter().map(|a| self.expr(a)).collect())
            }
        };
        Expr { kind, span: e.span }
    }

    fn args(&self, args: &[ast::Argument]) -> Vec<ast::Argument> {
        args.iter()
            .map(|a| ast::Argument {
                name: a.name.clone(),
                value: self.expr(&a.value),
            })
            .collect()
    }

    fn statement(&self, st: Statement) -> Statement {
        match st {
            Statement::Element(e) => Statement::Element(ast::ElementDecl {
                name: self.ident(&e.name),
                args: self.args(&e.args),
                ..e
            }),
            Statement::Junctions(j) => Statement::Junctions(JunctionDecl {
                names: j.names.iter().map(|n| self.ident(n)).collect(),
                ..j
            }),
            // Bond numbers belong to the model; inside a component they are counted on.
            Statement::Bond(b) => Statement::Bond(ast::BondDecl {
                number: None,
                from: self.path(&b.from),
                to: self.path(&b.to),
                ..b
            }),
            Statement::Table(t) => Statement::Table(ast::TableDecl {
                name: self.ident(&t.name),
                ..t
            }),
            Statement::Output(o) => Statement::Output(ast::OutputDecl {
                name: self.ident(&o.name),
                value: self.expr(&o.value),
                ..o
            }),
            Statement::Input(o) => Statement::Input(ast::OutputDecl {
                name: self.ident(&o.name),
                value: self.expr(&o.value),
                ..o
            }),
            Statement::State(s) => Statement::State(ast::StateDecl {
                name: self.ident(&s.name),
                args: self.args(&s.args),
                ..s
            }),
            Statement::Der(d) => Statement::Der(ast::DerDecl {
                name: self.ident(&d.name),
                value: self.expr(&d.value),
                span: d.span,
            }),
            Statement::StopWhen(s) => Statement::StopWhen(ast::StopDecl {
                condition: self.expr(&s.condition),
                span: s.span,
            }),
            Statement::Assert(a) => Statement::Assert(ast::AssertDecl {
                condition: self.expr(&a.condition),
                message: a.message.clone(),
                span: a.span,
            }),
            // A component's experiment is not the model's.
            Statement::Experiment(x) => Statement::Invalid(x.span),
            other => other,
        }
    }
}
