use std::cmp::Ordering;
use std::collections::BTreeSet;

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
    Sqrt,
    Abs,
    Min,
    Max,
    /// −1, 0 or 1; appears in derivatives of `abs`, `min` and `max`.
    Sign,
}

impl Func {
    pub const ALL: [Func; 14] = [
        Func::Sin,
        Func::Cos,
        Func::Tan,
        Func::Asin,
        Func::Acos,
        Func::Atan,
        Func::Atan2,
        Func::Exp,
        Func::Log,
        Func::Sqrt,
        Func::Abs,
        Func::Min,
        Func::Max,
        Func::Sign,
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
            Func::Sqrt => "sqrt",
            Func::Abs => "abs",
            Func::Min => "min",
            Func::Max => "max",
            Func::Sign => "sign",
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
        }
    }
}

/// An expression tree. `a - b` is `a + (-1)·b` and `a / b` is `a·b^(-1)`.
#[derive(Clone, Debug)]
pub enum Expr {
    Num(f64),
    Sym(Sym),
    Add(Vec<Expr>),
    Mul(Vec<Expr>),
    Pow(Box<Expr>, Box<Expr>),
    Call(Func, Vec<Expr>),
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
        Expr::Pow(Box::new(a), Box::new(b))
    }

    pub fn call(f: Func, args: Vec<Expr>) -> Expr {
        Expr::Call(f, args)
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

    /// The value, with symbol `Sym(i)` taking `values[i]`.
    pub fn eval(&self, values: &[f64]) -> f64 {
        match self {
            Expr::Num(v) => *v,
            Expr::Sym(s) => values[s.0 as usize],
            Expr::Add(ts) => ts.iter().map(|t| t.eval(values)).sum(),
            Expr::Mul(fs) => fs.iter().map(|f| f.eval(values)).product(),
            Expr::Pow(b, e) => pow_value(b.eval(values), e.eval(values)),
            Expr::Call(f, args) => {
                let mut a = [0.0; 2];
                for (slot, arg) in a.iter_mut().zip(args) {
                    *slot = arg.eval(values);
                }
                f.apply(&a[..args.len()])
            }
        }
    }

    /// Replaces every symbol for which `f` answers.
    pub fn substitute(&self, f: &dyn Fn(Sym) -> Option<Expr>) -> Expr {
        match self {
            Expr::Num(_) => self.clone(),
            Expr::Sym(s) => f(*s).unwrap_or_else(|| self.clone()),
            Expr::Add(ts) => Expr::Add(ts.iter().map(|t| t.substitute(f)).collect()),
            Expr::Mul(fs) => Expr::Mul(fs.iter().map(|t| t.substitute(f)).collect()),
            Expr::Pow(b, e) => Expr::pow(b.substitute(f), e.substitute(f)),
            Expr::Call(func, args) => {
                Expr::Call(*func, args.iter().map(|a| a.substitute(f)).collect())
            }
        }
    }

    /// Calls `visit` on every symbol, in tree order.
    pub fn for_each_sym(&self, visit: &mut dyn FnMut(Sym)) {
        match self {
            Expr::Num(_) => {}
            Expr::Sym(s) => visit(*s),
            Expr::Add(xs) | Expr::Mul(xs) | Expr::Call(_, xs) => {
                xs.iter().for_each(|x| x.for_each_sym(visit))
            }
            Expr::Pow(b, e) => {
                b.for_each_sym(visit);
                e.for_each_sym(visit);
            }
        }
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

    fn rank(&self) -> u8 {
        match self {
            Expr::Num(_) => 0,
            Expr::Sym(_) => 1,
            Expr::Pow(..) => 2,
            Expr::Mul(_) => 3,
            Expr::Add(_) => 4,
            Expr::Call(..) => 5,
        }
    }
}

impl std::ops::Add for Expr {
    type Output = Expr;
    fn add(self, b: Expr) -> Expr {
        Expr::Add(vec![self, b])
    }
}

impl std::ops::Sub for Expr {
    type Output = Expr;
    fn sub(self, b: Expr) -> Expr {
        Expr::Add(vec![self, -b])
    }
}

impl std::ops::Mul for Expr {
    type Output = Expr;
    fn mul(self, b: Expr) -> Expr {
        Expr::Mul(vec![self, b])
    }
}

impl std::ops::Div for Expr {
    type Output = Expr;
    fn div(self, b: Expr) -> Expr {
        Expr::Mul(vec![self, Expr::recip(b)])
    }
}

impl std::ops::Neg for Expr {
    type Output = Expr;
    fn neg(self) -> Expr {
        Expr::Mul(vec![Expr::Num(-1.0), self])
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
            (Expr::Add(a), Expr::Add(b)) | (Expr::Mul(a), Expr::Mul(b)) => a.cmp(b),
            (Expr::Pow(a, x), Expr::Pow(b, y)) => a.cmp(b).then_with(|| x.cmp(y)),
            (Expr::Call(f, a), Expr::Call(g, b)) => f.cmp(g).then_with(|| a.cmp(b)),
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
