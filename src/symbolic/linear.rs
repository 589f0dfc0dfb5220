//! Symbolic solution of linear systems by sparse Gaussian elimination on expressions: the
//! pivot is always the shortest equation left (Markowitz's rule), so that a ladder or a
//! tree of resistors is eliminated from its ends inwards with no fill-in, in time that
//! grows with the system's size, not its cube.

use super::diff::diff;
use super::expr::{Expr, Sym};
use super::simplify::{simplify, simplify_substituted};
use std::collections::{BTreeMap, BTreeSet};

/// Why a system could not be solved.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unsolvable {
    /// Some equation is not linear in the unknowns.
    Nonlinear,
    /// The equations do not determine the unknowns.
    Singular,
    /// The solution's expressions grow past 20,000 nodes: symbolic coefficients
    /// that elimination multiplies out. Solve such a system numerically.
    TooLarge,
}

/// The largest expression (in nodes) a coefficient or solution may grow to.
pub const MAX_TERM_SIZE: usize = 20_000;
/// Solutions from this size on are shared by the others that use them, not copied in.
const SHARED_FROM: usize = 64;

/// A coefficient as elimination builds it: what eliminations add to it is gathered and
/// simplified once, when it is used, so that a row that takes a term from each of n
/// eliminations (n resistors in parallel) costs n, not n². Numbers add at once.
#[derive(Clone)]
struct Coefficient {
    value: Expr,
    pending: Vec<Expr>,
}

impl Coefficient {
    fn new(value: Expr) -> Coefficient {
        Coefficient {
            value,
            pending: Vec::new(),
        }
    }

    fn add(&mut self, delta: Expr) {
        match (&self.value, delta.as_num(), self.pending.is_empty()) {
            (Expr::Num(v), Some(d), true) => self.value = Expr::Num(v + d),
            _ => self.pending.push(delta),
        }
    }

    /// The value, simplified; an error when it has grown past the budget.
    fn get(&mut self) -> Result<&Expr, Unsolvable> {
        if !self.pending.is_empty() {
            let mut terms = std::mem::take(&mut self.pending);
            terms.push(self.value.clone());
            self.value = simplify(&Expr::add(terms));
            if exceeds(&self.value, MAX_TERM_SIZE) {
                return Err(Unsolvable::TooLarge);
            }
        }
        Ok(&self.value)
    }
}

/// One equation `Σ coefficient·u = rhs`, by the unknowns' indices.
struct Row {
    coefficients: BTreeMap<usize, Coefficient>,
    rhs: Coefficient,
}

/// Solves `equations[i] = 0` for `unknowns`, when every equation is linear in them (its
/// coefficients may be any expressions in other symbols).
pub fn solve_linear_system(unknowns: &[Sym], equations: &[Expr]) -> Result<Vec<Expr>, Unsolvable> {
    let k = unknowns.len();
    if equations.len() != k {
        return Err(Unsolvable::Singular);
    }
    let index: BTreeMap<Sym, usize> = unknowns.iter().enumerate().map(|(i, s)| (*s, i)).collect();
    let zero_all = |e: &Expr| simplify_substituted(e, &|s| index.contains_key(&s).then(Expr::zero));
    let mut rows: Vec<Option<Row>> = Vec::with_capacity(k);
    // Which rows each unknown may appear in (a gathered coefficient may turn out 0).
    let mut appears: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); k];
    for (r, eq) in equations.iter().enumerate() {
        // Differentiated term by term, each for the unknowns it uses: a junction's sum of
        // n flows costs n, not n² (differentiating the whole sum for each of them).
        let mut terms = Vec::new();
        sum_terms(eq, None, &mut terms);
        let mut parts: BTreeMap<usize, Vec<Expr>> = BTreeMap::new();
        for term in &terms {
            let mut used = BTreeSet::new();
            term.for_each_sym(&mut |s| {
                if let Some(&i) = index.get(&s) {
                    used.insert(i);
                }
            });
            for i in used {
                parts.entry(i).or_default().push(diff(term, unknowns[i]));
            }
        }
        let mut coefficients = BTreeMap::new();
        for (i, part) in parts {
            let a = simplify(&Expr::add(part));
            if a.is_zero() {
                continue;
            }
            if a.symbols().iter().any(|s| index.contains_key(s)) {
                return Err(Unsolvable::Nonlinear);
            }
            appears[i].insert(r);
            coefficients.insert(i, Coefficient::new(a));
        }
        rows.push(Some(Row {
            coefficients,
            rhs: Coefficient::new(simplify(&-zero_all(eq))),
        }));
    }
    // Rows by length, the shortest first; stale entries are skipped.
    let mut queue: BTreeSet<(usize, usize)> = rows
        .iter()
        .enumerate()
        .filter_map(|(r, row)| row.as_ref().map(|row| (row.coefficients.len(), r)))
        .collect();
    // (pivot unknown, its row), in the order eliminated.
    let mut eliminated: Vec<(usize, Row)> = Vec::with_capacity(k);
    while let Some((len, p)) = queue.pop_first() {
        let Some(row) = rows[p].as_mut() else {
            continue;
        };
        if row.coefficients.len() != len {
            continue;
        }
        // Gathered coefficients that came to 0 leave the row: it is queued again shorter.
        let mut zeros = Vec::new();
        for (&i, c) in row.coefficients.iter_mut() {
            if c.get()?.is_zero() {
                zeros.push(i);
            }
        }
        if !zeros.is_empty() {
            for i in zeros {
                row.coefficients.remove(&i);
                appears[i].remove(&p);
            }
            queue.insert((row.coefficients.len(), p));
            continue;
        }
        // Of the row's unknowns, the one in the fewest other rows; a numeric coefficient
        // is preferred, as it cannot vanish for some parameter values.
        let Some(&j) = row
            .coefficients
            .iter()
            .min_by_key(|(i, a)| (a.value.as_num().is_none(), appears[**i].len()))
            .map(|(i, _)| i)
        else {
            return Err(Unsolvable::Singular);
        };
        let Some(mut pivot) = rows[p].take() else {
            continue;
        };
        pivot.rhs.get()?;
        let a = pivot.coefficients[&j].value.clone();
        for &i in pivot.coefficients.keys() {
            appears[i].remove(&p);
        }
        let others: Vec<usize> = appears[j].iter().copied().collect();
        for r in others {
            // Only live rows are listed; one that is not is skipped, never a panic.
            let Some(row) = rows[r].as_mut() else {
                continue;
            };
            let Some(mut c) = row.coefficients.remove(&j) else {
                continue;
            };
            appears[j].remove(&r);
            let factor = simplify(&(c.get()?.clone() / a.clone()));
            for (&i, coefficient) in &pivot.coefficients {
                if i == j {
                    continue;
                }
                let delta = match (factor.as_num(), coefficient.value.as_num()) {
                    (Some(f), Some(v)) => Expr::Num(-f * v),
                    _ => -(factor.clone() * coefficient.value.clone()),
                };
                appears[i].insert(r);
                row.coefficients
                    .entry(i)
                    .or_insert_with(|| Coefficient::new(Expr::zero()))
                    .add(delta);
            }
            row.rhs.add(-(factor * pivot.rhs.value.clone()));
            queue.insert((row.coefficients.len(), r));
        }
        eliminated.push((j, pivot));
    }
    if eliminated.len() < k {
        return Err(Unsolvable::Singular);
    }
    // Back-substitution, the last eliminated first: its row holds only itself. A large
    // value found already enters the others as a stand-in symbol, replaced after they are
    // simplified, so that it is shared rather than simplified again for each of them
    // (n resistors in parallel share one effort of n terms).
    let stand_in = |i: usize| Sym(u32::MAX - i as u32);
    let mut solution: Vec<Option<Expr>> = vec![None; k];
    for (j, row) in eliminated.into_iter().rev() {
        let mut rest = row.rhs.value;
        let mut a = Expr::one();
        let mut shared = Vec::new();
        for (i, coefficient) in row.coefficients {
            if i == j {
                a = coefficient.value;
                continue;
            }
            let value = solution[i].as_ref().ok_or(Unsolvable::Singular)?;
            let value = if exceeds(value, SHARED_FROM) {
                shared.push(i);
                Expr::Sym(stand_in(i))
            } else {
                value.clone()
            };
            rest = rest - coefficient.value * value;
        }
        let value = simplify(&(rest / a));
        if exceeds(&value, MAX_TERM_SIZE) {
            return Err(Unsolvable::TooLarge);
        }
        let value = if shared.is_empty() {
            value
        } else {
            value.substitute(&|s| {
                shared
                    .iter()
                    .find(|&&i| stand_in(i) == s)
                    .and_then(|&i| solution[i].clone())
            })
        };
        solution[j] = Some(value);
    }
    solution
        .into_iter()
        .map(|v| v.ok_or(Unsolvable::Singular))
        .collect()
}

/// The terms of a sum, nested sums and numeric multiples of sums opened (`u − (a + b)`
/// is `u − a − b`), each times `scale`.
fn sum_terms(e: &Expr, scale: Option<f64>, out: &mut Vec<Expr>) {
    let scaled = |t: &Expr| match scale {
        Some(c) => Expr::mul(vec![Expr::Num(c), t.clone()]),
        None => t.clone(),
    };
    match e {
        Expr::Add(ts) => ts.iter().for_each(|t| sum_terms(t, scale, out)),
        Expr::Mul(fs) => match (&fs[..], scale) {
            ([Expr::Num(c), inner @ Expr::Add(_)], s) => {
                sum_terms(inner, Some(c * s.unwrap_or(1.0)), out)
            }
            _ => out.push(scaled(e)),
        },
        _ => out.push(scaled(e)),
    }
}

/// Whether `e` has more than `limit` nodes (shared ones counted each time they are
/// reached, as printing and compiling reach them), counting no further than that.
pub fn exceeds(e: &Expr, limit: usize) -> bool {
    fn count(e: &Expr, left: &mut usize) -> bool {
        if *left == 0 {
            return true;
        }
        *left -= 1;
        let mut over = false;
        e.for_each_child(&mut |c| over = over || count(c, left));
        over
    }
    let mut left = limit;
    count(e, &mut left)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    #[test]
    fn solves_a_symbolic_two_by_two_system() {
        // x + y = a, x - b*y = 0  =>  y = a/(1 + b), x = a*b/(1 + b)
        let (x, y, a, b) = (Sym(0), Sym(1), s(2), s(3));
        let eqs = [s(0) + s(1) - a.clone(), s(0) - b.clone() * s(1)];
        let sol = solve_linear_system(&[x, y], &eqs).expect("linear");
        for (av, bv) in [(2.0, 3.0), (-1.5, 0.25)] {
            let values = [0.0, 0.0, av, bv];
            assert!((sol[1].eval(&values) - av / (1.0 + bv)).abs() < 1e-12);
            assert!((sol[0].eval(&values) - av * bv / (1.0 + bv)).abs() < 1e-12);
        }
    }

    /// A tridiagonal system of 2,000 unknowns (u_{i-1} − 3u_i + u_{i+1} = −1, u at both
    /// ends 0) solves in a moment and matches the numeric solution.
    #[test]
    fn a_long_sparse_system_solves_without_fill_in() {
        let k = 2000u32;
        let u = |i: u32| s(i);
        let eqs: Vec<Expr> = (0..k)
            .map(|i| {
                let mut e = Expr::Num(-3.0) * u(i) + Expr::Num(1.0);
                if i > 0 {
                    e = e + u(i - 1);
                }
                if i + 1 < k {
                    e = e + u(i + 1);
                }
                e
            })
            .collect();
        let unknowns: Vec<Sym> = (0..k).map(Sym).collect();
        let sol = solve_linear_system(&unknowns, &eqs).expect("solves");
        // Far from the ends the solution is the fixed point u = 1.
        let middle = sol[1000].as_num().expect("a number");
        assert!((middle - 1.0).abs() < 1e-12, "{middle}");
        for (i, e) in eqs.iter().enumerate().step_by(97) {
            let values: Vec<f64> = sol.iter().map(|v| v.as_num().expect("number")).collect();
            assert!(e.eval(&values).abs() < 1e-9, "equation {i}");
        }
    }

    #[test]
    fn nonlinear_and_singular_systems_are_refused() {
        let (x, y) = (Sym(0), Sym(1));
        assert_eq!(
            solve_linear_system(&[x], &[s(0) * s(0) - s(2)]),
            Err(Unsolvable::Nonlinear)
        );
        assert_eq!(
            solve_linear_system(&[x, y], &[s(0) + s(1), s(0) + s(1) - s(2)]),
            Err(Unsolvable::Singular)
        );
    }
}
