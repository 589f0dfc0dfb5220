//! Canonical form: sums and products flattened, sorted and collected, numbers folded,
//! products distributed over sums. Two expressions that are equal as rational functions
//! of their symbols (and share their function calls) simplify to the same tree.

use super::expr::{pow_value, Expr, Func, Sym};
use std::cmp::Ordering;
use std::rc::Rc;

/// Products with more terms than this after distribution are left factored.
const MAX_EXPANDED_TERMS: usize = 256;

pub fn simplify(e: &Expr) -> Expr {
    simplify_substituted(e, &|_| None)
}

/// The canonical form of `e` with `value(s)` put in for each symbol it answers for. The
/// values must be canonical already: they are taken as they are, not simplified again,
/// which is what makes substituting resolved definitions cheap.
pub fn simplify_substituted(e: &Expr, value: &dyn Fn(Sym) -> Option<Expr>) -> Expr {
    let go = |x: &Expr| simplify_substituted(x, value);
    match e {
        Expr::Num(_) => e.clone(),
        Expr::Sym(s) => value(*s).unwrap_or_else(|| e.clone()),
        Expr::Add(ts) => sum(ts.iter().map(go).collect()),
        Expr::Mul(fs) => product(fs.iter().map(go).collect()),
        Expr::Pow(b, x) => power(go(b), go(x)),
        Expr::Call(f, args) => call(*f, args.iter().map(go).collect()),
        Expr::Cmp(op, a, b) => match (go(a), go(b)) {
            (Expr::Num(x), Expr::Num(y)) => truth(op.holds(x, y)),
            (a, b) => Expr::cmp(*op, a, b),
        },
        Expr::And(xs) => logic(xs.iter().map(go), false),
        Expr::Or(xs) => logic(xs.iter().map(go), true),
        Expr::Not(x) => match go(x) {
            Expr::Num(v) => truth(v == 0.0),
            x => Expr::negation(x),
        },
        Expr::If(c, a, b) => match go(c) {
            Expr::Num(v) if v != 0.0 => go(a),
            Expr::Num(_) => go(b),
            c => {
                let (a, b) = (go(a), go(b));
                if a == b {
                    a
                } else {
                    Expr::if_then_else(c, a, b)
                }
            }
        },
        Expr::Table(t, x) => match go(x) {
            Expr::Num(v) => Expr::Num(t.at(v)),
            x => Expr::table(t.clone(), x),
        },
    }
}

fn truth(b: bool) -> Expr {
    Expr::Num(if b { 1.0 } else { 0.0 })
}

/// `and` (decisive value false) or `or` (decisive value true) of simplified operands.
fn logic(xs: impl Iterator<Item = Expr>, decisive: bool) -> Expr {
    let mut out = Vec::new();
    for x in xs {
        match x {
            Expr::Num(v) if (v != 0.0) == decisive => return truth(decisive),
            Expr::Num(_) => {}
            x => out.push(x),
        }
    }
    match out.len() {
        0 => truth(!decisive),
        1 => out.remove(0),
        _ if decisive => Expr::Or(out.into()),
        _ => Expr::And(out.into()),
    }
}

/// A simplified term without its numeric coefficient, borrowed from the term: `c·a·b`
/// stands for `a·b`. It is ordered as the expression it stands for, so that like terms
/// are found without building that expression for every term.
#[derive(Clone, Copy)]
enum Rest<'a> {
    Whole(&'a Expr),
    /// Two or more factors after the coefficient: their product.
    Factors(&'a [Expr]),
}

impl<'a> Rest<'a> {
    /// The term's coefficient and the rest.
    fn of(t: &'a Expr) -> (f64, Rest<'a>) {
        match t {
            Expr::Mul(fs) => match &fs[..] {
                [Expr::Num(c), only] => (*c, Rest::Whole(only)),
                [Expr::Num(c), more @ ..] => (*c, Rest::Factors(more)),
                _ => (1.0, Rest::Whole(t)),
            },
            other => (1.0, Rest::Whole(other)),
        }
    }

    /// The order of the expressions they stand for.
    fn cmp(self, other: Rest) -> Ordering {
        let factors_against = |a: &[Expr], e: &Expr| match e {
            Expr::Mul(b) => a.cmp(b),
            _ => Expr::MUL_RANK.cmp(&e.rank()),
        };
        match (self, other) {
            (Rest::Whole(a), Rest::Whole(b)) => a.cmp(b),
            (Rest::Factors(a), Rest::Factors(b)) => a.cmp(b),
            (Rest::Factors(a), Rest::Whole(e)) => factors_against(a, e),
            (Rest::Whole(e), Rest::Factors(a)) => factors_against(a, e).reverse(),
        }
    }

    fn to_expr(self) -> Expr {
        match self {
            Rest::Whole(e) => e.clone(),
            Rest::Factors(fs) => Expr::Mul(fs.into()),
        }
    }
}

fn scaled(c: f64, t: Expr) -> Expr {
    if c == 1.0 {
        return t;
    }
    match t {
        Expr::Num(v) => Expr::Num(c * v),
        Expr::Mul(fs) => {
            let mut with = Vec::with_capacity(fs.len() + 1);
            with.push(Expr::Num(c));
            with.extend(fs.iter().cloned());
            Expr::mul(with)
        }
        other => Expr::mul(vec![Expr::Num(c), other]),
    }
}

/// Sum of simplified terms.
fn sum(mut terms: Vec<Expr>) -> Expr {
    // A single term that is no sum is its own sum.
    if terms.len() == 1 && !matches!(terms[0], Expr::Add(_) | Expr::Num(_)) {
        return terms.remove(0);
    }
    let mut constant = 0.0;
    let mut flat = Vec::with_capacity(terms.len());
    let mut stack = terms;
    while let Some(t) = stack.pop() {
        match t {
            Expr::Add(inner) => stack.extend(inner.iter().cloned()),
            Expr::Num(v) => constant += v,
            t => flat.push(t),
        }
    }
    // Each term's rest, its coefficient and the term; like terms side by side, and a
    // term without a like one kept as it is.
    let mut split: Vec<(Rest, f64, &Expr)> = flat
        .iter()
        .map(|t| {
            let (c, rest) = Rest::of(t);
            (rest, c, t)
        })
        .collect();
    split.sort_by(|a, b| a.0.cmp(b.0));
    let mut out = Vec::with_capacity(split.len() + 1);
    if constant != 0.0 {
        out.push(Expr::Num(constant));
    }
    for run in split.chunk_by(|a, b| a.0.cmp(b.0) == Ordering::Equal) {
        if let [(_, _, t)] = run {
            out.push((*t).clone());
            continue;
        }
        let c = run.iter().fold(0.0, |c, r| c + r.1);
        if c != 0.0 {
            out.push(scaled(c, run[0].0.to_expr()));
        }
    }
    match out.len() {
        0 => Expr::Num(constant),
        1 => out.remove(0),
        _ => Expr::add(out),
    }
}

/// Product of simplified factors.
fn product(factors: Vec<Expr>) -> Expr {
    let mut coefficient = 1.0;
    let mut flat = Vec::with_capacity(factors.len());
    let mut stack = factors;
    while let Some(f) = stack.pop() {
        match f {
            Expr::Mul(inner) => stack.extend(inner.iter().cloned()),
            Expr::Num(v) => coefficient *= v,
            f => flat.push(f),
        }
    }
    if coefficient == 0.0 {
        return Expr::zero();
    }
    // Distribute over sums, unless that would blow up.
    if let Some(i) = flat.iter().position(|f| matches!(f, Expr::Add(_))) {
        let width: usize = flat
            .iter()
            .map(|f| match f {
                Expr::Add(ts) => ts.len(),
                _ => 1,
            })
            .product();
        if width <= MAX_EXPANDED_TERMS {
            let Expr::Add(terms) = flat.swap_remove(i) else {
                unreachable!("position found an Add")
            };
            let rest = flat;
            return sum(terms
                .iter()
                .map(|t| {
                    let mut fs = rest.clone();
                    fs.push(t.clone());
                    fs.push(Expr::Num(coefficient));
                    product(fs)
                })
                .collect());
        }
    }
    // One factor left (the commonest case): nothing to collect.
    if flat.len() == 1 {
        return scaled(coefficient, flat.remove(0));
    }
    // Few factors of distinct bases (the next commonest): nothing to collect either;
    // the collection below would give these factors, sorted.
    fn base(f: &Expr) -> &Expr {
        match f {
            Expr::Pow(b, _) => b,
            f => f,
        }
    }
    let distinct =
        |fs: &[Expr]| (1..fs.len()).all(|i| fs[..i].iter().all(|g| base(g) != base(&fs[i])));
    if (2..=8).contains(&flat.len()) && distinct(&flat) {
        flat.sort();
        if coefficient != 1.0 {
            flat.insert(0, Expr::Num(coefficient));
        }
        return Expr::mul(flat);
    }
    // Powers of the same base side by side; a base that appears once keeps its factor.
    let mut powers: Vec<(Expr, Expr, Expr)> = flat
        .into_iter()
        .map(|f| match &f {
            Expr::Pow(b, x) => ((**b).clone(), (**x).clone(), f),
            other => (other.clone(), Expr::one(), f),
        })
        .collect();
    powers.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out = Vec::with_capacity(powers.len() + 1);
    for run in powers.chunk_by(|a, b| a.0 == b.0) {
        let combined = match run {
            [(_, _, f)] => f.clone(),
            _ => power(
                run[0].0.clone(),
                sum(run.iter().map(|r| r.1.clone()).collect()),
            ),
        };
        match combined {
            Expr::Num(v) => coefficient *= v,
            Expr::Mul(inner) => {
                // (a·b)^n came apart: fold any number it produced.
                for f in inner.iter() {
                    match f {
                        Expr::Num(v) => coefficient *= v,
                        f => out.push(f.clone()),
                    }
                }
            }
            f => out.push(f),
        }
    }
    if coefficient == 0.0 {
        return Expr::zero();
    }
    out.sort();
    if coefficient != 1.0 || out.is_empty() {
        out.insert(0, Expr::Num(coefficient));
    }
    if out.len() == 1 {
        out.remove(0)
    } else {
        Expr::mul(out)
    }
}

fn is_integer(x: &Expr) -> bool {
    matches!(x, Expr::Num(v) if v.fract() == 0.0)
}

/// `b^x` of simplified parts.
fn power(b: Expr, x: Expr) -> Expr {
    match (&b, &x) {
        (_, Expr::Num(v)) if *v == 0.0 => Expr::one(),
        (_, Expr::Num(v)) if *v == 1.0 => b,
        (Expr::Num(v), _) if *v == 1.0 => Expr::one(),
        (Expr::Num(a), Expr::Num(n)) => {
            let v = pow_value(*a, *n);
            if v.is_finite() && (*a >= 0.0 || n.fract() == 0.0) {
                Expr::Num(v)
            } else {
                Expr::pow(b, x)
            }
        }
        (Expr::Pow(..), _) if is_integer(&x) => {
            let Expr::Pow(inner, y) = b else {
                unreachable!("matched a Pow")
            };
            power(
                Rc::unwrap_or_clone(inner),
                product(vec![Rc::unwrap_or_clone(y), x]),
            )
        }
        // sqrt(a)^n = a^(n/2): what a geometry's `sqrt(x^2 + h^2)^2` means.
        (Expr::Call(Func::Sqrt, a), _) if is_integer(&x) => {
            power(a[0].clone(), product(vec![Expr::Num(0.5), x]))
        }
        (Expr::Mul(_), _) if is_integer(&x) => {
            let Expr::Mul(fs) = b else {
                unreachable!("matched a Mul")
            };
            product(fs.iter().map(|f| power(f.clone(), x.clone())).collect())
        }
        _ => Expr::pow(b, x),
    }
}

fn call(f: Func, args: Vec<Expr>) -> Expr {
    let values: Option<Vec<f64>> = args.iter().map(Expr::as_num).collect();
    if let Some(values) = values {
        let v = f.apply(&values);
        if v.is_finite() {
            return Expr::Num(v);
        }
    }
    Expr::call(f, args)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::Sym;

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    #[test]
    fn like_terms_cancel_in_any_order() {
        // a/b*c - c*a/b = 0
        let a = (s(0) / s(1)) * s(2);
        let b = (s(2) * s(0)) / s(1);
        assert_eq!(simplify(&(a - b)), Expr::zero());
    }

    #[test]
    fn products_distribute_over_sums() {
        // r*(x - y) - (r*x - r*y) = 0
        let left = s(0) * (s(1) - s(2));
        let right = (s(0) * s(1)) - (s(0) * s(2));
        assert_eq!(simplify(&(left - right)), Expr::zero());
    }

    #[test]
    fn reciprocal_of_reciprocal_and_numbers_fold() {
        // q / (1/k) = k*q ; 2*3 + 1 = 7
        let e = s(0) / (Expr::one() / s(1));
        assert_eq!(simplify(&e), simplify(&(s(1) * s(0))));
        let n = (Expr::Num(2.0) * Expr::Num(3.0)) + Expr::one();
        assert_eq!(simplify(&n), Expr::Num(7.0));
    }

    /// Factors of distinct bases come out sorted behind their coefficient, as the
    /// collection of powers gives them; numbers alone fold to a number.
    #[test]
    fn products_of_distinct_factors_are_sorted_and_numbers_fold() {
        let e = s(2) * Expr::Num(2.0) * Expr::pow(s(1), Expr::Num(-1.0)) * s(0);
        let want = Expr::mul(vec![
            Expr::Num(2.0),
            s(0),
            s(2),
            Expr::pow(s(1), Expr::Num(-1.0)),
        ]);
        let mut sorted = vec![s(0), s(2), Expr::pow(s(1), Expr::Num(-1.0))];
        sorted.sort();
        assert_eq!(
            simplify(&e),
            Expr::mul([vec![Expr::Num(2.0)], sorted].concat())
        );
        assert_eq!(simplify(&e), simplify(&want));
        // The same factors in another order, and with a base given twice: collected.
        assert_eq!(
            simplify(&(s(0) * s(2) * Expr::Num(2.0) / s(1))),
            simplify(&e)
        );
        assert_eq!(
            simplify(&(s(0) * s(1) * s(0))),
            simplify(&(Expr::pow(s(0), Expr::Num(2.0)) * s(1)))
        );
        let one = Expr::Num(-1.0) * Expr::Num(-1.0);
        assert_eq!(simplify(&one), Expr::one());
        assert_eq!(
            simplify(&(s(0) / (Expr::one() / s(1)))),
            simplify(&(s(1) * s(0)))
        );
    }

    #[test]
    fn powers_of_one_base_collect() {
        // x * x^2 / x = x^2
        let e = (s(0) * (Expr::pow(s(0), Expr::Num(2.0)))) / s(0);
        assert_eq!(simplify(&e), Expr::pow(s(0), Expr::Num(2.0)));
    }

    #[test]
    fn calls_of_numbers_fold_but_not_to_nan() {
        assert_eq!(
            simplify(&Expr::call(Func::Cos, vec![Expr::zero()])),
            Expr::one()
        );
        let bad = Expr::call(Func::Log, vec![Expr::Num(-1.0)]);
        assert_eq!(simplify(&bad), bad);
    }
}
