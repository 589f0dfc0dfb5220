//! The elaborated model: parameters, the bond graph with its laws, the experiment, and
//! the table that gives every symbol its meaning and name.

use crate::diagnostics::{closest, code, Diagnostic};
use crate::graph::BondGraph;
use crate::source::Span;
use crate::symbolic::{Expr, Sym};
use petgraph::stable_graph::{EdgeIndex, NodeIndex};
use rustc_hash::FxHashMap as HashMap;

/// What a symbol stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SymKind {
    Time,
    /// A named constant such as `pi`.
    Constant(f64),
    /// A model parameter, by index into [`Model::parameters`].
    Parameter(usize),
    /// An element's modulus (`I5`, `C2`, `R8`, `n`, `r`) kept as one symbol.
    Modulus(NodeIndex),
    /// A source's value (`SE4`, `SF1`) kept as one symbol.
    Source(NodeIndex),
    /// A storage element's state: `p` of an I, `q` of a C.
    State(NodeIndex),
    /// A state declared with `state Real x`, by index into [`Model::aux_states`].
    AuxState(usize),
    /// An `output`, by index into [`Model::outputs`].
    Output(usize),
    /// An `input`, by index into [`Model::inputs`].
    Input(usize),
    /// An element's own variable inside its law: `q` in `C c(e = q/C0)`.
    Own(OwnVar),
    /// The effort or flow of a bond, while equations are being derived.
    Effort(EdgeIndex),
    Flow(EdgeIndex),
    /// The time derivative of a state, by index into the equations' states.
    Rate(usize),
    /// The time derivative of the state of a storage element in derivative causality.
    DependentRate(NodeIndex),
}

pub use crate::graph::OwnVar;

#[derive(Clone, Debug)]
pub struct SymInfo {
    pub name: String,
    pub kind: SymKind,
}

/// Every symbol of a model, indexed by `Sym`.
#[derive(Clone, Debug, Default)]
pub struct Symbols {
    table: Vec<SymInfo>,
}

impl Symbols {
    pub fn add(&mut self, name: impl Into<String>, kind: SymKind) -> Sym {
        self.table.push(SymInfo {
            name: name.into(),
            kind,
        });
        Sym(self.table.len() as u32 - 1)
    }

    pub fn info(&self, s: Sym) -> &SymInfo {
        &self.table[s.0 as usize]
    }

    pub fn set_kind(&mut self, s: Sym, kind: SymKind) {
        self.table[s.0 as usize].kind = kind;
    }

    pub fn kind(&self, s: Sym) -> SymKind {
        self.info(s).kind
    }

    pub fn name(&self, s: Sym) -> &str {
        &self.info(s).name
    }

    pub fn len(&self) -> usize {
        self.table.len()
    }

    pub fn is_empty(&self) -> bool {
        self.table.is_empty()
    }

    pub fn find(&self, kind: SymKind) -> Option<Sym> {
        self.table
            .iter()
            .position(|i| i.kind == kind)
            .map(|i| Sym(i as u32))
    }
}

#[derive(Clone, Debug)]
pub struct Parameter {
    pub name: String,
    pub sym: Sym,
    /// The binding, in other parameters and constants.
    pub binding: Expr,
    pub doc: Option<String>,
    pub span: Span,
}

/// `output Real name = value;`: recorded beside the states.
#[derive(Clone, Debug)]
pub struct Output {
    pub name: String,
    pub sym: Sym,
    pub value: Expr,
    pub doc: Option<String>,
    pub span: Span,
}

/// `state Real x(start = …); der(x) = …;`
#[derive(Clone, Debug)]
pub struct AuxState {
    pub name: String,
    pub sym: Sym,
    pub start: Expr,
    pub derivative: Expr,
    pub doc: Option<String>,
    pub span: Span,
}

/// `stop when condition;`
#[derive(Clone, Debug)]
pub struct StopWhen {
    pub condition: Expr,
    pub span: Span,
}

/// `assert condition "message";`: a limit that should hold for the whole run.
#[derive(Clone, Debug)]
pub struct Limit {
    pub condition: Expr,
    /// The condition as written.
    pub text: String,
    pub message: Option<String>,
    pub span: Span,
}

/// A setting of `experiment(…)`, kept as an expression until parameters are known.
#[derive(Clone, Debug)]
pub struct Setting {
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, Default)]
pub struct Experiment {
    pub start: Option<Setting>,
    pub stop: Option<Setting>,
    pub interval: Option<Setting>,
    pub tolerance: Option<Setting>,
    /// `maxStep`: the largest step the integrator may take.
    pub max_step: Option<Setting>,
}

#[derive(Clone, Debug)]
pub struct Model {
    pub name: String,
    pub name_span: Span,
    pub doc: Option<String>,
    pub symbols: Symbols,
    pub time: Sym,
    pub parameters: Vec<Parameter>,
    /// Parameters in an order where each comes after those its binding uses.
    pub parameter_order: Vec<usize>,
    pub graph: BondGraph,
    /// The state symbol of every storage element (I and C).
    pub storage: HashMap<NodeIndex, Sym>,
    /// The effort and flow symbols of every bond.
    pub bond_vars: HashMap<EdgeIndex, (Sym, Sym)>,
    pub outputs: Vec<Output>,
    /// Named inputs (`input Real road = …;`): signals linear analysis takes as inputs.
    pub inputs: Vec<Output>,
    pub aux_states: Vec<AuxState>,
    pub stops: Vec<StopWhen>,
    pub limits: Vec<Limit>,
    /// Each table read, kept inside its points: limits of bgl's own, watched like the
    /// model's and reported as warnings (see [`crate::lint::add_table_checks`]).
    pub table_checks: Vec<Limit>,
    pub experiment: Experiment,
    /// How many junctions simplification took out (graph::simplify).
    pub simplified: usize,
}

impl Model {
    pub fn parameter(&self, name: &str) -> Option<usize> {
        self.parameters.iter().position(|p| p.name == name)
    }

    /// The usage error for a name that is not one of the parameters, with the closest
    /// parameter's name (an instance's argument is made one first, see
    /// [`crate::elaborate::expose`]).
    pub fn not_a_parameter(&self, name: &str) -> Diagnostic {
        // A signal of the model's own: say what it is, and how a value is given to it.
        let of_model = |what: &str| {
            format!(
                "`{name}` is {what} of model `{}`, not a parameter",
                self.name
            )
        };
        let parameter_named = |e: &Expr| match e {
            Expr::Sym(s) => self.parameters.iter().find(|p| p.sym == *s),
            _ => None,
        };
        if let Some(i) = self.inputs.iter().find(|o| o.name == name) {
            let help = match parameter_named(&i.value) {
                Some(p) => format!("its value is the parameter `{}`: `--set {}=…`", p.name, p.name),
                None => format!(
                    "its value is its expression; to set it from outside, bind it to a parameter: \
                     `parameter Real {name}0 = …;` and `input Real {name} = {name}0;`, then `--set {name}0=…`"
                ),
            };
            return Diagnostic::error(code::USAGE, of_model("an input"))
                .primary(i.span, "declared here")
                .help(help);
        }
        if let Some(o) = self.outputs.iter().find(|o| o.name == name) {
            return Diagnostic::error(code::USAGE, of_model("an output"))
                .primary(o.span, "computed from the model, not set")
                .help("set the parameters it depends on instead");
        }
        if let Some(x) = self.aux_states.iter().find(|x| x.name == name) {
            let help = match parameter_named(&x.start) {
                Some(p) => format!("its start value is the parameter `{}`: `--set {}=…`", p.name, p.name),
                None => format!(
                    "a state's start value is set through a parameter: `state Real {name}(start = {name}0);` \
                     with `parameter Real {name}0 = …;`, then `--set {name}0=…`"
                ),
            };
            return Diagnostic::error(code::USAGE, of_model("a state"))
                .primary(x.span, "declared here")
                .help(help);
        }
        let names: Vec<&str> = self.parameters.iter().map(|p| p.name.as_str()).collect();
        // The model's own elements' laws may be meant too (`sprng.C`: `spring.C`).
        let g = &self.graph;
        let laws: Vec<String> = g
            .nodes()
            .map(|n| g.node(n))
            .filter(|n| !n.name.contains('.'))
            .filter_map(|n| {
                let (kind, law) = (n.element()?, n.law()?);
                let (argument, _, _) = kind.laws().iter().find(|(_, f, _)| *f == law.form)?;
                Some(format!("{}.{argument}", n.name))
            })
            .collect();
        let candidates = names.iter().copied().chain(laws.iter().map(String::as_str));
        let hint = match closest(name, candidates) {
            Some(c) => format!("did you mean `{c}`?"),
            None if names.is_empty() && laws.is_empty() => {
                "this model has no parameters".to_string()
            }
            None if names.is_empty() => format!(
                "this model declares no parameters; its elements' arguments are set by their \
                 full names: {}",
                crate::diagnostics::listing(&laws)
            ),
            None => format!("the parameters are {}", crate::diagnostics::listing(&names)),
        };
        Diagnostic::error(
            code::USAGE,
            format!("`{name}` is not a parameter of model `{}`", self.name),
        )
        .help(hint)
    }

    /// The value of every symbol that has one (constants and parameters), NaN elsewhere;
    /// `overrides` replace parameter bindings by index.
    pub fn constant_values(&self, overrides: &[(usize, f64)]) -> Result<Vec<f64>, Diagnostic> {
        let mut values = vec![f64::NAN; self.symbols.len()];
        for (i, v) in values.iter_mut().enumerate() {
            if let SymKind::Constant(c) = self.symbols.kind(Sym(i as u32)) {
                *v = c;
            }
        }
        for &p in &self.parameter_order {
            let param = &self.parameters[p];
            let value = match overrides.iter().find(|(i, _)| *i == p) {
                Some((_, v)) => *v,
                None => param.binding.eval(&values),
            };
            if !value.is_finite() {
                return Err(Diagnostic::error(
                    code::NON_FINITE,
                    format!("parameter `{}` evaluates to {value}", param.name),
                )
                .primary(param.span, "not a finite number")
                .help("check for a division by zero or a function outside its domain"));
            }
            values[param.sym.0 as usize] = value;
        }
        Ok(values)
    }
}
