//! Numeric programs for the solver: right-hand sides and their analytic Jacobian with
//! every parameter folded in, reading states from `y` and time from one slot.

use crate::symbolic::{diff, simplify, Expr, Sym};

/// `der(y) = f(t, y)` and `∂f/∂y`, ready to evaluate.
#[derive(Clone, Debug)]
pub struct OdeProgram {
    pub n: usize,
    rhs: Vec<Expr>,
    /// Non-zero Jacobian entries (row, column, expression).
    jacobian: Vec<(usize, usize, Expr)>,
    /// `[y_0 … y_{n-1}, t]`, reused between calls.
    slots: Vec<f64>,
}

impl OdeProgram {
    /// `rhs` over the model's symbols; `values` gives every constant symbol its value,
    /// `states` are the symbols of `y` in order and `time` the symbol of time.
    pub fn new(rhs: &[Expr], values: &[f64], states: &[Sym], time: Sym) -> OdeProgram {
        let n = states.len();
        let slot_of = |s: Sym| -> Option<Expr> {
            if s == time {
                return Some(Expr::Sym(Sym(n as u32)));
            }
            if let Some(i) = states.iter().position(|x| *x == s) {
                return Some(Expr::Sym(Sym(i as u32)));
            }
            values
                .get(s.0 as usize)
                .filter(|v| !v.is_nan())
                .map(|v| Expr::Num(*v))
        };
        let rhs: Vec<Expr> = rhs
            .iter()
            .map(|r| simplify(&r.substitute(&slot_of)))
            .collect();
        let mut jacobian = Vec::new();
        for (i, r) in rhs.iter().enumerate() {
            for j in 0..n {
                let s = Sym(j as u32);
                if r.depends_on(s) {
                    let d = diff(r, s);
                    if !d.is_zero() {
                        jacobian.push((i, j, d));
                    }
                }
            }
        }
        OdeProgram {
            n,
            rhs,
            jacobian,
            slots: vec![0.0; n + 1],
        }
    }

    fn load(&mut self, t: f64, y: &[f64]) {
        self.slots[..self.n].copy_from_slice(y);
        self.slots[self.n] = t;
    }

    /// Writes `f(t, y)` into `out`; returns the first component that is not finite.
    pub fn rhs(&mut self, t: f64, y: &[f64], out: &mut [f64]) -> Option<usize> {
        self.load(t, y);
        let mut bad = None;
        for (i, (o, r)) in out.iter_mut().zip(&self.rhs).enumerate() {
            *o = r.eval(&self.slots);
            if !o.is_finite() && bad.is_none() {
                bad = Some(i);
            }
        }
        bad
    }

    /// Calls `set(row, column, value)` for every structurally non-zero Jacobian entry.
    pub fn jacobian(&mut self, t: f64, y: &[f64], mut set: impl FnMut(usize, usize, f64)) {
        self.load(t, y);
        for (i, j, e) in &self.jacobian {
            set(*i, *j, e.eval(&self.slots));
        }
    }
}
