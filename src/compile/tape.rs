//! A straight-line register program compiled from expressions: every distinct
//! subexpression is computed once (shared across all the expressions of one tape),
//! constants are folded, and evaluation writes into registers allocated at compile time,
//! so a solver callback allocates nothing.

use super::schedule::{Schedule, Step, Terms};
use crate::symbolic::{CmpOp, Expr, Func, Table};
use rustc_hash::FxHashMap as HashMap;
use std::ops::Range;
use std::rc::Rc;
use std::sync::Arc;

/// A register index.
pub(super) type Reg = u32;

/// One instruction over operands `R`: registers in a tape (it writes the register after
/// the previous instruction's), values while building, numbers when evaluated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Op<R> {
    Add(R, R),
    Sub(R, R),
    Mul(R, R),
    Div(R, R),
    Neg(R),
    Powi(R, i32),
    Powf(R, R),
    Call1(Func, R),
    Call2(Func, R, R),
    Cmp(CmpOp, R, R),
    And(R, R),
    Or(R, R),
    Not(R),
    /// `if c then a else b`: both sides are computed, one is taken.
    Select(R, R, R),
    /// Interpolation in table `.0` of the tape.
    Table(u32, R),
}

/// A compiled list of expressions over input slots `0..inputs`. Some inputs may be
/// parameters, which change only between runs: the instructions that depend on nothing
/// else form a prologue, run when the parameters are set, not at every evaluation.
#[derive(Clone, Debug)]
pub struct Tape {
    /// `[inputs | constants | one per instruction]`.
    pub(super) registers: Vec<f64>,
    pub(super) inputs: usize,
    /// The prologue first, then the instructions run at every evaluation; instruction
    /// `k` writes register `first + k`.
    pub(super) code: Vec<Op<Reg>>,
    prologue: usize,
    pub(super) tables: Vec<Arc<Table>>,
    /// The register holding each expression's value.
    pub(super) results: Vec<Reg>,
    /// The input slots that are parameters.
    parameters: Range<usize>,
    /// What runs at every evaluation, specialised to the parameters' values (a product
    /// with a parameter that is 1 is its other factor, sums of terms scaled by known
    /// values are one step).
    run_code: Schedule,
    /// The registers `run_code` reads and writes, numbered afresh so that they lie
    /// together: `[inputs | the fixed values it reads | its steps' | one per result]`.
    run_registers: Vec<f64>,
    run_results: Vec<Reg>,
    /// The results that are not in their own place of the results' block (an input, a
    /// fixed value, a value a step reads or that is given twice), each copied on its own.
    scattered: Vec<usize>,
    /// Where the results' block starts in `run_registers`.
    block: usize,
}

/// The most terms one linear combination takes: past it, the sum is left in steps.
const MAX_TERMS: usize = 32;

impl Tape {
    /// Compiles `exprs`, whose symbols `Sym(i)` are input slot `i` (`i < inputs`).
    pub fn new(exprs: &[Expr], inputs: usize) -> Tape {
        Tape::with_parameters(exprs, inputs, 0..0, &vec![0.0; inputs])
    }

    /// The same, with the input slots in `parameters` set only by
    /// [`Tape::set_parameters`], specialised to their values in `values` (one per input
    /// slot; only the parameters' are read).
    pub fn with_parameters(
        exprs: &[Expr],
        inputs: usize,
        parameters: Range<usize>,
        values: &[f64],
    ) -> Tape {
        let mut b = Builder {
            inputs,
            constants: Vec::new(),
            constant_of: HashMap::default(),
            code: Vec::new(),
            op_of: HashMap::default(),
            tables: Vec::new(),
        };
        let results: Vec<Value> = exprs.iter().map(|e| b.expr(e)).collect();
        // Which instructions depend on parameters and constants alone: operands come
        // before their instruction, so one pass in order decides.
        let mut fixed = vec![false; b.code.len()];
        for (k, op) in b.code.iter().enumerate() {
            let mut all = true;
            op.map(|v| {
                all &= match v {
                    Value::Input(i) => parameters.contains(&(i as usize)),
                    Value::Const(_) => true,
                    Value::Temp(t) => fixed[t as usize],
                }
            });
            fixed[k] = all;
        }
        // The prologue first, each part in its order: a valid order still.
        let order: Vec<usize> = (0..b.code.len())
            .filter(|&k| fixed[k])
            .chain((0..b.code.len()).filter(|&k| !fixed[k]))
            .collect();
        let mut position = vec![0 as Reg; b.code.len()];
        for (new, &old) in order.iter().enumerate() {
            position[old] = new as Reg;
        }
        // Registers: inputs, then constants, then instructions; renumber to that layout.
        let first_constant = inputs as Reg;
        let first_temp = first_constant + b.constants.len() as Reg;
        let reg = |v: Value| match v {
            Value::Input(i) => i,
            Value::Const(k) => first_constant + k,
            Value::Temp(k) => first_temp + position[k as usize],
        };
        let code: Vec<Op<Reg>> = order.iter().map(|&k| b.code[k].map(reg)).collect();
        let mut registers = vec![0.0; inputs];
        registers.extend(&b.constants);
        registers.resize(first_temp as usize + code.len(), 0.0);
        let mut tape = Tape {
            registers,
            inputs,
            code,
            prologue: fixed.iter().filter(|f| **f).count(),
            tables: b.tables.iter().map(|t| Arc::new((**t).clone())).collect(),
            results: results.into_iter().map(reg).collect(),
            parameters,
            run_code: Schedule::default(),
            run_registers: Vec::new(),
            run_results: Vec::new(),
            scattered: Vec::new(),
            block: 0,
        };
        tape.set_parameters(values);
        tape
    }

    /// Runs the prologue on the parameters in `inputs`, and specialises the rest to
    /// their values.
    pub fn set_parameters(&mut self, inputs: &[f64]) {
        self.registers[..self.inputs].copy_from_slice(&inputs[..self.inputs]);
        let first = self.first_temp();
        let r = &mut self.registers;
        for (k, op) in self.code[..self.prologue].iter().enumerate() {
            let v = op.eval(|i| r[i as usize], &self.tables);
            r[first + k] = v;
        }
        // A register's value when the parameters fix it: parameters, constants, the
        // prologue's results.
        let known = |x: Reg| {
            let x = x as usize;
            let fixed = if x < self.inputs {
                self.parameters.contains(&x)
            } else {
                x < first + self.prologue
            };
            fixed.then(|| self.registers[x])
        };
        let mut alias: Vec<Reg> = (0..self.registers.len() as Reg).collect();
        let mut code: Vec<(Reg, Op<Reg>)> = Vec::new();
        for (k, op) in self.code.iter().enumerate().skip(self.prologue) {
            let dest = (first + k) as Reg;
            let op = op.map(|x| alias[x as usize]);
            let same = match op {
                Op::Mul(a, b) if known(b) == Some(1.0) => Some(a),
                Op::Mul(a, b) if known(a) == Some(1.0) => Some(b),
                Op::Div(a, b) if known(b) == Some(1.0) => Some(a),
                Op::Add(a, b) if known(b) == Some(0.0) => Some(a),
                Op::Add(a, b) if known(a) == Some(0.0) => Some(b),
                Op::Sub(a, b) if known(b) == Some(0.0) => Some(a),
                _ => None,
            };
            match same {
                Some(x) => alias[dest as usize] = x,
                None => code.push((dest, op)),
            }
        }
        let results: Vec<Reg> = self.results.iter().map(|&x| alias[x as usize]).collect();
        let registers = self.registers.len();
        let (mut steps, mut terms) = combine(&code, &results, registers, known);
        // Each result a step computes and no step reads is written in its place of a
        // block at the end, so that the results are read out in one copy, or written
        // straight into the output (see `run_state_into`).
        const NONE: Reg = Reg::MAX;
        let mut result_of = vec![NONE; registers];
        steps
            .iter()
            .for_each(|&(dest, _)| result_of[dest as usize] = 0);
        let mut read = vec![false; registers];
        for (_, step) in &steps {
            match *step {
                Step::Op(op) => {
                    op.map(|x| read[x as usize] = true);
                }
                Step::Lin(a, b) => terms[a as usize..b as usize]
                    .iter()
                    .for_each(|&(_, x)| read[x as usize] = true),
            }
        }
        // A result given twice is read twice: it is a temporary too.
        let mut given = vec![false; registers];
        for &x in &results {
            read[x as usize] |= given[x as usize];
            given[x as usize] = true;
        }
        self.scattered.clear();
        for (k, &x) in results.iter().enumerate() {
            if result_of[x as usize] == 0 && !read[x as usize] {
                result_of[x as usize] = k as Reg + 1;
            } else {
                self.scattered.push(k);
            }
        }
        // The rest in the order the steps first touch them, after the inputs.
        let mut place = vec![NONE; registers];
        let mut file = self.registers[..self.inputs].to_vec();
        (0..self.inputs).for_each(|i| place[i] = i as Reg);
        let mut visit = |x: Reg| {
            let x = x as usize;
            if place[x] == NONE && matches!(result_of[x], 0 | NONE) {
                place[x] = file.len() as Reg;
                file.push(self.registers[x]);
            }
        };
        for (dest, step) in &steps {
            match step {
                Step::Op(op) => {
                    op.map(&mut visit);
                }
                Step::Lin(a, b) => terms[*a as usize..*b as usize]
                    .iter()
                    .for_each(|&(_, x)| visit(x)),
            }
            visit(*dest);
        }
        results.iter().for_each(|&x| visit(x));
        let block = file.len();
        self.block = block;
        for (x, &k) in result_of.iter().enumerate() {
            if !matches!(k, 0 | NONE) {
                place[x] = (block + k as usize - 1) as Reg;
            }
        }
        // A power of two, so that the schedule's loops check no bounds (see `Masked`).
        file.resize((block + results.len()).next_power_of_two(), 0.0);
        let moved = |x: Reg| place[x as usize];
        for (dest, step) in &mut steps {
            *dest = moved(*dest);
            if let Step::Op(op) = step {
                *op = op.map(moved);
            }
        }
        terms.iter_mut().for_each(|(_, x)| *x = moved(*x));
        self.run_results = results.into_iter().map(moved).collect();
        self.run_code = Schedule::new(&steps, terms, file.len(), block as Reg);
        self.run_registers = file;
    }

    /// The first register written by an instruction.
    pub(super) fn first_temp(&self) -> usize {
        self.registers.len() - self.code.len()
    }

    pub fn len(&self) -> usize {
        self.results.len()
    }

    pub fn is_empty(&self) -> bool {
        self.results.is_empty()
    }

    /// Instructions executed per evaluation.
    pub fn instructions(&self) -> usize {
        self.run_code.len()
    }

    /// Runs the program on `inputs` (its parameters as last set); read the results with
    /// [`Tape::result`].
    pub fn run(&mut self, inputs: &[f64]) {
        // A tape of nothing (a model without stops, events or limits) has nothing to read.
        if self.results.is_empty() {
            return;
        }
        // The parameters' registers hold the values last set: the code is specialised to
        // them, so copying them again at every evaluation would change nothing.
        let (p, n) = (self.parameters.clone(), self.inputs);
        let r = &mut self.run_registers;
        r[..p.start].copy_from_slice(&inputs[..p.start]);
        r[p.end..n].copy_from_slice(&inputs[p.end..n]);
        self.run_code.run(r, &self.tables);
    }

    /// Expression `k`'s value from the last [`Tape::run`].
    pub fn result(&self, k: usize) -> f64 {
        self.run_registers[self.run_results[k] as usize]
    }

    /// Runs the program and writes every result into `out`; returns the first that is
    /// not finite.
    pub fn run_into(&mut self, inputs: &[f64], out: &mut [f64]) -> Option<usize> {
        self.run(inputs);
        self.results_into(out)
    }

    /// [`Tape::run_into`] with the first inputs given apart: the state `y` in slots
    /// `0..y.len()` and `t` in the next, the rest from `inputs` (whose first slots are not
    /// read). The results no step reads are written straight into `out`, so
    /// [`Tape::result`] reads what [`Tape::run`] left, not this.
    pub fn run_state_into(
        &mut self,
        y: &[f64],
        t: f64,
        inputs: &[f64],
        out: &mut [f64],
    ) -> Option<usize> {
        let (p, n, w) = (self.parameters.clone(), self.inputs, y.len());
        let r = &mut self.run_registers;
        r[..w].copy_from_slice(y);
        r[w] = t;
        // What is neither the state, the time nor a parameter: the modes.
        let after = (w + 1).max(p.end);
        if p.start > w + 1 {
            r[w + 1..p.start].copy_from_slice(&inputs[w + 1..p.start]);
        }
        r[after..n].copy_from_slice(&inputs[after..n]);
        let Some(out) = out.get_mut(..self.run_results.len()) else {
            self.run_code.run(r, &self.tables);
            return self.results_into(out);
        };
        self.run_code.run_into(r, out, &self.tables);
        self.scattered_into(out)
    }

    /// Copies the results of the last run into `out`; returns the first that is not
    /// finite.
    fn results_into(&self, out: &mut [f64]) -> Option<usize> {
        let r = &self.run_registers;
        let k = self.run_results.len().min(out.len());
        let out = &mut out[..k];
        out.copy_from_slice(&r[self.block..self.block + k]);
        self.scattered_into(out)
    }

    /// Copies the results that are not in their place of the block into `out`, whose
    /// others are there; returns the first result that is not finite.
    fn scattered_into(&self, out: &mut [f64]) -> Option<usize> {
        let k = out.len();
        for &i in self.scattered.iter().take_while(|&&i| i < k) {
            out[i] = self.run_registers[self.run_results[i] as usize];
        }
        // A value times zero is zero when it is finite and NaN otherwise: summed in four
        // lanes the compiler vectorises, one test for all; the search only when something
        // is not finite.
        let (fours, rest) = out.as_chunks::<4>();
        let mut lanes = [0.0f64; 4];
        for four in fours {
            for (lane, v) in lanes.iter_mut().zip(four) {
                *lane += v * 0.0;
            }
        }
        let all = rest
            .iter()
            .fold(lanes.iter().sum::<f64>(), |a, v| a + v * 0.0);
        if !all.is_nan() {
            return None;
        }
        out.iter().position(|v| !v.is_finite())
    }
}

/// Sums, differences and products by known values folded into linear combinations
/// (`k*x1 + b*x2/m - k*x3` is one step of three terms, not six instructions): each sum
/// takes in the terms of the linear steps it uses that nothing else uses, and of every
/// known multiple of one register. What is taken in everywhere it is used is not run.
fn combine(
    code: &[(Reg, Op<Reg>)],
    results: &[Reg],
    registers: usize,
    known: impl Fn(Reg) -> Option<f64>,
) -> (Vec<(Reg, Step)>, Terms) {
    let mut uses = vec![0u32; registers];
    for (_, op) in code {
        op.map(|x| uses[x as usize] += 1);
    }
    results.iter().for_each(|&x| uses[x as usize] += 1);
    let mut form: Vec<Option<Terms>> = vec![None; registers];
    let inlined = |x: Reg, form: &[Option<Terms>]| {
        form[x as usize]
            .as_ref()
            .filter(|f| uses[x as usize] == 1 || f.len() == 1)
            .is_some()
    };
    let scaled = |c: f64, x: Reg, form: &[Option<Terms>]| -> Terms {
        match &form[x as usize] {
            Some(f) if inlined(x, form) => f.iter().map(|&(d, y)| (c * d, y)).collect(),
            _ => vec![(c, x)],
        }
    };
    for &(dest, op) in code {
        let terms = match op {
            Op::Add(a, b) => Some([scaled(1.0, a, &form), scaled(1.0, b, &form)].concat()),
            Op::Sub(a, b) => Some([scaled(1.0, a, &form), scaled(-1.0, b, &form)].concat()),
            Op::Neg(a) => Some(scaled(-1.0, a, &form)),
            Op::Mul(a, b) => match (known(a), known(b)) {
                (Some(c), _) if c.is_finite() => Some(scaled(c, b, &form)),
                (_, Some(c)) if c.is_finite() => Some(scaled(c, a, &form)),
                _ => None,
            },
            // A quotient by a known value is a product by its reciprocal (within an ulp).
            Op::Div(a, b) => match known(b) {
                Some(c) if c.is_finite() && c != 0.0 => Some(scaled(1.0 / c, a, &form)),
                _ => None,
            },
            _ => None,
        };
        form[dest as usize] = terms.filter(|t| t.len() <= MAX_TERMS);
    }
    // A register is run when something reads it as a register: a result, an instruction
    // that is not linear, or a sum that could not take in its terms.
    let mut needed = vec![false; registers];
    results.iter().for_each(|&x| needed[x as usize] = true);
    for &(dest, op) in code {
        let linear = form[dest as usize].is_some();
        op.map(|x| {
            if !(linear && inlined(x, &form)) {
                needed[x as usize] = true;
            }
        });
    }
    let takes_in = |op: Op<Reg>, form: &[Option<Terms>]| {
        let mut any = false;
        op.map(|x| any |= inlined(x, form));
        any
    };
    let mut steps = Vec::new();
    let mut terms = Vec::new();
    for &(dest, op) in code {
        match &form[dest as usize] {
            None => steps.push((dest, Step::Op(op))),
            Some(_) if !needed[dest as usize] => {}
            // Nothing taken in: the instruction itself is as fast.
            Some(_) if !takes_in(op, &form) => steps.push((dest, Step::Op(op))),
            Some(f) => {
                let start = terms.len() as u32;
                terms.extend_from_slice(f);
                steps.push((dest, Step::Lin(start, terms.len() as u32)));
            }
        }
    }
    (steps, terms)
}

impl<R: Copy> Op<R> {
    /// The same instruction over `f` of each operand.
    pub(super) fn map<S>(self, mut f: impl FnMut(R) -> S) -> Op<S> {
        match self {
            Op::Add(a, b) => Op::Add(f(a), f(b)),
            Op::Sub(a, b) => Op::Sub(f(a), f(b)),
            Op::Mul(a, b) => Op::Mul(f(a), f(b)),
            Op::Div(a, b) => Op::Div(f(a), f(b)),
            Op::Neg(a) => Op::Neg(f(a)),
            Op::Powi(a, e) => Op::Powi(f(a), e),
            Op::Powf(a, b) => Op::Powf(f(a), f(b)),
            Op::Call1(func, a) => Op::Call1(func, f(a)),
            Op::Call2(func, a, b) => Op::Call2(func, f(a), f(b)),
            Op::Cmp(c, a, b) => Op::Cmp(c, f(a), f(b)),
            Op::And(a, b) => Op::And(f(a), f(b)),
            Op::Or(a, b) => Op::Or(f(a), f(b)),
            Op::Not(a) => Op::Not(f(a)),
            Op::Select(c, a, b) => Op::Select(f(c), f(a), f(b)),
            Op::Table(t, a) => Op::Table(t, f(a)),
        }
    }
}

impl<R: Copy> Op<R> {
    /// The instruction's result, with `x` giving each operand's value: the one definition
    /// of what each instruction does, for running a tape and for folding constants.
    #[inline(always)]
    pub(super) fn eval<T: AsRef<Table>>(self, x: impl Fn(R) -> f64, tables: &[T]) -> f64 {
        let truth = |b: bool| if b { 1.0 } else { 0.0 };
        match self {
            Op::Add(a, b) => x(a) + x(b),
            Op::Sub(a, b) => x(a) - x(b),
            Op::Mul(a, b) => x(a) * x(b),
            Op::Div(a, b) => x(a) / x(b),
            Op::Neg(a) => -x(a),
            Op::Powi(a, e) => x(a).powi(e),
            Op::Powf(a, b) => x(a).powf(x(b)),
            Op::Call1(f, a) => f.apply(&[x(a)]),
            Op::Call2(f, a, b) => f.apply(&[x(a), x(b)]),
            Op::Cmp(c, a, b) => truth(c.holds(x(a), x(b))),
            Op::And(a, b) => truth(x(a) != 0.0 && x(b) != 0.0),
            Op::Or(a, b) => truth(x(a) != 0.0 || x(b) != 0.0),
            Op::Not(a) => truth(x(a) == 0.0),
            Op::Select(c, a, b) => {
                if x(c) != 0.0 {
                    x(a)
                } else {
                    x(b)
                }
            }
            Op::Table(t, a) => tables[t as usize].as_ref().at(x(a)),
        }
    }
}

/// A value while building: an input slot, a constant or an instruction's result.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
enum Value {
    Input(u32),
    Const(u32),
    Temp(u32),
}

struct Builder {
    inputs: usize,
    constants: Vec<f64>,
    constant_of: HashMap<u64, u32>,
    code: Vec<Op<Value>>,
    /// Hash-consing: an instruction already emitted gives its value again.
    op_of: HashMap<Op<Value>, u32>,
    tables: Vec<Rc<Table>>,
}

impl Builder {
    fn constant(&mut self, v: f64) -> Value {
        let next = self.constants.len() as u32;
        let k = *self.constant_of.entry(v.to_bits()).or_insert(next);
        if k == next {
            self.constants.push(v);
        }
        Value::Const(k)
    }

    fn value_of_constant(&self, v: Value) -> Option<f64> {
        match v {
            Value::Const(k) => Some(self.constants[k as usize]),
            _ => None,
        }
    }

    /// Emits `op` unless it is already there or all its operands are constant.
    fn emit(&mut self, op: Op<Value>) -> Value {
        let mut constant = true;
        op.map(|v| constant &= matches!(v, Value::Const(_)));
        if constant {
            let v = op.eval(
                |v| self.value_of_constant(v).unwrap_or(f64::NAN),
                &self.tables,
            );
            // A NaN is left to run time, where the solver reports it.
            if v.is_finite() {
                return self.constant(v);
            }
        }
        let next = self.code.len() as u32;
        let k = *self.op_of.entry(op).or_insert(next);
        if k == next {
            self.code.push(op);
        }
        Value::Temp(k)
    }

    fn binary(
        &mut self,
        make: fn(Value, Value) -> Op<Value>,
        a: Value,
        b: Value,
        commutes: bool,
    ) -> Value {
        let (a, b) = if commutes && b < a { (b, a) } else { (a, b) };
        self.emit(make(a, b))
    }

    fn expr(&mut self, e: &Expr) -> Value {
        match e {
            Expr::Num(v) => self.constant(*v),
            Expr::Sym(s) if (s.0 as usize) < self.inputs => Value::Input(s.0),
            // A symbol without a slot is a bug upstream; NaN reports it through the solver.
            Expr::Sym(_) => self.constant(f64::NAN),
            Expr::Add(terms) => self.sum(terms),
            Expr::Mul(factors) => self.product(factors),
            Expr::Pow(b, x) => {
                let base = self.expr(b);
                match x.as_num() {
                    Some(p) => self.power(base, p),
                    None => {
                        let x = self.expr(x);
                        self.binary(Op::Powf, base, x, false)
                    }
                }
            }
            Expr::Call(f, args) => {
                let a: Vec<Value> = args.iter().map(|x| self.expr(x)).collect();
                match a[..] {
                    [x] => self.emit(Op::Call1(*f, x)),
                    [x, y] => self.emit(Op::Call2(*f, x, y)),
                    _ => self.constant(f64::NAN),
                }
            }
            Expr::Cmp(op, a, b) => {
                let (a, b) = (self.expr(a), self.expr(b));
                self.emit(Op::Cmp(*op, a, b))
            }
            Expr::And(xs) => self.chain(xs, Op::And, 1.0),
            Expr::Or(xs) => self.chain(xs, Op::Or, 0.0),
            Expr::Not(x) => {
                let x = self.expr(x);
                self.emit(Op::Not(x))
            }
            Expr::If(c, a, b) => {
                let c = self.expr(c);
                if let Some(cv) = self.value_of_constant(c) {
                    return self.expr(if cv != 0.0 { a } else { b });
                }
                let (a, b) = (self.expr(a), self.expr(b));
                if a == b {
                    return a;
                }
                self.emit(Op::Select(c, a, b))
            }
            Expr::Table(t, x) => {
                let x = self.expr(x);
                let k = match self.tables.iter().position(|u| Rc::ptr_eq(u, t)) {
                    Some(k) => k,
                    None => {
                        self.tables.push(t.clone());
                        self.tables.len() - 1
                    }
                };
                self.emit(Op::Table(k as u32, x))
            }
        }
    }

    /// A left fold of a logical connective; `unit` is its value for no operands.
    fn chain(&mut self, xs: &[Expr], make: fn(Value, Value) -> Op<Value>, unit: f64) -> Value {
        let vs: Vec<Value> = xs.iter().map(|x| self.expr(x)).collect();
        let mut acc = match vs.first() {
            Some(v) => {
                // A single operand still becomes 0 or 1.
                let unit = self.constant(unit);
                self.binary(make, *v, unit, false)
            }
            None => return self.constant(unit),
        };
        for v in &vs[1..] {
            acc = self.binary(make, acc, *v, false);
        }
        acc
    }

    /// A sum, with negated terms subtracted.
    fn sum(&mut self, terms: &[Expr]) -> Value {
        let mut acc: Option<(Value, bool)> = None;
        for t in terms {
            let (v, negative) = self.signed(t);
            acc = Some(match acc {
                None => (v, negative),
                Some((a, false)) if negative => (self.binary(Op::Sub, a, v, false), false),
                Some((a, false)) => (self.binary(Op::Add, a, v, true), false),
                // −a − v = −(a + v); −a + v = v − a.
                Some((a, true)) if negative => (self.binary(Op::Add, a, v, true), true),
                Some((a, true)) => (self.binary(Op::Sub, v, a, false), false),
            });
        }
        match acc {
            None => self.constant(0.0),
            Some((v, false)) => v,
            Some((v, true)) => self.emit(Op::Neg(v)),
        }
    }

    /// A term's magnitude and whether it is negated: `-2·x` gives (`2·x`, true).
    fn signed(&mut self, t: &Expr) -> (Value, bool) {
        match t {
            Expr::Mul(fs) => match fs.first().and_then(Expr::as_num) {
                Some(c) if c < 0.0 => {
                    let rest = &fs[1..];
                    let v = if c == -1.0 {
                        self.product(rest)
                    } else {
                        let m = self.constant(-c);
                        let r = self.product(rest);
                        self.binary(Op::Mul, m, r, true)
                    };
                    (v, true)
                }
                _ => (self.expr(t), false),
            },
            _ => (self.expr(t), false),
        }
    }

    /// A product, with negative powers divided out: `a·b·c^-1·d^-2` is `(a·b)/(c·d²)`.
    fn product(&mut self, factors: &[Expr]) -> Value {
        let mut num: Option<Value> = None;
        let mut den: Option<Value> = None;
        for f in factors {
            let (slot, v) = match f {
                Expr::Pow(b, x) if x.as_num().is_some_and(|p| p < 0.0) => {
                    let base = self.expr(b);
                    let p = x.as_num().unwrap_or(-1.0);
                    (&mut den, self.power(base, -p))
                }
                _ => (&mut num, self.expr(f)),
            };
            let acc = *slot;
            *slot = Some(match acc {
                None => v,
                Some(a) => self.binary(Op::Mul, a, v, true),
            });
        }
        match (num, den) {
            (None, None) => self.constant(1.0),
            (Some(n), None) => n,
            (n, Some(d)) => {
                let n = n.unwrap_or_else(|| self.constant(1.0));
                self.binary(Op::Div, n, d, false)
            }
        }
    }

    /// `base^p` for a constant `p`, by multiplication where exact.
    fn power(&mut self, base: Value, p: f64) -> Value {
        if p == 1.0 {
            base
        } else if p == 2.0 {
            self.binary(Op::Mul, base, base, true)
        } else if p == -1.0 {
            let one = self.constant(1.0);
            self.binary(Op::Div, one, base, false)
        } else if p.fract() == 0.0 && p.abs() < 64.0 {
            self.emit(Op::Powi(base, p as i32))
        } else if p == 0.5 {
            self.emit(Op::Call1(Func::Sqrt, base))
        } else {
            let x = self.constant(p);
            self.binary(Op::Powf, base, x, false)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::symbolic::Sym;

    fn s(i: u32) -> Expr {
        Expr::Sym(Sym(i))
    }

    /// Tape and tree agree on a mix of every kind of node.
    #[test]
    fn agrees_with_tree_evaluation() {
        let table = Rc::new(Table::linear("t", vec![0.0, 1.0, 2.0], vec![0.0, 2.0, 1.0]));
        let exprs = vec![
            s(0) - Expr::Num(3.0) * s(1) + Expr::Num(-1.0) * s(2),
            Expr::Num(-1.0) * s(0) * s(1) / (s(2) * s(2)),
            Expr::pow(s(0), Expr::Num(-3.0)) + Expr::pow(s(1), Expr::Num(0.5)),
            Expr::pow(s(0), s(1)) + Expr::call(Func::Atan2, vec![s(1), s(2)]),
            Expr::if_then_else(
                Expr::And(
                    vec![
                        Expr::cmp(CmpOp::Gt, s(0), Expr::Num(0.0)),
                        Expr::negation(Expr::cmp(CmpOp::Lt, s(1), s(2))),
                    ]
                    .into(),
                ),
                Expr::table(table.clone(), s(1)),
                Expr::Or(vec![s(2)].into()),
            ),
            Expr::add(vec![Expr::Num(-1.0) * s(0), Expr::Num(-2.0) * s(1)]),
        ];
        let mut tape = Tape::new(&exprs, 3);
        for point in [[0.7, 1.3, -0.4], [2.0, 0.25, 0.5], [-1.5, 3.0, 2.0]] {
            tape.run(&point);
            for (k, e) in exprs.iter().enumerate() {
                let (want, got) = (e.eval(&point), tape.result(k));
                assert!(
                    (want - got).abs() <= 1e-14 * want.abs().max(1.0)
                        || (want.is_nan() && got.is_nan()),
                    "expression {k} at {point:?}: tree {want}, tape {got}"
                );
            }
        }
    }

    /// The results no step reads are written straight into the output; beside them a
    /// result another result's step reads, a state as a result, a result given twice,
    /// a row whose terms pass the most one step takes. Every result equals the tree's,
    /// by either way of running, and into an output too short for them all.
    #[test]
    fn results_no_step_reads_go_straight_to_the_output() {
        // Slots: x0..x5 (the state), t, k and b (parameters).
        let (k, b) = (s(7), s(8));
        let row = |i: u32, j: u32| k.clone() * s(i) - b.clone() * s(j);
        let shared = Expr::call(Func::Sin, vec![row(1, 2)]);
        let long = Expr::add(
            (0..40)
                .map(|i| Expr::Num(i as f64 + 0.5) * s(i % 6))
                .collect(),
        );
        let exprs = vec![
            row(0, 1),
            shared.clone(),
            Expr::call(Func::Sin, vec![s(6)]) + k.clone() * s(3),
            shared * s(4),
            s(5),
            row(4, 5),
            long,
            row(0, 1),
        ];
        let values = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.25];
        let mut tape = Tape::with_parameters(&exprs, 9, 7..9, &values);
        // The sine read by result 3, the state and both places of the repeated row are
        // copied apart.
        assert_eq!(tape.scattered, [0, 1, 4, 7]);
        for y in [
            [0.75, -2.0, 0.5, 3.0, -1.25, 4.0],
            [0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        ] {
            let mut point = values;
            point[..6].copy_from_slice(&y);
            point[6] = 0.3;
            let want: Vec<f64> = exprs.iter().map(|e| e.eval(&point)).collect();
            let mut out = [f64::NAN; 8];
            assert_eq!(tape.run_state_into(&y, 0.3, &point, &mut out), None);
            assert_eq!(out.to_vec(), want);
            let mut out = [f64::NAN; 8];
            assert_eq!(tape.run_into(&point, &mut out), None);
            assert_eq!(out.to_vec(), want);
            assert!((0..8).all(|i| tape.result(i) == want[i]));
            let mut short = [f64::NAN; 5];
            assert_eq!(tape.run_state_into(&y, 0.3, &point, &mut short), None);
            assert_eq!(short, want[..5]);
        }
        // The first result that is not finite is named, whichever way it is written.
        let mut y = [0.75, -2.0, 0.5, 3.0, -1.25, 4.0];
        let mut out = [0.0; 8];
        y[4] = f64::INFINITY;
        assert_eq!(tape.run_state_into(&y, 0.3, &values, &mut out), Some(3));
        y[4] = 0.0;
        y[0] = f64::NAN;
        assert_eq!(tape.run_state_into(&y, 0.3, &values, &mut out), Some(0));
    }

    #[test]
    fn shared_subexpressions_are_computed_once() {
        let common = s(0) * s(1);
        let exprs = vec![
            common.clone() + s(2),
            Expr::call(Func::Sin, vec![common.clone()]),
            s(1) * s(0),
        ];
        let tape = Tape::new(&exprs, 3);
        // x0·x1 (once, either order), + x2, sin.
        assert_eq!(tape.instructions(), 3);
    }

    #[test]
    fn constants_fold_but_a_nan_is_left_to_run_time() {
        let exprs = vec![
            Expr::Num(2.0) * Expr::call(Func::Exp, vec![Expr::Num(0.0)]) + s(0),
            Expr::call(Func::Log, vec![Expr::Num(-1.0)]),
        ];
        let mut tape = Tape::new(&exprs, 1);
        // 2·exp(0) folds to 2; log(−1) is computed once, before the runs, and is still
        // reported at run time.
        assert_eq!(tape.instructions(), 1);
        let mut out = [0.0; 2];
        assert_eq!(tape.run_into(&[1.0], &mut out), Some(1));
        assert_eq!(out[0], 3.0);
    }

    #[test]
    fn parameters_run_before_and_specialise_the_rest() {
        // x·m/k + c, parameters m, k, c in slots 1, 2, 3: m/k is known once they are
        // set, so the run is one linear combination, (m/k)·x + c.
        let exprs = vec![s(0) * s(1) * Expr::recip(s(2)) + s(3)];
        let mut tape = Tape::with_parameters(&exprs, 4, 1..4, &[0.0; 4]);
        let mut out = [0.0];
        tape.set_parameters(&[0.0, 3.0, 2.0, 1.0]);
        tape.run_into(&[5.0, 3.0, 2.0, 1.0], &mut out);
        assert_eq!(out[0], 5.0 * 3.0 / 2.0 + 1.0);
        assert_eq!(tape.instructions(), 1);
        // m = 1 and c = 0: the product with m and the sum with c are gone, x/k is left.
        tape.set_parameters(&[0.0, 1.0, 2.0, 0.0]);
        assert_eq!(tape.instructions(), 1);
        tape.run_into(&[5.0, 1.0, 2.0, 0.0], &mut out);
        assert_eq!(out[0], 2.5);
        // And back, with other values.
        tape.set_parameters(&[0.0, 4.0, 2.0, -1.0]);
        tape.run_into(&[5.0, 4.0, 2.0, -1.0], &mut out);
        assert_eq!(out[0], 9.0);
    }

    /// A chain's rows, `k·q1 + b·v1/m − k·q2` and the like over shared products: one
    /// linear combination a row, equal to the tree's value to rounding.
    #[test]
    fn sums_of_known_multiples_are_one_step() {
        let (k, b, m) = (s(3), s(4), s(5));
        let force = |q: u32, v: u32| k.clone() * s(q) + b.clone() * s(v) * Expr::recip(m.clone());
        let exprs = vec![
            force(0, 1) - k.clone() * s(2),
            k.clone() * s(2) - b.clone() * s(1) * Expr::recip(m.clone()),
            Expr::call(Func::Sin, vec![force(0, 2)]),
        ];
        let mut tape = Tape::with_parameters(&exprs, 6, 3..6, &[0.0; 6]);
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..100 {
            let mut point = [0.0; 6];
            for p in &mut point {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                *p = (x >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0;
            }
            point[5] += 3.0;
            tape.set_parameters(&point);
            // Two rows of one step each; the sine's argument is a third, then the sine.
            assert_eq!(tape.instructions(), 4);
            tape.run(&point);
            for (i, e) in exprs.iter().enumerate() {
                let (want, got) = (e.eval(&point), tape.result(i));
                assert!(
                    (want - got).abs() <= 1e-14 * 8.0,
                    "row {i} at {point:?}: {want} against {got}"
                );
            }
        }
        // A non-finite value still shows: 0·∞ is NaN in a combination too.
        tape.set_parameters(&[0.0, 0.0, 0.0, 0.0, 1.0, 1.0]);
        tape.run(&[0.0, 1.0, f64::INFINITY, 0.0, 1.0, 1.0]);
        assert!(tape.result(0).is_nan());
    }

    /// Results of every kind read out together: computed ones (in the results' block),
    /// an input, a constant, a parameter, a value that is also an earlier result and one
    /// a parameter equal to 1 makes an alias of an input; and the first that is not
    /// finite is the one named.
    #[test]
    fn results_of_every_kind_are_read_out_in_order() {
        // Slots: x0, x1 (the state), t, p (a parameter).
        let exprs = vec![
            s(0) - s(1),
            s(1),
            Expr::Num(2.5),
            s(3),
            s(0) - s(1),
            s(0) * s(3),
            Expr::call(Func::Sin, vec![s(2)]) * s(0),
            Expr::recip(s(1)),
        ];
        let mut tape = Tape::with_parameters(&exprs, 4, 3..4, &[0.0; 4]);
        for p in [1.0, -0.5] {
            tape.set_parameters(&[0.0, 0.0, 0.0, p]);
            for y in [[0.75, -2.0], [3.0, 0.5]] {
                let mut out = [f64::NAN; 8];
                let point = [y[0], y[1], 0.3, p];
                assert_eq!(tape.run_state_into(&y, 0.3, &point, &mut out), None);
                tape.run(&point);
                for (k, e) in exprs.iter().enumerate() {
                    assert_eq!(out[k], e.eval(&point), "result {k} at {point:?}");
                    assert_eq!(tape.result(k), out[k], "result {k} at {point:?}");
                }
            }
        }
        let mut out = [0.0; 8];
        assert_eq!(
            tape.run_state_into(&[1.0, 0.0], 0.3, &[0.0; 4], &mut out),
            Some(7)
        );
        assert_eq!(
            tape.run_state_into(&[f64::NAN, 0.0], 0.3, &[0.0; 4], &mut out),
            Some(0)
        );
    }
}
