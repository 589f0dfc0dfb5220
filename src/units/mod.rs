//! Units: the optional units of parameters, outputs, inputs, states and tables
//! (`parameter Real m(unit = "kg")`, or `"body mass [kg]"` in the documentation), and the
//! domains of ports (`port a: translation;`), checked against what the bond graph makes
//! of them. Each bond's effort and flow is a unit to find: a junction gives all its bonds
//! one effort and one flow, a port its domain's, an element's law ties them to its
//! argument (an I's inertia is effort·time/flow). What is known spreads through these
//! relations, and each relation whose units are all known is checked; a disagreement is a
//! warning (W0218) with both units. A model without units is not bothered.
//!
//! Each component is checked once, on its own, as Modelica checks a class: an instance is
//! its ports' units and its parameters', so the check grows linearly with the model.
//! Numbers carry no unit: a product with a number in it (`2*pi*f*time`, `m*9.81`) is
//! checked nowhere, except `1/x`.

mod unit;

use unit::significant;

pub use unit::{parse, Unit};

use crate::diagnostics::{closest, code, Diagnostic};
use crate::elaborate::Library;
use crate::graph::ElementKind;
use crate::source::{FileId, Span};
use crate::syntax::ast::{self, BinOp, Expr, ExprKind, Ident, Model, Statement};
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

/// The domains a port may declare, with their effort's and flow's units.
pub const DOMAINS: [(&str, &str, &str); 5] = [
    ("translation", "N", "m/s"),
    ("rotation", "N m", "rad/s"),
    ("electrical", "V", "A"),
    ("hydraulic", "Pa", "m3/s"),
    ("thermal", "K", "W"),
];

/// The unit warnings of the model in `file` and of the components its file defines, and
/// the units found for the model's variables. Library components are checked for their
/// instances' sake, silently.
pub fn check(
    file: &ast::File,
    file_id: FileId,
    library: &Library,
) -> (Vec<Diagnostic>, KnownUnits) {
    let mut checker = Checker {
        library,
        file: file_id,
        interfaces: HashMap::default(),
        active: HashSet::default(),
        warnings: Vec::new(),
    };
    let mut known = KnownUnits::default();
    for model in &file.models {
        known = KnownUnits(checker.body(model, ""));
    }
    for (name, component) in &file.components {
        if component.span.file == file_id {
            checker.interface(name, component);
        }
    }
    (checker.warnings, known)
}

/// The units of a model's variables that its units determine: `of("cart.mass", "p")`.
#[derive(Clone, Default)]
pub struct KnownUnits(Interface);

impl KnownUnits {
    /// The unit of `var` (`e`, `f`, `p`, `q`) of the element `element`, or of a
    /// parameter, output, input or state when `var` is empty.
    pub fn of(&self, element: &str, var: &str) -> Option<Unit> {
        let mut path: Vec<&str> = element.split('.').collect();
        if !var.is_empty() {
            path.push(var);
        }
        self.0.lookup(&path)
    }
}

impl std::fmt::Debug for KnownUnits {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "KnownUnits({} names)", self.0.names.len())
    }
}

/// What an instance shows of its component: the units of its parameters, ports,
/// outputs and parts, as far as they are known.
#[derive(Clone, Default)]
struct Interface {
    parameters: HashMap<String, Unit>,
    names: HashMap<String, Unit>,
    ports: HashMap<String, (Option<Unit>, Option<Unit>)>,
    children: HashMap<String, Rc<Interface>>,
}

impl Interface {
    fn is_empty(&self) -> bool {
        self.parameters.is_empty()
            && self.names.is_empty()
            && self.ports.values().all(|(e, f)| e.is_none() && f.is_none())
    }

    fn lookup(&self, path: &[&str]) -> Option<Unit> {
        if let Some(u) = self.names.get(&path.join(".")) {
            return Some(*u);
        }
        let (first, rest) = path.split_first()?;
        self.children.get(*first)?.lookup(rest)
    }
}

struct Checker<'l> {
    library: &'l Library<'l>,
    file: FileId,
    interfaces: HashMap<String, Rc<Interface>>,
    /// Components being checked: one that contains itself (E0214) is left unknown.
    active: HashSet<String>,
    warnings: Vec<Diagnostic>,
}

impl<'l> Checker<'l> {
    fn interface(&mut self, qualified: &str, component: &Model) -> Option<Rc<Interface>> {
        if let Some(i) = self.interfaces.get(qualified) {
            return Some(i.clone());
        }
        if !self.active.insert(qualified.to_string()) {
            return None;
        }
        let package = qualified.rsplit_once('.').map_or("", |(p, _)| p);
        let interface = Rc::new(self.body(component, package));
        self.active.remove(qualified);
        self.interfaces
            .insert(qualified.to_string(), interface.clone());
        Some(interface)
    }

    /// Checks one model or component, reporting what is wrong where it is the user's file.
    /// A body that declares no unit and has no part that knows one is skipped: nothing
    /// in it could disagree.
    fn body(&mut self, model: &Model, package: &str) -> Interface {
        if !self.knows_units(model, package) {
            return Interface::default();
        }
        let mut body = Body::default();
        body.declare(model, package, self);
        body.solve();
        if model.span.file == self.file {
            self.warnings.extend(body.found.take());
        }
        body.interface()
    }

    fn knows_units(&mut self, model: &Model, package: &str) -> bool {
        let documented = |doc: &Option<ast::Doc>| {
            doc.as_ref()
                .is_some_and(|d| d.text.contains('[') && unit::in_doc(&d.text).is_some())
        };
        let imports = imports_of(model);
        let mut knows = false;
        for st in &model.statements {
            knows |= match st {
                Statement::Parameters(ps) => {
                    ps.iter().any(|p| p.unit.is_some() || documented(&p.doc))
                }
                Statement::Output(o) | Statement::Input(o) => {
                    o.unit.is_some() || documented(&o.doc)
                }
                Statement::State(x) => x.unit.is_some() || documented(&x.doc),
                Statement::Table(t) => !t.units.is_empty(),
                Statement::Ports(p) => p.domain.is_some(),
                Statement::Element(e) => {
                    let type_name = ast::dotted(&e.type_name);
                    ElementKind::from_name(&type_name).is_none()
                        && self
                            .library
                            .resolve(&type_name, package, &imports)
                            .and_then(|(q, c)| self.interface(&q, c))
                            .is_some_and(|i| !i.is_empty())
                }
                _ => false,
            };
        }
        knows
    }
}

type Slot = usize;

/// A product of powers of slots (units still to find, or found), times a known unit.
#[derive(Clone, Debug)]
struct Term {
    slots: Vec<(Slot, i32)>,
    unit: Unit,
}

impl Term {
    fn known(unit: Unit) -> Term {
        Term {
            slots: Vec::new(),
            unit,
        }
    }

    fn slot(s: Slot) -> Term {
        Term {
            slots: vec![(s, 1)],
            unit: Unit::ONE,
        }
    }

    fn times(mut self, other: &Term) -> Term {
        self.slots.extend(other.slots.iter().copied());
        self.unit = self.unit.times(other.unit);
        self
    }

    fn powi(mut self, n: i32) -> Term {
        for (_, k) in &mut self.slots {
            *k *= n;
        }
        self.unit = self.unit.powi(n);
        self
    }

    fn over(&self, other: &Term) -> Term {
        self.clone().times(&other.clone().powi(-1))
    }
}

/// What an expression's unit is found to be.
#[derive(Clone, Copy, Debug)]
enum Value {
    Known(Unit),
    /// A number takes part: the unit is this times the number's, which nobody wrote.
    Soft(Unit),
    Unknown,
}

/// Where a slot's unit was learnt, for the message when something disagrees with it.
#[derive(Clone)]
struct Reason {
    span: Span,
    text: String,
}

enum Side<'a> {
    Expr(&'a Expr),
    Term(Term),
}

/// `lhs` has the unit `rhs`: a law and its bond, a binding and its parameter, a
/// declared unit and what it is declared on. Without `rhs` only the expression's own
/// parts are checked (a limit's condition).
struct Constraint<'a> {
    lhs: Side<'a>,
    rhs: Option<Term>,
    /// The law's own variables (`q` in a C's `e = …`).
    own: Vec<(&'static str, Term)>,
    span: Span,
    /// What `lhs` is (`the capacitance of \`C2\``) and what `rhs` is.
    what: String,
    need: String,
}

#[derive(Default)]
struct Body<'a> {
    parent: Vec<Slot>,
    known: Vec<Option<(Unit, Reason)>>,
    describe: Vec<String>,
    /// Parameters, outputs, inputs and states.
    names: HashMap<&'a str, Term>,
    /// Elements, junctions and ports: the effort and flow of their bond.
    nodes: HashMap<&'a str, (Slot, Slot)>,
    bond_vars: HashMap<u32, (Slot, Slot)>,
    tables: HashMap<String, (Option<Unit>, Option<Unit>)>,
    children: HashMap<String, Rc<Interface>>,
    parameters: Vec<(String, Slot)>,
    ports: Vec<(String, Slot, Slot)>,
    constraints: Vec<Constraint<'a>>,
    found: RefCell<Vec<Diagnostic>>,
    reported: RefCell<HashSet<(u32, u32, u32)>>,
}

/// An element's bonds: the one of a one-port, or (in, out) of a two-port.
#[derive(Default)]
struct Ends {
    to: Vec<usize>,
    from: Vec<usize>,
}

impl<'a> Body<'a> {
    fn new_slot(&mut self, describe: String) -> Slot {
        self.parent.push(self.parent.len());
        self.known.push(None);
        self.describe.push(describe);
        self.parent.len() - 1
    }

    fn find(&self, mut s: Slot) -> Slot {
        while self.parent[s] != s {
            s = self.parent[s];
        }
        s
    }

    fn union(&mut self, a: Slot, b: Slot) {
        let (a, b) = (self.find(a), self.find(b));
        if a != b {
            self.parent[b] = a;
        }
    }

    fn warn(&self, d: Diagnostic, span: Span) {
        if self
            .reported
            .borrow_mut()
            .insert((span.file.0, span.start, span.end))
        {
            self.found.borrow_mut().push(d);
        }
    }

    /// A declared unit: from `(unit = "…")`, else from the documentation's brackets.
    fn declared(&self, unit: Option<&ast::Doc>, doc: Option<&ast::Doc>) -> Option<(Unit, Span)> {
        if let Some(u) = unit {
            return match parse(&u.text) {
                Some(parsed) => Some((parsed, u.span)),
                None => {
                    self.warn(
                        Diagnostic::warning(
                            code::BAD_UNIT,
                            format!("`{}` is not a unit bgl knows", u.text),
                        )
                        .primary(u.span, "not read as a unit")
                        .help("write SI symbols with prefixes, `ft`, `lb` or `slug`, joined by spaces, `.`, `*` and `/`, with exponents: `N m/rad`, `kg.m2`, `m/s2`"),
                        u.span,
                    );
                    None
                }
            };
        }
        let doc = doc?;
        let (parsed, range) = unit::in_doc(&doc.text)?;
        // The documentation's span includes its quote.
        let start = doc.span.start as usize + 1 + range.start;
        let span = Span::new(doc.span.file, start, start + range.len());
        Some((parsed, span))
    }

    fn declare_slot(
        &mut self,
        name: &'a Ident,
        what: &str,
        declared: Option<(Unit, Span)>,
    ) -> Slot {
        let s = self.new_slot(format!("{what} `{}`", name.name));
        self.names.insert(&name.name, Term::slot(s));
        if let Some((u, span)) = declared {
            self.constraints.push(Constraint {
                lhs: Side::Term(Term::known(u)),
                rhs: Some(Term::slot(s)),
                own: Vec::new(),
                span,
                what: format!("the unit declared for `{}`", name.name),
                need: format!("{what} `{}`", name.name),
            });
        }
        s
    }

    fn relation(&mut self, lhs: &'a Expr, rhs: Term, what: String, need: String) {
        self.relation_with(lhs, rhs, Vec::new(), what, need);
    }

    fn relation_with(
        &mut self,
        lhs: &'a Expr,
        rhs: Term,
        own: Vec<(&'static str, Term)>,
        what: String,
        need: String,
    ) {
        self.constraints.push(Constraint {
            lhs: Side::Expr(lhs),
            rhs: Some(rhs),
            own,
            span: lhs.span,
            what,
            need,
        });
    }

    fn parts_only(&mut self, e: &'a Expr) {
        self.constraints.push(Constraint {
            lhs: Side::Expr(e),
            rhs: None,
            own: Vec::new(),
            span: e.span,
            what: String::new(),
            need: String::new(),
        });
    }

    fn declare(&mut self, model: &'a Model, package: &str, checker: &mut Checker) {
        let imports = imports_of(model);
        let mut elements: Vec<(&ast::ElementDecl, ElementKind)> = Vec::new();
        let mut junctions: Vec<&Ident> = Vec::new();
        let mut port_domains: Vec<(&Ident, Option<&Ident>)> = Vec::new();
        for st in &model.statements {
            match st {
                Statement::Parameters(ps) => {
                    for p in ps {
                        let declared = self.declared(p.unit.as_ref(), p.doc.as_ref());
                        let s = self.declare_slot(&p.name, "parameter", declared);
                        self.parameters.push((p.name.name.clone(), s));
                        if let Some(v) = &p.value {
                            self.relation(
                                v,
                                Term::slot(s),
                                format!("the value of `{}`", p.name.name),
                                format!("parameter `{}`", p.name.name),
                            );
                        }
                    }
                }
                Statement::Output(o) | Statement::Input(o) => {
                    let what = if matches!(st, Statement::Output(_)) {
                        "output"
                    } else {
                        "input"
                    };
                    let declared = self.declared(o.unit.as_ref(), o.doc.as_ref());
                    let s = self.declare_slot(&o.name, what, declared);
                    self.relation(
                        &o.value,
                        Term::slot(s),
                        format!("the value of `{}`", o.name.name),
                        format!("{what} `{}`", o.name.name),
                    );
                }
                Statement::State(x) => {
                    let declared = self.declared(x.unit.as_ref(), x.doc.as_ref());
                    let s = self.declare_slot(&x.name, "state", declared);
                    for a in x.args.iter().filter(|a| a.name.name == "start") {
                        self.relation(
                            &a.value,
                            Term::slot(s),
                            format!("the start value of `{}`", x.name.name),
                            format!("state `{}`", x.name.name),
                        );
                    }
                }
                Statement::Table(t) => {
                    let unit_of = |axis: &str| {
                        t.units
                            .iter()
                            .find(|(n, _)| n.name == axis)
                            .and_then(|(_, d)| self.declared(Some(d), None).map(|(u, _)| u))
                    };
                    let units = (unit_of("x"), unit_of("y"));
                    self.tables.insert(t.name.name.clone(), units);
                }
                Statement::Element(e) => {
                    let type_name = ast::dotted(&e.type_name);
                    if let Some(kind) = ElementKind::from_name(&type_name) {
                        elements.push((e, kind));
                    } else if let Some((qualified, component)) =
                        checker.library.resolve(&type_name, package, &imports)
                    {
                        if let Some(i) = checker.interface(&qualified, component) {
                            self.children.insert(e.name.name.clone(), i);
                        }
                    }
                }
                Statement::Junctions(j) => junctions.extend(&j.names),
                Statement::Ports(p) => {
                    port_domains.extend(p.names.iter().map(|n| (n, p.domain.as_ref())));
                }
                _ => {}
            }
        }

        // Bonds, numbered as the language numbers them, and what their ends are.
        let mut ends: HashMap<&str, Ends> = HashMap::default();
        let mut bonds: Vec<(Slot, Slot, u32)> = Vec::new();
        let mut number = 0;
        let mut instance_ends: Vec<(usize, &[Ident])> = Vec::new();
        for st in &model.statements {
            let Statement::Bond(b) = st else { continue };
            number = b.number.map_or(number + 1, |(n, _)| n);
            let e = self.new_slot(format!("the effort of bond {number}"));
            let f = self.new_slot(format!("the flow of bond {number}"));
            let k = bonds.len();
            bonds.push((e, f, number));
            self.bond_vars.insert(number, (e, f));
            for (path, to) in [(&b.from, false), (&b.to, true)] {
                match path.as_slice() {
                    [one] => {
                        let end = ends.entry(one.name.as_str()).or_default();
                        if to {
                            end.to.push(k);
                        } else {
                            end.from.push(k);
                        }
                    }
                    [_, _] => instance_ends.push((k, path)),
                    _ => {}
                }
            }
        }
        let bonds_of = |name: &str| -> Vec<usize> {
            ends.get(name)
                .map(|e| e.to.iter().chain(&e.from).copied().collect())
                .unwrap_or_default()
        };

        // A junction's bonds share its effort and flow; so do a port's, inside.
        for j in &junctions {
            let all = bonds_of(&j.name);
            if let Some(&first) = all.first() {
                for &k in &all[1..] {
                    self.union(bonds[first].0, bonds[k].0);
                    self.union(bonds[first].1, bonds[k].1);
                }
                self.nodes.insert(&j.name, (bonds[first].0, bonds[first].1));
            }
        }
        for (port, domain) in &port_domains {
            let (e, f) = match bonds_of(&port.name).first() {
                Some(&k) => (bonds[k].0, bonds[k].1),
                None => continue,
            };
            for &k in &bonds_of(&port.name)[1..] {
                self.union(e, bonds[k].0);
                self.union(f, bonds[k].1);
            }
            self.ports.push((port.name.clone(), e, f));
            self.nodes.insert(&port.name, (e, f));
            if let Some(d) = domain {
                match domain_named(&d.name) {
                    Some((name, effort, flow)) => {
                        for (slot, unit, which) in [(e, effort, "effort"), (f, flow, "flow")] {
                            self.constraints.push(Constraint {
                                lhs: Side::Term(Term::known(parse(unit).unwrap_or(Unit::ONE))),
                                rhs: Some(Term::slot(slot)),
                                own: Vec::new(),
                                span: d.span,
                                what: format!("the {which} of a {name} port"),
                                need: format!("the {which} at port `{}`", port.name),
                            });
                        }
                    }
                    None => {
                        let names = DOMAINS.iter().map(|(n, _, _)| *n);
                        let hint = match closest(&d.name, names) {
                            Some(c) => format!("did you mean `{c}`?"),
                            None => "the domains are translation, rotation, electrical, hydraulic and thermal".to_string(),
                        };
                        self.warn(
                            Diagnostic::warning(
                                code::BAD_UNIT,
                                format!("`{}` is not a domain", d.name),
                            )
                            .primary(d.span, "unknown domain: the port's units stay unknown")
                            .help(hint),
                            d.span,
                        );
                    }
                }
            }
        }
        for (k, path) in instance_ends {
            let (instance, port) = (&path[0].name, &path[1].name);
            let Some(i) = self.children.get(instance) else {
                continue;
            };
            let Some(&(e, f)) = i.ports.get(port) else {
                continue;
            };
            for (unit, slot, which) in [(e, bonds[k].0, "effort"), (f, bonds[k].1, "flow")] {
                if let Some(u) = unit {
                    self.constraints.push(Constraint {
                        lhs: Side::Term(Term::known(u)),
                        rhs: Some(Term::slot(slot)),
                        own: Vec::new(),
                        span: ast::path_span(path),
                        what: format!("the {which} at port `{port}` of `{instance}`"),
                        need: format!("the {which} of bond {}", bonds[k].2),
                    });
                }
            }
        }

        // Elements: their variables, and their laws against their bonds.
        let second = Term::known(Unit::SECOND);
        for (decl, kind) in &elements {
            let name = &decl.name.name;
            let end = ends.get(name.as_str());
            let inward = end.and_then(|e| e.to.first()).map(|&k| bonds[k]);
            let outward = end.and_then(|e| e.from.first()).map(|&k| bonds[k]);
            let two_port = matches!(
                kind,
                ElementKind::TF | ElementKind::MTF | ElementKind::GY | ElementKind::MGY
            );
            if two_port {
                let (Some((e1, f1, _)), Some((e2, f2, _))) = (inward, outward) else {
                    continue;
                };
                let (e1, f1, e2, f2) = (
                    Term::slot(e1),
                    Term::slot(f1),
                    Term::slot(e2),
                    Term::slot(f2),
                );
                let pairs = if matches!(kind, ElementKind::TF | ElementKind::MTF) {
                    [
                        (e1.over(&e2), "effort in / effort out"),
                        (f2.over(&f1), "flow out / flow in"),
                    ]
                } else {
                    [
                        (e1.over(&f2), "effort in / flow out"),
                        (e2.over(&f1), "effort out / flow in"),
                    ]
                };
                for a in &decl.args {
                    for (term, need) in &pairs {
                        self.relation(
                            &a.value,
                            term.clone(),
                            format!("the modulus of `{name}`"),
                            format!("its bonds' {need}"),
                        );
                    }
                }
                continue;
            }
            let Some((e, f, _)) = inward.or(outward) else {
                continue;
            };
            self.nodes.insert(name, (e, f));
            for a in &decl.args {
                let law = ONE_PORT_LAWS
                    .iter()
                    .find(|l| l.kind == *kind && l.argument == a.name.name);
                let Some(law) = law else { continue };
                let own = law
                    .own
                    .iter()
                    .filter_map(|var| Some((*var, variable(e, f, var)?)))
                    .collect();
                let rhs = law
                    .unit
                    .iter()
                    .fold(Term::known(Unit::ONE), |t, (var, power)| {
                        match variable(e, f, var) {
                            Some(v) => t.times(&v.powi(*power)),
                            None => t,
                        }
                    });
                let what = format!("{} `{name}`", law.what);
                self.relation_with(&a.value, rhs, own, what, law.need.to_string());
            }
        }

        // Instances' arguments against their components' parameters.
        for st in &model.statements {
            let Statement::Element(e) = st else { continue };
            let Some(i) = self.children.get(&e.name.name).cloned() else {
                continue;
            };
            for a in &e.args {
                if let Some(&u) = i.parameters.get(&a.name.name) {
                    self.relation(
                        &a.value,
                        Term::known(u),
                        format!("the argument `{}` of `{}`", a.name.name, e.name.name),
                        format!("the component's parameter `{}`", a.name.name),
                    );
                }
            }
        }
        for st in &model.statements {
            match st {
                Statement::Der(d) => {
                    if let Some(x) = self.names.get(d.name.name.as_str()).cloned() {
                        self.relation(
                            &d.value,
                            x.over(&second),
                            format!("the rate of `{}`", d.name.name),
                            format!("`{}` per second", d.name.name),
                        );
                    }
                }
                Statement::StopWhen(s) => self.parts_only(&s.condition),
                Statement::Assert(a) => self.parts_only(&a.condition),
                _ => {}
            }
        }
    }

    fn unit_of(&self, t: &Term) -> Option<Unit> {
        let mut u = t.unit;
        for &(s, k) in &t.slots {
            let (known, _) = self.known[self.find(s)].as_ref()?;
            u = u.times(known.powi(k));
        }
        Some(u)
    }

    /// Spreads what is known until nothing new is learnt (each relation is looked at
    /// again only when one of its units is learnt), then checks every relation.
    fn solve(&mut self) {
        let mut watchers: HashMap<Slot, Vec<usize>> = HashMap::default();
        for (c, constraint) in self.constraints.iter().enumerate() {
            let mut slots = Vec::new();
            self.slots_of(constraint, &mut slots);
            for s in slots {
                watchers.entry(self.find(s)).or_default().push(c);
            }
        }
        let mut queue: VecDeque<usize> = (0..self.constraints.len()).collect();
        let mut queued = vec![true; self.constraints.len()];
        while let Some(c) = queue.pop_front() {
            queued[c] = false;
            if let Some(learnt) = self.attempt(c, false) {
                for &other in watchers.get(&learnt).into_iter().flatten() {
                    if !queued[other] {
                        queued[other] = true;
                        queue.push_back(other);
                    }
                }
            }
        }
        for c in 0..self.constraints.len() {
            self.attempt(c, true);
        }
    }

    fn slots_of(&self, c: &Constraint, out: &mut Vec<Slot>) {
        if let Some(rhs) = &c.rhs {
            out.extend(rhs.slots.iter().map(|(s, _)| *s));
        }
        match &c.lhs {
            Side::Term(t) => out.extend(t.slots.iter().map(|(s, _)| *s)),
            Side::Expr(e) => self.expr_slots(e, &c.own, out),
        }
    }

    fn expr_slots(&self, e: &Expr, own: &[(&str, Term)], out: &mut Vec<Slot>) {
        match &e.kind {
            ExprKind::Name(path) => {
                if let Some(t) = self.lookup(path, own) {
                    out.extend(t.slots.iter().map(|(s, _)| *s));
                }
            }
            ExprKind::BondVar(n, v) => {
                if let Some(t) = self.bond_var(*n, &v.name) {
                    out.extend(t.slots.iter().map(|(s, _)| *s));
                }
            }
            ExprKind::Number(_) => {}
            ExprKind::Neg(x) | ExprKind::Not(x) => self.expr_slots(x, own, out),
            ExprKind::Binary(_, a, b) => {
                self.expr_slots(a, own, out);
                self.expr_slots(b, own, out);
            }
            ExprKind::Call(_, args) => args.iter().for_each(|a| self.expr_slots(a, own, out)),
            ExprKind::If(c, a, b) => {
                for x in [c, a, b] {
                    self.expr_slots(x, own, out);
                }
            }
        }
    }

    fn bond_var(&self, n: u32, var: &str) -> Option<Term> {
        let &(e, f) = self.bond_vars.get(&n)?;
        variable(e, f, var)
    }

    fn lookup(&self, path: &[Ident], own: &[(&str, Term)]) -> Option<Term> {
        if let [one] = path {
            if let Some((_, t)) = own.iter().find(|(n, _)| *n == one.name) {
                return Some(t.clone());
            }
            match one.name.as_str() {
                "time" => return Some(Term::known(Unit::SECOND)),
                "pi" => return Some(Term::known(Unit::ONE)),
                _ => {}
            }
        }
        match path {
            [one] => return self.names.get(one.name.as_str()).cloned(),
            [node, var] => {
                if let Some(&(e, f)) = self.nodes.get(node.name.as_str()) {
                    return variable(e, f, &var.name);
                }
            }
            _ => {}
        }
        let (first, rest) = path.split_first()?;
        let child = self.children.get(&first.name)?;
        let rest: Vec<&str> = rest.iter().map(|i| i.name.as_str()).collect();
        child.lookup(&rest).map(Term::known)
    }

    /// Tries relation `c`: learns the one unit it leaves unknown, and (when `report`)
    /// says where its units disagree. Returns the slot learnt.
    fn attempt(&mut self, c: usize, report: bool) -> Option<Slot> {
        let constraint = &self.constraints[c];
        let lhs = match &constraint.lhs {
            Side::Term(t) => t.clone(),
            Side::Expr(e) => match self.eval(e, &constraint.own, report) {
                Value::Known(u) => Term::known(u),
                Value::Soft(_) => return None,
                // A bare name (a parameter without a unit) takes the unit it must have.
                Value::Unknown => match &e.kind {
                    ExprKind::Name(path) => self.lookup(path, &constraint.own)?,
                    _ => return None,
                },
            },
        };
        let rhs = constraint.rhs.as_ref()?;
        // lhs / rhs must be one: a product of slot powers and a unit.
        let mut powers: Vec<(Slot, i32)> = Vec::new();
        let mut rest = lhs.unit.over(rhs.unit);
        let both = lhs
            .slots
            .iter()
            .copied()
            .chain(rhs.slots.iter().map(|&(s, k)| (s, -k)));
        for (s, k) in both {
            let root = self.find(s);
            match &self.known[root] {
                Some((u, _)) => rest = rest.times(u.powi(k)),
                None => match powers.iter_mut().find(|(r, _)| *r == root) {
                    Some((_, total)) => *total += k,
                    None => powers.push((root, k)),
                },
            }
        }
        powers.retain(|(_, k)| *k != 0);
        match powers.as_slice() {
            [] if report && !rest.same(Unit::ONE) => {
                self.mismatch(c, &lhs);
                None
            }
            [(slot, k)] if !report && k.abs() == 1 => {
                let unit = if *k == 1 { rest.powi(-1) } else { rest };
                let reason = Reason {
                    span: constraint.span,
                    text: constraint.what.clone(),
                };
                self.known[*slot] = Some((unit, reason));
                Some(*slot)
            }
            _ => None,
        }
    }

    fn mismatch(&self, c: usize, lhs: &Term) {
        let constraint = &self.constraints[c];
        let Some(rhs) = constraint.rhs.as_ref() else {
            return;
        };
        let (Some(have), Some(want)) = (self.unit_of(lhs), self.unit_of(rhs)) else {
            return;
        };
        let scale_only = have.same_dimension(want);
        // In the unit it is compared with, where only the size differs: `12 lb`.
        // A unit without a name of its own is said in the other's (`12 lb`).
        let named = |u: Unit| !u.to_string().starts_with(|c: char| c.is_ascii_digit());
        let ratio = significant(have.scale_to(want));
        let have_text = if scale_only && !named(have) && named(want) {
            format!("{ratio} {want}")
        } else {
            have.to_string()
        };
        let mut d = Diagnostic::warning(
            code::UNITS,
            format!(
                "units disagree: {} is in {have_text}, but {} is in {want}",
                constraint.what, constraint.need
            ),
        )
        .primary(
            constraint.span,
            if scale_only {
                format!(
                    "in {have_text}: the same kind of quantity as {want}, {ratio} times its size"
                )
            } else {
                format!("in {have}")
            },
        );
        // Where the units it is compared with were learnt.
        let mut slots: Vec<Slot> = rhs.slots.iter().map(|(s, _)| *s).collect();
        if let Side::Expr(e) = &constraint.lhs {
            self.expr_slots(e, &constraint.own, &mut slots);
        }
        let mut shown: Vec<Span> = vec![constraint.span];
        for s in slots {
            let root = self.find(s);
            if let Some((u, reason)) = &self.known[root] {
                if !shown.contains(&reason.span) && shown.len() < 4 {
                    d = d.secondary(
                        reason.span,
                        format!("{} is in {u}, from {}", self.describe[root], reason.text),
                    );
                    shown.push(reason.span);
                }
            }
        }
        let help = if scale_only {
            "convert one of them: bgl does not convert units, it checks them"
        } else {
            "check the law and the units declared"
        };
        self.warn(d.help(help), constraint.span);
    }

    fn eval(&self, e: &Expr, own: &[(&str, Term)], report: bool) -> Value {
        use Value::*;
        match &e.kind {
            ExprKind::Number(_) => Soft(Unit::ONE),
            // Time is in seconds, but models write `sin(time)` and `v = time` meaning a
            // coefficient of one: it takes part like a number.
            ExprKind::Name(path) if matches!(path.as_slice(), [t] if t.name == "time") => {
                Soft(Unit::SECOND)
            }
            ExprKind::Name(path) => match self.lookup(path, own) {
                Some(t) => self.unit_of(&t).map_or(Unknown, Known),
                None => Unknown,
            },
            ExprKind::BondVar(n, v) => match self.bond_var(*n, &v.name) {
                Some(t) => self.unit_of(&t).map_or(Unknown, Known),
                None => Unknown,
            },
            ExprKind::Neg(x) => self.eval(x, own, report),
            ExprKind::Not(x) => {
                self.eval(x, own, report);
                Soft(Unit::ONE)
            }
            ExprKind::If(c, a, b) => {
                self.eval(c, own, report);
                let (va, vb) = (self.eval(a, own, report), self.eval(b, own, report));
                self.same(e, va, vb, "the two branches of `if`", report)
            }
            ExprKind::Binary(op, a, b) => {
                let (va, vb) = (self.eval(a, own, report), self.eval(b, own, report));
                match op {
                    BinOp::Add | BinOp::Sub => self.same(e, va, vb, "a sum's terms", report),
                    BinOp::Lt | BinOp::Le | BinOp::Gt | BinOp::Ge | BinOp::Eq | BinOp::Ne => {
                        self.same(e, va, vb, "the two sides of a comparison", report);
                        Soft(Unit::ONE)
                    }
                    BinOp::And | BinOp::Or => Soft(Unit::ONE),
                    BinOp::Mul => combine(va, vb, Unit::times),
                    BinOp::Div => match (&a.kind, vb) {
                        // `1/k` is a reciprocal, not a number times one.
                        (ExprKind::Number(one), Known(u)) if *one == 1.0 => Known(u.powi(-1)),
                        _ => combine(va, vb, Unit::over),
                    },
                    BinOp::Pow => self.power(e, va, b, report),
                }
            }
            ExprKind::Call(f, args) => self.call(e, f, args, own, report),
        }
    }

    /// Where two values must have one unit (a sum, the branches of an `if`).
    fn same(&self, e: &Expr, a: Value, b: Value, what: &str, report: bool) -> Value {
        use Value::*;
        match (a, b) {
            (Known(x), Known(y)) => {
                if report && !x.same(y) {
                    self.warn(
                        Diagnostic::warning(
                            code::UNITS,
                            format!("units disagree: {what} are in {x} and in {y}"),
                        )
                        .primary(e.span, format!("{x} and {y}"))
                        .help("terms that are added, compared or chosen between need one unit"),
                        e.span,
                    );
                }
                Known(x)
            }
            (Known(x), _) | (_, Known(x)) => Known(x),
            (Soft(x), _) | (_, Soft(x)) => Soft(x),
            _ => Unknown,
        }
    }

    fn power(&self, e: &Expr, base: Value, exponent: &Expr, report: bool) -> Value {
        let rational = match &exponent.kind {
            ExprKind::Number(v) => Some(*v),
            ExprKind::Neg(x) => match x.kind {
                ExprKind::Number(v) => Some(-v),
                _ => None,
            },
            ExprKind::Binary(BinOp::Div, a, b) => match (&a.kind, &b.kind) {
                (ExprKind::Number(p), ExprKind::Number(q)) => Some(p / q),
                _ => None,
            },
            _ => None,
        };
        let twelfths = rational
            .map(|r| r * 12.0)
            .filter(|t| (t - t.round()).abs() < 1e-9 && t.abs() <= 144.0);
        let raise = |u: Unit| twelfths.and_then(|t| u.pow(t.round() as i32, 12));
        match base {
            Value::Known(u) => match raise(u) {
                Some(r) => Value::Known(r),
                None if u.is_one() => Value::Known(Unit::ONE),
                None => {
                    if report && rational.is_none() {
                        self.dimensionless(e, u, "raised to a power that is not a number");
                    }
                    Value::Unknown
                }
            },
            Value::Soft(u) => raise(u).map_or(Value::Unknown, Value::Soft),
            Value::Unknown => Value::Unknown,
        }
    }

    fn dimensionless(&self, e: &Expr, u: Unit, what: &str) {
        self.warn(
            Diagnostic::warning(
                code::UNITS,
                format!("units disagree: a quantity in {u} is {what}"),
            )
            .primary(e.span, format!("in {u}; a pure number is needed here"))
            .help(
                "divide by a reference value of the same unit (`x/L`), or check the units declared",
            ),
            e.span,
        );
    }

    fn call(
        &self,
        e: &Expr,
        f: &Ident,
        args: &[Expr],
        own: &[(&str, Term)],
        report: bool,
    ) -> Value {
        use Value::*;
        if f.name == "interp" {
            let [table, x] = args else { return Unknown };
            let ExprKind::Name(path) = &table.kind else {
                return Unknown;
            };
            let Some(&(x_unit, y_unit)) = self.tables.get(&ast::dotted(path)) else {
                return Unknown;
            };
            let vx = self.eval(x, own, report);
            if let Some(u) = x_unit {
                self.same(
                    x,
                    Known(u),
                    vx,
                    "a table's argument and its first column",
                    report,
                );
            }
            return y_unit.map_or(Unknown, Known);
        }
        let values: Vec<Value> = args.iter().map(|a| self.eval(a, own, report)).collect();
        match (f.name.as_str(), values.as_slice()) {
            (
                "sin" | "cos" | "tan" | "asin" | "acos" | "atan" | "sinh" | "cosh" | "tanh"
                | "asinh" | "acosh" | "atanh" | "exp" | "log" | "log10",
                [v],
            ) => {
                if let (Known(u), true) = (v, report) {
                    if !u.same_dimension(Unit::ONE) {
                        self.dimensionless(e, *u, &format!("the argument of `{}`", f.name));
                    }
                }
                // An angle is a pure number in radians; `sin(x)` is a number that
                // nobody gave a unit, like `0.5` (`F = sin(time)` is read as 1 N times).
                match f.name.as_str() {
                    "asin" | "acos" | "atan" => Known(Unit::ONE),
                    _ => Soft(Unit::ONE),
                }
            }
            ("sqrt", [v]) => match v {
                Known(u) => u.pow(1, 2).map_or(Unknown, Known),
                Soft(u) => u.pow(1, 2).map_or(Unknown, Soft),
                Unknown => Unknown,
            },
            ("abs" | "floor" | "ceil" | "integer", [v]) => *v,
            ("sign", [_]) => Soft(Unit::ONE),
            ("min" | "max" | "mod" | "rem" | "hypot", [a, b]) => {
                self.same(e, *a, *b, &format!("the arguments of `{}`", f.name), report)
            }
            ("atan2", [a, b]) => {
                self.same(e, *a, *b, "the arguments of `atan2`", report);
                Known(Unit::ONE)
            }
            ("div", [a, b]) => combine(*a, *b, Unit::over),
            ("pow", [a, _]) => self.power(e, *a, &args[1], report),
            ("der", [v]) => combine(*v, Known(Unit::SECOND), Unit::over),
            _ => Unknown,
        }
    }

    fn interface(self) -> Interface {
        let known = |t: &Term| self.unit_of(t);
        let slot_unit = |s: Slot| self.known[self.find(s)].as_ref().map(|(u, _)| *u);
        Interface {
            parameters: self
                .parameters
                .iter()
                .filter_map(|(n, s)| Some((n.clone(), slot_unit(*s)?)))
                .collect(),
            names: self
                .names
                .iter()
                .filter_map(|(n, t)| Some((n.to_string(), known(t)?)))
                .chain(self.nodes.iter().flat_map(|(n, &(e, f))| {
                    ["e", "f", "p", "q"].into_iter().filter_map(move |var| {
                        Some((format!("{n}.{var}"), known(&variable(e, f, var)?)?))
                    })
                }))
                .collect(),
            ports: self
                .ports
                .iter()
                .map(|(n, e, f)| (n.clone(), (slot_unit(*e), slot_unit(*f))))
                .collect(),
            children: self.children.clone(),
        }
    }
}

/// What a one-port element's argument must be in: a product of powers of its bond's
/// variables (`e`, `f`, `p` = e·time, `q` = f·time), and the own variable its law reads.
struct OnePortLaw {
    kind: ElementKind,
    argument: &'static str,
    unit: &'static [(&'static str, i32)],
    own: Option<&'static str>,
    what: &'static str,
    need: &'static str,
}

const fn law(
    kind: ElementKind,
    argument: &'static str,
    unit: &'static [(&'static str, i32)],
    own: Option<&'static str>,
    what: &'static str,
    need: &'static str,
) -> OnePortLaw {
    OnePortLaw {
        kind,
        argument,
        unit,
        own,
        what,
        need,
    }
}

#[rustfmt::skip]
const ONE_PORT_LAWS: [OnePortLaw; 11] = {
    use ElementKind::*;
    [
        law(Se, "e", &[("e", 1)], None, "the effort of", "its bond's effort"),
        law(Sf, "f", &[("f", 1)], None, "the flow of", "its bond's flow"),
        law(C, "C", &[("q", 1), ("e", -1)], None, "the capacitance of", "its bond's flow × time / effort"),
        law(C, "e", &[("e", 1)], Some("q"), "the law of", "its bond's effort"),
        law(C, "q0", &[("q", 1)], None, "the start value of", "its bond's flow × time"),
        law(I, "I", &[("p", 1), ("f", -1)], None, "the inertia of", "its bond's effort × time / flow"),
        law(I, "f", &[("f", 1)], Some("p"), "the law of", "its bond's flow"),
        law(I, "p0", &[("p", 1)], None, "the start value of", "its bond's effort × time"),
        law(R, "R", &[("e", 1), ("f", -1)], None, "the resistance of", "its bond's effort / flow"),
        law(R, "e", &[("e", 1)], Some("f"), "the law of", "its bond's effort"),
        law(R, "f", &[("f", 1)], Some("e"), "the law of", "its bond's flow"),
    ]
};

/// A domain by its name, or by the names Modelica and 20-sim give it (`Translational`,
/// `mechanical`, `electric`), whatever the case.
fn domain_named(name: &str) -> Option<&'static (&'static str, &'static str, &'static str)> {
    let name = match name.to_lowercase().as_str() {
        "translational" | "mechanical" => "translation".to_string(),
        "rotational" => "rotation".to_string(),
        "electric" => "electrical".to_string(),
        other => other.to_string(),
    };
    DOMAINS.iter().find(|(n, _, _)| *n == name)
}

/// A model's or component's `import`s, for resolving its components' names.
fn imports_of(model: &Model) -> Vec<&ast::Import> {
    model
        .statements
        .iter()
        .filter_map(|st| match st {
            Statement::Import(i) => Some(i),
            _ => None,
        })
        .collect()
}

/// A node's variable: its bond's effort or flow, or their integrals (an I's momentum, a
/// C's displacement).
fn variable(e: Slot, f: Slot, var: &str) -> Option<Term> {
    let second = Term::known(Unit::SECOND);
    match var {
        "e" => Some(Term::slot(e)),
        "f" => Some(Term::slot(f)),
        "p" => Some(Term::slot(e).times(&second)),
        "q" => Some(Term::slot(f).times(&second)),
        _ => None,
    }
}

fn combine(a: Value, b: Value, op: fn(Unit, Unit) -> Unit) -> Value {
    use Value::*;
    match (a, b) {
        (Known(x), Known(y)) => Known(op(x, y)),
        (Known(x) | Soft(x), Known(y) | Soft(y)) => Soft(op(x, y)),
        _ => Unknown,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::Sources;

    /// The standard library declares its units and domains; checked as if it were the
    /// user's file, it must agree with itself, and its instances must show their units.
    #[test]
    fn the_standard_library_agrees_with_its_units() {
        let mut sources = Sources::new();
        let libraries = crate::library::load(&mut sources, &[]).expect("the standard library");
        assert_eq!(
            libraries.len(),
            crate::library::STANDARD.len(),
            "every file parses"
        );
        let library = Library::of(&libraries, &[]);
        for (id, file) in &libraries {
            let (warnings, _) = check(file, *id, &library);
            let text: Vec<String> = warnings.iter().map(|d| d.message.clone()).collect();
            assert!(warnings.is_empty(), "{}: {text:#?}", sources.get(*id).name);
        }
        let mut checker = Checker {
            library: &library,
            file: FileId(u32::MAX),
            interfaces: HashMap::default(),
            active: HashSet::default(),
            warnings: Vec::new(),
        };
        let unit = |t: &str| parse(t).unwrap();
        let (qualified, mass) = library.resolve("Mechanical.Mass", "", &[]).unwrap();
        let mass = checker.interface(&qualified, mass).unwrap();
        assert!(mass.parameters["m"].same(unit("kg")));
        assert!(mass.parameters["g"].same(unit("m/s2")));
        assert!(mass.names["velocity"].same(unit("m/s")));
        assert!(mass.names["mass.p"].same(unit("N s")));
        let (qualified, motor) = library.resolve("Electrical.DCMotor", "", &[]).unwrap();
        let motor = checker.interface(&qualified, motor).unwrap();
        assert!(motor.ports["s"].0.unwrap().same(unit("N m")));
        assert!(motor.ports["a"].1.unwrap().same(unit("A")));
        assert!(motor.parameters["K"].same(unit("V s")));
        // Parameters without a unit of their own take the one their use gives them.
        let (qualified, body) = library.resolve("Multibody.RigidBody3D", "", &[]).unwrap();
        let body = checker.interface(&qualified, body).unwrap();
        assert!(body.parameters["Jx"].same(unit("kg m2")));
    }
}
