use super::table::Table;
use std::cmp::Ordering;
use std::collections::BTreeSet;
use std::rc::Rc;

/// A symbol: its meaning (state, parameter, time, …) lives in the caller's table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Sym(pub u32);

/// Built-in functions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Exp,
    Log,
    Log10,
    Sqrt,
    Abs,
    Min,
    Max,
    /// −1, 0 or 1; appears in derivatives of `abs`, `min` and `max`.
    Sign,
    Sinh,
    Cosh,
    Tanh,
    Asinh,
    Acosh,
    Atanh,
    /// The largest integer not above the argument.
    Floor,
}

impl Func {
    pub const ALL: [Func; 22] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Asin,
        Func::Acos,
        Func::Atan,
        Func::Atan2,
        Func::Exp,
        Func::Log,
        Func::Log10,
        Func::Sqrt,
        Func::Abs,
        Func::Min,
        Func::Max,
        Func::Sign,
        Func::Sinh,
        Func::Cosh,
        Func::Tanh,
        Func::Asinh,
        Func::Acosh,
        Func::Atanh,
        Func::Floor,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Func::Sin => "sin",
            Func::Cos => "cos",
            Func::Tan => "tan",
            Func::Asin => "asin",
            Func::Acos => "acos",
            Func::Atan => "atan",
            Func::Atan2 => "atan2",
            Func::Exp => "exp",
            Func::Log => "log",
            Func::Log10 => "log10",
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Min => "min",
            Func::Max => "max",
            Func::Sign => "sign",
            Func::Sinh => "sinh",
            Func::Cosh => "cosh",
            Func::Tanh => "tanh",
            Func::Asinh => "asinh",
            Func::Acosh => "acosh",
            Func::Atanh => "atanh",
            Func::Floor => "floor",
        }
    }

    pub fn from_name(name: &str) -> Option<Func> {
        Func::ALL.into_iter().find(|f| f.name() == name)
    }

    pub fn arity(self) -> usize {
        match self {
            Func::Atan2 | Func::Min | Func::Max => 2,
            _ => 1,
        }
    }

    pub fn apply(self, a: &[f64]) -> f64 {
        match self {
            Func::Sin => a[0].sin(),
            Func::Cos => a[0].cos(),
            Func::Tan => a[0].tan(),
            Func::Asin => a[0].asin(),
            Func::Acos => a[0].acos(),
            Func::Atan => a[0].atan(),
            Func::Atan2 => a[0].atan2(a[1]),
            Func::Exp => a[0].exp(),
            Func::Log => a[0].ln(),
            Func::Log10 => a[0].log10(),
            Func::Sqrt => a[0].sqrt(),
            Func::Abs => a[0].abs(),
            Func::Min => a[0].min(a[1]),
            Func::Max => a[0].max(a[1]),
            Func::Sign => {
                if a[0] > 0.0 {
                    1.0
                } else if a[0] < 0.0 {
                    -1.0
                } else {
                    0.0
                }
            }
            Func::Sinh => a[0].sinh(),
            Func::Cosh => a[0].cosh(),
            Func::Tanh => a[0].tanh(),
            Func::Asinh => a[0].asinh(),
            Func::Acosh => a[0].acosh(),
            Func::Atanh => a[0].atanh(),
            Func::Floor => a[0].floor(),
        }
    }
}

/// A comparison; it evaluates to 1 (true) or 0 (false).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum CmpOp {
    Lt,
    Le,
    Gt,
    Ge,
    Eq,
    Ne,
}

impl CmpOp {
    pub fn text(self) -> &'static str {
        match self {
            CmpOp::Lt => "<",
            CmpOp::Le => "<=",
            CmpOp::Gt => ">",
            CmpOp::Ge => ">=",
            CmpOp::Eq => "==",
            CmpOp::Ne => "<>",
        }
    }

    pub fn holds(self, a: f64, b: f64) -> bool {
        match self {
            CmpOp::Lt => a < b,
            CmpOp::Le => a <= b,
            CmpOp::Gt => a > b,
            CmpOp::Ge => a >= b,
            CmpOp::Eq => a == b,
            CmpOp::Ne => a != b,
        }
    }

    /// Whether the relation holds just after `a - b` crosses zero in `direction` (±1).
    pub fn after_crossing(self, direction: f64) -> bool {
        match self {
            CmpOp::Gt | CmpOp::Ge => direction > 0.0,
            CmpOp::Lt | CmpOp::Le => direction < 0.0,
            CmpOp::Eq => false,
            CmpOp::Ne => true,
        }
    }
}

/// A shared child.
pub type Node = Rc<Expr>;
/// Shared operands.
pub type Nodes = Rc<[Expr]>;

/// An expression tree whose subtrees are shared: cloning is a reference count, so
/// substituting a resolved definition into many places copies nothing. `a - b` is
/// `a + (-1)·b` and `a / b` is `a·b^(-1)`; truth values are 1 and 0.
#[derive(Clone, Debug)]
pub enum Expr {
    Num(f64),
    Sym(Sym),
    Add(Nodes),
    Mul(Nodes),
    Pow(Node, Node),
    Call(Func, Nodes),
    Cmp(CmpOp, Node, Node),
    And(Nodes),
    Or(Nodes),
    Not(Node),
    If(Node, Node, Node),
    /// Interpolation in a table at the argument.
    Table(Rc<Table>, Node),
}

impl Expr {
    pub fn zero() -> Expr {
        Expr::Num(0.0)
    }

    pub fn one() -> Expr {
        Expr::Num(1.0)
    }

    pub fn sym(s: Sym) -> Expr {
        Expr::Sym(s)
    }

    pub fn recip(a: Expr) -> Expr {
        Expr::pow(a, Expr::Num(-1.0))
    }

    pub fn pow(a: Expr, b: Expr) -> Expr {
        Expr::Pow(Rc::new(a), Rc::new(b))
    }

    pub fn add(terms: Vec<Expr>) -> Expr {
        Expr::Add(terms.into())
    }

    pub fn mul(factors: Vec<Expr>) -> Expr {
        Expr::Mul(factors.into())
    }

    pub fn call(f: Func, args: Vec<Expr>) -> Expr {
        Expr::Call(f, args.into())
    }

    pub fn cmp(op: CmpOp, a: Expr, b: Expr) -> Expr {
        Expr::Cmp(op, Rc::new(a), Rc::new(b))
    }

    pub fn negation(a: Expr) -> Expr {
        Expr::Not(Rc::new(a))
    }

    pub fn if_then_else(c: Expr, a: Expr, b: Expr) -> Expr {
        Expr::If(Rc::new(c), Rc::new(a), Rc::new(b))
    }

    pub fn table(t: Rc<Table>, x: Expr) -> Expr {
        Expr::Table(t, Rc::new(x))
    }

    pub fn as_num(&self) -> Option<f64> {
        match self {
            Expr::Num(v) => Some(*v),
            _ => None,
        }
    }

    pub fn is_zero(&self) -> bool {
        self.as_num() == Some(0.0)
    }

    /// Visits the direct children.
    pub fn for_each_child(&self, f: &mut dyn FnMut(&Expr)) {
        match self {
            Expr::Num(_) | Expr::Sym(_) => {}
            Expr::Add(xs) | Expr::Mul(xs) | Expr::Call(_, xs) | Expr::And(xs) | Expr::Or(xs) => {
                xs.iter().for_each(f)
            }
            Expr::Pow(a, b) | Expr::Cmp(_, a, b) => {
                f(a);
                f(b);
            }
            Expr::Not(a) | Expr::Table(_, a) => f(a),
            Expr::If(c, a, b) => {
                f(c);
                f(a);
                f(b);
            }
        }
    }

    /// The same node with every direct child replaced by `f(child)`.
    pub fn map_children(&self, f: &mut dyn FnMut(&Expr) -> Expr) -> Expr {
        let mut all = |xs: &[Expr]| -> Nodes { xs.iter().map(&mut *f).collect() };
        match self {
            Expr::Num(_) | Expr::Sym(_) => self.clone(),
            Expr::Add(xs) => Expr::Add(all(xs)),
            Expr::Mul(xs) => Expr::Mul(all(xs)),
            Expr::And(xs) => Expr::And(all(xs)),
            Expr::Or(xs) => Expr::Or(all(xs)),
            Expr::Call(func, xs) => Expr::Call(*func, all(xs)),
            Expr::Pow(x, y) => Expr::Pow(Rc::new(f(x)), Rc::new(f(y))),
            Expr::Cmp(op, x, y) => Expr::Cmp(*op, Rc::new(f(x)), Rc::new(f(y))),
            Expr::Not(x) => Expr::Not(Rc::new(f(x))),
            Expr::Table(t, x) => Expr::Table(t.clone(), Rc::new(f(x))),
            Expr::If(c, x, y) => Expr::If(Rc::new(f(c)), Rc::new(f(x)), Rc::new(f(y))),
        }
    }

    /// The value, with symbol `Sym(i)` taking `values[i]`.
    pub fn eval(&self, values: &[f64]) -> f64 {
        let truth = |b: bool| if b { 1.0 } else { 0.0 };
        match self {
            Expr::Num(v) => *v,
            // A symbol without a value is a bug upstream; NaN reports it through the solver.
            Expr::Sym(s) => values.get(s.0 as usize).copied().unwrap_or(f64::NAN),
            Expr::Add(ts) => ts.iter().map(|t| t.eval(values)).sum(),
            Expr::Mul(fs) => fs.iter().map(|f| f.eval(values)).product(),
            Expr::Pow(b, e) => pow_value(b.eval(values), e.eval(values)),
            Expr::Call(f, args) => {
                let mut a = [0.0; 2];
                for (slot, arg) in a.iter_mut().zip(args.iter()) {
                    *slot = arg.eval(values);
                }
                f.apply(&a[..args.len()])
            }
            Expr::Cmp(op, a, b) => truth(op.holds(a.eval(values), b.eval(values))),
            Expr::And(xs) => truth(xs.iter().all(|x| x.eval(values) != 0.0)),
            Expr::Or(xs) => truth(xs.iter().any(|x| x.eval(values) != 0.0)),
            Expr::Not(x) => truth(x.eval(values) == 0.0),
            Expr::If(c, a, b) => {
                if c.eval(values) != 0.0 {
                    a.eval(values)
                } else {
                    b.eval(values)
                }
            }
            Expr::Table(t, x) => t.at(x.eval(values)),
        }
    }

    /// Replaces every symbol for which `f` answers.
    pub fn substitute(&self, f: &dyn Fn(Sym) -> Option<Expr>) -> Expr {
        match self {
            Expr::Sym(s) => f(*s).unwrap_or_else(|| self.clone()),
            _ => self.map_children(&mut |x| x.substitute(f)),
        }
    }

    /// Calls `visit` on every symbol, in tree order.
    pub fn for_each_sym(&self, visit: &mut dyn FnMut(Sym)) {
        match self {
            Expr::Sym(s) => visit(*s),
            _ => self.for_each_child(&mut |x| x.for_each_sym(visit)),
        }
    }

    /// Calls `visit` on every node, parents before children.
    pub fn for_each_node(&self, visit: &mut dyn FnMut(&Expr)) {
        visit(self);
        self.for_each_child(&mut |x| x.for_each_node(visit));
    }

    /// Calls `visit(table, argument)` for each table read in the expression.
    pub fn for_each_table(&self, visit: &mut dyn FnMut(&Rc<Table>, &Expr)) {
        if let Expr::Table(t, x) = self {
            visit(t, x);
        }
        self.for_each_child(&mut |c| c.for_each_table(visit));
    }

    pub fn symbols(&self) -> BTreeSet<Sym> {
        let mut set = BTreeSet::new();
        self.for_each_sym(&mut |s| {
            set.insert(s);
        });
        set
    }

    pub fn depends_on(&self, s: Sym) -> bool {
        let mut found = false;
        self.for_each_sym(&mut |t| found |= t == s);
        found
    }

    /// Where a product stands among the kinds of expression.
    pub(super) const MUL_RANK: u8 = 3;

    /// The order of the kinds of expression.
    pub(super) fn rank(&self) -> u8 {
        match self {
            Expr::Num(_) => 0,
            Expr::Sym(_) => 1,
            Expr::Pow(..) => 2,
            Expr::Mul(_) => Expr::MUL_RANK,
            Expr::Add(_) => 4,
            Expr::Call(..) => 5,
            Expr::Table(..) => 6,
            Expr::Cmp(..) => 7,
            Expr::Not(_) => 8,
            Expr::And(_) => 9,
            Expr::Or(_) => 10,
            Expr::If(..) => 11,
        }
    }
}

impl std::ops::Add for Expr {
    type Output = Expr;
    fn add(self, b: Expr) -> Expr {
        Expr::add(vec![self, b])
    }
}

impl std::ops::Sub for Expr {
    type Output = Expr;
    fn sub(self, b: Expr) -> Expr {
        Expr::add(vec![self, -b])
    }
}

impl std::ops::Mul for Expr {
    type Output = Expr;
    fn mul(self, b: Expr) -> Expr {
        Expr::mul(vec![self, b])
    }
}

impl std::ops::Div for Expr {
    type Output = Expr;
    fn div(self, b: Expr) -> Expr {
        Expr::mul(vec![self, Expr::recip(b)])
    }
}

impl std::ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::mul(vec![Expr::Num(-1.0), self])
    }
}

/// `b^e` for reals; integer exponents by repeated multiplication, for exactness.
pub(crate) fn pow_value(b: f64, e: f64) -> f64 {
    if e == -1.0 {
        1.0 / b
    } else if e == 2.0 {
        b * b
    } else if e.fract() == 0.0 && e.abs() < 64.0 {
        b.powi(e as i32)
    } else {
        b.powf(e)
    }
}

/// A total order, used to put sums and products in canonical form.
impl Ord for Expr {
    fn cmp(&self, other: &Expr) -> Ordering {
        match (self, other) {
            (Expr::Num(a), Expr::Num(b)) => a.total_cmp(b),
            (Expr::Sym(a), Expr::Sym(b)) => a.cmp(b),
            // A shared subtree is equal to itself: no need to walk it.
            (Expr::Add(a), Expr::Add(b)) | (Expr::Mul(a), Expr::Mul(b)) if Rc::ptr_eq(a, b) => {
                Ordering::Equal
            }
            (Expr::Add(a), Expr::Add(b)) | (Expr::Mul(a), Expr::Mul(b)) => a.cmp(b),
            (Expr::And(a), Expr::And(b)) | (Expr::Or(a), Expr::Or(b)) => a.cmp(b),
            (Expr::Pow(a, x), Expr::Pow(b, y)) => a.cmp(b).then_with(|| x.cmp(y)),
            (Expr::Call(f, a), Expr::Call(g, b)) => f.cmp(g).then_with(|| a.cmp(b)),
            (Expr::Cmp(o, a, x), Expr::Cmp(p, b, y)) => {
                o.cmp(p).then_with(|| a.cmp(b)).then_with(|| x.cmp(y))
            }
            (Expr::Not(a), Expr::Not(b)) => a.cmp(b),
            (Expr::If(c, a, x), Expr::If(d, b, y)) => {
                c.cmp(d).then_with(|| a.cmp(b)).then_with(|| x.cmp(y))
            }
            (Expr::Table(t, a), Expr::Table(u, b)) => t.key().cmp(&u.key()).then_with(|| a.cmp(b)),
            _ => self.rank().cmp(&other.rank()),
        }
    }
}

impl PartialOrd for Expr {
    fn partial_cmp(&self, other: &Expr) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Expr {
    fn eq(&self, other: &Expr) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Expr {}
