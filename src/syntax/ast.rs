//! The syntax tree, with spans; independent of the parser generator.

use crate::source::Span;

#[derive(Clone, Debug, PartialEq)]
pub struct Ident {
    pub name: String,
    pub span: Span,
}

/// A documentation string, `"…"`.
#[derive(Clone, Debug, PartialEq)]
pub struct Doc {
    pub text: String,
    pub span: Span,
}

#[derive(Clone, Debug, Default, PartialEq)]
pub struct File {
    pub models: Vec<Model>,
    /// Components by qualified name (`Mechanical.Mass`), packages unfolded.
    pub components: Vec<(String, Model)>,
}

/// What a file holds at its top level.
#[derive(Clone, Debug, PartialEq)]
pub enum Item {
    Model(Model),
    Component(Model),
    Package(Package),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Package {
    pub name: Ident,
    pub doc: Option<Doc>,
    pub items: Vec<Item>,
    pub end_name: Ident,
    pub span: Span,
}

impl File {
    pub fn from_items(items: Vec<Item>) -> File {
        let mut file = File {
            models: Vec::new(),
            components: Vec::new(),
        };
        fn unfold(items: Vec<Item>, prefix: &str, file: &mut File) {
            for item in items {
                match item {
                    Item::Model(m) => file.models.push(m),
                    Item::Component(c) => file
                        .components
                        .push((format!("{prefix}{}", c.name.name), c)),
                    Item::Package(p) => unfold(p.items, &format!("{prefix}{}.", p.name.name), file),
                }
            }
        }
        unfold(items, "", &mut file);
        file
    }
}

/// `import Mechanical.*;` or `import Mechanical.Mass;`
#[derive(Clone, Debug, PartialEq)]
pub struct Import {
    pub path: Vec<Ident>,
    pub all: bool,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    pub name: Ident,
    pub doc: Option<Doc>,
    pub statements: Vec<Statement>,
    pub end_name: Ident,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub enum Statement {
    /// `parameter Real a = 1 "doc", b = 2;`
    Parameters(Vec<ParameterDecl>),
    /// `Type name(arg = expr, …) "doc";`
    Element(ElementDecl),
    /// `0 a, b;` or `1 c;`
    Junctions(JunctionDecl),
    /// `bond 5: a -> b;`
    Bond(BondDecl),
    /// `experiment(stop = 10, …);`
    Experiment(ExperimentDecl),
    /// `table drag = [0, 1.0; 100, 1.4];`
    Table(TableDecl),
    /// `output Real theta = atan2(x, h) "doc";`
    Output(OutputDecl),
    /// `input Real road = interp(profile, time) "doc";`: a signal that linear analysis
    /// takes as an input.
    Input(OutputDecl),
    /// `state Real x(start = 0) "doc";`
    State(StateDecl),
    /// `der(x) = plane.f;`
    Der(DerDecl),
    /// `stop when plane.f < 0.1;`
    StopWhen(StopDecl),
    /// `assert E4 < 45000 "pendant working limit [lb]";`: a limit of the run.
    Assert(AssertDecl),
    /// `port a, b;` in a component: each is one bond to the outside.
    Ports(PortDecl),
    /// `import Mechanical.*;`
    Import(Import),
    /// Names of a part that could not be built (its error is reported): uses of them
    /// add no errors of their own.
    Placeholder(Vec<Ident>),
    /// A statement that did not parse; its diagnostic is already reported.
    Invalid(Span),
}

#[derive(Clone, Debug, PartialEq)]
pub struct ParameterDecl {
    pub name: Ident,
    /// `(unit = "kg")`; a unit may also be given in brackets in the documentation.
    pub unit: Option<Doc>,
    /// None for a component's required parameter.
    pub value: Option<Expr>,
    pub doc: Option<Doc>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ElementDecl {
    /// The type, possibly qualified: `C` or `Mechanical.Mass`.
    pub type_name: Vec<Ident>,
    pub name: Ident,
    pub args: Vec<Argument>,
    pub doc: Option<Doc>,
    pub span: Span,
    /// Flattened from a component: the declaration of the outermost instance, in the
    /// model's own file, where messages about it point.
    pub instance: Option<Span>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Argument {
    pub name: Ident,
    pub value: Expr,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JunctionKind {
    /// Common effort.
    Zero,
    /// Common flow.
    One,
}

#[derive(Clone, Debug, PartialEq)]
pub struct JunctionDecl {
    pub kind: JunctionKind,
    pub names: Vec<Ident>,
    pub span: Span,
    /// A component's port, flattened into a junction of its one inside and one outside bond.
    pub port: bool,
}

#[derive(Clone, Debug, PartialEq)]
pub struct PortDecl {
    /// `in` or `out` in `port in a;`: the way power must pass the port, into the component
    /// or out of it.
    pub direction: Option<Ident>,
    pub names: Vec<Ident>,
    /// `port a: rotation;`: the physical domain, which gives the port's effort and flow
    /// their units.
    pub domain: Option<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct BondDecl {
    pub number: Option<(u32, Span)>,
    pub from: Vec<Ident>,
    pub to: Vec<Ident>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct ExperimentDecl {
    pub args: Vec<Argument>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct TableDecl {
    pub name: Ident,
    /// `(x = "m", y = "N")`: the units of the argument and of the value.
    pub units: Vec<(Ident, Doc)>,
    pub rows: Vec<Vec<Expr>>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct OutputDecl {
    pub name: Ident,
    pub unit: Option<Doc>,
    pub value: Expr,
    pub doc: Option<Doc>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StateDecl {
    pub name: Ident,
    pub args: Vec<Argument>,
    /// `state Real x(start = 0, unit = "m")`.
    pub unit: Option<Doc>,
    pub doc: Option<Doc>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct DerDecl {
    pub name: Ident,
    pub value: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct StopDecl {
    pub condition: Expr,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct AssertDecl {
    pub condition: Expr,
    pub message: Option<Doc>,
    pub span: Span,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Expr {
    pub kind: ExprKind,
    pub span: Span,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
    And,
    Or,
}

impl BinOp {
    /// The operator as the language writes it.
    pub fn text(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
            BinOp::Lt => "<",
            BinOp::Le => "<=",
            BinOp::Gt => ">",
            BinOp::Ge => ">=",
            BinOp::Eq => "==",
            BinOp::Ne => "<>",
            BinOp::And => "and",
            BinOp::Or => "or",
        }
    }
}

#[derive(Clone, Debug, PartialEq)]
pub enum ExprKind {
    Number(f64),
    /// A name, possibly dotted: `k1`, `plane.p`.
    Name(Vec<Ident>),
    Neg(Box<Expr>),
    Binary(BinOp, Box<Expr>, Box<Expr>),
    Call(Ident, Vec<Expr>),
    Not(Box<Expr>),
    /// `if c then a else b`
    If(Box<Expr>, Box<Expr>, Box<Expr>),
    /// `bond[5].e`: a bond's effort or flow by number.
    BondVar(u32, Ident),
}

/// `a.b.c` as written.
pub fn dotted(path: &[Ident]) -> String {
    let mut name = String::with_capacity(path.iter().map(|i| i.name.len() + 1).sum());
    for (k, i) in path.iter().enumerate() {
        if k > 0 {
            name.push('.');
        }
        name.push_str(&i.name);
    }
    name
}

/// The span covering a whole path.
pub fn path_span(path: &[Ident]) -> Span {
    match (path.first(), path.last()) {
        (Some(a), Some(b)) => a.span.to(b.span),
        _ => Span::default(),
    }
}
