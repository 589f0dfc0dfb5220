//! Names declared in a model and the lowering of syntax expressions to symbolic ones.

use super::suggest::closest;
use crate::diagnostics::{code, Diagnostic};
use crate::model::{SymKind, Symbols};
use crate::source::Span;
use crate::symbolic::{Expr, Func, Sym};
use crate::syntax::ast::{self, BinOp, ExprKind};
use petgraph::stable_graph::NodeIndex;
use std::collections::HashMap;

/// What a model-level name refers to.
#[derive(Clone, Copy, Debug)]
pub enum Named {
    Parameter(Sym),
    Constant(Sym),
    Time(Sym),
    Node(NodeIndex),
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
            return Err(Diagnostic::error(
                code::DUPLICATE_NAME,
                format!("`{name}` is declared twice"),
            )
            .primary(span, "declared again here")
            .secondary(*first, "first declared here")
            .help("parameters, elements and junctions share one namespace; rename one of them"));
        }
        self.names.insert(name.to_string(), (what, span));
        Ok(())
    }

    pub fn builtin(&mut self, name: &str, what: Named) {
        self.names.insert(name.to_string(), (what, Span::default()));
    }

    pub fn get(&self, name: &str) -> Option<Named> {
        self.names.get(name).map(|(n, _)| *n)
    }

    fn parameter_names(&self) -> impl Iterator<Item = &str> {
        self.names
            .iter()
            .filter(|(_, (n, _))| matches!(n, Named::Parameter(..) | Named::Constant(_)))
            .map(|(k, _)| k.as_str())
    }
}

/// Where an expression stands decides which names it may use.
#[derive(Clone, Copy, PartialEq, Eq)]
pub enum Context {
    /// Parameter bindings and experiment settings: constants only.
    Constant,
    /// Element laws: parameters and `time`.
    Law,
}

/// Lowers a syntax expression, collecting every problem in `errors`.
pub fn lower(e: &ast::Expr, scope: &Scope, context: Context, errors: &mut Vec<Diagnostic>) -> Expr {
    let recurse = |x: &ast::Expr, errors: &mut Vec<Diagnostic>| lower(x, scope, context, errors);
    match &e.kind {
        ExprKind::Number(v) => Expr::Num(*v),
        ExprKind::Neg(x) => -recurse(x, errors),
        ExprKind::Binary(op, a, b) => {
            let (a, b) = (recurse(a, errors), recurse(b, errors));
            match op {
                BinOp::Add => a + b,
                BinOp::Sub => a - b,
                BinOp::Mul => a * b,
                BinOp::Div => a / b,
                BinOp::Pow => Expr::pow(a, b),
            }
        }
        ExprKind::Call(f, args) => {
            let lowered: Vec<Expr> = args.iter().map(|a| recurse(a, errors)).collect();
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
                    let names = Func::ALL.iter().map(|f| f.name());
                    let mut d =
                        Diagnostic::error(code::BAD_CALL, format!("unknown function `{}`", f.name))
                            .primary(f.span, "not a built-in function");
                    d = match closest(&f.name, names) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!(
                            "the functions are {}",
                            Func::ALL
                                .iter()
                                .map(|f| f.name())
                                .collect::<Vec<_>>()
                                .join(", ")
                        )),
                    };
                    errors.push(d);
                    Expr::zero()
                }
            }
        }
        ExprKind::Name(path) => {
            let name = ast::dotted(path);
            match scope.get(&name) {
                Some(Named::Parameter(s)) | Some(Named::Constant(s)) => Expr::Sym(s),
                Some(Named::Time(s)) if context == Context::Law => Expr::Sym(s),
                Some(Named::Time(_)) => {
                    errors.push(
                        Diagnostic::error(code::NOT_CONSTANT, "`time` in a constant expression")
                            .primary(
                                e.span,
                                "parameters and experiment settings cannot depend on time",
                            )
                            .help("use `time` in an element's law, such as `Sf s(f = sin(time))`"),
                    );
                    Expr::zero()
                }
                Some(Named::Broken) => Expr::zero(),
                Some(Named::Node(_)) => {
                    errors.push(
                        Diagnostic::error(
                            code::UNKNOWN_NAME,
                            format!("`{name}` is an element or junction, not a value"),
                        )
                        .primary(e.span, "used as a value here")
                        .help("expressions use parameters, `time` and `pi`"),
                    );
                    Expr::zero()
                }
                None => {
                    let mut d =
                        Diagnostic::error(code::UNKNOWN_NAME, format!("unknown name `{name}`"))
                            .primary(e.span, "not declared in this model");
                    d = match closest(&name, scope.parameter_names()) {
                        Some(s) => d.help(format!("did you mean `{s}`?")),
                        None => d.help(format!("declare it: `parameter Real {name} = …;`")),
                    };
                    errors.push(d);
                    Expr::zero()
                }
            }
        }
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

fn signature(f: Func) -> String {
    match f.arity() {
        1 => format!("{}(x)", f.name()),
        _ => format!("{}(a, b)", f.name()),
    }
}

/// Adds the built-in symbols to a fresh table and scope.
pub fn builtins(symbols: &mut Symbols, scope: &mut Scope) -> Sym {
    // Constants first, so that products print as `3*pi*time`.
    let pi = symbols.add("pi", SymKind::Constant(std::f64::consts::PI));
    scope.builtin("pi", Named::Constant(pi));
    let time = symbols.add("time", SymKind::Time);
    scope.builtin("time", Named::Time(time));
    time
}
