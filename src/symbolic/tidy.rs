//! Expressions in a form a person checks more easily, for printing only: the sums of
//! fractions over a common denominator and nested fractions cleared, where that makes
//! the expression smaller — `m2*F0/m1/(1 + m2/m1)` is `m2*F0/(m1 + m2)`. The solver runs
//! the canonical form; this changes no value.

use super::expr::{Expr, Node};
use super::simplify::simplify;
use std::rc::Rc;

/// Expressions larger than this many nodes are printed as they are: tidying costs
/// time on what no one reads by eye.
const LARGEST: usize = 4000;

pub fn tidy(e: &Expr) -> Expr {
    let before = size(e, LARGEST + 1);
    if before > LARGEST {
        return e.clone();
    }
    // Every sum over its common denominator, then kept only if smaller as a whole.
    let after = go(e);
    if size(&after, usize::MAX) < before {
        after
    } else {
        e.clone()
    }
}

fn go(e: &Expr) -> Expr {
    let inner = e.map_children(&mut go);
    match &inner {
        Expr::Add(_) => together(&inner),
        Expr::Mul(_) | Expr::Pow(..) => collect(&inner),
        _ => inner,
    }
}

/// The number of nodes of `e`, counting up to `limit`.
fn size(e: &Expr, limit: usize) -> usize {
    let mut n = 0;
    count(e, &mut n, limit);
    n
}

fn count(e: &Expr, n: &mut usize, limit: usize) {
    *n += 1;
    if *n > limit {
        return;
    }
    e.for_each_child(&mut |x| count(x, n, limit));
}

/// A product as (base, integer exponent) factors and a coefficient, nested products and
/// integer powers of products flattened.
fn factors(e: &Expr, power: f64, out: &mut Vec<(Expr, f64)>, coefficient: &mut f64) {
    match e {
        Expr::Num(v) => *coefficient *= v.powf(power),
        Expr::Mul(fs) => fs.iter().for_each(|f| factors(f, power, out, coefficient)),
        Expr::Pow(b, x) => match x.as_num() {
            Some(k) if k.fract() == 0.0 && matches!(**b, Expr::Mul(_)) => {
                factors(b, power * k, out, coefficient)
            }
            Some(k) => push(out, (**b).clone(), power * k),
            None => push(out, e.clone(), power),
        },
        _ => push(out, e.clone(), power),
    }
}

fn push(out: &mut Vec<(Expr, f64)>, base: Expr, power: f64) {
    match out.iter_mut().find(|(b, _)| *b == base) {
        Some((_, p)) => *p += power,
        None => out.push((base, power)),
    }
}

fn rebuild(coefficient: f64, fs: Vec<(Expr, f64)>) -> Expr {
    let mut all: Vec<Expr> = Vec::new();
    if coefficient != 1.0 || fs.iter().all(|(_, p)| *p == 0.0) {
        all.push(Expr::Num(coefficient));
    }
    for (b, p) in fs {
        match p {
            0.0 => {}
            1.0 => all.push(b),
            _ => all.push(Expr::Pow(Node::new(b), Rc::new(Expr::Num(p)))),
        }
    }
    match all.len() {
        1 => all.pop().unwrap_or_else(Expr::one),
        _ => Expr::mul(all),
    }
}

/// A product with equal bases merged (`m1^-1 * m1` is 1), without distributing it over
/// sums as the canonical form does.
fn collect(e: &Expr) -> Expr {
    let mut fs = Vec::new();
    let mut coefficient = 1.0;
    factors(e, 1.0, &mut fs, &mut coefficient);
    if coefficient == 0.0 {
        return Expr::zero();
    }
    rebuild(coefficient, fs)
}

/// Each term as its coefficient and factors.
fn split(terms: &[Expr]) -> Vec<(f64, Vec<(Expr, f64)>)> {
    terms
        .iter()
        .map(|t| {
            let mut fs = Vec::new();
            let mut c = 1.0;
            factors(t, 1.0, &mut fs, &mut c);
            (c, fs)
        })
        .collect()
}

/// The factors (base, positive power) that every term shares, and the sum left when
/// they are divided out.
fn content(terms: &[Expr]) -> (Vec<(Expr, f64)>, Expr) {
    let split = split(terms);
    let mut common: Vec<(Expr, f64)> = split[0]
        .1
        .iter()
        .filter(|(_, p)| *p > 0.0 && p.fract() == 0.0)
        .cloned()
        .collect();
    for (_, fs) in &split[1..] {
        common.retain_mut(|(b, p)| match fs.iter().find(|(x, _)| x == b) {
            Some((_, q)) if *q > 0.0 => {
                *p = p.min(*q);
                true
            }
            _ => false,
        });
    }
    if common.is_empty() {
        return (common, Expr::add(terms.to_vec()));
    }
    let rest = split
        .into_iter()
        .map(|(c, mut fs)| {
            for (b, p) in &common {
                push(&mut fs, b.clone(), -p);
            }
            rebuild(c, fs)
        })
        .collect();
    (common, Expr::add(rest))
}

/// A sum over the least common denominator of its terms: Σ nᵢ/dᵢ = (Σ nᵢ·L/dᵢ)/L.
fn together(sum: &Expr) -> Expr {
    let Expr::Add(terms) = sum else {
        return sum.clone();
    };
    let split = split(terms);
    // The least common denominator: each base at its deepest negative power.
    let mut lcd: Vec<(Expr, f64)> = Vec::new();
    for (_, fs) in &split {
        for (b, p) in fs.iter().filter(|(_, p)| *p < 0.0 && p.fract() == 0.0) {
            match lcd.iter_mut().find(|(x, _)| x == b) {
                Some((_, q)) => *q = q.max(-p),
                None => lcd.push((b.clone(), -p)),
            }
        }
    }
    if lcd.is_empty() {
        return sum.clone();
    }
    let numerator: Vec<Expr> = split
        .into_iter()
        .map(|(c, mut fs)| {
            for (b, q) in &lcd {
                push(&mut fs, b.clone(), *q);
            }
            rebuild(c, fs)
        })
        .collect();
    let numerator = simplify(&Expr::add(numerator));
    let mut fs = Vec::new();
    let mut c = 1.0;
    match &numerator {
        // The factors every term of the numerator shares come out, to cancel.
        Expr::Add(terms) => {
            let (common, rest) = content(terms);
            fs.extend(common);
            fs.push((rest, 1.0));
        }
        _ => factors(&numerator, 1.0, &mut fs, &mut c),
    }
    for (b, q) in lcd {
        push(&mut fs, b, -q);
    }
    rebuild(c, fs)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::{Printer, Sym};

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    fn show(e: &Expr) -> String {
        let names = |s: Sym| ["m1", "m2", "F0", "R1", "Ca", "Cb"][s.0 as usize].to_string();
        Printer::new(&names).print(e)
    }

    /// The same value at a few points, and the printed form asked for.
    fn check(e: Expr, printed: &str) {
        let tidied = tidy(&simplify(&e));
        for k in 1..4 {
            let at: Vec<f64> = (0..6).map(|i| 0.7 + 0.3 * (i * k) as f64).collect();
            let (a, b) = (e.eval(&at), tidied.eval(&at));
            assert!((a - b).abs() <= 1e-12 * a.abs().max(1.0), "{a} against {b}");
        }
        assert_eq!(show(&tidied), printed);
    }

    #[test]
    fn fractions_over_a_common_denominator() {
        // Two rigidly coupled masses: m2*F0/m1/(1 + m2/m1).
        check(
            s(1) * s(2) / s(0) / (Expr::one() + s(1) / s(0)),
            "m2*F0/(m1 + m2)",
        );
        // A transfer function's coefficient: 1/R1/Ca − Cb/R1/Ca²/(1 + Cb/Ca).
        let a = Expr::one() / s(3) / s(4);
        let b = s(5) / s(3) / Expr::pow(s(4), Expr::Num(2.0)) / (Expr::one() + s(5) / s(4));
        check(a - b, "1/R1/(Ca + Cb)");
    }
}
