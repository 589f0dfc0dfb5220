//! Arguments made parameters (`--set cart.m=3`): an argument of one of the model's own
//! instances or elements, given a parameter's value (a number, or an expression of the
//! model's parameters), becomes a parameter of the model named after it (`cart.m`),
//! bound to that value, and the instance is given the parameter instead. It can then be
//! set, swept and fitted like any parameter, one compilation serving every value.

use super::flatten::Library;
use crate::diagnostics::{code, Diagnostic};
use crate::graph::ElementKind;
use crate::source::FileId;
use crate::syntax::ast::{self, Argument, Expr, ExprKind, Ident, Model, ParameterDecl, Statement};
use crate::syntax::print::readable;

/// What an argument's name stands for in `model`.
enum Found {
    /// Not an argument of the model's own instances or elements: the name is looked up
    /// as a parameter, and reported as one that is not.
    No,
    /// Made a parameter (or one already).
    Yes,
    /// An argument that cannot be a parameter, and why.
    Refused(Diagnostic),
}

/// Makes each of `names` that is an argument of the model's own instances or elements a
/// parameter of `tree`'s model. A name that is no such argument is left for the
/// parameter lookup to report; an argument that varies (`road(v = 0.1*sin(time))`) is an
/// error.
pub fn expose(
    tree: &mut ast::File,
    names: &[&str],
    libraries: &[(FileId, ast::File)],
) -> Result<(), Diagnostic> {
    expose_each(tree, names.iter().copied(), libraries, true)
}

/// The same for names that were made parameters before the model changed: those that
/// are no longer arguments (their instance removed) are left out, with their values.
pub fn expose_again(tree: &mut ast::File, names: &[String], libraries: &[(FileId, ast::File)]) {
    let _ = expose_each(tree, names.iter().map(String::as_str), libraries, false);
}

/// Exposes each name; a refusal ends it with its error when `refusals` is set, and is
/// passed over otherwise.
fn expose_each<'n>(
    tree: &mut ast::File,
    names: impl Iterator<Item = &'n str>,
    libraries: &[(FileId, ast::File)],
    refusals: bool,
) -> Result<(), Diagnostic> {
    let (components, model) = (&tree.components, tree.models.first_mut());
    let Some(model) = model else { return Ok(()) };
    let library = Library::of(libraries, components);
    for name in names {
        match expose_one(model, name, &library) {
            Found::Refused(d) if refusals => return Err(d),
            _ => {}
        }
    }
    Ok(())
}

fn expose_one(model: &mut Model, name: &str, library: &Library) -> Found {
    let Some((owner, argument)) = name.rsplit_once('.') else {
        return Found::No;
    };
    if is_parameter(model, name) {
        return Found::Yes;
    }
    let parameters: Vec<String> = parameter_names(model);
    let imports: Vec<ast::Import> = model
        .statements
        .iter()
        .filter_map(|s| match s {
            Statement::Import(i) => Some(i.clone()),
            _ => None,
        })
        .collect();
    let imports: Vec<&ast::Import> = imports.iter().collect();
    let Some(element) = model.statements.iter_mut().find_map(|s| match s {
        Statement::Element(e) if e.name.name == owner => Some(e),
        _ => None,
    }) else {
        return inside_an_instance(model, name, library, &imports);
    };
    let type_name = ast::dotted(&element.type_name);
    let given = element.args.iter().position(|a| a.name.name == argument);
    let kind = ElementKind::from_name(&type_name);
    let component = library.resolve(&type_name, "", &imports);
    // A storage element's start value not given is zero.
    let start = match kind {
        Some(ElementKind::I) => "p0",
        Some(ElementKind::C) => "q0",
        _ => "",
    };
    if given.is_none() && argument != start {
        let names: Vec<&str> = match (kind, &component) {
            (Some(_), _) => element.args.iter().map(|a| a.name.name.as_str()).collect(),
            (None, Some((_, c))) => own_parameters(c).map(|p| p.name.name.as_str()).collect(),
            (None, None) => return Found::No,
        };
        if !names.contains(&argument) {
            let what = match &component {
                Some((q, _)) if kind.is_none() => format!("`{owner}` is a `{q}`, which"),
                _ => {
                    let a = super::article(&type_name);
                    let a = a.split(' ').next().unwrap_or("a");
                    format!("`{owner}` is {a} `{type_name}` element given no `{argument}`")
                }
            };
            let state = start.strip_suffix('0').filter(|s| *s == argument);
            let hint = match crate::diagnostics::closest(argument, names.iter().copied()) {
                _ if state.is_some() => format!(
                    "`{name}` is the element's state; its start value is `{owner}.{start}`: \
                     `--set {owner}.{start}=…`"
                ),
                Some(c) => format!("did you mean `{owner}.{c}`?"),
                None if names.is_empty() => format!("`{owner}` has nothing to set"),
                None => format!("it takes {}", crate::diagnostics::listing(&names)),
            };
            let what = match kind {
                Some(_) => what,
                None => format!("{what} has no `{argument}`"),
            };
            let d = Diagnostic::error(code::USAGE, format!("`{name}` is not a parameter: {what}"))
                .primary(element.span, "declared here")
                .help(hint);
            return Found::Refused(d);
        }
    }
    // The value the argument has now, and the parameter's unit and documentation.
    let declared = component.and_then(|(_, c)| declaration(c, argument));
    let (value, unit, doc) = match given {
        Some(k) => {
            let value = element.args[k].value.clone();
            let (unit, doc) = declared.map_or((None, None), |p| (p.unit.clone(), p.doc.clone()));
            (value, unit, doc)
        }
        None if kind.is_some() => (
            Expr {
                kind: ExprKind::Number(0.0),
                span: element.name.span,
            },
            None,
            None,
        ),
        None => {
            let Some(p) = declared else {
                return Found::No;
            };
            let Some(default) = &p.value else {
                return Found::No;
            };
            if let Some(read) = first_name(default) {
                return Found::Refused(refusal(
                    name,
                    element,
                    format!(
                        "its default `{}` reads `{read}`, another parameter of `{type_name}`",
                        readable(default)
                    ),
                    format!("give it in `{owner}(…)` first: `{argument} = …`, then set it"),
                ));
            }
            (default.clone(), p.unit.clone(), p.doc.clone())
        }
    };
    // An element's own variables (`q` in a C's law) come before parameters of the name.
    let mut parameters = parameters;
    if kind.is_some() {
        parameters.retain(|p| !["p", "q", "e", "f"].contains(&p.as_str()));
    }
    if let Some(read) = first_name_not_in(&value, &parameters) {
        return Found::Refused(refusal(
            name,
            element,
            format!(
                "it is given `{argument} = {}`, which reads `{read}`; only a number or an \
                 expression of the model's parameters can be set",
                readable(&value)
            ),
            "set the parameters it reads instead, or declare a parameter for the part you \
             want to change and use it there"
                .to_string(),
        ));
    }
    let span = value.span;
    let stand_in = Expr {
        kind: ExprKind::Name(vec![Ident {
            name: name.to_string(),
            span,
        }]),
        span,
    };
    match given {
        Some(k) => element.args[k].value = stand_in,
        None => element.args.push(Argument {
            name: Ident {
                name: argument.to_string(),
                span: element.name.span,
            },
            value: stand_in,
        }),
    }
    model.statements.insert(
        0,
        Statement::Parameters(vec![ParameterDecl {
            name: Ident {
                name: name.to_string(),
                span,
            },
            unit,
            value: Some(value),
            doc,
        }]),
    );
    Found::Yes
}

/// Writes `value` as the argument `name` (`cart.m`) of the model's instance: how a value
/// set on an argument made a parameter is written back into the model's text.
pub fn write_argument(model: &mut Model, name: &str, value: f64) {
    let Some((owner, argument)) = name.rsplit_once('.') else {
        return;
    };
    let Some(element) = model.statements.iter_mut().find_map(|s| match s {
        Statement::Element(e) if e.name.name == owner => Some(e),
        _ => None,
    }) else {
        return;
    };
    let number = Expr {
        kind: ExprKind::Number(value),
        span: element.name.span,
    };
    match element.args.iter_mut().find(|a| a.name.name == argument) {
        Some(a) => a.value = number,
        None => element.args.push(Argument {
            name: Ident {
                name: argument.to_string(),
                span: element.name.span,
            },
            value: number,
        }),
    }
}

fn refusal(name: &str, element: &ast::ElementDecl, why: String, help: String) -> Diagnostic {
    Diagnostic::error(
        code::USAGE,
        format!("`{name}` cannot be set as a parameter: {why}"),
    )
    .primary(element.span, "its arguments are given here")
    .help(help)
}

fn parameter_names(model: &Model) -> Vec<String> {
    let mut names = vec!["pi".to_string()];
    for s in &model.statements {
        if let Statement::Parameters(ps) = s {
            names.extend(ps.iter().map(|p| p.name.name.clone()));
        }
    }
    names
}

fn is_parameter(model: &Model, name: &str) -> bool {
    model.statements.iter().any(|s| match s {
        Statement::Parameters(ps) => ps.iter().any(|p| p.name.name == name),
        _ => false,
    })
}

/// A component's parameters.
fn own_parameters(component: &Model) -> impl Iterator<Item = &ParameterDecl> {
    component.statements.iter().flat_map(|s| match s {
        Statement::Parameters(ps) => ps.as_slice(),
        _ => &[],
    })
}

/// A component's declaration of its parameter `name`.
fn declaration<'m>(component: &'m Model, name: &str) -> Option<&'m ParameterDecl> {
    own_parameters(component).find(|p| p.name.name == name)
}

/// A name inside one of the model's instances (`cart.mass.I`): what can be set is the
/// instance's own arguments.
fn inside_an_instance(
    model: &Model,
    name: &str,
    library: &Library,
    imports: &[&ast::Import],
) -> Found {
    let first = name.split('.').next().unwrap_or(name);
    let instance = model.statements.iter().find_map(|s| match s {
        Statement::Element(e) if e.name.name == first => Some(e),
        _ => None,
    });
    let Some(e) = instance else {
        return Found::No;
    };
    let Some((qualified, component)) = library.resolve(&ast::dotted(&e.type_name), "", imports)
    else {
        return Found::No;
    };
    let own: Vec<String> = own_parameters(component)
        .map(|p| format!("{first}.{}", p.name.name))
        .collect();
    let own: Vec<&str> = own.iter().map(String::as_str).collect();
    let hint = if own.is_empty() {
        format!(
            "`{qualified}` has no parameters: to change what is inside it, copy it into a \
             component of your own with a parameter for it"
        )
    } else {
        format!(
            "set the instance's own parameters: {}; or give `{qualified}` a parameter for \
             it in a component of your own",
            crate::diagnostics::listing(&own)
        )
    };
    Found::Refused(
        Diagnostic::error(
            code::USAGE,
            format!("`{name}` is inside the instance `{first}` (a `{qualified}`): it is not a parameter of the model"),
        )
        .primary(e.span, "the instance")
        .help(hint),
    )
}

fn first_name(e: &Expr) -> Option<String> {
    first_name_not_in(e, &[])
}

/// The first name `e` reads that is not one of `allowed` (a bond's variable counts).
fn first_name_not_in(e: &Expr, allowed: &[String]) -> Option<String> {
    let go = |x: &Expr| first_name_not_in(x, allowed);
    match &e.kind {
        ExprKind::Number(_) => None,
        ExprKind::Name(path) => {
            let n = ast::dotted(path);
            (!allowed.contains(&n)).then_some(n)
        }
        ExprKind::BondVar(n, v) => Some(format!("bond[{n}].{}", v.name)),
        ExprKind::Neg(x) | ExprKind::Not(x) => go(x),
        ExprKind::Binary(_, a, b) => go(a).or_else(|| go(b)),
        ExprKind::If(c, a, b) => go(c).or_else(|| go(a)).or_else(|| go(b)),
        ExprKind::Call(_, args) => args.iter().find_map(go),
    }
}
